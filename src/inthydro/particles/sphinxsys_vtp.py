"""SPHinXsys ``.vtp`` particle files (VTK XML PolyData), read and written as SPHinXsys writes
them (``BodyStatesRecordingToVtp``: src/shared/io_system/io_vtk.cpp and io_vtk.hpp).

SPHinXsys writes them two ways, both read here:

- its default build writes the XML itself, ASCII: ``FieldData`` ``TimeValue`` (Float64, the
  physical time, when the system is physical), one ``Piece Name="<body>"``, ``Points``
  (``Position``, Float32, 3 components: 2D runs have z = 0), ``PointData``: ``SortedParticle_ID``
  (0..N-1, the storage order: not read), ``OriginalID`` (Int32), the Real variables (Float32:
  ``Density``, ``Pressure``, ``Mass``...), the vector ones (Float32, 3 components:
  ``Velocity``...), matrices (9 components, column by column); then ``Verts``.  Every number
  ``%.9f`` (the stream's ``std::fixed << setprecision(9)``).
- built with VTK, ``vtkXMLPolyDataWriter``: the same arrays (``Points`` for the positions),
  ASCII or, with ``setBinaryOutput(true)``, base64 ``binary`` (zlib-compressed blocks by VTK's
  default, a UInt32 or UInt64 header).  ``appended`` data SPHinXsys never writes: refused.

Time: the ``TimeValue`` field; a file without it has no time.  The file name is
``<body>_<t * 1e6 as 10 digits>.vtp`` (``writeToFile()``) or ``<body>_ite_<step>.vtp``
(``writeToFile(step)``): the step is read from the latter; the former's time (to 1e-6) is used
only when the file has no ``TimeValue``.

Names: ``Velocity`` -> ``vx, vy, vz``; ``Density`` ``rho``; ``Pressure`` ``p``; ``Mass`` ``m``;
``Temperature`` ``T``; ``SmoothingLength`` ``h``; ``OriginalID`` ``id``; other vectors
``<Name>_x, _y, _z``, matrices ``<Name>_xx, _yx, ...`` (row, column).  Attribute ``body``.
"""
from __future__ import annotations

import base64
import os
import re
import xml.etree.ElementTree as ET
import zlib

import numpy as np

from .snapshot import Raw, columns_of, fail

NAMES = {"Position": "", "Points": "", "Velocity": "v", "Density": "rho", "Pressure": "p",
         "Mass": "m", "Temperature": "T", "SmoothingLength": "h", "OriginalID": "id"}
SCALAR_NAMES = {ours: theirs for theirs, ours in NAMES.items() if ours not in ("", "v")}
VTK_TYPES = {"Float32": "f4", "Float64": "f8", "Int8": "i1", "UInt8": "u1", "Int16": "i2",
             "UInt16": "u2", "Int32": "i4", "UInt32": "u4", "Int64": "i8", "UInt64": "u8"}
AXES = "xyz"
NAME_PATTERN = re.compile(r"_(?:(?P<ite>ite_)(?P<step>\d+)|(?P<time>\d{10}))\.vtp$")


