"""The gradient interpolant ``I[A] = -∫ A(r') ê(r-r') W(|r-r'|; r0) dr'`` (Eq. 1) on a periodic grid.

Since ``ê W = -∇f`` (Eq. 3), ``I[A] = ∇(f * A)``: a Fourier multiplier ``D_a = i m_a(k)`` with
``m_a`` real and odd in k.  Two quadratures of the integral give ``m_a``:

``continuum``
    the exact integral over all space of the periodic field: ``m_a = k_a f̂(|k|)``, with
    ``m_a = 0`` at the Nyquist wavenumber of an even axis a.
``lattice``
    the paper's Sec. III sum over grid points (Eq. 28), ``I[A]_i = -Σ_j w(r_ij) ê_ij A_j`` with
    ``ê_ij = (r_i - r_j)/r_ij`` and no self term, summed over periodic images; ``w = ΔV W`` by
    default, or the paper's Eq. 29 weight ``w = S_d r^{d-1} ΔV^{1/d} W`` (``weight="eq29"``).
    Done as an FFT convolution: ``m_a`` is the DFT of the sampled (odd) kernel.

An odd real multiplier makes ``D_a`` exactly antisymmetric on the grid,
``Σ_x u D_a[w] = -Σ_x w D_a[u]``, which is what makes the solver conserve
(docs/theory/laws.md#exact-conservation).

FFT counts (single-field transforms): ``grad`` 1 forward + d inverse; ``div`` d forward + 1
inverse; ``div_tensor`` d² forward + d inverse.  The ``*_hat`` entry points work on spectra and
transform nothing, so a caller can reuse one forward transform for several derivatives.
"""
from __future__ import annotations

import itertools
import math

import numpy as np

from .fft import make_transforms
from .grid import Grid
from .smoothing import Kernel, sphere_measure

QUADRATURES = ("continuum", "lattice")
WEIGHTS = ("volume", "eq29")


