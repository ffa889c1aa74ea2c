"""PySPH output files, read and written as PySPH 1.0 writes them (``pysph/solver/output.py``:
``dump``, ``HDFOutput._dump``, ``NumpyOutput._dump``; ``Solver.dump_output`` for the names).

HDF5 (``<fname>_<count:05d>.hdf5``)::

    /solver_data                 group; attributes dt, t, count (Solver._get_solver_data)
    /particles/<array>/constants group; one dataset per constant of the array
    /particles/<array>/arrays/<prop>
                                 one dataset per property; attributes stored (whether the data
                                 is there: properties not in the array's output arrays are
                                 empty (0,) datasets), name, type (its C type), default,
                                 stride (values per particle), data ('None')

``.npz``, version 2 (``numpy.savez(version=2, particles=..., solver_data=...)``): ``particles``
is a pickled dict ``{array: {"properties": {prop: {name, type, default, stride, data}},
"constants": {...}, "output_property_arrays": [...], "lb_props": [...], "arrays": {prop:
ndarray}}}``; version 1 has ``arrays`` = ``{array: {prop: ndarray}}`` instead.  Pickles run code
when loaded, so they are read only when asked (``allow_pickle=True``).

PySPH names velocities ``u, v, w``: read as ``vx, vy, vz``.  A PySPH array always has its
bookkeeping ``gid`` (global index, 2**32 - 1 in a serial run), ``pid`` (rank) and ``tag`` (0 for
a real particle); they are read under their own names and written as a serial run has them.
"""
from __future__ import annotations

import zipfile

import numpy as np

from .._checks import did_you_mean
from .snapshot import Raw, columns_of, fail

NAMES = {"u": "vx", "v": "vy", "w": "vz"}
PYSPH_NAMES = {ours: theirs for theirs, ours in NAMES.items()}
#: numpy dtype kind+size -> the C type name PySPH records (cyarray's types)
C_TYPES = {"f8": "double", "f4": "float", "i4": "int", "u4": "unsigned int", "i8": "long",
           "u8": "unsigned long", "i2": "short", "u2": "unsigned short"}
UINT_MAX = 2**32 - 1
BOOKKEEPING = {"gid": (np.uint32, UINT_MAX), "pid": (np.int32, 0), "tag": (np.int32, 0)}


def choose_array(names, array, source):
    """The particle array to read: ``array`` if given, else ``fluid`` if the file has it, else
    its only one; else an error naming the arrays."""
    names = list(names)
    if not names:
        fail(source, "the file holds no particle arrays")
    if array is not None:
        if array not in names:
            fail(source, f"array={array!r}: not in the file{did_you_mean(array, names)} "
                         f"(it holds: {', '.join(names)})")
        return array
    if "fluid" in names:
        return "fluid"
    if len(names) == 1:
        return names[0]
    fail(source, f"the file holds several particle arrays ({', '.join(names)}): "
                 "pick one with array=")


def _solver_attrs(solver_data, array):
    get = lambda key: (None if solver_data.get(key) is None
                       else np.asarray(solver_data[key]).item())
    return {"time": get("t"), "step": get("count"), "timestep": get("dt"), "array": array}


def _split_strided(name, data, stride, source):
    data = np.asarray(data)
    stride = int(stride)
    if stride == 1:
        return {name: data}
    if data.size % stride:
        fail(source, f"property {name!r}: {data.size} values are not a whole number of "
                     f"particles at stride {stride}")
    per = data.reshape(-1, stride)
    return {f"{name}_{k}": per[:, k] for k in range(stride)}


def read_hdf5(path, *, array=None, **_):
    """The particle array ``array`` of a PySPH ``.hdf5`` output file as a
    :class:`~inthydro.particles.snapshot.Raw`."""
    import h5py
    try:
        f = h5py.File(path, "r")
    except OSError as exc:
        fail(path, f"not a readable HDF5 file (truncated, or not HDF5): {exc}")
    with f:
        if "particles" not in f or "solver_data" not in f:
            fail(path, "not a PySPH output file: it has no 'particles' and 'solver_data' groups "
                       f"(it has: {', '.join(f) or 'nothing'})")
        name = choose_array(list(f["particles"]), array, path)
        group = f["particles"][name]
        if "arrays" not in group:
            fail(path, f"particles/{name} has no 'arrays' group")
        columns = {}
        try:
            for prop, h5obj in group["arrays"].items():
                if not h5obj.attrs.get("stored", True):
                    continue
                columns |= _split_strided(prop, h5obj[()], h5obj.attrs.get("stride", 1), path)
            attrs = _solver_attrs(dict(f["solver_data"].attrs), name)
        except (OSError, KeyError) as exc:
            fail(path, f"truncated or damaged HDF5 file: {exc}")
    return Raw(columns, NAMES, attrs)


