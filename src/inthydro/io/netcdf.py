"""The netCDF4 output of a run, following the CF conventions (CF-1.10), one frame at a time.

Layout (what ``xarray.open_dataset`` shows):

- coordinates ``time`` (unlimited, ``axis = "T"``) and ``x[, y, z]`` (cell positions, ``axis``);
- fields ``rho, vx[, vy, vz], T, p, e`` on ``(time[, z, y], x)`` — the CF order, x varying
  fastest, so that ``ds.vx.isel(time=-1).plot()`` draws x across; ``e`` the total energy
  density, absent for an isothermal model (``model.energy = false``: T is T0 and ``p = P(ρ, T0)``)
  — zlib-compressed, one chunk per frame; ``step``, the step count of each frame;
- diagnostics (:mod:`inthydro.diagnostics`) on their own time axis ``diagnostics_time``, sampled
  every ``output.diagnostics_every`` steps and at every frame (so also at ``t_end``), flushed
  with each frame;
- global attributes ``Conventions, title, history, source``, every resolved case parameter as
  ``section_key``, the resolved case as TOML (``case``), the case file's text (``case_file``),
  ``inthydro_version`` and ``status`` (``running``, ``completed``, ``interrupted``, ``failed: …``).
  A restart that appends to the file records its own case there: the attributes describe the
  last run that wrote to the file, ``history`` every command that did.

A new file is made under a partial name beside its path (``.NAME.PID.partial``) and takes its
name with its first frame, so a run refused or failed before it leaves an existing file (an
``--overwrite``) as it was.  Every frame is flushed to disk as it completes: a run killed between frames leaves a readable
file holding every finished frame, and :func:`read_restart` continues from its last one.

A distributed run (:mod:`inthydro.parallel`) writes the same one file: every field is gathered
to rank 0, which alone opens the file and writes; a restart reads each rank's block of the last
frame, on any number of ranks.
"""
from __future__ import annotations

import contextlib
import datetime
import os
import signal
import sys
import threading
import tomllib

import netCDF4
import numpy as np

from .._version import __version__
from .._checks import writable_path
from ..cases.schema import dumps, flatten
from ..diagnostics import DIAGNOSTICS, names as diagnostic_names

CONVENTIONS = "CF-1.10"
SOURCE = (f"inthydro {__version__}: integral hydrodynamics of Romero-Rochin & Rubi, "
          "Phys. Rev. E 58, 1843 (1998), on a periodic grid")

#: the ``source`` attribute of a convergence study's file (``inthydro converge``)
STUDY_SOURCE = "inthydro converge"

# : the variable on ``time`` holding a fluctuating run's random-stream state
# (docs/theory/fluctuations.md#fluctuations)
RANDOM_STATE = "random_state"

#: every field any model writes (``model.field_names()``): its CF ``long_name`` and the kind of
#: its units (:func:`units`); a field missing here is refused when its file is made
FIELDS = {"rho": ("mass density", "density"),
          **{f"v{ax}": (f"velocity, {ax} component", "velocity") for ax in "xyz"},
          "T": ("temperature", "temperature"), "p": ("pressure", "pressure"),
          "e": ("total energy density (kinetic + internal)", "energy density"),
          "sigma": ("particle mass density (sum of m delta over the particles; rho is the SPH "
                    "density)", "density")}


def field_attributes(name, ndim, system):
    """``{"long_name", "units"}`` of the field ``name`` (:data:`FIELDS`) in unit ``system``."""
    if name not in FIELDS:
        raise KeyError(f"field {name!r}: no long_name and units in inthydro.io.netcdf.FIELDS")
    long_name, kind = FIELDS[name]
    return {"long_name": long_name, "units": units(kind, ndim, system)}


def units(kind, ndim, system):
    """CF/UDUNITS units of a quantity ``kind`` in ``system`` (``SI`` or ``nondimensional``:
    then every quantity is in the case's own units, written ``1``).  Box integrals are per unit
    length (2D) or area (1D) of the directions the grid does not have."""
    if system != "SI":
        return "1"
    per = {3: "", 2: " m-1", 1: " m-2"}[ndim]
    return {"length": "m", "time": "s", "density": "kg m-3", "velocity": "m s-1", "temperature": "K",
            "pressure": "Pa", "energy density": "J m-3", "1": "1",
            "mass": "kg" + per, "energy": "J" + per, "momentum": "kg m s-1" + per,
            "enstrophy": {3: "m3 s-2", 2: "m2 s-2", 1: "m s-2"}[ndim]}[kind]


