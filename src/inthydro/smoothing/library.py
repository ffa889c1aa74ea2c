"""The kernel library: exponential (the paper's Eqs. 30–32), Gaussian, the SPH B-splines (M4,
M5, M6), Wendland and Lucy kernels, and the spectral limit.

Conventions (docs/theory/interpolant.md#kernels): for the exponential and Gaussian kernels r0 is the
decay length; for compact kernels r0 is the support radius, ``f = 0`` for ``r >= r0``.
"""
from __future__ import annotations

import math

import numpy as np
from numpy.polynomial import Polynomial

from .base import Kernel, gauss_legendre, moment_series, radial_fourier_quadrature, \
    register_kernel, sphere_measure


@register_kernel
class Exponential(Kernel):
    """The paper's kernel: the radial delta sequence ``e^{-r/r0}/r0`` of Eq. 30 spread over the
    sphere, ``f = e^{-r/r0} / (S_d r^{d-1} r0)``; in 3D ``W`` is Eq. 31.

    ``f̂ = 1/(1+κ²)`` (1D), ``1/√(1+κ²)`` (2D), ``arctan κ / κ`` (3D); ``c2 = 1/d``.  ``W`` is
    singular at r = 0 (``∝ r^{-d}`` for d > 1), but every moment n >= 1 exists.
    """

    name = "exponential"

    def _phi(self, q, d):
        return np.exp(-q) / q ** (d - 1)

    def _dphi(self, q, d):
        return -np.exp(-q) * (1.0 / q ** (d - 1) + (d - 1) / q**d)

    def _norm(self, d):
        return sphere_measure(d)

    def _qmoment(self, m, d):
        return math.gamma(m + 1)

    def _fhat(self, kappa, d):
        kappa = np.asarray(kappa, dtype=float)
        if d == 1:
            return 1.0 / (1.0 + kappa**2)
        if d == 2:
            return 1.0 / np.sqrt(1.0 + kappa**2)
        with np.errstate(divide="ignore", invalid="ignore"):
            return np.where(kappa > 0, np.arctan(kappa) / np.where(kappa > 0, kappa, 1.0), 1.0)

    def truncation(self, d, rtol=1e-18):
        return -math.log(rtol)


@register_kernel
class Gaussian(Kernel):
    """``f = (π r0²)^{-d/2} e^{-r²/r0²}``, ``f̂ = e^{-κ²/4}``, ``c2 = 1/4``."""

    name = "gaussian"

    def _phi(self, q, d):
        return np.exp(-q * q)

    def _dphi(self, q, d):
        return -2.0 * q * np.exp(-q * q)

    def _norm(self, d):
        return math.pi ** (d / 2)

    def _qmoment(self, m, d):
        return math.gamma((m + d) / 2) / math.gamma(d / 2)

    def _fhat(self, kappa, d):
        return np.exp(-0.25 * np.asarray(kappa, dtype=float) ** 2)

    def truncation(self, d, rtol=1e-18):
        return math.sqrt(-math.log(rtol)) + 0.5


