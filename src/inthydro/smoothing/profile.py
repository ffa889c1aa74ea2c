"""A kernel from a user-supplied radial profile, normalized numerically."""
from __future__ import annotations

import math

import numpy as np

from .._checks import finite_number
from .base import Kernel, radial_fourier_quadrature, sphere_measure


class ProfileKernel(Kernel):
    """``f(r) = φ(r/r0) / (N_d r0^d)`` for a user's vectorized profile ``φ(q)``, ``q >= 0``.

    Parameters
    ----------
    profile : callable
        ``φ(q)`` on numpy arrays; the same profile serves every dimension (normalized per d).
    r0 : float
        Width; with ``support`` given, ``f = 0`` for ``r >= support * r0``.
    support : float, optional
        Support radius in units of r0 for a compact profile; else the profile must decay, and it
        is integrated up to where ``|φ| q^d`` falls below 1e-18 of its peak.
    derivative : callable, optional
        ``φ'(q)``; without it ``W`` uses adaptive finite differences
        (:func:`scipy.differentiate.derivative`, about 1e-10 relative).

    Normalization and moments use :func:`scipy.integrate.quad`, ``f̂`` the piecewise
    Gauss–Legendre Hankel quadrature of :func:`~inthydro.smoothing.base.radial_fourier_quadrature`.
    """

    def __init__(self, profile, r0, support=None, derivative=None, name="user"):
        super().__init__(r0)
        self.profile = profile
        self.support = None if support is None else finite_number("support", support, above=0)
        self.derivative = derivative
        self.name = name
        self._norms = {}
        for d in (1, 2, 3):
            norm = self._integrate(lambda q: self._phi(q, d) * q ** (d - 1), d) * sphere_measure(d)
            if not (math.isfinite(norm) and norm > 0):
                raise ValueError(f"profile={profile!r}: its integral in {d}D is {norm!r}, "
                                 "not a finite positive number")
            self._norms[d] = norm

    def _phi(self, q, d):
        q = np.asarray(q, dtype=float)
        out = np.asarray(self.profile(q), dtype=float) * np.ones_like(q)
        if self.support is not None:
            out = np.where(q < self.support, out, 0.0)
        return out

    def _dphi(self, q, d):
        q = np.asarray(q, dtype=float)
        if self.derivative is not None:
            out = np.asarray(self.derivative(q), dtype=float) * np.ones_like(q)
        else:
            from scipy.differentiate import derivative
            out = derivative(lambda x: np.asarray(self.profile(x), dtype=float), q,
                             initial_step=1e-2, tolerances={"rtol": 1e-12}).df
        if self.support is not None:
            out = np.where(q < self.support, out, 0.0)
        return out

    def truncation(self, d, rtol=1e-18):
        if self.support is not None:
            return self.support
        q = np.geomspace(1e-3, 1e4, 4000)
        mag = np.abs(self._phi(q, d)) * q**d
        above = np.nonzero(mag > rtol * mag.max())[0]
        if above[-1] == q.size - 1:
            raise ValueError(f"profile={self.profile!r}: does not decay by q = 1e4; give support=")
        return float(q[above[-1] + 1])

    def _integrate(self, g, d):
        upper = self.truncation(d)
        from scipy import integrate     # here, not at import: the package's start-up
        value, _ = integrate.quad(g, 0.0, upper, limit=500, epsabs=0.0, epsrel=1e-13)
        return value

    def _norm(self, d):
        return self._norms[d]

    def _qmoment(self, m, d):
        return self._integrate(lambda q: q ** (m + d - 1) * self._phi(q, d), d) \
            * sphere_measure(d) / self._norms[d]

    def _fhat(self, kappa, d):
        edges = np.linspace(0.0, self.truncation(d), 9)
        return radial_fourier_quadrature(lambda q: self._phi(q, d) / self._norms[d], edges,
                                         kappa, d)
