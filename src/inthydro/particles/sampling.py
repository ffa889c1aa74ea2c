"""The fields of a run at arbitrary points: each frame's Fourier series evaluated where the
particles are (docs/theory.md §11).

A field on the periodic grid is the trigonometric polynomial through its values,
``A(x) = Σ_m Â_m e^{i k_m·x}``, ``k_m = 2π m / L`` — the field the model evolves (its tendencies
live on these modes), not an approximation of it.  Evaluating that sum at a point is exact to
round-off: type-2 non-uniform FFT (finufft) for many points, the direct sum for few; the two
agree to 1e-10 relative (tests/test_sample.py).  On an even axis the Nyquist coefficient is split
equally between ``m = -N/2`` and ``m = +N/2``, which makes the polynomial real and its value at
the grid points the grid values.  Points outside the box are wrapped periodically.

Frames are picked by time: a time must be a frame's (to ``1e-9`` relative), or is interpolated
between frames when asked — ``linear`` (second order in the frame spacing) or ``cubic`` (the
Lagrange polynomial through the four nearest frames, fourth order).  ``[output] times`` writes
frames exactly at a particle run's snapshot times.
"""
from __future__ import annotations

import math
import os

import numpy as np
import xarray as xr

from .._checks import did_you_mean

#: how a time between frames is read: name -> (points used, order of accuracy in the frame spacing)
INTERPOLATIONS = {"linear": (2, 2), "cubic": (4, 4)}
#: a frame sits at time t when it is within this fraction of max(|t|, the run's span)
TIME_TOLERANCE = 1e-9
#: finufft's requested relative precision (its double-precision floor is about 1e-14)
NUFFT_EPS = 1e-13
#: the direct sum is used when points × modes is at most this (and always without finufft)
DIRECT_WORK = 2_000_000