class PiecewisePolynomial(Kernel):
    """A compact kernel whose profile is a polynomial on each piece of ``[0, 1]`` (r0 = support).

    Each piece ``(a, b, P)`` holds its polynomial in the variable ``s = q - b``, the Taylor basis
    about its right end: a profile vanishing to high order at the support edge, ``(1 - q)^n``, is
    then ``(-s)^n`` exactly, and the tiny values there (which dominate the high moments) keep
    their relative accuracy.  In the monomial basis they would cancel to absolute round-off.

    Moments are exact (Gauss–Legendre of sufficient order on each piece).  ``f̂`` uses the Taylor
    series in exact moments for ``κ < 6``; beyond it the closed form by repeated integration by
    parts, ``∫ p e^{iκq} dq = [e^{iκq} Σ_j (-1)^j p^{(j)} / (iκ)^{j+1}]``, in 1D and 3D, and
    piecewise Gauss–Legendre Hankel quadrature in 2D (where the closed form needs Struve
    functions).
    """

    support = 1.0
    series_below = 6.0

    def _pieces(self, d) -> list[tuple[float, float, Polynomial]]:
        """``[(a, b, P), ...]`` with ``φ_d(q) = P(q - b)`` on ``a <= q < b``."""
        raise NotImplementedError

    def _cached_pieces(self, d):
        cache = self.__dict__.setdefault("_piece_cache", {})
        if d not in cache:
            cache[d] = self._pieces(d)
        return cache[d]

    def _eval(self, q, d, deriv):
        q = np.asarray(q, dtype=float)
        out = np.zeros_like(q)
        for a, b, p in self._cached_pieces(d):
            sel = (q >= a) & (q < b)
            out[sel] = (p.deriv(deriv) if deriv else p)(q[sel] - b)
        return out

    def _phi(self, q, d):
        return self._eval(q, d, 0)

    def _dphi(self, q, d):
        return self._eval(q, d, 1)

    def _raw_moment(self, m, d):
        """``S_d ∫ q^{m+d-1} φ dq`` by Gauss–Legendre, exact for these polynomials."""
        total = 0.0
        for a, b, p in self._cached_pieces(d):
            n = (m + d - 1 + p.degree()) // 2 + 2
            x, w = gauss_legendre(n)
            q = a + (b - a) * x
            total += (b - a) * np.dot(w, q ** (m + d - 1) * p(q - b))
        return sphere_measure(d) * total

    def _norm(self, d):
        cache = self.__dict__.setdefault("_norm_cache", {})
        if d not in cache:
            cache[d] = self._raw_moment(0, d)
        return cache[d]

    def _qmoment(self, m, d):
        return self._raw_moment(m, d) / self._norm(d)

    @staticmethod
    def _fourier_pieces(pieces, kappa):
        """``Σ_pieces ∫_a^b P(q - b) e^{iκq} dq`` in closed form (κ > 0)."""
        z = 1.0 / (1j * kappa)
        total = np.zeros(kappa.shape, dtype=complex)
        for a, b, p in pieces:
            derivs = [p.deriv(j) for j in range(p.degree() + 1)]
            for q_end, sign in ((b, 1.0), (a, -1.0)):
                horner = np.zeros(kappa.shape, dtype=complex)
                for dp in reversed(derivs):
                    horner = horner * (-z) + dp(q_end - b)
                total += sign * np.exp(1j * kappa * q_end) * z * horner
        return total

    def _fhat(self, kappa, d):
        kappa = np.asarray(kappa, dtype=float)
        out = np.empty_like(kappa)
        low = kappa < self.series_below
        out[low] = moment_series(kappa[low], d, lambda m: self._qmoment(m, d))
        high = ~low
        if np.any(high):
            kh = kappa[high]
            pieces = self._cached_pieces(d)
            norm = self._norm(d)
            if d == 1:
                out[high] = 2.0 * self._fourier_pieces(pieces, kh).real / norm
            elif d == 3:
                qpieces = [(a, b, p * Polynomial([b, 1.0])) for a, b, p in pieces]
                out[high] = 4 * math.pi * self._fourier_pieces(qpieces, kh).imag / (norm * kh)
            else:
                edges = sorted({a for a, _, _ in pieces} | {b for _, b, _ in pieces})
                out[high] = radial_fourier_quadrature(lambda q: self._phi(q, d) / norm,
                                                      edges, kh, d)
        return out


def truncated_powers(terms) -> list[tuple[float, float, Polynomial]]:
    """Pieces of ``Σ w (c - q)_+^n`` for ``terms = [(w, c, n), ...]`` on ``[0, max c]``, each
    polynomial in ``s = q - b``: ``(c - q)^n = ((c - b) - s)^n``."""
    breaks = sorted({0.0} | {c for _, c, _ in terms})
    pieces = []
    for a, b in zip(breaks[:-1], breaks[1:]):
        p = Polynomial([0.0])
        for w, c, n in terms:
            if c >= b:
                p = p + w * Polynomial([c - b, -1.0]) ** n
        pieces.append((a, b, p))
    return pieces


@register_kernel
class CubicSpline(PiecewisePolynomial):
    """The M4 cubic B-spline of SPH, support radius r0 (``h = r0/2``)."""

    name = "cubic-spline"

    def _pieces(self, d):
        return truncated_powers([(1.0, 1.0, 3), (-4.0, 0.5, 3)])


@register_kernel
class QuarticSpline(PiecewisePolynomial):
    """The M5 quartic B-spline of SPH (Schoenberg 1946; Monaghan, Rep. Prog. Phys. 68, 1703,
    2005, §2.1), ``(5/2 − q)⁴ − 5 (3/2 − q)⁴ + 10 (1/2 − q)⁴`` on ``q = r/h`` (each term where
    its base is positive), support radius r0 (``h = r0/2.5``)."""

    name = "quartic-spline"

    def _pieces(self, d):
        return truncated_powers([(1.0, 1.0, 4), (-5.0, 0.6, 4), (10.0, 0.2, 4)])


