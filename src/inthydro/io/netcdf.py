"""The netCDF4 output of a run: one frame per output time, flushed as it is written.

Layout (what ``xarray.open_dataset`` shows):

- coordinates ``time`` (unlimited) and ``x[, y, z]`` (cell positions);
- fields ``rho, vx[, vy, vz], T, p, e`` on ``(time, x[, y, z])`` — ``e`` the total energy density;
- time series ``mass, momentum_x…, energy``: the box integrals of ρ, j and e;
- global attributes: every resolved case parameter as ``section_key``, the resolved case as TOML
  text (``case``), the case file's text (``case_file``), ``inthydro_version``, and ``status``
  (``running``, ``completed`` or ``failed: …``).
"""
from __future__ import annotations

import os

import netCDF4

from .. import __version__
from ..cases.schema import dumps, flatten

FIELDS = {"rho": "mass density", "T": "temperature", "p": "pressure",
          "e": "total energy density (kinetic + internal)"}


class FrameWriter:
    """Writes the frames of one run to ``path``; refuses to replace an existing file unless
    ``overwrite``."""

    def __init__(self, path, model, case, case_text="", overwrite=False):
        path = os.fspath(path)
        if os.path.exists(path) and not overwrite:
            raise ValueError(f"out={path!r}: file exists (pass --overwrite to replace it)")
        self.path = path
        self.model = model
        grid = model.grid
        self._axes = grid.axes
        ds = self._ds = netCDF4.Dataset(path, "w", format="NETCDF4")
        ds.createDimension("time", None)
        t = ds.createVariable("time", "f8", ("time",))
        t.long_name = "time"
        for ax, n, c in zip(grid.axes, grid.shape, grid.coords):
            ds.createDimension(ax, n)
            var = ds.createVariable(ax, "f8", (ax,))
            var.long_name = f"{ax} coordinate"
            var[:] = c
        dims = ("time",) + grid.axes
        chunks = (1,) + grid.shape
        for name in ["rho"] + [f"v{ax}" for ax in grid.axes] + ["T", "p", "e"]:
            var = ds.createVariable(name, "f8", dims, chunksizes=chunks)
            var.long_name = FIELDS[name] if name in FIELDS else f"velocity, {name[1]} component"
        series = ["mass"] + [f"momentum_{ax}" for ax in grid.axes] + ["energy"]
        for name in series:
            var = ds.createVariable(name, "f8", ("time",))
            var.long_name = f"box integral of the {name.replace('_', ' ')} density"
        self._series = series
        for key, value in flatten(case).items():
            ds.setncattr(key, value)
        ds.setncattr("case", dumps(case))
        ds.setncattr("case_file", case_text)
        ds.setncattr("inthydro_version", __version__)
        ds.setncattr("status", "running")
        ds.sync()
        self.frames = 0

    def write(self, t, y):
        """Append the frame of state ``y`` at time ``t`` and flush it to disk."""
        ds, model, n = self._ds, self.model, self.frames
        rho, v, T = model.primitives(y)
        d = model.ndim
        ds["time"][n] = t
        ds["rho"][n] = rho
        for a, ax in enumerate(self._axes):
            ds[f"v{ax}"][n] = v[a]
        ds["T"][n] = T
        ds["p"][n] = model.eos.pressure(rho, T)
        ds["e"][n] = y[d + 1]
        for name, total in zip(self._series, model.totals(y)):
            ds[name][n] = total
        ds.sync()
        self.frames += 1

    def close(self, status="completed"):
        if self._ds.isopen():
            self._ds.setncattr("status", status)
            self._ds.close()

    def __enter__(self):
        return self

    def __exit__(self, exc_type, exc, tb):
        self.close("completed" if exc_type is None else f"failed: {exc}")
        return False

