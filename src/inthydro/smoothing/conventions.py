"""The kernel conventions of the particle codes: each code's smoothing length ``h`` mapped to our
``r0`` (docs/theory/interpolant.md#kernels: the decay length of the gaussian, the support radius of
a compact kernel), kernel by kernel, with the code's own formula ``W_code(r, h, d)``.

Each formula is written out here from the code's source (file and commit below), not derived
from our kernels, so that ``tests/test_conventions.py`` can hold one against the other.  Where a
code's kernel is not exactly ours the entry says so and carries the exact difference:

* ``scale``: ``W_code = scale · f_ours`` where both are nonzero; 1 unless the code rounds or
  miscomputes its normalising constant;
* ``cutoff``: the code truncates at ``cutoff · h`` a kernel that is ours untruncated;
* ``integral``: ``∫ W_code d^d r`` in closed form (1 for an exact kernel).

Sources read (the newest snapshot of each repository at the time of writing):

* **PySPH**, ``pysph/base/kernels.py`` (pypr/pysph a57e6534, 2025-06): ``q = r/h``, every class
  has ``radius_scale`` 2 (splines, Wendlands) or 3 (``QuinticSpline``, ``Gaussian``) and its
  normalisation ``fac``.  ``SuperGaussian`` has no counterpart here.
* **DualSPHysics**, ``src/source/FunSphKernel.h`` (DualSPHysics/DualSPHysics ef3721a8, 2025-04):
  ``GetKernelCubic_*`` and ``GetKernelWendland_*``, ``KernelSize = 2h``, 2D (``sim2d``) and 3D;
  computed in single precision, which is not modelled.
* **SPHinXsys**, ``src/shared/kernels/kernel_wendland_c2.cpp``, ``kernel_cubic_B_spline.cpp``,
  ``base_kernel.cpp`` (Xiangyu-Hu/SPHinXsys 9f33297d): ``W = factor_W_dD · W_dD(r/h)``, support
  ``kernel_size · h = 2h``.  ``KernelLaguerreGauss``, ``KernelQuadratic``, ``KernelHyperbolic``
  and the tabulated and anisotropic kernels have no counterpart here.
* **LAMMPS** SDPD and SPH, ``src/DPD-SMOOTH/pair_sdpd_taitwater_isothermal.cpp`` and
  ``src/SPH/pair_sph_*.cpp`` (lammps/lammps): the Lucy kernel (Lucy 1977, AJ 82, 1013), whose pair
  coefficient ``h`` is the cutoff, so r0 = h.  The pair styles use only its derivative,
  ``dW/dr = −C r (h − r)² / h^{d+4}`` with ``C = 19.098593171027440292`` (2D),
  ``25.066903536973515383`` (3D); ``W`` is ``5/(π h²)`` resp. ``105/(16π h³)`` times
  ``(1 + 3q)(1 − q)³`` (the constants 1.5915494309189533576, 2.0889086280811262819 of its source).
  ``pair_style sph/rhosum`` (density summation) uses instead the quartic ``(1 − r²/h²)⁴``
  (``5/(π h²)``, ``2.1541870227086614782/h³``), which has no counterpart here.  No 1D.

``inthydro`` is the identity: every kernel of the library, h = r0.
"""
from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import Callable

import numpy as np

from .._checks import did_you_mean, finite_number
from .base import DIMENSIONS, kernel_names
from .lookup import kernel


@dataclass(frozen=True)
class CodeKernel:
    """One kernel of one code, as the code defines it."""
    #: the code's own names for it (class, string name), the first the one it is known by
    names: tuple
    #: our kernel
    kernel: str
    #: r0 = factor · h
    factor: float
    #: the dimensions the code has it in and we map it in
    dims: tuple
    #: the code's formula ``W_code(r, h, d)``
    W: Callable
    #: ``W_code = scale[d] · f_ours`` where both are nonzero (default 1)
    scale: dict = field(default_factory=dict)
    #: the code truncates at ``cutoff · h`` (None: at our support, or nowhere)
    cutoff: float | None = None
    #: ``∫ W_code d^d r`` by closed form, where it is not ``scale[d]``: ``{d: value}``, or a
    #: function of d (evaluated when asked for, so that the module imports no special functions)
    integral: dict | Callable = field(default_factory=dict)
    #: the code's ``dW/dr (r, h, d)`` where the code computes it separately (None: not recorded)
    dW: Callable | None = None
    #: dimensions the code has the kernel in but that we cannot map, and why
    unmatched: dict = field(default_factory=dict)
    #: how it differs from ours, in words ("" when it is ours exactly)
    note: str = ""

    def scale_in(self, d) -> float:
        return self.scale.get(d, 1.0)

    def integral_in(self, d) -> float:
        if callable(self.integral):
            return self.integral(d)
        return self.integral.get(d, self.scale_in(d))