# ---- the run's grid -----------------------------------------------------------------------
class GridFrames:
    """The frames of a run's file (or Dataset) as a periodic grid: ``axes`` (x, y, z order),
    ``origin``, ``length``, ``shape``, ``times`` and the field ``names``; :meth:`field` reads one
    field of one frame in ``(x, y, z)`` index order."""

    def __init__(self, source):
        self.ds = _open(source)
        ds = self.ds
        if "time" not in ds.dims:
            raise ValueError(f"{_name(source)}: has no time dimension (not a run's file)")
        self.axes = tuple(ax for ax in ("x", "y", "z") if ax in ds.dims)
        if not self.axes:
            raise ValueError(f"{_name(source)}: has no x, y or z dimension (not a run's file)")
        spatial = set(self.axes)
        self.names = [name for name, var in ds.data_vars.items()
                      if var.dims[:1] == ("time",) and set(var.dims[1:]) == spatial]
        if not self.names:
            raise ValueError(f"{_name(source)}: has no field on (time, {', '.join(self.axes)})")
        self.origin, self.length = [], []
        for ax in self.axes:
            c = np.asarray(ds[ax].values, dtype=float)
            step = np.diff(c)
            if c.size < 2 or not np.allclose(step, step[0], rtol=1e-9, atol=0):
                raise ValueError(f"{_name(source)}: coordinate {ax} is not uniformly spaced")
            self.origin.append(float(c[0]))
            self.length.append(float(step[0]) * c.size)
        self.shape = tuple(ds.sizes[ax] for ax in self.axes)
        self.times = np.asarray(ds["time"].values, dtype=float)
        if self.times.size == 0:
            raise ValueError(f"{_name(source)}: holds no frame")

    @property
    def ndim(self):
        return len(self.axes)

    @property
    def cell_volume(self):
        """``ΔV = Π_a L_a / N_a``."""
        return math.prod(L / n for L, n in zip(self.length, self.shape))

    def check_field(self, name, key):
        """Refuse a ``name`` that is not a field of the run, in a message naming ``key``."""
        if name not in self.names:
            raise ValueError(f"{key}={name!r}: not a field of the run (fields: "
                             f"{', '.join(self.names)}){did_you_mean(name, self.names)}")

    def field(self, name, index):
        """Frame ``index`` of field ``name``, float64 in ``(x, y, z)`` index order."""
        return np.asarray(self.ds[name].isel(time=index).transpose(*self.axes).values,
                          dtype=np.float64)

    def weights(self, time, interpolate=None):
        """``[(frame index, weight), ...]`` that give the fields at ``time``: one frame at weight
        1 when a frame sits there, else the interpolation's Lagrange weights (an error without
        one, or outside the frames)."""
        t = self.times
        span = float(t[-1] - t[0])
        tol = TIME_TOLERANCE * max(abs(time), span)
        if not (t[0] - tol <= time <= t[-1] + tol):
            raise ValueError(f"time={time!r}: outside the run's frames, t = {t[0]:.9g} to "
                             f"{t[-1]:.9g}")
        nearest = int(np.argmin(np.abs(t - time)))
        if abs(t[nearest] - time) <= tol:
            return [(nearest, 1.0)]
        if interpolate is None:
            below, above = t[t < time].max(), t[t > time].min()
            raise ValueError(f"time={time!r}: no frame at that time (frames at {below:.9g} and "
                             f"{above:.9g}); interpolate (linear or cubic), or write frames there "
                             "with [output] times")
        if interpolate not in INTERPOLATIONS:
            raise ValueError(f"interpolate={interpolate!r}: must be one of "
                             f"{', '.join(INTERPOLATIONS)}{did_you_mean(interpolate, INTERPOLATIONS)}")
        points = INTERPOLATIONS[interpolate][0]
        if t.size < points:
            raise ValueError(f"interpolate={interpolate!r}: needs {points} frames, the run has "
                             f"{t.size}")
        upper = int(np.searchsorted(t, time))          # t[upper - 1] < time < t[upper]
        first = min(max(upper - points // 2, 0), t.size - points)
        nodes = range(first, first + points)
        return [(i, math.prod((time - t[j]) / (t[i] - t[j]) for j in nodes if j != i))
                for i in nodes]

    def fields_at(self, names, time, interpolate=None):
        """``(nvar, *shape)`` float64: the fields ``names`` at ``time``."""
        out = np.zeros((len(names),) + self.shape)
        for index, w in self.weights(time, interpolate):
            for n, name in enumerate(names):
                out[n] += w * self.field(name, index)
        return out


def _open(source):
    if isinstance(source, xr.Dataset):
        return source
    path = os.fspath(source)
    try:
        return xr.open_dataset(path)
    except (OSError, ValueError) as exc:
        raise ValueError(f"file={path!r}: cannot open as netCDF ({exc})") from None


def _name(source):
    return "dataset" if isinstance(source, xr.Dataset) else f"file={os.fspath(source)!r}"


# ---- the Fourier series -------------------------------------------------------------------
def fourier_series(values):
    """Coefficients ``Â`` of the trigonometric polynomial through ``values`` (``(nvar, *shape)``,
    real), on the modes ``-⌊N/2⌋ … ⌊N/2⌋`` of each axis, centred: an even axis has ``N + 1``
    modes, its Nyquist coefficient halved onto both ends, an odd axis its ``N``."""
    shape = values.shape[1:]
    axes = tuple(range(1, values.ndim))
    coef = np.fft.fftshift(np.fft.fftn(values, axes=axes), axes=axes) / math.prod(shape)
    for axis, n in zip(axes, shape):
        if n % 2 == 0:          # index 0 holds m = -N/2: split it onto m = -N/2 and m = +N/2
            edge = np.take(coef, [0], axis=axis) * 0.5
            coef = np.concatenate([edge, np.take(coef, range(1, n), axis=axis), edge], axis=axis)
    return coef


#: the farthest a point may lie from the box, in box lengths: wrapping a coordinate ``q`` periods
#: out into the box keeps it to ``ε q L`` (ε the float64 epsilon), so beyond 10^4 periods more
#: than four of its sixteen digits would be lost
WRAP_PERIODS = 1e4


def phases(points, frames):
    """Points as angles ``2π (x - origin) / L`` wrapped into ``[-π, π)``, ``(d, npoints)``;
    ``ValueError`` naming the first point more than :data:`WRAP_PERIODS` box lengths out."""
    theta = np.empty((frames.ndim, points.shape[0]))
    for a in range(frames.ndim):
        periods = (points[:, a] - frames.origin[a]) / frames.length[a]
        far = np.abs(periods) > WRAP_PERIODS
        if far.any():
            i = int(np.argmax(far))
            raise ValueError(f"points: point {i} ({frames.axes[a]} = {points[i, a]:.6g}) lies "
                             f"{abs(periods[i]):.3g} box lengths from the box's origin; wrapping it in "
                             f"would lose more than {math.log10(WRAP_PERIODS):.0f} of its 16 "
                             f"digits (positions within {WRAP_PERIODS:.0e} box lengths are read)")
        raw = 2.0 * np.pi * (points[:, a] - frames.origin[a]) / frames.length[a]
        theta[a] = np.mod(raw + np.pi, 2.0 * np.pi) - np.pi
    return theta


def direct_sum(coef, theta, chunk=4096):
    """``Σ_m Â_m e^{i m·θ}`` at each point, summed directly one axis at a time (``(nvar, npoints)``)."""
    nvar, modes = coef.shape[0], coef.shape[1:]
    out = np.empty((nvar, theta.shape[1]))
    m = [np.arange(n) - n // 2 for n in modes]
    for start in range(0, theta.shape[1], chunk):
        th = theta[:, start:start + chunk]
        acc = coef
        for a in reversed(range(len(modes))):      # contract the last remaining axis
            e = np.exp(1j * np.outer(m[a], th[a]))  # (modes_a, p)
            if a == len(modes) - 1:
                acc = acc @ e                       # (nvar, ..., p)
            else:                                   # acc (nvar, ..., modes_a, p): diagonal in p
                acc = np.einsum("...mp,mp->...p", acc, e)
        out[:, start:start + chunk] = acc.real
    return out


def nufft_sum(coef, theta):
    """The same sum by finufft's type-2 transform (modes centred, ``e^{+i m·θ}``)."""
    import finufft
    nvar, modes = coef.shape[0], coef.shape[1:]
    plan = finufft.Plan(2, modes, n_trans=nvar, eps=NUFFT_EPS, isign=1, dtype="complex128")
    plan.setpts(*(np.ascontiguousarray(th) for th in theta))
    values = plan.execute(np.ascontiguousarray(coef.astype(np.complex128)))
    return np.asarray(values).reshape(nvar, theta.shape[1]).real


def _have_finufft():
    try:
        import finufft  # noqa: F401
    except ImportError:
        return False
    return True


#: evaluation methods by name; ``auto`` picks the direct sum for small work
METHODS = {"direct": direct_sum, "finufft": nufft_sum}


def method_for(npoints, nmodes, method="auto"):
    if method == "auto":
        small = npoints * nmodes <= DIRECT_WORK
        return "direct" if small or not _have_finufft() else "finufft"
    if method not in METHODS:
        raise ValueError(f"method={method!r}: must be auto or one of {', '.join(METHODS)}"
                         f"{did_you_mean(method, METHODS)}")
    return method


# ---- points -------------------------------------------------------------------------------
def positions(points, ndim):
    """``(npoints, d)`` float64 positions of ``points``: an array, or a particle Dataset (or
    mapping) with columns ``x, y[, z]``; checked for the run's dimension and finite values."""
    axes = ("x", "y", "z")[:ndim]
    if isinstance(points, (xr.Dataset, dict)):
        have = [ax for ax in ("x", "y", "z") if ax in points]
        missing = [ax for ax in axes if ax not in points]
        if missing:
            raise ValueError(f"points: no {', '.join(missing)} column (the run is {ndim}D; the "
                             f"points have {', '.join(have) or 'no positions'})")
        if len(have) > ndim:
            raise ValueError(f"points: {len(have)}D positions ({', '.join(have)}) for a {ndim}D run")
        pos = np.stack([np.asarray(points[ax], dtype=float).ravel() for ax in axes], axis=1)
    else:
        pos = np.asarray(points, dtype=float)
        if pos.ndim == 1 and ndim == 1:
            pos = pos[:, None]
        if pos.ndim != 2 or pos.shape[1] != ndim:
            raise ValueError(f"points: shape {pos.shape}, expected (npoints, {ndim}) for a "
                             f"{ndim}D run")
    bad = ~np.isfinite(pos).all(axis=1)
    if bad.any():
        raise ValueError(f"points: {int(bad.sum())} position(s) not finite, the first at "
                         f"particle {int(np.argmax(bad))}")
    return pos


def check_box(snapshot, frames):
    """A snapshot that records its box (``box_lo``, ``box_hi``: LAMMPS does) must have the run's
    period on every axis of the run, else its positions would be wrapped into another box."""
    lo, hi = snapshot.attrs.get("box_lo"), snapshot.attrs.get("box_hi")
    if lo is None or hi is None:
        return
    lo, hi = np.atleast_1d(lo).astype(float), np.atleast_1d(hi).astype(float)
    for a, ax in enumerate(frames.axes[:min(lo.size, hi.size)]):
        period = hi[a] - lo[a]
        if abs(period - frames.length[a]) > 1e-9 * frames.length[a]:
            raise ValueError(f"snapshot: its box along {ax}, {lo[a]:.9g} to {hi[a]:.9g} (period "
                             f"{period:.9g}), is not the run's period {frames.length[a]:.9g}")


# ---- the entry point ----------------------------------------------------------------------
def sample(source, points, time=None, *, variables=None, interpolate=None, method="auto"):
    """The fields of a run at ``points``, as an xarray Dataset on the ``particle`` dimension.

    ``source``: a run's netCDF file or its Dataset.  ``points``: ``(npoints, d)`` positions or a
    particle snapshot (:func:`inthydro.particles.read_snapshot`).  ``time``: the snapshot's own
    time when it records one, else required unless the run has one frame (a snapshot without a
    time, a LAMMPS dump without ``ITEM: TIME``, is never silently read as the last frame); a time
    between frames needs ``interpolate``
    (``"linear"`` or ``"cubic"``).  ``variables``: the fields to sample (default all).
    ``method``: ``"auto"`` (finufft beyond a few million point-modes), ``"direct"``, ``"finufft"``.
    The result holds the positions as given and one variable per field with its units; its
    attributes say the time, the frames used and the method."""
    frames = GridFrames(source)
    names = list(frames.names if variables is None else variables)
    for name in names:
        frames.check_field(name, "variable")
    pos = positions(points, frames.ndim)
    if isinstance(points, xr.Dataset):
        check_box(points, frames)
    if time is None:
        time = points.attrs.get("time") if isinstance(points, xr.Dataset) else None
    if time is None:
        t = frames.times
        if t.size > 1:
            raise ValueError(f"time: not given, and the points record none; the run has {t.size} "
                             f"frames, t = {t[0]:.9g} to {t[-1]:.9g} (give --time)")
        time = float(t[0])
    weights = frames.weights(float(time), interpolate)
    values = frames.fields_at(names, float(time), interpolate)
    coef = fourier_series(values)
    chosen = method_for(pos.shape[0], math.prod(coef.shape[1:]), method)
    sampled = METHODS[chosen](coef, phases(pos, frames))
    out = xr.Dataset({ax: ("particle", pos[:, a]) for a, ax in enumerate(frames.axes)})
    for name, column in zip(names, sampled):
        out[name] = ("particle", column)
        out[name].attrs = {k: v for k, v in frames.ds[name].attrs.items()
                           if k in ("long_name", "units", "standard_name")}
    for ax in frames.axes:
        out[ax].attrs = {k: v for k, v in frames.ds[ax].attrs.items() if k in ("units",)}
    out.attrs.update(time=float(time), ndim=frames.ndim, method=chosen,
                     frames=[int(i) for i, _ in weights],
                     frame_weights=[float(w) for _, w in weights],
                     interpolation=interpolate or "none")
    return out
