"""Reading a run's frames: the grid, the fields and the times of a netCDF file (or an open
xarray Dataset) written by :class:`~inthydro.io.netcdf.FrameWriter`, and the frames' weights at
a time, on a frame or between frames (``linear``: second order in the frame spacing; ``cubic``:
the Lagrange polynomial through the four nearest frames, fourth order).

The one frame reader of the package: the sampling at particles (:mod:`inthydro.particles.sampling`),
the structure factors (:mod:`inthydro.fluctuations.structure`) and the plots of fields
(:mod:`.plot`) stand on it.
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