def command_line():
    """The command line of this process as ``inthydro …``: a file's ``history`` entry."""
    return " ".join(["inthydro"] + sys.argv[1:])


class FrameWriter:
    """Writes the frames and diagnostics of one run.

    ``FrameWriter(path, model, case, …)`` creates ``path`` (never replacing an existing file
    unless ``overwrite``); :meth:`append` reopens a file to continue it."""

    def __init__(self, path, model, case, case_text="", overwrite=False, history=None):
        self.model, self.layout = model, model.grid.layout
        self._ds, self._partial, self._overwrite = None, None, overwrite
        # what the file records, refused before anything is opened
        system = case["output"]["units"]
        fields = {name: field_attributes(name, model.grid.ndim, system)
                  for name in model.field_names()}
        attributes = case_attributes(case, case_text)
        self.path = self.layout.on_root(self._create, path, model, case, fields, attributes,
                                        overwrite, history)
        self.frames = 0
        self._pending = []
        self.last_sample_step = -1

    def _create(self, path, model, case, fields, attributes, overwrite, history):
        """Create the file and its variables (rank 0) under a partial name beside ``path``, which
        the first frame renames to ``path``: a run that fails before it replaces nothing.  Its
        final path."""
        path = writable_path("out", path, overwrite)
        folder, name = os.path.split(path)
        self._partial = os.path.join(folder, f".{name}.{os.getpid()}.partial")
        self._ds = netCDF4.Dataset(self._partial, "w", format="NETCDF4")
        try:
            self._define(self._ds, model, case, fields, attributes, history)
        except BaseException:
            self.close("failed")
            raise
        return path

    @staticmethod
    def _define(ds, model, case, fields, attributes, history):
        """The dimensions, variables and attributes of a new file."""
        grid = model.grid
        system = case["output"]["units"]
        d = grid.ndim
        ds.setncattr("Conventions", CONVENTIONS)
        ds.setncattr("history", f"{_now()}: {history or command_line()}")
        ds.setncattr("source", SOURCE)
        ds.createDimension("time", None)
        t = ds.createVariable("time", "f8", ("time",))
        t.setncatts({"standard_name": "time", "long_name": "time", "units": units("time", d, system),
                     "axis": "T"})
        step = ds.createVariable("step", "i8", ("time",))
        step.setncatts({"long_name": "number of time steps taken", "units": "1"})
        for ax, n, c in zip(grid.axes, grid.shape, grid.coords):
            ds.createDimension(ax, n)
            var = ds.createVariable(ax, "f8", (ax,))
            var.setncatts({"long_name": f"{ax} coordinate (cell position)",
                           "units": units("length", d, system), "axis": ax.upper()})
            var[:] = c
        dims, chunks = ("time",) + grid.axes[::-1], (1,) + grid.shape[::-1]
        for name, field in fields.items():
            var = ds.createVariable(name, "f8", dims, zlib=True, complevel=4, shuffle=True,
                                    chunksizes=chunks)
            var.setncatts(field)
        if case.get("fluctuations", {}).get("enabled"):
            var = ds.createVariable(RANDOM_STATE, str, ("time",))
            var.setncatts({"long_name": "state of the random stream after this frame's step "
                           "(numpy Generator, PCG64 bit generator, as JSON)", "units": "1"})
        ds.createDimension("diagnostics_time", None)
        dt = ds.createVariable("diagnostics_time", "f8", ("diagnostics_time",))
        dt.setncatts({"long_name": "time of the diagnostics samples",
                      "units": units("time", d, system)})
        dstep = ds.createVariable("diagnostics_step", "i8", ("diagnostics_time",))
        dstep.setncatts({"long_name": "step of the diagnostics samples", "units": "1"})
        for name in diagnostic_names(grid.axes, model.energy):
            var = ds.createVariable(name, "f8", ("diagnostics_time",))
            if name.startswith("momentum_"):
                long_name, kind = f"box integral of the momentum density, {name[-1]} component", "momentum"
            else:
                long_name, kind = DIAGNOSTICS[name]
            var.setncatts({"long_name": long_name, "units": units(kind, d, system)})
        ds.setncatts(attributes)
        ds.setncattr("status", "running")
        ds.sync()

    @classmethod
    def append(cls, path, model, case, case_text="", history=None):
        """Reopen ``path`` to continue writing after its last frame, recording ``case`` (the
        restart's) as the file's case."""
        self = cls.__new__(cls)
        self.path, self.model = os.fspath(path), model
        self.layout, self._ds, self._pending, self._partial = model.grid.layout, None, [], None
        self.frames, self.last_sample_step = self.layout.on_root(self._reopen, case, case_text,
                                                                 history)
        return self

    def _reopen(self, case, case_text, history):
        """Open the file to append (rank 0): its frame count and last diagnostics step."""
        try:
            ds = self._ds = netCDF4.Dataset(self.path, "a")
        except OSError as exc:
            raise ValueError(f"restart={self.path!r}: cannot open to append ({exc.strerror or exc}); "
                             "give --out NEW.nc to continue into a new file") from None
        attributes = case_attributes(case, case_text)
        if "case" in ds.ncattrs():   # a key the file's run recorded and this one has not (moved)
            for key in flatten(tomllib.loads(ds.getncattr("case"))):
                if key not in attributes and key in ds.ncattrs():
                    ds.delncattr(key)
        ds.setncatts(attributes)
        n = len(ds.dimensions["diagnostics_time"])
        ds.setncattr("history", f"{ds.getncattr('history')}\n{_now()}: {history or command_line()}")
        ds.setncattr("status", "running")
        ds.sync()
        return len(ds.dimensions["time"]), int(ds["diagnostics_step"][n - 1]) if n else -1

    def sample(self, t, step, values):
        """Buffer one diagnostics sample (written with the next frame)."""
        if step > self.last_sample_step:
            self._pending.append((t, step, values))
            self.last_sample_step = step

    def write(self, t, y, step, random_state=None):
        """Append the frame of state ``y`` at time ``t`` (after ``step`` steps) and the buffered
        diagnostics, and flush them to disk; ``random_state`` (a fluctuating run's
        :func:`~inthydro.fluctuations.stream.state_text`) goes with the frame."""
        ds, n = self._ds, self.frames
        fields = self.model.fields(y)
        if self.layout.distributed:      # every rank's block to rank 0, which writes
            fields = {name: self.layout.gather(field) for name, field in fields.items()}
        if ds is None:                   # not rank 0
            self._pending = []
            self.frames += 1
            return
        if RANDOM_STATE in ds.variables and random_state is None:
            raise ValueError(f"{RANDOM_STATE}: a fluctuating run's frame needs the state of its "
                             "random stream")
        with held_signals():             # a Ctrl-C or SIGTERM waits for the whole frame
            ds["time"][n] = t
            ds["step"][n] = step
            if RANDOM_STATE in ds.variables:
                ds[RANDOM_STATE][n] = random_state
            for name, field in fields.items():
                ds[name][n] = field.T          # (x, y, z) in memory, (z, y, x) in the file
            self._write_samples()
            ds.sync()
        self.frames += 1
        if self._partial is not None:     # the first frame: the file takes its name
            if not self._overwrite and os.path.exists(self.path):
                raise ValueError(f"out={self.path!r}: file exists (made while this run started; "
                                 "pass --overwrite to replace it)")
            os.replace(self._partial, self.path)
            self._partial = None

    def _write_samples(self):
        ds = self._ds
        k = len(ds.dimensions["diagnostics_time"])
        for t, step, values in self._pending:
            ds["diagnostics_time"][k] = t
            ds["diagnostics_step"][k] = step
            for name, value in values.items():
                ds[name][k] = value
            k += 1
        self._pending = []

    def close(self, status="completed"):
        """Set ``status`` and close.  Diagnostics sampled after the last frame are dropped: a
        restart continues from that frame, and its own samples follow it."""
        if self._ds is not None and self._ds.isopen():
            self._pending = []
            self._ds.setncattr("status", status)
            self._ds.close()
        if self._partial is not None:     # no frame was written: nothing to keep or replace
            os.remove(self._partial)
            self._partial = None

    def __enter__(self):
        return self

    def __exit__(self, exc_type, exc, tb):
        if exc_type is None:
            self.close("completed")
        elif issubclass(exc_type, KeyboardInterrupt):
            self.close("interrupted")
        else:
            self.close(f"failed: {exc}")
        return False


