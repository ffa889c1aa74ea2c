"""LAMMPS ``dump custom`` (and ``dump atom``) text files, read and written as LAMMPS writes them
(``DumpCustom::header_item``, src/dump_custom.cpp; LAMMPS 22 Jul 2025 made tests/data's fixture).

A file holds one or more snapshots, each::

    ITEM: UNITS                  (once, first, with ``dump_modify units yes``)
    lj
    ITEM: TIME                   (with ``dump_modify time yes``: the time, {:.16})
    0.01
    ITEM: TIMESTEP
    10
    ITEM: NUMBER OF ATOMS
    27
    ITEM: BOX BOUNDS pp pp pp    (``xy xz yz pp pp pp`` and a third column of tilts if triclinic)
    0.0000000000000000e+00 3.0000000000000000e+00
    ... (y, z)
    ITEM: ATOMS id type x y z vx vy vz mass c_rho
    1 1 0.000257573 0.000463917 ...          (one line per atom, dump order)

Names: ``mass`` is ``m``; ``x y z`` are positions, else the unwrapped ``xu yu zu``, else the
scaled ``xs ys zs`` (``xsu``...) converted with the box (orthogonal boxes only; a triclinic one is
refused); the attribute ``position_columns`` says which.  Every other column keeps its name
(``c_rho`` too: ``columns={"rho": "c_rho"}`` reads a compute's density as ours).  Attributes
``step`` (TIMESTEP), ``time`` (when recorded), ``box_lo``, ``box_hi``, ``boundary``, ``units``
and ``box_tilt`` (triclinic; then the bounds are LAMMPS's bounding box, as it writes them).
"""
from __future__ import annotations

import warnings

import numpy as np

from .snapshot import POSITIONS, Raw, columns_of, fail, same_time

INTEGER_COLUMNS = {"id", "type", "mol", "proc", "procp1", "ix", "iy", "iz"}
NAMES = {"mass": "m"}


def _frames(lines, source):
    """The snapshots of a dump: their headers, and where their atom lines are."""
    frames, pending, i = [], {}, 0

    def value(k, kind, what):
        if k >= len(lines):
            fail(source, f"truncated: the file ends after line {k} where {what} was due")
        try:
            return kind(lines[k].split()[0] if kind is int else lines[k].strip())
        except (ValueError, IndexError):
            fail(source, f"line {k + 1}: {lines[k].strip()[:40]!r} is not {what}")

    while i < len(lines):
        line = lines[i].strip()
        if not line:
            i += 1
            continue
        if not line.startswith("ITEM:"):
            fail(source, f"line {i + 1}: expected an 'ITEM:' line of a LAMMPS dump, "
                         f"found {line[:40]!r}")
        item = line[5:].strip()
        if item == "UNITS":
            pending["units"] = value(i + 1, str, "a unit style")
            i += 2
        elif item == "TIME":
            pending["time"] = value(i + 1, float, "a time")
            i += 2
        elif item == "TIMESTEP":
            pending["step"] = value(i + 1, int, "a timestep")
            i += 2
        elif item == "NUMBER OF ATOMS":
            pending["n"] = value(i + 1, int, "a number of atoms")
            i += 2
        elif item.startswith("BOX BOUNDS"):
            flags = item[len("BOX BOUNDS"):].split()
            triclinic = flags[:3] == ["xy", "xz", "yz"]
            rows = []
            for k in range(i + 1, i + 4):
                if k >= len(lines):
                    fail(source, f"truncated: the file ends inside the BOX BOUNDS of line {i + 1}")
                try:
                    rows.append([float(v) for v in lines[k].split()])
                except ValueError:
                    fail(source, f"line {k + 1}: {lines[k].strip()[:40]!r} is not a box bound")
            if any(len(r) != (3 if triclinic else 2) for r in rows):
                fail(source, f"line {i + 2}: box bounds need {3 if triclinic else 2} numbers a line")
            box = np.array(rows)
            pending |= {"box_lo": box[:, 0], "box_hi": box[:, 1],
                        "boundary": " ".join(flags[3:] if triclinic else flags)}
            if triclinic:
                pending["box_tilt"] = box[:, 2]
            i += 4
        elif item.startswith("ATOMS"):
            for key, what in (("step", "TIMESTEP"), ("n", "NUMBER OF ATOMS")):
                if key not in pending:
                    fail(source, f"line {i + 1}: a snapshot without its ITEM: {what}")
            n = pending["n"]
            if i + 1 + n > len(lines):
                fail(source, f"truncated: the snapshot of step {pending['step']} has "
                             f"{len(lines) - i - 1} of its {n} atom lines")
            frames.append(pending | {"names": item[len("ATOMS"):].split(), "first": i + 1})
            units = pending.get("units")
            pending = {"units": units} if units else {}
            i += 1 + n
        else:
            fail(source, f"line {i + 1}: 'ITEM: {item[:30]}' is not part of a dump custom/atom "
                         "snapshot")
    if pending.keys() - {"units"}:
        fail(source, "truncated: the file ends inside a snapshot's header")
    if not frames:
        fail(source, "not a LAMMPS dump: no 'ITEM: ATOMS' snapshot in it")
    return frames


