"""Particle snapshots read and written as the particle codes write them:
:func:`read_snapshot` makes one ``xarray.Dataset`` on a ``particle`` dimension (the data model:
:mod:`inthydro.particles.snapshot`) from any format of :data:`FORMATS`; :func:`write_snapshot`
writes one in any of them.

=============  =========================================  ====================================
format         what                                       module
=============  =========================================  ====================================
``pysph``      PySPH output ``.hdf5``                     :mod:`.pysph_files`
``pysph-npz``  PySPH output ``.npz`` (pickled: read only  :mod:`.pysph_files`
               with ``allow_pickle=True``)
``lammps``     LAMMPS ``dump custom`` text                :mod:`.lammps_dump`
``sphinxsys``  SPHinXsys ``.vtp`` (VTK XML PolyData)      :mod:`.sphinxsys_vtp`
``csv``        CSV, a header row of names                 :mod:`.tables`
``npz``        ``.npz``, one array per column             :mod:`.tables`
=============  =========================================  ====================================

Every problem with a file is a one-line ``ValueError`` that starts with the path and names the
problem (the CLI makes it exit status 2).
"""
from __future__ import annotations

import os
from dataclasses import dataclass
from typing import Callable

import xarray as xr

from .._checks import did_you_mean
from . import lammps_dump, pysph_files, sphinxsys_vtp, tables
from .snapshot import build, check_choice, columns_of, fail


@dataclass(frozen=True)
class Format:
    """A snapshot format: its reader (``path, **options -> Raw``), its writer (``ds, path``),
    the file extensions it is guessed from, and the reading options it takes besides
    ``columns``."""
    read: Callable
    write: Callable
    extensions: tuple
    options: frozenset
    description: str
    chooses: bool = False     # the reader picks one of several snapshots by step/time itself


_CHOICE = frozenset({"step", "time"})
FORMATS = {
    "pysph": Format(pysph_files.read_hdf5, pysph_files.write_hdf5, (".hdf5", ".h5"),
                    _CHOICE | {"array"}, "PySPH output, HDF5"),
    "pysph-npz": Format(pysph_files.read_npz, pysph_files.write_npz, (".npz",),
                        _CHOICE | {"array", "allow_pickle"}, "PySPH output, .npz (pickled)"),
    "lammps": Format(lammps_dump.read, lammps_dump.write, (".dump", ".lammpstrj"), _CHOICE,
                     "LAMMPS dump custom", chooses=True),
    "sphinxsys": Format(sphinxsys_vtp.read, sphinxsys_vtp.write, (".vtp",), _CHOICE,
                        "SPHinXsys .vtp"),
    "csv": Format(tables.read_csv, tables.write_csv, (".csv",), _CHOICE,
                  "CSV with a header row"),
    "npz": Format(tables.read_npz, tables.write_npz, (".npz",), _CHOICE,
                  ".npz, one array per column"),
}


def _starts_like_lammps(path):
    try:
        with open(path, "rb") as f:
            head = f.read(256)
    except OSError:
        return False
    return head.lstrip().startswith((b"ITEM: TIMESTEP", b"ITEM: TIME", b"ITEM: UNITS"))


def guess_format(path) -> str:
    """The format of ``path`` from its extension (a ``.npz`` from what it holds; a file whose
    text starts with ``ITEM: TIMESTEP`` is a LAMMPS dump whatever its name)."""
    ext = os.path.splitext(str(path))[1].lower()
    if ext == ".npz":
        return "pysph-npz" if pysph_files.npz_kind(path) == "pysph" else "npz"
    for name, fmt in FORMATS.items():
        if ext in fmt.extensions:
            return name
    if _starts_like_lammps(path):
        return "lammps"
    known = sorted({e for f in FORMATS.values() for e in f.extensions})
    fail(path, f"cannot tell the format from the extension {ext or '(none)'!r} (known: "
               f"{', '.join(known)}): name it with format=")


def _format(name, path):
    if name not in FORMATS:
        fail(path, f"format={name!r}: unknown{did_you_mean(name, FORMATS)} "
                   f"(known: {', '.join(FORMATS)})")
    return FORMATS[name]


def read_snapshot(path, format=None, *, columns=None, allow_pickle=False, array=None, step=None,
                  time=None) -> xr.Dataset:
    """One particle snapshot of ``path`` as a Dataset on ``particle`` (data model:
    :mod:`inthydro.particles.snapshot`).

    ``format``: a name of :data:`FORMATS`, else guessed (:func:`guess_format`).  ``columns``:
    ``{"ours": "theirs"}`` for columns the file names otherwise.  ``allow_pickle``: read a
    PySPH ``.npz``, whose pickles run code when loaded.  ``array``: PySPH's particle array
    (default ``fluid`` if present, else the only one).  ``step`` / ``time``: the snapshot of a
    LAMMPS dump to read (default the last); for a one-snapshot file, a check that it is the one
    asked for."""
    path = os.fspath(path)
    if not os.path.isfile(path):
        fail(path, "no such file" if not os.path.exists(path) else "not a file")
    name = guess_format(path) if format is None else format
    fmt = _format(name, path)
    given = {"array": array, "step": step, "time": time}
    stray = [k for k, v in given.items() if v is not None and k not in fmt.options]
    if stray:
        fail(path, f"{stray[0]}={given[stray[0]]!r}: format {name!r} takes no {stray[0]}")
    if "allow_pickle" in fmt.options:        # a permission, not a choice: ignored where moot
        given["allow_pickle"] = allow_pickle
    if columns is not None and not isinstance(columns, dict):
        fail(path, f"columns={columns!r}: must be a mapping {{ours: theirs}}")
    options = {k: v for k, v in given.items() if v is not None}
    raw = fmt.read(path, **options)
    if not fmt.chooses:
        check_choice(raw.attrs, path, step, time)
    return build(raw, format=name, source=path, columns=columns)


def write_snapshot(ds: xr.Dataset, path, format=None, *, overwrite=False):
    """Write ``ds`` (a snapshot Dataset: :func:`read_snapshot`'s, or one made the same way) to
    ``path`` as ``format`` writes it (default: from the extension; ``.npz`` is the table
    format, name ``pysph-npz`` for PySPH's).  A file already there is replaced only with
    ``overwrite``."""
    from .._checks import writable_path
    path = writable_path("path", os.fspath(path), overwrite)
    if format is None:
        ext = os.path.splitext(path)[1].lower()
        format = "npz" if ext == ".npz" else next(
            (n for n, f in FORMATS.items() if ext in f.extensions), None)
        if format is None:
            fail(path, f"cannot tell the format from the extension {ext or '(none)'!r}: "
                       "name it with format=")
    fmt = _format(format, path)
    columns_of(ds)
    fmt.write(ds, path)
    return path