def read_restart(path, block=None, state=True):
    """What a restart needs from a run's file: ``{"time", "step", "frames", "case", "case_file",
    "state"}`` (``case_file``: the text of the case file the run was made from, "" if none)
    with ``state = (rho, rho v, e)`` of the last frame (``(rho, rho v)`` for an isothermal run,
    whose file has no e), stacked like a model state, and for a fluctuating run
    ``random_state``, the frame's state of the random stream (JSON text).

    ``block``: one slice per grid axis (x, y, z order; a distributed layout's
    ``local_slice``): only that block of the state is read.  ``state=False``: no state."""
    path = os.fspath(path)
    try:
        ds = netCDF4.Dataset(path)
    except OSError as exc:
        raise ValueError(f"restart={path!r}: cannot open as netCDF ({exc.strerror or exc})") from None
    with ds:
        if getattr(ds, "source", None) == STUDY_SOURCE:
            raise ValueError(f"restart={path!r}: a convergence study, not a run's file")
        if "case" not in ds.ncattrs() or "time" not in ds.variables:
            raise ValueError(f"restart={path!r}: not a file written by inthydro run")
        n = len(ds.dimensions["time"])
        if n == 0:
            raise ValueError(f"restart={path!r}: holds no frame")
        case = tomllib.loads(ds.getncattr("case"))
        axes = ("x", "y", "z")[:len(case["grid"]["shape"])]

        def last(name):   # the last frame in (x, y, z) order, whatever the file's order
            var = ds[name]
            dims = var.dimensions[1:]
            where = [slice(None)] * len(dims) if block is None else \
                [block[axes.index(dim)] for dim in dims]
            order = [dims.index(ax) for ax in axes]
            return np.transpose(np.asarray(var[(n - 1, *where)], dtype=np.float64), order)

        info = {"time": float(ds["time"][n - 1]), "step": int(ds["step"][n - 1]), "frames": n,
                "case": case, "case_file": str(getattr(ds, "case_file", ""))}
        if state:
            rho = last("rho")
            v = np.stack([last(f"v{ax}") for ax in axes])
            parts = [rho[None], rho * v] + ([last("e")[None]] if "e" in ds.variables else [])
            info["state"] = np.concatenate(parts)
        if RANDOM_STATE in ds.variables:
            info["random_state"] = str(ds[RANDOM_STATE][n - 1])
        return info