def _piecewise(r, h, pieces):
    """``Σ value(q)`` over the pieces ``(lo, hi, value)`` with ``lo <= q < hi``, q = r/h."""
    q = np.abs(np.asarray(r, dtype=float)) / h
    out = np.zeros_like(q)
    for lo, hi, value in pieces:
        sel = (q >= lo) & (q < hi)
        out[sel] = value(q[sel])
    return out


def _sigma(d, h, factors):
    """A code's normalisation: ``factors[d] / h^d``."""
    return factors[d] / h**d


# ---- PySPH, pysph/base/kernels.py ----------------------------------------------------------------
PI = math.pi


def _pysph_cubic(r, h, d):   # CubicSpline.kernel: 1 - 1.5 q^2 (1 - 0.5 q); 0.25 (2 - q)^3
    s = _sigma(d, h, {1: 2.0 / 3.0, 2: 10.0 / (7.0 * PI), 3: 1.0 / PI})
    return s * _piecewise(r, h, [(0.0, 1.0, lambda q: 1 - 1.5 * q * q * (1 - 0.5 * q)),
                                 (1.0, 2.0, lambda q: 0.25 * (2 - q) ** 3)])


def _pysph_quintic(r, h, d):   # QuinticSpline.kernel: (3-q)^5 - 6 (2-q)^5 + 15 (1-q)^5
    s = _sigma(d, h, {1: 1.0 / 120.0, 2: 7.0 / (478.0 * PI), 3: 1.0 / (120.0 * PI)})
    return s * _piecewise(r, h, [
        (0.0, 1.0, lambda q: (3 - q) ** 5 - 6 * (2 - q) ** 5 + 15 * (1 - q) ** 5),
        (1.0, 2.0, lambda q: (3 - q) ** 5 - 6 * (2 - q) ** 5),
        (2.0, 3.0, lambda q: (3 - q) ** 5)])


def _pysph_wendland(factors, profile):
    def W(r, h, d):
        return _sigma(d, h, factors) * _piecewise(r, h, [(0.0, 2.0, profile)])
    return W


def _gaussian_mass_within_3h(d):
    """``P(d/2, 9)``: the mass of the untruncated unit gaussian inside r = 3h in d dimensions (the
    regularized lower incomplete gamma function; scipy's, imported here when first asked for)."""
    from scipy import special
    return float(special.gammainc(d / 2, 9.0))


def _pysph_gaussian(r, h, d):   # Gaussian.kernel: (1/sqrt(pi))^d exp(-q^2) h^-d for q < 3
    return _sigma(d, h, {d: math.pi ** (-d / 2)}) * _piecewise(r, h, [(0.0, 3.0, lambda q: np.exp(-q * q))])


PYSPH = (
    CodeKernel(("CubicSpline",), "cubic-spline", 2.0, (1, 2, 3), _pysph_cubic),
    CodeKernel(("QuinticSpline",), "quintic-spline", 3.0, (1, 2, 3), _pysph_quintic),
    CodeKernel(("WendlandQuinticC2_1D",), "wendland-c2", 2.0, (1,),
               _pysph_wendland({1: 5.0 / 8.0}, lambda q: (1 - 0.5 * q) ** 3 * (1.5 * q + 1))),
    CodeKernel(("WendlandQuintic",), "wendland-c2", 2.0, (2, 3),
               _pysph_wendland({2: 7.0 / (4.0 * PI), 3: 21.0 / (16.0 * PI)},
                               lambda q: (1 - 0.5 * q) ** 4 * (2 * q + 1))),
    CodeKernel(("WendlandQuinticC4_1D",), "wendland-c4", 2.0, (1,),
               _pysph_wendland({1: 0.75}, lambda q: (1 - 0.5 * q) ** 5 * (2 * q * q + 2.5 * q + 1))),
    CodeKernel(("WendlandQuinticC4",), "wendland-c4", 2.0, (2, 3),
               _pysph_wendland({2: 9.0 / (4.0 * PI), 3: 495.0 / (256.0 * PI)},
                               lambda q: (1 - 0.5 * q) ** 6 * (35.0 / 12.0 * q * q + 3 * q + 1))),
    CodeKernel(("WendlandQuinticC6_1D",), "wendland-c6", 2.0, (1,),
               _pysph_wendland({1: 55.0 / 64.0}, lambda q: (1 - 0.5 * q) ** 7
                               * (2.625 * q**3 + 4.75 * q * q + 3.5 * q + 1))),
    CodeKernel(("WendlandQuinticC6",), "wendland-c6", 2.0, (2, 3),
               _pysph_wendland({2: 78.0 / (28.0 * PI), 3: 1365.0 / (512.0 * PI)},
                               lambda q: (1 - 0.5 * q) ** 8 * (4 * q**3 + 6.25 * q * q + 4 * q + 1))),
    CodeKernel(("Gaussian",), "gaussian", 1.0, (1, 2, 3), _pysph_gaussian, cutoff=3.0,
               # the mass of the untruncated gaussian inside r = 3h: P(d/2, 9)
               integral=_gaussian_mass_within_3h,
               note="truncated at 3h, normalised as the untruncated gaussian: integral P(d/2, 9)"),
)