class Interpolant:
    """``I = ∇(f*·)`` for ``kernel`` on ``grid`` (Eq. 1), built once and applied many times.

    Parameters
    ----------
    grid : Grid
    kernel : Kernel
    quadrature : "continuum" or "lattice"
    weight : "volume" (``ΔV W``, the default) or "eq29" (the paper's Eq. 29); lattice only.
    transforms : optional shared :class:`~inthydro.fft.Transforms` for ``grid.shape``
    backend : FFT backend name when ``transforms`` is not given
    dealias : multiply the multiplier by the 2/3 mask (:attr:`Grid.dealias_mask`); the mask is
        real and even, so the masked operator stays antisymmetric and conservation exact.
    """

    def __init__(self, grid: Grid, kernel: Kernel, quadrature: str = "continuum",
                 weight: str = "volume", transforms=None, backend: str | None = None,
                 dealias: bool = False):
        if not isinstance(grid, Grid):
            raise ValueError(f"grid={grid!r}: must be an inthydro.Grid")
        if not isinstance(kernel, Kernel):
            raise ValueError(f"kernel={kernel!r}: must be an inthydro kernel (inthydro.kernel(name, r0))")
        if quadrature not in QUADRATURES:
            raise ValueError(f"quadrature={quadrature!r}: must be one of {', '.join(QUADRATURES)}")
        if weight not in WEIGHTS:
            raise ValueError(f"weight={weight!r}: must be one of {', '.join(WEIGHTS)}")
        if weight != "volume" and quadrature != "lattice":
            raise ValueError(f"weight={weight!r}: applies to the lattice quadrature only")
        if quadrature == "lattice" and kernel.name == "spectral":
            raise ValueError("quadrature='lattice': kernel 'spectral' (a delta function) has no lattice form")
        if transforms is None:
            transforms = make_transforms(grid.shape, backend, layout=grid.layout)
        elif tuple(transforms.shape) != grid.shape:
            raise ValueError(f"transforms={transforms!r}: shape differs from grid.shape={grid.shape}")
        elif tuple(transforms.local_spectral_shape) != grid.local_spectral_shape:
            raise ValueError(f"transforms={transforms!r}: its blocks differ from the grid's layout "
                             f"{grid.layout!r}")
        self.grid = grid
        self.kernel = kernel
        self.quadrature = quadrature
        self.weight = weight
        self.transforms = transforms
        self.dealias = bool(dealias)
        m = self._continuum_multiplier() if quadrature == "continuum" else self._lattice_multiplier()
        if self.dealias:
            m = m * grid.dealias_mask
        #: ``i m_a(k)``, shape ``(ndim, *grid.local_spectral_shape)`` (this process's block)
        self.multiplier = 1j * m

    def __repr__(self):
        extra = f", weight={self.weight!r}" if self.quadrature == "lattice" else ""
        extra += ", dealias=True" if self.dealias else ""
        return (f"Interpolant({self.grid!r}, {self.kernel!r}, quadrature={self.quadrature!r}{extra}, "
                f"backend={self.transforms.name!r})")

    @property
    def ndim(self):
        return self.grid.ndim

    @property
    def max_wavenumber(self) -> float:
        """``max_k |m(k)|``, the largest effective wavenumber ``|k f̂(k)|`` the operator applies
        (its spectral radius): what time-step limits must use."""
        local = float(np.max(np.sum(np.abs(self.multiplier) ** 2, axis=0)))
        return float(np.sqrt(self.grid.layout.max(local)))

    # ---- construction ------------------------------------------------------------------------
    def _continuum_multiplier(self):
        """``m_a = k_a f̂(|k|)``, zero at the Nyquist wavenumber of an even axis a."""
        g = self.grid
        fhat = self.kernel.fhat(g.kmag, g.ndim)
        ks = g.spectral_broadcast(g.derivative_wavenumbers())
        return np.stack([k * fhat for k in ks])

    def lattice_kernel(self):
        """The sampled kernel ``K_a(s) = -w(|s|) ŝ_a`` on the grid of displacements ``s``, summed
        over periodic images, with ``K_a(0) = 0`` and made exactly odd, ``K_a(-s) = -K_a(s)``.
        Shape ``(ndim, *grid.local_shape)`` (this process's block of the displacements); index
        ``j`` of an axis is the displacement ``j Δx``."""
        g = self.grid
        index = [np.arange(n)[s] for n, s in zip(g.shape, g.layout.local_slice)]
        K = self._sampled_kernel(index)
        if g.layout.distributed:    # K(-s) at indices (-j) mod N: another rank's block, sampled
            mirror = [(-i) % n for i, n in zip(index, g.shape)]
            return 0.5 * (K - self._sampled_kernel(mirror))
        flipped = K                 # the whole grid: K(-s) is K flipped and rolled by one
        for ax in range(1, g.ndim + 1):
            flipped = np.roll(np.flip(flipped, axis=ax), 1, axis=ax)
        return 0.5 * (K - flipped)

    def _sampled_kernel(self, index):
        """``K_a`` at the displacements of the grid indices ``index`` (one 1D array per axis),
        summed over periodic images."""
        g, ker, d = self.grid, self.kernel, self.grid.ndim
        cutoff = ker.truncation(d) * ker.r0
        # displacements in [-L/2, L/2) per axis (minimum image), then images n L
        base = [(np.fft.fftfreq(n) * L)[i] for n, L, i in zip(g.shape, g.length, index)]
        reach = [int(math.ceil(cutoff / L + 0.5)) for L in g.length]
        K = np.zeros((d,) + tuple(i.size for i in index))
        for shift in itertools.product(*[range(-r, r + 1) for r in reach]):
            comps = [b + n * L for b, n, L in zip(base, shift, g.length)]
            nearest = sum(np.abs(c).min() ** 2 for c in comps)
            if nearest > cutoff**2:
                continue
            comps = g.broadcast(comps)
            r = np.sqrt(sum(c * c for c in comps))
            inside = (r > 0) & (r < cutoff)
            if not inside.any():
                continue
            r_in = np.where(inside, r, 1.0)
            w = np.where(inside, self.pair_weight(r_in), 0.0)
            for a in range(d):
                K[a] -= w * comps[a] / r_in
        return K

    def pair_weight(self, r):
        """The quadrature weight of a pair at distance r: ``ΔV W`` or Eq. 29's ``S_d r^{d-1} ΔV^{1/d} W``."""
        g, d = self.grid, self.grid.ndim
        W = self.kernel.W(r, d)
        if self.weight == "volume":
            return g.cell_volume * W
        return sphere_measure(d) * r ** (d - 1) * g.cell_volume ** (1.0 / d) * W

    def _lattice_multiplier(self):
        """``m_a = Im DFT(K_a)``: the DFT of an odd real kernel is ``i m_a``."""
        K = self.lattice_kernel()
        m = self.transforms.forward(K).imag
        for a in range(self.ndim):
            j = self.grid.nyquist_index(a)
            if j is not None:
                j = self.grid.layout.spectral_index(a, j)
            if j is not None:
                index = [a] + [slice(None)] * self.ndim
                index[1 + a] = j
                m[tuple(index)] = 0.0
        return m

    # ---- spectral entry points ---------------------------------------------------------------
    def forward(self, a, out=None):
        """Half spectrum of a field or a batch of fields (leading axes)."""
        return self.transforms.forward(a, out)

    def inverse(self, ahat, out=None, normalized=True):
        """Field(s) of a half spectrum (``normalized = False``: without the 1/N,
        :meth:`Transforms.inverse <inthydro.fft.Transforms.inverse>`)."""
        return self.transforms.inverse(ahat, out, normalized=normalized)

    def workspace(self, direction, lead=()):
        """The transforms' own ``(src, dst)`` arrays for a batch (:meth:`Transforms.workspace`):
        fill ``src`` and pass both to :meth:`forward`/:meth:`inverse` to skip copies."""
        return self.transforms.workspace(direction, lead)

    def grad_hat(self, ahat, out=None):
        """``(I_a[A])^ = i m_a Â`` for a scalar spectrum: shape ``(ndim, *spectral_shape)``."""
        return np.multiply(self.multiplier, ahat, out=out)

    def div_hat(self, vhat, out=None):
        """``(Σ_a I_a[v_a])^`` for a vector spectrum ``(ndim, *spectral_shape)``."""
        out = np.multiply(self.multiplier[0], vhat[0], out=out)
        for a in range(1, self.ndim):
            out += self.multiplier[a] * vhat[a]
        return out

    # ---- physical space --------------------------------------------------------------------
    def grad(self, a, out=None):
        """``I[A]`` of Eq. 1, the interpolated gradient of a scalar field: ``(ndim, *shape)``.
        1 forward + ndim inverse transforms."""
        a = self._check(a, (), "a")
        return self.inverse(self.grad_hat(self.forward(a)), out)

    def div(self, v, out=None):
        """``Σ_a I_a[v_a]``, the interpolated divergence of a vector field ``(ndim, *shape)``.
        ndim forward + 1 inverse transforms."""
        v = self._check(v, (self.ndim,), "v")
        return self.inverse(self.div_hat(self.forward(v)), out)

    def div_tensor(self, T, out=None):
        """Divergence of a tensor's rows, ``out_i = Σ_j I_j[T_ij]``, for ``T`` of shape
        ``(ndim, ndim, *shape)``: the viscous terms of Eq. 11.  ndim² forward + ndim inverse."""
        T = self._check(T, (self.ndim, self.ndim), "T")
        That = self.forward(T)
        res = np.stack([self.div_hat(That[i]) for i in range(self.ndim)])
        return self.inverse(res, out)

    def _check(self, arr, lead, name):
        arr = np.asarray(arr, dtype=np.float64)
        want = lead + self.grid.local_shape
        if arr.shape != want:
            raise ValueError(f"{name}: shape {arr.shape}, expected {want}")
        return arr