def _decode_binary(text, dtype, header, compressed, source, name):
    text = "".join((text or "").split())
    hsize = np.dtype(header).itemsize
    chars = lambda nbytes: -(-nbytes // 3) * 4        # base64 characters of nbytes
    try:
        if not compressed:
            raw = base64.b64decode(text[:chars(hsize)])
            nbytes = int(np.frombuffer(raw[:hsize], header)[0])
            if len(raw) > hsize:                        # header and data encoded together
                data = base64.b64decode(text)[hsize:hsize + nbytes]
            else:                                       # encoded apart
                data = base64.b64decode(text[chars(hsize):])[:nbytes]
        else:
            nblocks = int(np.frombuffer(base64.b64decode(text[:chars(hsize)])[:hsize], header)[0])
            head_chars = chars(hsize * (3 + nblocks))
            head = np.frombuffer(base64.b64decode(text[:head_chars])[:hsize * (3 + nblocks)],
                                 header)
            blocks = base64.b64decode(text[head_chars:])
            ends = np.cumsum(head[3:]).astype(int)
            data = b"".join(zlib.decompress(blocks[a:b])
                            for a, b in zip(np.concatenate([[0], ends[:-1]]), ends))
    except (ValueError, zlib.error, IndexError) as exc:
        fail(source, f"DataArray {name!r}: damaged base64 binary data ({exc})")
    if len(data) % np.dtype(dtype).itemsize:
        fail(source, f"DataArray {name!r}: {len(data)} bytes are not whole {np.dtype(dtype)} values")
    return np.frombuffer(data, dtype)


def _values(element, root, source):
    name = element.get("Name", "?")
    vtk_type = element.get("type")
    if vtk_type not in VTK_TYPES:
        fail(source, f"DataArray {name!r}: type {vtk_type!r} is not a VTK numeric type")
    order = "<" if root.get("byte_order", "LittleEndian") == "LittleEndian" else ">"
    dtype = np.dtype(order + VTK_TYPES[vtk_type])
    kind = element.get("format", "ascii")
    if kind == "ascii":
        try:
            values = np.array((element.text or "").split(), dtype=dtype)
        except ValueError:
            fail(source, f"DataArray {name!r}: a value that is not a {vtk_type} number")
    elif kind == "binary":
        header = order + VTK_TYPES[root.get("header_type", "UInt32")]
        compressor = root.get("compressor")
        if compressor not in (None, "", "vtkZLibDataCompressor"):
            fail(source, f"compressor {compressor!r}: only zlib (VTK's default) is read")
        values = _decode_binary(element.text, dtype, header, bool(compressor), source, name)
    else:
        fail(source, f"DataArray {name!r}: format {kind!r} is not read (SPHinXsys writes "
                     "ascii or binary)")
    values = values.astype(np.float64 if dtype.kind == "f" else np.int64)
    ncomp = int(element.get("NumberOfComponents", 1))
    if values.size % ncomp:
        fail(source, f"DataArray {name!r}: {values.size} values are not whole tuples of {ncomp}")
    return values.reshape(-1, ncomp) if ncomp > 1 else values


def _split(name, values):
    """A DataArray's columns under the file's names: vectors by axis, matrices by entry."""
    if values.ndim == 1:
        return {name: values}
    ncomp = values.shape[1]
    if ncomp == 3:
        return {f"{name}_{AXES[k]}": values[:, k] for k in range(3)}
    if ncomp == 9:   # column by column: entry 3k + j is row j, column k
        return {f"{name}_{AXES[k % 3]}{AXES[k // 3]}": values[:, k] for k in range(9)}
    return {f"{name}_{k}": values[:, k] for k in range(ncomp)}


def read(path, **_):
    """A SPHinXsys ``.vtp`` (VTK PolyData) snapshot as a :class:`~inthydro.particles.snapshot.Raw`."""
    try:
        root = ET.parse(path).getroot()
    except ET.ParseError as exc:
        fail(path, f"not well-formed XML (truncated?): {exc}")
    except OSError as exc:
        fail(path, f"not a readable file: {exc}")
    if root.tag != "VTKFile" or root.get("type") != "PolyData":
        fail(path, f"not a VTK PolyData file (<{root.tag} type={root.get('type')!r}>)")
    pieces = root.findall("./PolyData/Piece")
    if len(pieces) != 1:
        fail(path, f"{len(pieces)} Pieces: a SPHinXsys body's file has one")
    piece = pieces[0]
    n = int(piece.get("NumberOfPoints", -1))
    points = piece.find("./Points/DataArray")
    if points is None:
        fail(path, "missing position column(s) x, y, z: the file has no <Points>")
    xyz = _values(points, root, path)
    if xyz.ndim != 2 or xyz.shape[1] != 3:
        fail(path, f"Points have {1 if xyz.ndim == 1 else xyz.shape[1]} components: VTK points "
                   "have 3 (mismatched dimension)")
    columns = {a: xyz[:, k] for k, a in enumerate(AXES)}
    for element in piece.findall("./PointData/DataArray"):
        name = element.get("Name")
        if name == "SortedParticle_ID":
            continue
        columns |= _split(name, _values(element, root, path))
    if n >= 0 and len(xyz) != n:
        fail(path, f"columns of unequal length: NumberOfPoints is {n}, Points hold {len(xyz)}")
    attrs = {"body": piece.get("Name") or None}
    for element in root.findall("./PolyData/FieldData/DataArray"):
        if element.get("Name") == "TimeValue":
            attrs["time"] = float(_values(element, root, path).ravel()[0])
    match = NAME_PATTERN.search(os.path.basename(str(path)))
    if match and match["ite"]:
        attrs["step"] = int(match["step"])
    elif match and "time" not in attrs:
        attrs["time"] = int(match["time"]) * 1.0e-6
    names = {f"Velocity_{a}": f"v{a}" for a in AXES} | {
        theirs: ours for theirs, ours in NAMES.items() if ours not in ("", "v")}
    return Raw(columns, names, attrs)


def _line(values):
    return "    " + "".join(f"{v:.9f} " for v in values) + "\n"


def write(ds, path):
    """``ds`` as SPHinXsys's default (VTK-less) writer writes a body: ``TimeValue`` when ``ds``
    has a time; positions and velocities in 3D (z = 0 in 2D); ``OriginalID`` from ``id`` (else
    0..N-1); ``rho, p, m, T, h`` as ``Density, Pressure, Mass, Temperature, SmoothingLength``, and
    other numeric variables under their own names, as Float32 scalars.  Body: the attribute
    ``body`` (default ``WaterBody``).  Every number ``%.9f``, as SPHinXsys prints them (it also
    prints the positions so whenever the system is physical; here always)."""
    columns = columns_of(ds)
    n = len(columns["x"])
    pos = np.stack([columns.pop(a, np.zeros(n)) for a in AXES], axis=1)
    vel = None
    if any(f"v{a}" in columns for a in AXES):
        vel = np.stack([columns.pop(f"v{a}", np.zeros(n)) for a in AXES], axis=1)
    ids = columns.pop("id", np.arange(n))
    body = ds.attrs.get("body", "WaterBody")
    out = ['<?xml version="1.0"?>\n',
           '<VTKFile type="PolyData" version="1.0" byte_order="LittleEndian">\n',
           " <PolyData>\n"]
    if "time" in ds.attrs:
        out += ["<FieldData>\n",
                '<DataArray type="Float64"  Name="TimeValue" NumberOfTuples="1" format="ascii">\n',
                f"{float(ds.attrs['time']):.9f}\n", " </DataArray>\n", "</FieldData>\n"]
    out += [f'  <Piece Name ="{body}" NumberOfPoints="{n}" NumberOfVerts="{n}">\n',
            "   <Points>\n",
            '    <DataArray Name="Position" type="Float32"  NumberOfComponents="3" format="ascii">\n',
            _line(pos.ravel()), "    </DataArray>\n", "   </Points>\n",
            '   <PointData  Vectors="vector">\n',
            '    <DataArray Name="SortedParticle_ID" type="Int32" format="ascii">\n',
            "    " + "".join(f"{i} " for i in range(n)) + "\n", "    </DataArray>\n",
            '    <DataArray Name="OriginalID" type="Int32" format="ascii">\n',
            "    " + "".join(f"{int(i)} " for i in ids) + "\n", "    </DataArray>\n"]
    for name, values in columns.items():
        if values.dtype.kind not in "fiub":
            fail(ds.attrs.get("source", "snapshot"),
                 f"column {name!r} holds {values.dtype} values: a .vtp stores numbers only")
        name = SCALAR_NAMES.get(name, name)
        if values.dtype.kind in "iub":     # SPHinXsys's int variables: Int32, printed as ints
            wide = values.size and not (-2**31 <= values.min() and values.max() < 2**31)
            out += [f'    <DataArray Name="{name}" type="{"Int64" if wide else "Int32"}" '
                    'format="ascii">\n',
                    "    " + "".join(f"{int(v)} " for v in values) + "\n", "    </DataArray>\n"]
        else:
            out += [f'    <DataArray Name="{name}" type="Float32" format="ascii">\n',
                    _line(values), "    </DataArray>\n"]
    if vel is not None:
        out += ['    <DataArray Name="Velocity" type="Float32"  NumberOfComponents="3" '
                'format="ascii">\n', _line(vel.ravel()), "    </DataArray>\n"]
    out += ["   </PointData>\n", "   <Verts>\n",
            '    <DataArray type="Int32"  Name="connectivity"  format="ascii">\n',
            "    " + "".join(f"{i} " for i in range(n)) + "\n", "    </DataArray>\n",
            '    <DataArray type="Int32"  Name="offsets"  format="ascii">\n',
            "    " + "".join(f"{i + 1} " for i in range(n)) + "\n", "    </DataArray>\n",
            "   </Verts>\n", "  </Piece>\n", " </PolyData>\n", "</VTKFile>\n"]
    with open(path, "w") as f:
        f.write("".join(out))