# ---- DualSPHysics, src/source/FunSphKernel.h ------------------------------------------------------
def _dsph_cubic(r, h, d):   # GetKernelCubic_Wab: a2 (1 + (0.75 q - 1.5) q^2); a2/4 (2 - q)^3
    a2 = _sigma(d, h, {2: 10.0 / (PI * 7.0), 3: 1.0 / PI})
    return _piecewise(r, h, [(0.0, 1.0, lambda q: a2 * (1 + (0.75 * q - 1.5) * q * q)),
                             (1.0, 2.0, lambda q: 0.25 * a2 * (2 - q) ** 3)])


def _dsph_wendland(r, h, d):   # GetKernelWendland_Wab: awen (2q + 1)(1 - q/2)^4
    awen = _sigma(d, h, {2: 0.557, 3: 0.41778})
    return _piecewise(r, h, [(0.0, 2.0, lambda q: awen * (q + q + 1) * (1 - 0.5 * q) ** 4)])


DUALSPHYSICS = (
    CodeKernel(("CubicSpline", "Cubic"), "cubic-spline", 2.0, (2, 3), _dsph_cubic),
    CodeKernel(("Wendland",), "wendland-c2", 2.0, (2, 3), _dsph_wendland,
               scale={2: 0.557 / (7.0 / (4.0 * PI)), 3: 0.41778 / (21.0 / (16.0 * PI))},
               note="constants rounded: 0.557/h^2, 0.41778/h^3 for 7/(4 pi h^2), 21/(16 pi h^3)"),
)


# ---- SPHinXsys, src/shared/kernels/ ---------------------------------------------------------------
def _sphinxsys_wendland(r, h, d):   # KernelWendlandC2: factor_W_dD (1 - 0.5 q)^4 (1 + 2q)
    factor = _sigma(d, h, {1: 3.0 / 4.0, 2: 7.0 / (4.0 * PI), 3: 21.0 / (16.0 * PI)})
    return factor * _piecewise(r, h, [(0.0, 2.0, lambda q: (1 - 0.5 * q) ** 4 * (1 + 2 * q))])


def _sphinxsys_cubic(r, h, d):   # KernelCubicBSpline: 1 - 3 q^2 (1 - q/2)/2; (2 - q)^3/4
    factor = _sigma(d, h, {1: 2.0 / 3.0, 2: 10.0 / (7.0 * PI), 3: 1.0 / PI})
    return factor * _piecewise(r, h, [(0.0, 1.0, lambda q: 1 - 3 * q * q * (1 - q / 2) / 2),
                                      (1.0, 2.0, lambda q: (2 - q) ** 3 / 4)])


SPHINXSYS = (
    CodeKernel(("KernelWendlandC2", "Wendland2CKernel"), "wendland-c2", 2.0, (2, 3),
               _sphinxsys_wendland,
               unmatched={1: "its 1D form 3/(4h) (1-q/2)^4 (1+2q) is the 3D Wendland function, "
                             "not our 1D wendland-c2"}),
    CodeKernel(("KernelCubicBSpline", "CubicBSpline"), "cubic-spline", 2.0, (1, 2, 3),
               _sphinxsys_cubic),
)


# ---- LAMMPS SDPD / SPH ----------------------------------------------------------------------------
def _lammps_lucy(r, h, d):   # Lucy: wf = C (h + 3r) ((h - r)/h^2)^3 [/h in 3D]
    C = {2: 1.5915494309189533576, 3: 2.0889086280811262819}[d]
    r = np.abs(np.asarray(r, dtype=float))
    wf = np.where(r < h, (h - r) / h**2, 0.0)
    return C * (h + 3 * r) * wf**3 / h ** (d - 2)


def _lammps_lucy_dw(r, h, d):   # the pair styles' wfd, times the r it "is lacking"
    C = {2: 19.098593171027440292, 3: 25.066903536973515383}[d]
    r = np.abs(np.asarray(r, dtype=float))
    wfd = np.where(r < h, h - r, 0.0)
    return -C * wfd * wfd / h ** (d + 4) * r


LAMMPS_SDPD = (
    CodeKernel(("Lucy",), "lucy", 1.0, (2, 3), _lammps_lucy, dW=_lammps_lucy_dw),
)


def _identity():
    def W(name):
        return lambda r, h, d: kernel(name, h).f(r, d)
    return tuple(CodeKernel((name,), name, 1.0, DIMENSIONS, W(name)) for name in kernel_names())