@contextlib.contextmanager
def held_signals(signals=(signal.SIGINT, signal.SIGTERM)):
    """``signals`` held while the block runs and handled, as they would have been, once it ends:
    a frame interrupted half-way would hold its time and step without all of its fields and
    diagnostics.  Only the main thread can set handlers; elsewhere nothing is held."""
    if threading.current_thread() is not threading.main_thread():
        yield
        return
    caught = []
    previous = {s: signal.signal(s, lambda signum, frame: caught.append((signum, frame)))
                for s in signals}
    try:
        yield
    finally:
        for s, handler in previous.items():
            signal.signal(s, handler)
        if caught:
            signum, frame = caught[0]
            handler = previous[signum]
            if callable(handler):
                handler(signum, frame)
            elif handler != signal.SIG_IGN:      # the default action, or one set outside Python
                signal.raise_signal(signum)


def case_attributes(case, case_text=""):
    """The global attributes that record ``case``: the CF title, every resolved parameter as
    ``section_key``, the case as TOML, the case file's text and the version that wrote them —
    each converted as netCDF will store it, so that a value it cannot store is refused
    (``ValueError`` naming the key) before any file is opened."""
    attributes = {"title": case["output"]["title"] or
                  f"inthydro {case['model']['equations']} run: {case['initial']['type']}"}
    for key, value in flatten(case).items():
        stored = np.asarray(value)
        if stored.dtype.kind not in "iufU" or stored.ndim > 1:
            section, name = key.split("_", 1)     # no section's name has an underscore
            raise ValueError(f"{section}.{name}={value!r}: cannot be recorded as a netCDF attribute")
        attributes[key] = value
    attributes.update(case=dumps(case), case_file=case_text, inthydro_version=__version__)
    return attributes


def _now():
    return datetime.datetime.now(datetime.timezone.utc).strftime("%Y-%m-%dT%H:%M:%SZ")
