"""Radial smoothing kernels: the common interface and the radial transforms.

A kernel is a normalized radial function ``f(r; r0)`` in ``d`` dimensions (Eq. 4 of the paper,
``∫ f d^d r = 1``), written through a dimensionless profile ``φ_d(q)`` of ``q = r / r0``:

    f(r) = φ_d(r / r0) / (N_d r0^d),     N_d = S_d ∫ φ_d(q) q^{d-1} dq,

with ``S_d = 2, 2π, 4π`` the measure of the unit sphere.  From it
(docs/theory/interpolant.md#kernels):

* ``W(r) = -∂f/∂r`` (Eq. 3), the weight function of the interpolant, Eq. 1;
* the moments of Eq. 2, ``∫ |r|^n W d^d r = r0^{n-1} M_n``; integrating by parts,
  ``M_n = (n + d - 1) ⟨q^{n-1}⟩`` with ``⟨q^m⟩ = ∫ (r/r0)^m f d^d r``, so ``M_1 = d``;
* ``σ² = ⟨r²⟩ / d`` and the Eq. 6 coefficient ``c2 = M_3 / (2 d (d + 2)) = ⟨q²⟩ / (2 d)``;
* the Fourier transform ``f̂(k) = S_d ∫ f(r) Ω_d(k r) r^{d-1} dr`` with ``Ω_1 = cos``,
  ``Ω_2 = J_0``, ``Ω_3 = sin x / x``, and its Taylor series
  ``f̂ = Γ(d/2) Σ_n (-(k r0)²/4)^n ⟨q^{2n}⟩ / (n! Γ(n + d/2)) = 1 - c2 (k r0)² + ...``.

Subclasses supply the profile, its derivative and whatever closed forms exist; the quadrature
here is the fallback for the rest.
"""
from __future__ import annotations

import math
from functools import lru_cache
from typing import NamedTuple

import numpy as np

from .._checks import finite_number

DIMENSIONS = (1, 2, 3)


def sphere_measure(d: int) -> float:
    """``S_d = 2 π^{d/2} / Γ(d/2)``: 2, 2π, 4π."""
    return 2 * math.pi ** (d / 2) / math.gamma(d / 2)


def check_ndim(ndim) -> int:
    """``ndim`` as an int, or a ``ValueError`` unless it is 1, 2 or 3."""
    if ndim not in DIMENSIONS:
        raise ValueError(f"ndim={ndim!r}: must be 1, 2 or 3")
    return int(ndim)


def radial_wave(d: int, x):
    """``Ω_d(x)``, the angular average of ``e^{i k·r}`` over the sphere of radius r, x = k r."""
    if d == 1:
        return np.cos(x)
    if d == 2:
        from scipy import special       # here, not at import: the package's start-up
        return special.j0(x)
    return np.sinc(x / np.pi)


@lru_cache(maxsize=None)
def gauss_legendre(n: int):
    """Gauss–Legendre nodes and weights on [0, 1]."""
    x, w = np.polynomial.legendre.leggauss(n)
    return 0.5 * (x + 1.0), 0.5 * w


def moment_series(kappa, d, qmoment, terms=40):
    """Taylor series of ``f̂`` in ``κ = k r0``: ``Γ(d/2) Σ_n (-κ²/4)^n ⟨q^{2n}⟩ / (n! Γ(n+d/2))``.

    Exact moments make this accurate where closed forms cancel (small κ); for a kernel of compact
    support (``⟨q^{2n}⟩ ≤ 1``) 40 terms converge to round-off for ``κ ≤ 6``.
    """
    kappa = np.asarray(kappa, dtype=float)
    z = -0.25 * kappa**2
    total = np.zeros_like(kappa)
    for n in reversed(range(terms)):
        coef = qmoment(2 * n) * math.exp(math.lgamma(d / 2) - math.lgamma(n + 1) - math.lgamma(n + d / 2))
        total = total * z + coef
    return total


