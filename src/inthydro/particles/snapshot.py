"""One particle snapshot as one ``xarray.Dataset``: the data model every particle format reads
into and writes from, and the checks every snapshot passes.

- one dimension ``particle``; data variables, each 1-D on it, named in our vocabulary:
  ``x, y[, z]`` positions, ``vx, vy[, vz]`` velocities, whichever of ``rho, p, T, m, h, id,
  type`` the file has; any other property the file has, under the file's own name;
- attributes ``ndim`` (from the position columns: 1, 2 or 3), ``format``, ``source`` (the path),
  ``time`` (when the file records it), ``step`` (the iteration number) and ``timestep`` (the
  time-step size) where the file records them, and what else a format records (box, body...);
- a ``z`` that is identically 0, with a ``vz`` that is too (or none), is a 2D snapshot stored in
  3D (PySPH, SPHinXsys and LAMMPS store 2D runs so): neither is kept.

A reader hands :func:`build` a :class:`Raw` (the file's columns under the file's names, the
format's map from those names to ours, and the attributes); :func:`build` applies the user's
column map, checks, and makes the Dataset.
"""
from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np
import xarray as xr

from .._checks import did_you_mean

DIM = "particle"
POSITIONS = ("x", "y", "z")
VELOCITIES = ("vx", "vy", "vz")
#: our names, in the order a snapshot lists them; other columns follow in the file's order
VOCABULARY = POSITIONS + VELOCITIES + ("rho", "p", "T", "m", "h", "id", "type")
#: ours that are real numbers, whatever a file wrote them as (a CSV's "1" is x = 1.0)
QUANTITIES = POSITIONS + VELOCITIES + ("rho", "p", "T", "m", "h")


@dataclass
class Raw:
    """What a reader found: ``columns`` under the file's names (1-D arrays, in file order),
    ``names``, the format's own map from file names to ours (``{"u": "vx", "mass": "m"}``), and
    ``attrs`` (``time``, ``step``, ``timestep``, and the format's own)."""
    columns: dict
    names: dict = field(default_factory=dict)
    attrs: dict = field(default_factory=dict)


def fail(source, problem):
    """The one shape of every snapshot error: ``ValueError("<source>: <problem>")``, one line."""
    raise ValueError(f"{source}: {problem}".replace("\n", " "))


def _listing(names, most=12):
    names = list(names)
    more = f", ... ({len(names)} in all)" if len(names) > most else ""
    return ", ".join(names[:most]) + more


def rename(raw: Raw, columns, source) -> dict:
    """The columns under our names: ``columns`` (``{"ours": "theirs"}``, the user's map) first,
    then the format's map, then the file's own names.  A name of ``columns`` that the file does
    not have is an error naming it, with the file's columns."""
    columns = dict(columns or {})
    out = {}
    for ours, theirs in columns.items():
        if theirs not in raw.columns:
            fail(source, f"columns: {ours!r}: {theirs!r} names no column of the file"
                         f"{did_you_mean(theirs, raw.columns)} (it has: {_listing(raw.columns)})")
        out[ours] = raw.columns[theirs]
    taken = set(columns.values())
    for name, values in raw.columns.items():
        if name in taken:
            continue
        ours = raw.names.get(name, name)
        if ours in out:          # the user's map took our name: keep the file's column as it is
            ours = name
        if ours not in out:
            out[ours] = values
    return out


def _ordered(columns: dict) -> dict:
    first = {k: columns[k] for k in VOCABULARY if k in columns}
    return first | {k: v for k, v in columns.items() if k not in first}


def _as_column(name, values, source):
    values = np.asarray(values)
    if values.ndim != 1:
        fail(source, f"column {name!r} has shape {values.shape}: a snapshot's columns are 1-D, "
                     "one value per particle (mismatched dimension)")
    if values.dtype.kind == "f" or (name in QUANTITIES and values.dtype.kind in "iu"):
        return values.astype(np.float64, copy=False)
    if values.dtype.kind in "iu":
        return values
    if values.dtype.kind == "b":
        return values
    if values.dtype.kind in "US":
        return values.astype(str)
    fail(source, f"column {name!r} holds {values.dtype} values, not numbers")


