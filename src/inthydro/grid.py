"""Periodic Eulerian grid in 1, 2 or 3 dimensions.

The box is ``[0, L_1) x ... x [0, L_d)`` with ``N_a`` points per axis at ``x_i = i L_a / N_a``
(docs/theory/interpolant.md#notation).  The grid owns coordinates and the wavenumbers of the real
FFT (full frequencies on every axis but the last, non-negative ones on the last); it knows nothing
of kernels.
"""
from __future__ import annotations

import math
from functools import cached_property

import numpy as np

from .parallel import Layout

AXIS_NAMES = ("x", "y", "z")


def _as_tuple(value, name, ndim=None):
    if np.isscalar(value):
        items = (value,) if ndim is None else (value,) * ndim
    else:
        items = tuple(value)
    if not items:
        raise ValueError(f"{name}={value!r}: needs at least one entry")
    return items


class Grid:
    """A periodic grid.

    Parameters
    ----------
    shape : int or sequence of int
        Points per axis, 1 to 3 axes, each ``N >= 2`` (even or odd).
    length : float or sequence of float
        Box length per axis (a scalar applies to every axis).
    layout : :class:`~inthydro.parallel.Layout` of ``shape``, the block of the grid this
        process holds (default: the serial layout, every point).  ``shape`` stays the global
        shape; arrays are ``local_shape`` in physical space and ``local_spectral_shape`` in
        spectral space, and every spectral array the grid gives is on that local block.
    """

    def __init__(self, shape, length=2 * math.pi, layout=None):
        shape = _as_tuple(shape, "shape")
        if len(shape) > 3:
            raise ValueError(f"shape={shape!r}: at most 3 axes are supported")
        for n in shape:
            if isinstance(n, bool) or not isinstance(n, (int, np.integer)) or n < 2:
                raise ValueError(f"shape={shape!r}: every entry must be an integer >= 2")
        length = _as_tuple(length, "length", len(shape))
        if len(length) != len(shape):
            raise ValueError(
                f"length={length!r}: has {len(length)} entries but shape={shape!r} has {len(shape)}")
        for L in length:
            if isinstance(L, bool) or not isinstance(L, (int, float, np.integer, np.floating)) \
                    or not math.isfinite(L) or L <= 0:
                raise ValueError(f"length={length!r}: every entry must be a finite number > 0")
        self.shape = tuple(int(n) for n in shape)
        self.length = tuple(float(L) for L in length)
        if layout is None:
            layout = Layout(self.shape)
        elif tuple(layout.shape) != self.shape:
            raise ValueError(f"layout={layout!r}: shape differs from shape={self.shape!r}")
        self.layout = layout

    def __repr__(self):
        return f"Grid(shape={self.shape}, length={self.length})"

    def __eq__(self, other):
        return isinstance(other, Grid) and (self.shape, self.length) == (other.shape, other.length)

    def __hash__(self):
        return hash((self.shape, self.length))

    @property
    def ndim(self) -> int:
        return len(self.shape)

    @property
    def axes(self) -> tuple[str, ...]:
        """Axis names, ``('x', 'y', 'z')[:ndim]``."""
        return AXIS_NAMES[: self.ndim]

    @property
    def size(self) -> int:
        return math.prod(self.shape)

    @property
    def local_shape(self) -> tuple[int, ...]:
        """The shape of this process's block of a field (:attr:`shape` when serial)."""
        return self.layout.local_shape

    @property
    def local_spectral_shape(self) -> tuple[int, ...]:
        """The shape of this process's block of a half spectrum (:attr:`spectral_shape` when
        serial)."""
        return self.layout.local_spectral_shape

    @property
    def spacing(self) -> tuple[float, ...]:
        """Grid spacing ``L_a / N_a`` per axis."""
        return tuple(L / n for L, n in zip(self.length, self.shape))

    @property
    def cell_volume(self) -> float:
        """``ΔV = Π_a Δx_a``, the quadrature weight of Eq. 28."""
        return math.prod(self.spacing)

    @property
    def volume(self) -> float:
        return math.prod(self.length)

    @cached_property
    def coords(self) -> tuple[np.ndarray, ...]:
        """One 1D array per axis, ``x_i = i L / N``."""
        return tuple(np.arange(n) * (L / n) for n, L in zip(self.shape, self.length))

    def mesh(self, sparse: bool = True) -> tuple[np.ndarray, ...]:
        """Coordinates broadcast over this process's block of the grid
        (``np.meshgrid(..., indexing='ij')``)."""
        coords = self.layout.local_physical(self.coords)
        return tuple(np.meshgrid(*coords, indexing="ij", sparse=sparse))

    def describe_point(self, index):
        """``x=…, y=… (grid index (i, j))``: a point of the grid, for messages."""
        where = ", ".join(f"{ax}={c[i]:.6g}" for ax, c, i in zip(self.axes, self.coords, index))
        return f"{where} (grid index {tuple(int(i) for i in index)})"

    # ---- spectral side -------------------------------------------------------------------
    @property
    def spectral_shape(self) -> tuple[int, ...]:
        """Shape of a real-FFT half spectrum: ``(N_1, ..., N_{d-1}, N_d // 2 + 1)``."""
        return self.shape[:-1] + (self.shape[-1] // 2 + 1,)

    @cached_property
    def wavenumbers(self) -> tuple[np.ndarray, ...]:
        """1D wavenumber arrays ``2π m / L`` of the real FFT; the last axis holds m >= 0.

        The Nyquist entry of an even axis (m = -N/2, or N/2 on the last axis) is kept at its
        value here; :meth:`derivative_wavenumbers` sets it to zero.
        """
        ks = []
        for a, (n, L) in enumerate(zip(self.shape, self.length)):
            freq = np.fft.rfftfreq(n) if a == self.ndim - 1 else np.fft.fftfreq(n)
            ks.append(2 * math.pi * n / L * freq)
        return tuple(ks)

    def nyquist_index(self, axis: int):
        """Index of the Nyquist wavenumber along ``axis`` in the half spectrum, or None (odd N)."""
        n = self.shape[axis]
        if n % 2:
            return None
        return n // 2

    def derivative_wavenumbers(self) -> tuple[np.ndarray, ...]:
        """Wavenumbers for a first derivative: as :attr:`wavenumbers` but 0 at the Nyquist
        entry of every even axis, which makes ``i k_a`` an odd (antisymmetric) multiplier."""
        ks = []
        for a, k in enumerate(self.wavenumbers):
            k = k.copy()
            j = self.nyquist_index(a)
            if j is not None:
                k[j] = 0.0
            ks.append(k)
        return tuple(ks)

    def gradient_multiplier(self, dealias=False):
        """``i k_a`` of the spectral first derivative on the half spectrum, ``(ndim,
        *local_spectral_shape)`` complex: :attr:`derivative_wavenumbers` (0 at the Nyquist entry
        of an even axis), times :attr:`dealias_mask` when ``dealias``."""
        mask = self.dealias_mask if dealias else 1.0
        ks = self.spectral_broadcast(self.derivative_wavenumbers())
        return 1j * np.stack([np.broadcast_to(k, self.local_spectral_shape) * mask for k in ks])

    def broadcast(self, vectors_1d):
        """Reshape one 1D array per axis so that they broadcast over the (spectral or
        physical) grid."""
        out = []
        for a, v in enumerate(vectors_1d):
            shape = [1] * self.ndim
            shape[a] = v.size
            out.append(v.reshape(shape))
        return tuple(out)

    def spectral_broadcast(self, vectors_1d):
        """One 1D array per axis of the (global) half spectrum, cut to this process's spectral
        block and reshaped to broadcast over it."""
        return self.broadcast(self.layout.local_spectral(vectors_1d))

    @cached_property
    def kmag(self) -> np.ndarray:
        """``|k|`` on (this process's block of) the half spectrum (Nyquist entries kept:
        ``|k|`` is even in each k_a)."""
        k2 = sum(k**2 for k in self.spectral_broadcast(self.wavenumbers))
        return np.sqrt(np.broadcast_to(k2, self.local_spectral_shape))

    @cached_property
    def _checkerboards(self):
        """``(axis, (-1)^i)`` for every even axis: the Nyquist mode along it."""
        return tuple((a, (-1.0) ** np.arange(n)) for a, n in enumerate(self.shape) if n % 2 == 0)

    def remove_nyquist(self, a):
        """Remove, in place, every Nyquist mode (``|m_a| = N_a/2`` on an even axis a) from ``a``,
        whose trailing axes are the grid's; returns ``a``.  In physical space, axis by axis:
        ``a -= s · mean(s a)`` with ``s = (-1)^{i_a}`` — the same as zeroing those modes of the
        spectrum, without a transform.  The checkerboard sums to zero, so the sum of ``a`` over
        the grid does not change (docs/theory/laws.md#nyquist).  On a distributed grid ``a`` is this
        process's block and the mean along an axis the ranks split is summed over them."""
        lead = a.ndim - self.ndim
        for axis, sign in self._checkerboards:
            at = lead + axis
            local = sign[self.layout.local_slice[axis]]
            alternating = np.tensordot(a, local / sign.size, axes=([at], [0]))
            alternating = self.layout.axis_sum(alternating, axis)
            shape = [1] * a.ndim
            shape[at] = local.size
            a -= np.expand_dims(alternating, at) * local.reshape(shape)
        return a

    def remove_nyquist_modes(self, ahat):
        """Zero, in place, every Nyquist entry of a half spectrum ``ahat`` (trailing axes
        :attr:`spectral_shape`): what :meth:`remove_nyquist` does in physical space."""
        lead = (slice(None),) * (ahat.ndim - self.ndim)
        for axis, _ in self._checkerboards:
            j = self.layout.spectral_index(axis, self.shape[axis] // 2)
            if j is not None:
                ahat[lead + (slice(None),) * axis + (j,)] = 0.0
        return ahat

    @cached_property
    def dealias_mask(self) -> np.ndarray:
        """Orszag's 2/3 rule on the half spectrum: 1.0 where every mode index satisfies
        ``|m_a| < N_a/3``, else 0.0.  Products of two fields so truncated alias only onto modes
        the mask removes.  Real and even in k, so a masked odd multiplier stays odd."""
        keep = []
        for a, n in enumerate(self.shape):
            m = np.fft.rfftfreq(n) * n if a == self.ndim - 1 else np.fft.fftfreq(n) * n
            keep.append(np.abs(m) < n / 3.0)
        mask = np.ones(self.local_spectral_shape)
        for k in self.spectral_broadcast(keep):
            mask = mask * k
        return mask