def _choose(frames, step, time, source):
    chosen = frames
    if step is not None:
        chosen = [f for f in chosen if f["step"] == int(step)]
        if not chosen:
            fail(source, f"step={step!r}: not in the file (it holds steps "
                         f"{', '.join(str(f['step']) for f in frames)})")
    if time is not None:
        if all(f.get("time") is None for f in frames):
            fail(source, f"time={time!r}: the file records no time (dump_modify time yes "
                         "writes it); choose by step=")
        chosen = [f for f in chosen if f.get("time") is not None and same_time(f["time"], time)]
        if not chosen:
            fail(source, f"time={time!r}: not in the file (it holds t = "
                         f"{', '.join(repr(f.get('time')) for f in frames)})")
    return chosen[-1]


def _column(name, cells, source):
    if name in INTEGER_COLUMNS:
        try:
            return np.array(cells, dtype=np.int64)
        except ValueError:
            pass
    try:
        return np.array(cells, dtype=np.float64)
    except ValueError:
        return np.array(cells, dtype=str)


def _positions(columns, frame, source):
    """Map or convert the position columns the dump has into ``x, y, z``."""
    names, used = {}, []
    for k, a in enumerate(POSITIONS):
        if a in columns:
            used.append(a)
        elif a + "u" in columns:
            names[a + "u"] = a
            used.append(a + "u")
        else:
            scaled = next((s for s in (a + "s", a + "su") if s in columns), None)
            if scaled is None:
                continue
            if "box_tilt" in frame:
                fail(source, f"scaled positions ({scaled}) in a triclinic box are not "
                             "converted: dump x y z (or xu yu zu) instead")
            if "box_lo" not in frame:
                fail(source, f"scaled positions ({scaled}) without ITEM: BOX BOUNDS")
            lo, hi = frame["box_lo"][k], frame["box_hi"][k]
            columns[a] = lo + columns[scaled] * (hi - lo)
            used.append(scaled)
    return names, " ".join(used)