def _pysph_columns(ds):
    """The properties of a PySPH particle array holding the snapshot: ours renamed (vx -> u...),
    positions and velocities in 3D as PySPH stores them (zeros for a 2D run's z and w), and the
    bookkeeping every PySPH array has."""
    columns = columns_of(ds)
    n = len(columns["x"])
    out = {}
    for ours in ("x", "y", "z", "vx", "vy", "vz"):
        out[PYSPH_NAMES.get(ours, ours)] = columns.pop(ours, np.zeros(n))
    for name, values in columns.items():
        if values.dtype.kind not in "fiub":
            fail(ds.attrs.get("source", "snapshot"),
                 f"column {name!r} holds {values.dtype} values: PySPH stores numbers only")
        out[PYSPH_NAMES.get(name, name)] = values.astype(np.int32) if values.dtype.kind == "b" \
            else values
    for name, (dtype, value) in BOOKKEEPING.items():
        out.setdefault(name, np.full(n, value, dtype=dtype))
    return out


def _properties(columns):
    """PySPH's property information (``get_particles_info``) for the columns."""
    props = {}
    for name, values in columns.items():
        ctype = C_TYPES.get(values.dtype.str[1:], "double")
        default = BOOKKEEPING.get(name, (None, 0))[1]
        props[name] = {"name": name, "type": ctype, "default": default, "stride": 1,
                       "data": None}
    return props


def _solver_data(ds):
    a = ds.attrs
    return {"dt": float(a.get("timestep", 0.0)), "t": float(a.get("time", 0.0)),
            "count": int(a.get("step", 0))}


def write_hdf5(ds, path):
    """``ds`` as PySPH's ``HDFOutput._dump`` writes one particle array (named by the attribute
    ``array``, default ``fluid``): every property stored."""
    import h5py
    columns = _pysph_columns(ds)
    name = str(ds.attrs.get("array", "fluid"))
    with h5py.File(path, "w") as f:
        solver = f.create_group("solver_data")
        arrays = f.create_group("particles").create_group(name)
        arrays.create_group("constants")
        arrays = arrays.create_group("arrays")
        for prop, info in _properties(columns).items():
            dataset = arrays.create_dataset(prop, data=columns[prop])
            dataset.attrs["stored"] = True
            for key, value in info.items():
                dataset.attrs[key] = "None" if value is None else value
        for key, value in _solver_data(ds).items():
            solver.attrs[key] = value


def npz_kind(path):
    """``"pysph"`` for a PySPH .npz (it has ``version`` and ``particles`` or ``arrays``), else
    ``"table"``; listing a .npz's members unpickles nothing."""
    try:
        with np.load(path, allow_pickle=False) as data:
            files = set(data.files)
    except (OSError, ValueError, EOFError, zipfile.BadZipFile) as exc:
        fail(path, f"not a readable .npz file (truncated, or not an npz): {exc}")
    return "pysph" if "version" in files and files & {"particles", "arrays"} else "table"


def read_npz(path, *, allow_pickle=False, array=None, **_):
    """The particle array ``array`` of a PySPH ``.npz`` output file as a
    :class:`~inthydro.particles.snapshot.Raw`; refused unless ``allow_pickle`` (it unpickles)."""
    if not allow_pickle:
        fail(path, "a PySPH .npz holds pickled Python objects, and unpickling a file runs code "
                   "from it: pass allow_pickle=True (--allow-pickle) if you trust the file, or "
                   "read PySPH's .hdf5 output instead")
    try:
        with np.load(path, allow_pickle=True, encoding="bytes") as data:
            version = int(data["version"])
            solver_data = _as_str_keys(data["solver_data"][()])
            stored = data["particles" if version == 2 else "arrays"][()]
    except (OSError, ValueError, EOFError, KeyError, zipfile.BadZipFile) as exc:
        fail(path, f"not a readable PySPH .npz file (truncated or damaged): {exc}")
    if version not in (1, 2):
        fail(path, f"PySPH .npz version {version}: only versions 1 and 2 are known")
    stored = {k: _as_str_keys(v) for k, v in _as_str_keys(stored).items()}
    if version == 1:
        by_array, strides = stored, {}
    else:
        by_array = {k: _as_str_keys(v["arrays"]) for k, v in stored.items()}
        strides = {k: {p: _as_str_keys(i).get("stride", 1)
                       for p, i in _as_str_keys(v["properties"]).items()}
                   for k, v in stored.items()}
    name = choose_array(list(by_array), array, path)
    columns = {}
    for prop, values in by_array[name].items():
        columns |= _split_strided(prop, values, strides.get(name, {}).get(prop, 1), path)
    attrs = _solver_attrs(solver_data, name)
    return Raw(columns, NAMES, attrs)


def _as_str_keys(d):
    """A dict saved by Python 2 has bytes keys (PySPH's ``_dict_bytes_to_str``)."""
    return {(k.decode() if isinstance(k, bytes) else k): v for k, v in dict(d).items()}


def write_npz(ds, path):
    """``ds`` as PySPH's ``NumpyOutput._dump`` writes one particle array (version 2)."""
    columns = _pysph_columns(ds)
    name = str(ds.attrs.get("array", "fluid"))
    info = {"properties": _properties(columns), "constants": {},
            "output_property_arrays": list(columns), "lb_props": list(columns),
            "arrays": columns}
    with open(path, "wb") as f:
        np.savez(f, version=2, particles={name: info}, solver_data=_solver_data(ds))

