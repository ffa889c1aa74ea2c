"""The kernel's convolutions beside the interpolant: the multipliers the continuum limits of SPH
schemes need (docs/theory/particles.md#sph-limits), on the same grid, kernel and transforms as an
:class:`~inthydro.Interpolant`.

``smoothing``
    ``f̂(|k|)``: ``f * A``, the SPH interpolant ``Σ_j m_j A_j/ρ_j W_ij`` in the limit; the
    summation density ``ρ = f * σ``.
``laplacian``
    ``−Λ(k)``, ``Λ(k) = 2 ∫_0^k q f̂(q) dq``: ``Δ_F[A] = 2 ∫ F(r − r') [A(r) − A(r')] dr'``
    with ``F(r) = f'(r)/r`` (≤ 0 where f decreases), A times the integral of ``2F`` less the
    convolution with ``2F``, ``2 [F̂(0) − F̂(k)] = −Λ(k)`` — the weight of Morris et al.'s (1997)
    laminar viscosity in the limit η → 0.  ``Λ → k²`` as r0 → 0 (``Δ_F → ∇²``); for small k
    ``Λ = k² (1 − c2 (k r0)²/2 + …)``.  Real and even: a symmetric operator.
``gradient``
    ``i k`` (0 at the Nyquist entry of an even axis): the exact spectral derivative, for the
    advection of the particle fields (SPH's derivative is Lagrangian).

Each is masked by the 2/3 rule when the interpolant is dealiased.  Only the continuum quadrature
has these (the lattice one would sample a kernel singular at the origin for the exponential).
"""
from __future__ import annotations

import numpy as np

from .smoothing.base import gauss_legendre


def morris_symbol(kernel, k, ndim, nodes=12):
    """``Λ(k) = 2 ∫_0^k q f̂(q) dq`` at every ``k`` (any shape), by Gauss–Legendre quadrature
    between consecutive distinct values (exact for the spectral kernel, ``Λ = k²``)."""
    k = np.asarray(k, dtype=float)
    values, inverse = np.unique(k.ravel(), return_inverse=True)
    edges = np.concatenate([[0.0], values])
    x, w = gauss_legendre(nodes)
    lo, width = edges[:-1, None], np.diff(edges)[:, None]
    q = lo + width * x[None, :]
    pieces = (width * w[None, :] * q * kernel.fhat(q, ndim)).sum(axis=1)
    return (2.0 * np.cumsum(pieces))[inverse].reshape(k.shape)


def ball_symbol(radius, k, ndim):
    """``χ̂(k)``, the transform of the indicator of the ball ``|s| < radius`` (its volume at
    k = 0): ``2 sin(kR)/k`` in 1D, ``2πR J1(kR)/k`` in 2D, ``4π (sin kR − kR cos kR)/k³`` in 3D."""
    from scipy import special
    k = np.asarray(k, dtype=float)
    x = k * radius
    small = x < 1e-3
    xs = np.where(small, 1.0, x)
    if ndim == 1:
        shape = np.where(small, 1.0 - x * x / 6, np.sin(xs) / xs)
        return 2 * radius * shape
    if ndim == 2:
        shape = np.where(small, 1.0 - x * x / 8, 2 * special.j1(xs) / xs)
        return np.pi * radius ** 2 * shape
    shape = np.where(small, 1.0 - x * x / 10, 3 * (np.sin(xs) - xs * np.cos(xs)) / xs ** 3)
    return 4.0 / 3.0 * np.pi * radius ** 3 * shape


class Convolutions:
    """The multipliers of the module doc for ``interpolant``'s grid and kernel."""

    def __init__(self, interpolant):
        if interpolant.quadrature != "continuum":
            raise ValueError(f"quadrature={interpolant.quadrature!r}: the SPH forms need the "
                             "continuum quadrature")
        g, ker = interpolant.grid, interpolant.kernel
        self.grid, self.kernel = g, ker
        mask = g.dealias_mask if interpolant.dealias else 1.0
        #: ``f̂(|k|)`` on the half spectrum (a cut kernel's value kernel,
        #: :meth:`~inthydro.smoothing.base.Kernel.value_fhat`)
        self.smoothing = ker.value_fhat(g.kmag, g.ndim) * mask
        #: ``−Λ(|k|)``, the Morris weight's smoothed Laplacian
        self.laplacian = -morris_symbol(ker, g.kmag, g.ndim) * mask
        #: ``i k_a``, shape ``(ndim, *spectral_shape)``
        self.gradient = g.gradient_multiplier(interpolant.dealias)

    @property
    def max_wavenumber(self):
        """The largest ``|k|`` the exact gradient applies (over every rank's block)."""
        local = float(np.max(np.sum(np.abs(self.gradient) ** 2, axis=0)))
        return float(np.sqrt(self.grid.layout.max(local)))

    @property
    def max_laplacian(self):
        """``max Λ``, the largest rate factor of the Morris viscosity (over every rank's
        block)."""
        return float(self.grid.layout.max(float(np.max(-self.laplacian))))