def read(path, *, step=None, time=None, **_):
    """One frame of a LAMMPS ``dump custom`` file (chosen by ``step`` or ``time`` where it holds
    several) as a :class:`~inthydro.particles.snapshot.Raw`."""
    try:
        with open(path) as f:
            lines = f.read().splitlines()
    except (OSError, UnicodeDecodeError) as exc:
        fail(path, f"not a readable text file: {exc}")
    frames = _frames(lines, path)
    frame = _choose(frames, step, time, path)
    names = frame["names"]
    rows = [lines[k].split() for k in range(frame["first"], frame["first"] + frame["n"])]
    for k, row in enumerate(rows):
        if len(row) != len(names):
            fail(path, f"line {frame['first'] + k + 1}: {len(row)} values for the {len(names)} "
                       f"columns of ITEM: ATOMS (columns of unequal length)")
    cells = list(zip(*rows)) if rows else [()] * len(names)
    columns = {name: _column(name, list(c), path) for name, c in zip(names, cells)}
    renames, used = _positions(columns, frame, path)
    attrs = {k: frame.get(k) for k in ("time", "step", "units", "boundary", "box_lo", "box_hi",
                                        "box_tilt")}
    attrs["position_columns"] = used
    attrs["snapshots_in_file"] = len(frames)
    return Raw(columns, NAMES | renames, attrs)


def _box(ds, columns):
    a = ds.attrs
    lo, hi = np.full(3, -0.5), np.full(3, 0.5)
    if "box_lo" in a and "box_hi" in a:     # a 2D box keeps LAMMPS's z bounds of a 2D run
        given_lo, given_hi = np.atleast_1d(a["box_lo"]), np.atleast_1d(a["box_hi"])
        lo[:given_lo.size], hi[:given_hi.size] = given_lo, given_hi
        return lo, hi
    for k, axis in enumerate(POSITIONS):
        if axis in columns:
            lo[k], hi[k] = columns[axis].min(), columns[axis].max()
            if lo[k] == hi[k]:
                lo[k], hi[k] = lo[k] - 0.5, hi[k] + 0.5
    return lo, hi


def _cell(value):
    return str(value) if isinstance(value, (str, np.integer, np.str_)) else "%.17g" % value


def write(ds, path):
    """``ds`` as one snapshot of ``dump custom`` with ``dump_modify time yes`` (when ``ds`` has
    a time) and ``format float %.17g`` (every value exactly): ``id type x y z [vx vy vz] [mass]``
    then the other variables under their names; 2D (or 1D) snapshots with z = 0 (and y = 0),
    as LAMMPS stores them.  The box: the attributes ``box_lo/box_hi`` (``boundary``), else the
    particles' extent, with a warning: a periodic box that large is not the run's period.  LAMMPS
    runs in 2D or 3D only: a 1D snapshot is refused."""
    columns = columns_of(ds)
    if "y" not in columns:
        fail(ds.attrs.get("source", path), "LAMMPS runs in 2D or 3D: a 1D snapshot has no dump")
    if not ("box_lo" in ds.attrs and "box_hi" in ds.attrs):
        warnings.warn(f"{path}: the snapshot records no box (box_lo, box_hi): the dump's box is "
                      "the particles' extent, not a period", stacklevel=3)
    n = len(columns["x"])
    lo, hi = _box(ds, columns)
    out = {"id": columns.pop("id", np.arange(1, n + 1)), "type": columns.pop("type", np.ones(n, int))}
    for axis in POSITIONS:
        out[axis] = columns.pop(axis, np.zeros(n))
    if any(v in columns for v in ("vx", "vy", "vz")):
        for v in ("vx", "vy", "vz"):
            out[v] = columns.pop(v, np.zeros(n))
    if "m" in columns:
        out["mass"] = columns.pop("m")
    out |= columns
    a = ds.attrs
    text = []
    if "time" in a:
        text += ["ITEM: TIME", "%.17g" % float(a["time"])]
    text += ["ITEM: TIMESTEP", str(int(a.get("step", 0))), "ITEM: NUMBER OF ATOMS", str(n),
             f"ITEM: BOX BOUNDS {a.get('boundary', 'pp pp pp')}"]
    text += ["%-1.16e %-1.16e" % (l, h) for l, h in zip(lo, hi)]
    text.append("ITEM: ATOMS " + " ".join(out))
    values = list(out.values())
    text += [" ".join(_cell(col[i]) for col in values) for i in range(n)]
    with open(path, "w") as f:
        f.write("\n".join(text) + "\n")