_TABLES = {"pysph": PYSPH, "dualsphysics": DUALSPHYSICS, "sphinxsys": SPHINXSYS,
           "lammps-sdpd": LAMMPS_SDPD}

#: the conventions a case's ``kernel.convention`` may name
CONVENTIONS = ("inthydro",) + tuple(_TABLES)


def check_convention(convention) -> str:
    """``convention``, or a ``ValueError`` naming the known ones (and the closest)."""
    if convention not in CONVENTIONS:
        raise ValueError(f"kernel.convention={convention!r}: must be one of {', '.join(CONVENTIONS)}"
                         f"{did_you_mean(convention, CONVENTIONS)}")
    return convention


def table(convention) -> tuple:
    """The kernels of ``convention``: a tuple of :class:`CodeKernel`."""
    check_convention(convention)
    return _identity() if convention == "inthydro" else _TABLES[convention]


def _matches(convention, name):
    """The entries ``name`` (the code's name or ours, any case) may mean, and every name known."""
    entries = table(convention)
    key = str(name).lower()
    found = [e for e in entries if key in {n.lower() for n in e.names} or key == e.kernel]
    return found, [n for e in entries for n in e.names]


def entry(convention, name, ndim=None) -> CodeKernel:
    """The :class:`CodeKernel` that ``name`` means in ``convention`` (in ``ndim`` dimensions
    when given); ``ValueError`` naming ``kernel.name`` or ``kernel.convention`` otherwise."""
    found, known = _matches(convention, name)
    if not found:
        if convention == "inthydro":
            raise ValueError(f"kernel.name={name!r}: must be one of {', '.join(known)}"
                             f"{did_you_mean(name, known)}")
        ours = sorted({e.kernel for e in table(convention)})
        raise ValueError(f"kernel.name={name!r}: not a kernel of kernel.convention={convention!r}, "
                         f"which has {', '.join(known)} (ours: {', '.join(ours)})"
                         f"{did_you_mean(name, known + ours)}")
    if ndim is not None:
        in_dim = [e for e in found if ndim in e.dims]
        if not in_dim:
            dims = sorted({d for e in found for d in e.dims})
            why = "; ".join(e.unmatched[ndim] for e in found if ndim in e.unmatched)
            raise ValueError(f"kernel.name={name!r}: kernel.convention={convention!r} maps it in "
                             f"{', '.join(map(str, dims))}D only, not in {ndim}D"
                             + (f" ({why})" if why else ""))
        found = in_dim
    if len({e.factor for e in found}) > 1:   # pragma: no cover - no table has such a kernel
        raise ValueError(f"kernel.name={name!r}: ambiguous in kernel.convention={convention!r} "
                         "without the dimension")
    return found[0]


def resolve(convention, name, h, ndim=None):
    """``(kernel_name, r0)``: our kernel and its r0 for the kernel ``name`` (the code's name or
    ours, any case) of ``convention`` with that code's smoothing length ``h``."""
    h = finite_number("kernel.h", h, above=0)
    e = entry(convention, name, ndim)
    return e.kernel, e.factor * h


def smoothing_length(convention, kernel_name, r0, ndim=None) -> float:
    """The inverse of :func:`resolve`: the code's ``h`` for our ``r0`` (for particle files)."""
    r0 = finite_number("kernel.r0", r0, above=0)
    return r0 / entry(convention, kernel_name, ndim).factor


def describe(conventions=None) -> str:
    """The conventions as a text table (docs/theory/interpolant.md#kernels): each code kernel, ours,
    r0/h, the dimensions, ``∫ W_code d^d r`` in each, and, below it, how each marked kernel
    differs."""
    rows = [("convention", "code's kernel", "ours", "r0/h", "dims", "integral of W_code")]
    notes = []
    for conv in conventions or CONVENTIONS[1:]:
        for e in table(conv):
            integral = ", ".join("1" if e.integral_in(d) == 1 else f"{e.integral_in(d):.9f}"
                                 for d in e.dims)
            dims = ",".join(map(str, e.dims)) + "".join(f" (not {d})" for d in e.unmatched)
            mark = ""
            for text in [e.note] + [f"{d}D: {why}" for d, why in e.unmatched.items()]:
                if text:
                    notes.append(f"({len(notes) + 1}) {conv} {e.names[0]}: {text}")
                    mark += f" ({len(notes)})"
            rows.append((conv, " | ".join(e.names), e.kernel, f"{e.factor:g}", dims,
                         integral + mark))
    widths = [max(len(r[i]) for r in rows) for i in range(len(rows[0]))]
    lines = ["  ".join(c.ljust(w) for c, w in zip(r, widths)).rstrip() for r in rows]
    lines.insert(1, "-" * max(map(len, lines)))
    return "\n".join(lines + notes)