@register_kernel
class QuinticSpline(PiecewisePolynomial):
    """The M6 quintic B-spline of SPH, support radius r0 (``h = r0/3``)."""

    name = "quintic-spline"

    def _pieces(self, d):
        return truncated_powers([(1.0, 1.0, 5), (-6.0, 2.0 / 3.0, 5), (15.0, 1.0 / 3.0, 5)])


class Wendland(PiecewisePolynomial):
    """Wendland functions ``(1-q)^n P(q)``: ``ψ_{1,k}`` in 1D and ``ψ_{3,k}`` in 2D and 3D
    (Wendland 1995; Dehnen & Aly 2012), support radius r0.  Positive definite in the dimensions
    they are used in, so ``f̂ > 0``: no zero, no negative lobe."""

    #: {dimension group: (power n, coefficients of P)}
    forms: dict = {}

    def _pieces(self, d):
        n, coefs = self.forms[1 if d == 1 else 3]
        # (1 - q)^n P(q) with q = 1 + s
        return [(0.0, 1.0, Polynomial([0.0, -1.0]) ** n * Polynomial(coefs)(Polynomial([1.0, 1.0])))]


@register_kernel
class WendlandC2(Wendland):
    """Wendland's C2 function: ``ψ_{1,1}`` in 1D, ``ψ_{3,1}`` in 2D and 3D."""

    name = "wendland-c2"
    forms = {1: (3, [1.0, 3.0]), 3: (4, [1.0, 4.0])}


@register_kernel
class WendlandC4(Wendland):
    """Wendland's C4 function: ``ψ_{1,2}`` in 1D, ``ψ_{3,2}`` in 2D and 3D."""

    name = "wendland-c4"
    forms = {1: (5, [1.0, 5.0, 8.0]), 3: (6, [1.0, 6.0, 35.0 / 3.0])}


@register_kernel
class WendlandC6(Wendland):
    """Wendland's C6 function: ``ψ_{1,3}`` in 1D, ``ψ_{3,3}`` in 2D and 3D."""

    name = "wendland-c6"
    forms = {1: (7, [1.0, 7.0, 19.0, 21.0]), 3: (8, [1.0, 8.0, 25.0, 32.0])}


@register_kernel
class Lucy(PiecewisePolynomial):
    """Lucy's kernel (Lucy 1977, AJ 82, 1013, Eq. 13): the profile ``(1 + 3q)(1 - q)³`` on
    ``q = r/r0 < 1`` in every dimension, r0 the support radius; ``f = 5/(4 r0)``, ``5/(π r0²)``,
    ``105/(16π r0³)`` times the profile in 1D, 2D, 3D.  The kernel of LAMMPS's SPH and SDPD
    packages, where the pair coefficient ``h`` is r0 (docs/theory/interpolant.md#kernels).

    In 1D it is Wendland's ψ_{1,1}, our ``wendland-c2`` there; in 2D and 3D it is not positive
    definite (``wendland-c2`` uses ``(1 - q)⁴(1 + 4q)`` there)."""

    name = "lucy"

    def _pieces(self, d):
        # (1 + 3q)(1 - q)^3 with q = 1 + s: (4 + 3s)(-s)^3
        return [(0.0, 1.0, Polynomial([4.0, 3.0]) * Polynomial([0.0, -1.0]) ** 3)]


@register_kernel
class Spectral(Kernel):
    """The limit r0 → 0: ``f = δ``, ``f̂ ≡ 1``, so that the interpolant is the exact spectral
    gradient (Eq. 6 with no remainder).  ``r0`` is accepted and ignored; ``f`` and ``W`` have no
    pointwise values, and there is no lattice form."""

    name = "spectral"

    def _pointwise(self, *args):
        raise ValueError("kernel 'spectral' is the delta function: f and W have no pointwise values")

    _phi = _dphi = _pointwise

    def _norm(self, d):
        return 1.0

    def _qmoment(self, m, d):
        return 1.0 if m == 0 else 0.0

    def _fhat(self, kappa, d):
        return np.ones_like(np.asarray(kappa, dtype=float))

    def truncation(self, d, rtol=1e-18):
        return 0.0