def radial_fourier_quadrature(g, edges, kappa, d, nodes=16, max_elements=4_000_000):
    """``S_d ∫ g(q) Ω_d(κ q) q^{d-1} dq`` over the pieces ``edges[i] .. edges[i+1]``.

    Each piece is split into sub-intervals of at most half an oscillation (``π / κ``) and each
    sub-interval integrated by ``nodes``-point Gauss–Legendre: for a profile smooth on every piece
    this converges to round-off.  ``g`` is the normalized profile ``φ_d / N_d``.
    """
    kappa = np.asarray(kappa, dtype=float)
    flat = kappa.ravel()
    out = np.empty_like(flat)
    uniq, inverse = np.unique(flat, return_inverse=True)
    vals = np.empty_like(uniq)
    edges = np.asarray(edges, dtype=float)
    width = np.diff(edges)
    x0, w0 = gauss_legendre(nodes)
    # group kappas by the number of sub-intervals they need
    nsub_all = np.maximum(1, np.ceil(uniq * width.max() / np.pi)).astype(int)
    for nsub in np.unique(nsub_all):
        sel = np.nonzero(nsub_all == nsub)[0]
        q_list, w_list = [], []
        for a, b in zip(edges[:-1], edges[1:]):
            sub = np.linspace(a, b, nsub + 1)
            h = np.diff(sub)
            q_list.append((sub[:-1, None] + h[:, None] * x0[None, :]).ravel())
            w_list.append((h[:, None] * w0[None, :]).ravel())
        q = np.concatenate(q_list)
        w = np.concatenate(w_list) * g(q) * q ** (d - 1) * sphere_measure(d)
        chunk = max(1, max_elements // q.size)
        for start in range(0, sel.size, chunk):
            idx = sel[start:start + chunk]
            vals[idx] = radial_wave(d, uniq[idx, None] * q[None, :]) @ w
    out[:] = vals[inverse]
    return out.reshape(kappa.shape)


class Kernel:
    """A normalized radial kernel of width ``r0`` in 1, 2 and 3 dimensions.

    Public methods take physical ``r`` or ``k`` and the dimension ``ndim``; private ones work on the
    dimensionless ``q = r / r0`` and ``κ = k r0``.
    """

    name = "abstract"
    #: support radius in units of r0 (``f = 0`` for ``r >= support * r0``), or None if unbounded
    support: float | None = None

    def __init__(self, r0):
        self.r0 = finite_number("r0", r0, above=0)

    def __repr__(self):
        return f"kernel({self.name!r}, r0={self.r0!r})"

    # ---- to be provided by subclasses (dimensionless) -----------------------------------
    def _phi(self, q, d):
        raise NotImplementedError

    def _dphi(self, q, d):
        raise NotImplementedError

    def _norm(self, d) -> float:
        """``N_d = S_d ∫ φ_d(q) q^{d-1} dq``."""
        raise NotImplementedError

    def _qmoment(self, m, d) -> float:
        """``⟨q^m⟩ = S_d ∫ q^{m+d-1} φ_d dq / N_d``."""
        raise NotImplementedError

    def _fhat(self, kappa, d):
        raise NotImplementedError

    def truncation(self, d, rtol=1e-18) -> float:
        """A radius (units of r0) beyond which ``|W|`` has fallen below ``rtol`` of its scale;
        the support for compact kernels."""
        if self.support is not None:
            return self.support
        raise NotImplementedError

    # ---- public, physical units ----------------------------------------------------------
    def f(self, r, ndim):
        """The kernel ``f(r; r0)``, normalized in ``ndim`` dimensions (Eq. 4)."""
        d = check_ndim(ndim)
        q = np.abs(np.asarray(r, dtype=float)) / self.r0
        with np.errstate(divide="ignore", invalid="ignore"):
            return self._phi(q, d) / (self._norm(d) * self.r0**d)

    def W(self, r, ndim):
        """The weight function ``W = -∂f/∂r`` of Eqs. 1 and 3."""
        d = check_ndim(ndim)
        q = np.abs(np.asarray(r, dtype=float)) / self.r0
        with np.errstate(divide="ignore", invalid="ignore"):
            return -self._dphi(q, d) / (self._norm(d) * self.r0 ** (d + 1))

    def fhat(self, k, ndim):
        """Fourier transform ``f̂(|k|)`` in ``ndim`` dimensions; ``f̂(0) = 1``."""
        d = check_ndim(ndim)
        kappa = np.abs(np.asarray(k, dtype=float)) * self.r0
        return self._fhat(kappa, d)

    def value(self, r, ndim):
        """The kernel a code's pair values ``W_ij`` use (summation density, XSPH): f itself,
        except for a kernel cut as a code cuts it (:class:`~inthydro.smoothing.cut.CutKernel`)."""
        return self.f(r, ndim)

    def value_fhat(self, k, ndim):
        """The transform of :meth:`value`: ``f̂``, except for a cut kernel."""
        return self.fhat(k, ndim)

    def moment(self, n, ndim) -> float:
        """Dimensionless moment ``M_n`` of Eq. 2, ``∫ |r|^n W d^d r = r0^{n-1} M_n`` (n >= 1)."""
        d = check_ndim(ndim)
        if n < 1:
            raise ValueError(f"n={n!r}: moments of W are defined for n >= 1")
        return (n + d - 1) * self._qmoment(n - 1, d)

    def sigma(self, ndim) -> float:
        """Width ``σ`` with ``σ² = ⟨r²⟩ / d`` (physical units)."""
        d = check_ndim(ndim)
        return self.r0 * math.sqrt(self._qmoment(2, d) / d)

    def c2(self, ndim) -> float:
        """Coefficient of Eq. 6, ``I[A] = ∇A + c2 r0² ∇∇²A + ...``: ``M_3 / (2d(d+2))``."""
        d = check_ndim(ndim)
        return self.moment(3, d) / (2 * d * (d + 2))

    #: spacing in κ = k r0 of the samples on which :meth:`fhat_zero` looks for sign changes
    ZERO_SEARCH_STEP = 0.005

    def fhat_zero(self, ndim, kmax_r0=30.0):
        """First zero of ``f̂`` and its deepest negative lobe, ``κ = k r0`` in ``(0, kmax_r0]``.

        Returns ``FhatZeros(zero, tolerance, lobe)``: ``zero`` the first ``κ`` where ``f̂``
        vanishes, a sign change or an even-order zero such as the fourth-order ones of
        ``sinc^4``; a zero of high order (sinc⁴'s, or the fifth-order sign change of sinc⁵) is
        fixed only to within the band where ``|f̂|`` is below 1e-14, so ``zero`` is that band's
        centre and ``tolerance`` its half-width (1e-12 at least: a simple zero's);
        ``lobe = (κ_min, f̂_min)`` the minimum of ``f̂`` where it is negative; each None where
        there is none in the range.  These are the modes that the interpolant ``i k f̂``
        cannot see or sees with the wrong sign.
        """
        from scipy import optimize

        d = check_ndim(ndim)
        # a fixed resolution in κ, so that a narrow negative dip is found whatever kmax_r0 is
        kap = np.linspace(0.0, kmax_r0, int(math.ceil(kmax_r0 / self.ZERO_SEARCH_STEP)) + 1)[1:]
        fh = self._fhat(kap, d)
        tau = 1e-14
        value = lambda x: float(self._fhat(np.array(x), d))  # noqa: E731

        def band(x0, i):
            """Centre and half-width of the band around the zero ``x0`` (near sample ``i``)
            where ``|f̂| <= tau``, from the nearest samples outside it on either side."""
            outside = np.abs(fh) > tau
            left, right = np.nonzero(outside[:i])[0], np.nonzero(outside[i:])[0]
            g = lambda x: abs(value(x)) - tau  # noqa: E731
            lo = optimize.brentq(g, kap[left[-1]], x0, xtol=1e-14) if left.size and g(x0) < 0 else x0
            hi = (optimize.brentq(g, x0, kap[i + right[0]], xtol=1e-14)
                  if right.size and g(x0) < 0 else x0)
            if hi - lo <= 2e-12:
                return x0, 1e-12
            return 0.5 * (lo + hi), 0.5 * (hi - lo)

        zero, tol = None, None
        neg = np.nonzero(fh < 0)[0]
        end = neg[0] if neg.size else kap.size
        # double zeros (f̂ touching 0 without changing sign, as sinc^4 does) before any sign change
        interior = np.nonzero((fh[1:-1] < fh[:-2]) & (fh[1:-1] <= fh[2:]))[0] + 1
        for i in interior[interior < end]:
            res = optimize.minimize_scalar(value, bounds=(kap[i - 1], kap[i + 1]),
                                           method="bounded", options={"xatol": 1e-12})
            if not (np.abs(fh[i:]) > 1e-10).any():   # f̂ stays near round-off from here on (the gaussian
                break                        # underflows, a smooth kernel decays): no zero can
            #                                  be told apart from rounding there
            if abs(res.fun) < 1e-13:
                # an even-order zero is flat, fixed only to within the band where |f̂| is
                # below round-off: report its centre and half-width
                zero, tol = band(float(res.x), i)
                break
        if zero is None and neg.size:
            i = neg[0]
            zero, tol = band(optimize.brentq(value, kap[i - 1], kap[i], xtol=1e-13), i)
        lobe = None
        i = int(np.argmin(fh))
        if fh[i] < 0:
            lobe = (float(kap[i]), float(fh[i]))
        return FhatZeros(zero, tol, lobe)


class FhatZeros(NamedTuple):
    zero: float | None
    tolerance: float | None
    lobe: tuple[float, float] | None


_KERNELS: dict[str, type] = {}


def register_kernel(cls):
    """Class decorator: make a kernel class available by its ``name``."""
    _KERNELS[cls.name] = cls
    return cls


def kernel_names() -> list[str]:
    """The names of the registered kernels, in registration order."""
    return list(_KERNELS)


def kernel_class(name):
    """The registered kernel class called ``name``, or None."""
    return _KERNELS.get(name)
