"""Snapshots as plain tables: CSV with a header row of names, and ``.npz`` with one array per
column (no pickles), named in our vocabulary (``x, y, z, vx, vy, vz, rho, p, T, m``...; other
names through ``columns={"ours": "theirs"}``).

CSV: leading comment lines ``# key = value`` carry ``time``, ``step``, ``timestep`` (our
writer writes them); a column whose every entry is an integer is read as integers, else as
floats (``nan``, ``inf`` included), else as text when no entry is a number and the column's
name is none of our quantities (a ``type``, a label); an empty or non-numeric cell in a column
of numbers is an error naming the file, the line and the column.  ``.npz``: 1-D arrays are
columns, 0-d ``time``, ``step``, ``timestep`` are the attributes.
"""
from __future__ import annotations

import csv
import zipfile

import numpy as np

from .snapshot import QUANTITIES, Raw, columns_of, fail

SCALARS = ("time", "step", "timestep")


def _is_number(cell):
    try:
        np.float64(cell)
    except (ValueError, OverflowError):
        return False
    return True


def _column(cells, name, path, first_line):
    """The cells of column ``name`` (the first on line ``first_line`` of ``path``) as integers,
    else floats, else text; a cell that is not a number, in a column of numbers, is an error."""
    for dtype in (np.int64, np.float64):
        try:
            return np.array(cells, dtype=dtype)
        except (ValueError, OverflowError):
            continue
    numbers = [_is_number(c) for c in cells]
    if any(numbers) or name in QUANTITIES:
        k = numbers.index(False)
        what = "an empty cell" if not cells[k] else f"{cells[k]!r} is not a number"
        fail(path, f"line {first_line + k}, column {name!r}: {what}")
    return np.array(cells, dtype=str)


def read_csv(path, **_):
    """A CSV table of columns (a header row of names, ``#`` lines before it) as a
    :class:`~inthydro.particles.snapshot.Raw`."""
    attrs = {}
    try:
        with open(path, newline="") as f:
            lines = f.read().splitlines()
    except (OSError, UnicodeDecodeError) as exc:
        fail(path, f"not a readable text file: {exc}")
    body = 0
    while body < len(lines) and (lines[body].startswith("#") or not lines[body].strip()):
        key, eq, value = lines[body].lstrip("#").partition("=")
        if eq and key.strip() in SCALARS:
            try:
                attrs[key.strip()] = float(value)
            except ValueError:
                fail(path, f"line {body + 1}: {key.strip()} = {value.strip()!r} is not a number")
        body += 1
    rows = list(csv.reader(lines[body:]))
    if not rows:
        fail(path, "empty: no header row of column names")
    header = [h.strip() for h in rows[0]]
    if len(set(header)) != len(header):
        fail(path, f"header: a column name twice ({', '.join(header)})")
    for k, row in enumerate(rows[1:]):
        if len(row) != len(header):
            fail(path, f"line {body + k + 2}: {len(row)} values for the {len(header)} columns of "
                       "the header (columns of unequal length; truncated?)")
    cells = list(zip(*rows[1:])) if len(rows) > 1 else [()] * len(header)
    columns = {h: _column([c.strip() for c in col], h, path, body + 2)
               for h, col in zip(header, cells)}
    return Raw(columns, {}, attrs)


def _cell(value):
    """A float as the shortest text that reads back to it (``0.1``, not ``%.17g``'s
    ``0.10000000000000001``); anything else as ``str``."""
    return repr(float(value)) if isinstance(value, (float, np.floating)) else str(value)


def write_csv(ds, path):
    """``ds`` as CSV: ``# time = ...`` (``step``, ``timestep``) comments, the header, a row per
    particle; floats as their shortest repr, every value exactly."""
    columns = columns_of(ds)
    text = [f"# {k} = {_cell(ds.attrs[k])}" for k in SCALARS if k in ds.attrs]
    text.append(",".join(columns))
    values = list(columns.values())
    text += [",".join(_cell(col[i]) for col in values) for i in range(len(values[0]))]
    with open(path, "w", newline="") as f:
        f.write("\n".join(text) + "\n")


def read_npz(path, **_):
    """An ``.npz`` of columns (one array each; 0-d scalars as attributes) as a
    :class:`~inthydro.particles.snapshot.Raw`."""
    columns, attrs = {}, {}
    try:
        with np.load(path, allow_pickle=False) as data:
            for name in data.files:
                values = data[name]
                if values.ndim == 0 and name in SCALARS:
                    attrs[name] = values.item()
                else:
                    columns[name] = values
    except ValueError as exc:
        if "pickle" in str(exc):
            fail(path, "a member of the .npz holds pickled objects: a table's columns are plain "
                       "arrays (for PySPH's .npz, use format 'pysph-npz')")
        fail(path, f"not a readable .npz file (truncated, or not an npz): {exc}")
    except (OSError, EOFError, zipfile.BadZipFile) as exc:
        fail(path, f"not a readable .npz file (truncated, or not an npz): {exc}")
    return Raw(columns, {}, attrs)


def write_npz(ds, path):
    """``ds`` as ``.npz``: one array per column, 0-d ``time``/``step``/``timestep``."""
    columns = columns_of(ds)
    scalars = {k: np.asarray(ds.attrs[k]) for k in SCALARS if k in ds.attrs}
    with open(path, "wb") as f:
        np.savez(f, **columns, **scalars)