def check_positions(columns: dict, source):
    """The position columns present (``x``, then ``y``, then ``z``: no gaps) and finite; else a
    one-line error naming what is missing, or how many positions are not finite and the first."""
    if "x" not in columns or ("z" in columns and "y" not in columns):
        missing = [a for a in POSITIONS if a not in columns and (a == "x" or "z" in columns)]
        fail(source, f"missing position column(s) {', '.join(missing)} "
                     f"(the snapshot has: {_listing(columns) or 'no columns'})")
    axes = [a for a in POSITIONS if a in columns]
    for a in axes:
        if columns[a].dtype.kind not in "fiu":
            fail(source, f"position column {a!r} holds {columns[a].dtype} values, not numbers")
    bad = ~np.isfinite(np.stack([np.asarray(columns[a], dtype=float) for a in axes]))
    if bad.any():
        rows = np.flatnonzero(bad.any(axis=0))
        first = int(rows[0])
        which = [a for a, b in zip(axes, bad[:, first]) if b]
        fail(source, f"{rows.size} particle(s) with a NaN or infinite position, the first at "
                     f"particle index {first} ({', '.join(which)} = "
                     f"{', '.join(repr(float(columns[a][first])) for a in which)})")
    return axes


def build(raw: Raw, *, format, source, columns=None) -> xr.Dataset:
    """The Dataset of a snapshot (module docstring) from what a reader found, after every check:
    the column map, columns of one length, positions present and finite."""
    named = {k: _as_column(k, v, source) for k, v in rename(raw, columns, source).items()}
    lengths = {k: len(v) for k, v in named.items()}
    if len(set(lengths.values())) > 1:
        groups = {}
        for k, m in lengths.items():
            groups.setdefault(m, []).append(k)
        fail(source, "columns of unequal length: " + "; ".join(
            f"{_listing(names, 6)} {'has' if len(names) == 1 else 'have'} {m}"
            for m, names in sorted(groups.items(), key=lambda g: -len(g[1]))))
    for axis in ("z", "y"):     # a 2D (1D) run stored with z (and y) identically 0
        if axis not in named or axis != [a for a in POSITIONS if a in named][-1]:
            continue
        v = "v" + axis
        if not named[axis].any() and (v not in named or not named[v].any()):
            named.pop(axis)
            named.pop(v, None)
    axes = check_positions(named, source)
    if not len(named["x"]):
        fail(source, "the snapshot holds no particles")
    attrs = {"ndim": len(axes), "format": format, "source": str(source)}
    for key, value in raw.attrs.items():
        if value is not None:
            attrs[key] = value
    if "time" in attrs:
        attrs["time"] = float(attrs["time"])
    if "step" in attrs:
        attrs["step"] = int(attrs["step"])
    if "timestep" in attrs:
        attrs["timestep"] = float(attrs["timestep"])
    return xr.Dataset({k: (DIM, v) for k, v in _ordered(named).items()}, attrs=attrs)


def same_time(a, b) -> bool:
    """Two recorded times the same: to the 16 digits a file records them with, and 1e-12 of
    the time unit near 0."""
    return math.isclose(float(a), float(b), rel_tol=1e-12, abs_tol=1e-12)


def check_choice(attrs: dict, source, step=None, time=None):
    """For a file that holds one snapshot: ``step`` / ``time``, where asked, are the ones it
    records; else an error saying what it records."""
    if step is not None:
        if attrs.get("step") is None:
            fail(source, f"step={step!r}: the file records no step")
        if int(step) != int(attrs["step"]):
            fail(source, f"step={step!r}: not in the file (it holds step {int(attrs['step'])})")
    if time is not None:
        if attrs.get("time") is None:
            fail(source, f"time={time!r}: the file records no time")
        if not same_time(time, attrs["time"]):
            fail(source, f"time={time!r}: not in the file (it holds t = {float(attrs['time'])!r})")


def columns_of(ds: xr.Dataset, what="snapshot") -> dict:
    """The columns of a snapshot Dataset, checked as a reader checks them (positions present
    and finite, 1-D on ``particle``), for a writer."""
    source = ds.attrs.get("source", what)
    out = {}
    for name, var in ds.data_vars.items():
        if var.dims != (DIM,):
            fail(source, f"variable {name!r} has dimensions {var.dims}: a snapshot's variables "
                         f"are 1-D on {DIM!r} (mismatched dimension)")
        out[name] = _as_column(name, var.values, source)
    check_positions(out, source)
    return out


def ndim_of(columns: dict) -> int:
    """The number of position columns (``x``, ``y``, ``z``) in ``columns``."""
    return sum(a in columns for a in POSITIONS)
