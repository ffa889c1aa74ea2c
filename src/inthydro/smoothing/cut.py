"""A kernel cut as a particle code cuts it (docs/theory/interpolant.md#cut-kernels).

A code that truncates an unbounded kernel at a radius R (PySPH's ``Gaussian`` at 3h) keeps the
untruncated normalisation and, inside R, the untruncated value and gradient: its pair weights
are

* ``W_ij = f(r) 1[r < R]`` (summation density, XSPH, averages): the *value* kernel, of mass
  ``∫_{r<R} f < 1``;
* ``∇_i W_ij = f'(r) r̂ 1[r < R]`` (every gradient): no ring at the cut, so the gradient is not the
  gradient of the value kernel.

The second is the exact gradient of ``f_R(r) = (f(r) − f(R)) 1[r < R]``, continuous at R: in the
paper's terms (Eq. 3, ``W = −∂f/∂r``) the code's interpolant is ``I[A] = ∇(f_R * A)``, the
multiplier ``i k f̂_R(k)``.  So :meth:`CutKernel.f`, :meth:`~CutKernel.W` and
:meth:`~CutKernel.fhat` are those of ``f_R`` (what the interpolant and the Morris symbol use), and
:meth:`~CutKernel.value` and :meth:`~CutKernel.value_fhat` those of the value kernel (what the
smoothing ``f * A`` uses).  Neither transform is 1 at k = 0 (the mass outside R is missing):
both are computed by the Hankel quadrature of
:func:`~inthydro.smoothing.base.radial_fourier_quadrature`, the moments by ``scipy.integrate.quad``.
"""
from __future__ import annotations

import numpy as np

from .._checks import finite_number
from .base import Kernel, check_ndim, radial_fourier_quadrature, sphere_measure


class CutKernel(Kernel):
    """``base`` (an unbounded kernel) cut at ``radius`` (units of ``base.r0``) as the module doc
    describes.  ``r0`` and the name are the base kernel's."""

    def __init__(self, base, radius):
        super().__init__(base.r0)
        if base.support is not None:
            raise ValueError(f"cutoff: kernel {base.name!r} has a compact support already "
                             f"({base.support:g} r0); only an unbounded kernel is cut")
        self.base = base
        self.name = base.name
        #: the cut radius R in units of r0
        self.support = finite_number("cutoff", radius, above=0)
        self._moments = {}

    def __repr__(self):
        return f"kernel({self.name!r}, r0={self.r0!r}, cut at {self.support:g} r0)"

    # ---- the gradient's kernel f_R (profiles in units of r0^-d, so N_d = 1) ----------------
    def _phi(self, q, d):
        q = np.asarray(q, dtype=float)
        r0, R = self.r0, self.support
        edge = float(self.base.f(R * r0, d))
        return np.where(q < R, (self.base.f(q * r0, d) - edge) * r0 ** d, 0.0)

    def _dphi(self, q, d):
        q = np.asarray(q, dtype=float)
        return np.where(q < self.support, -self.base.W(q * self.r0, d) * self.r0 ** (d + 1), 0.0)

    def _norm(self, d):
        return 1.0                # the base kernel's: the code keeps the untruncated normalisation

    def _qmoment(self, m, d):
        """``⟨q^m⟩`` of ``f_R`` (``⟨q^0⟩ = ∫ f_R < 1``)."""
        key = (m, d)
        if key not in self._moments:
            from scipy import integrate
            value, _ = integrate.quad(lambda q: q ** (m + d - 1) * self._phi(q, d), 0.0,
                                      self.support, limit=200, epsabs=0.0, epsrel=1e-13)
            self._moments[key] = value * sphere_measure(d) / self._norm(d)
        return self._moments[key]

    def _quadrature(self, profile, kappa, d):
        edges = np.linspace(0.0, self.support, 9)
        return radial_fourier_quadrature(lambda q: profile(q, d) / self._norm(d), edges, kappa, d)

    def _fhat(self, kappa, d):
        return self._quadrature(self._phi, kappa, d)

    # ---- the value kernel f 1[r < R] ----------------------------------------------------
    def _value_phi(self, q, d):
        q = np.asarray(q, dtype=float)
        return np.where(q < self.support, self.base.f(q * self.r0, d) * self.r0 ** d, 0.0)

    def value(self, r, ndim):
        """The code's ``W_ij``: the untruncated kernel inside R, 0 beyond."""
        d = check_ndim(ndim)
        q = np.abs(np.asarray(r, dtype=float)) / self.r0
        return self._value_phi(q, d) / self.r0 ** d

    def value_fhat(self, k, ndim):
        """The transform of :meth:`value`: the multiplier of the code's ``Σ_j m_j A_j/ρ_j W_ij``
        in the limit; ``value_fhat(0)`` is the mass inside R."""
        d = check_ndim(ndim)
        kappa = np.abs(np.asarray(k, dtype=float)) * self.r0
        return self._quadrature(self._value_phi, kappa, d)

    def missing_mass(self, ndim) -> float:
        """``1 − ∫ f_R``: the relative weight the cut gradient misses at small k."""
        return 1.0 - self._qmoment(0, check_ndim(ndim))


def cut(base, radius):
    """``base`` cut at ``radius`` r0 (:class:`CutKernel`); ``radius = None`` gives ``base``."""
    return base if radius is None else CutKernel(base, radius)
