"""The fields of a run at arbitrary points: each frame's Fourier series evaluated where the
particles are (docs/theory/particles.md#particle-codes).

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

import numpy as np
import xarray as xr

from .._checks import did_you_mean
from ..io.frames import INTERPOLATIONS, GridFrames  # noqa: F401  (read by io.frames)

#: finufft's requested relative precision (its double-precision floor is about 1e-14)
NUFFT_EPS = 1e-13
#: the direct sum is used when points × modes is at most this (and always without finufft)
DIRECT_WORK = 2_000_000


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
    """The evaluation method's name: ``method`` checked, or for ``auto`` the direct sum when
    ``npoints * nmodes`` is small or finufft is missing, else finufft."""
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
