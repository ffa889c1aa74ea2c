"""Particle snapshots (inthydro.particles.formats): each format's fixture, made by the particle
code (or its writer transcribed) as tests/data/make_*.py and lammps_sph.in say, reads into the
data model with the values it was made from; every format round-trips our writer; every bad
input is a one-line error naming the problem."""
import shutil
from pathlib import Path

import h5py
import numpy as np
import pytest
import xarray as xr

from inthydro.particles.formats import FORMATS, guess_format, read_snapshot, write_snapshot

DATA = Path(__file__).resolve().parent / "data"
PYSPH_H5, PYSPH_NPZ = DATA / "pysph_2d_00010.hdf5", DATA / "pysph_2d_00010.npz"
LAMMPS, LAMMPS_SCALED = DATA / "lammps_two_steps.lammpstrj", DATA / "lammps_scaled.lammpstrj"
VTP_ASCII = DATA / "sphinxsys_WaterBody_0000100000.vtp"
VTP_VTK = DATA / "sphinxsys_vtk_binary_ite_0000000020.vtp"
F32 = np.finfo(np.float32).eps      # Float32 files: values to float32's relative precision


def one_line_error(match, call, *args, **kwargs):
    with pytest.raises(ValueError, match=match) as info:
        call(*args, **kwargs)
    assert "\n" not in str(info.value)
    return str(info.value)


# ---------------------------------------------------------------- fixtures made by the codes

def test_pysph_hdf5_fixture_holds_what_was_dumped():
    ds = read_snapshot(PYSPH_H5)
    x, y = (g.ravel() for g in np.mgrid[0.125:1:0.25, 0.125:1:0.25])
    assert ds.attrs["format"] == "pysph" and ds.attrs["array"] == "fluid"
    assert (ds.attrs["time"], ds.attrs["step"], ds.attrs["timestep"]) == (0.01, 10, 1e-3)
    assert ds.attrs["ndim"] == 2 and "z" not in ds and "vz" not in ds   # PySPH's 2D z = w = 0
    np.testing.assert_array_equal(ds.x, x)
    np.testing.assert_array_equal(ds.y, y)
    np.testing.assert_array_equal(ds.vx, 0.1 * np.sin(2 * np.pi * y))
    np.testing.assert_array_equal(ds.vy, 0.0)
    np.testing.assert_array_equal(ds.rho, 1 + 0.01 * np.cos(2 * np.pi * x))
    np.testing.assert_array_equal(ds.p, 0.1 * np.cos(2 * np.pi * x))
    np.testing.assert_array_equal(ds.m, 0.0625)
    np.testing.assert_array_equal(ds.h, 0.3)
    np.testing.assert_array_equal(ds.gid, 2**32 - 1)   # a serial run's global index
    np.testing.assert_array_equal(ds.tag, 0)
    assert ds.sizes == {"particle": 16}


def test_pysph_npz_fixture_is_the_same_dump_and_needs_allow_pickle():
    assert guess_format(PYSPH_NPZ) == "pysph-npz"
    msg = one_line_error("allow_pickle=True", read_snapshot, PYSPH_NPZ)
    assert "pickle" in msg and "runs code" in msg
    ds = read_snapshot(PYSPH_NPZ, allow_pickle=True)
    ref = read_snapshot(PYSPH_H5)
    assert ds.attrs["format"] == "pysph-npz"
    xr.testing.assert_identical(ds.drop_attrs(), ref.drop_attrs())
    assert {k: ds.attrs[k] for k in ("time", "step", "timestep")} == \
        {k: ref.attrs[k] for k in ("time", "step", "timestep")}


def test_pysph_picks_an_array():
    solid = read_snapshot(PYSPH_H5, array="solid")
    np.testing.assert_array_equal(solid.x, [0.0, 1.0])
    np.testing.assert_array_equal(solid.y, [-0.1, -0.1])
    assert one_line_error("not in the file", read_snapshot, PYSPH_H5, array="solids")
    assert "did you mean 'solid'" in one_line_error("array=", read_snapshot, PYSPH_H5,
                                                    array="solids")


def test_pysph_without_fluid_names_its_arrays(tmp_path):
    path = tmp_path / "two_00010.hdf5"
    shutil.copy(PYSPH_H5, path)
    with h5py.File(path, "r+") as f:
        f["particles"].move("fluid", "water")
    msg = one_line_error("several particle arrays", read_snapshot, path)
    assert "solid" in msg and "water" in msg and "array=" in msg
    assert read_snapshot(path, array="water").sizes == {"particle": 16}


def test_lammps_fixture_two_steps():
    last = read_snapshot(LAMMPS)                 # default: the last snapshot
    assert (last.attrs["step"], last.attrs["time"]) == (10, 0.01)
    assert last.attrs["snapshots_in_file"] == 2 and last.attrs["ndim"] == 3
    first = read_snapshot(LAMMPS, step=0)
    assert first.attrs["time"] == 0.0
    # the simple cubic lattice of lammps_sph.in: 3x3x3 at spacing 1, ids in x, then y, then z
    k = np.arange(27)
    np.testing.assert_array_equal(first.id, k + 1)
    np.testing.assert_array_equal(first.x, k % 3)
    np.testing.assert_array_equal(first.y, k // 3 % 3)
    np.testing.assert_array_equal(first.z, k // 9)
    np.testing.assert_array_equal(first.m, 1.0)     # `mass` is m
    np.testing.assert_array_equal(first.type, 1)
    np.testing.assert_array_equal(first.attrs["box_lo"], 0.0)
    np.testing.assert_array_equal(first.attrs["box_hi"], 3.0)
    assert first.attrs["boundary"] == "pp pp pp"
    xr.testing.assert_identical(read_snapshot(LAMMPS, time=0.01), last)
    # the SPH density is a compute's column: read as ours with a column map
    assert "rho" not in last
    with_rho = read_snapshot(LAMMPS, columns={"rho": "c_rho"})
    np.testing.assert_array_equal(with_rho.rho, last.c_rho)
    np.testing.assert_array_equal(read_snapshot(LAMMPS, step=0, columns={"rho": "c_rho"}).rho, 1)


def test_lammps_scaled_positions_are_converted_with_the_box():
    scaled, plain = read_snapshot(LAMMPS_SCALED), read_snapshot(LAMMPS)
    assert scaled.attrs["position_columns"] == "xs ys zs"
    # both dumps print %g, 6 significant digits, of values up to 3: 5e-6 apart at most
    for a in "xyz":
        np.testing.assert_allclose(scaled[a], plain[a], rtol=0, atol=5e-6 + 3 * 5e-7)
        np.testing.assert_array_equal(scaled[a], 3.0 * scaled[a + "s"])


def test_lammps_unwrapped_positions_are_positions(tmp_path):
    text = LAMMPS.read_text().replace("ITEM: ATOMS id type x y z", "ITEM: ATOMS id type xu yu zu")
    (tmp_path / "u.lammpstrj").write_text(text)
    ds = read_snapshot(tmp_path / "u.lammpstrj")
    assert ds.attrs["position_columns"] == "xu yu zu"
    np.testing.assert_array_equal(ds.x, read_snapshot(LAMMPS).x)


def test_lammps_triclinic_scaled_positions_are_refused(tmp_path):
    lines = LAMMPS_SCALED.read_text().splitlines()
    for i in [k for k, line in enumerate(lines) if line == "ITEM: BOX BOUNDS pp pp pp"]:
        lines[i] = "ITEM: BOX BOUNDS xy xz yz pp pp pp"
        lines[i + 1:i + 4] = [f"{r} 0.0" for r in lines[i + 1:i + 4]]
    (tmp_path / "tri.dump").write_text("\n".join(lines) + "\n")
    one_line_error("triclinic", read_snapshot, tmp_path / "tri.dump")


def test_sphinxsys_fixtures_hold_what_was_written():
    x, y = (g.ravel() for g in np.meshgrid(0.125 + 0.25 * np.arange(3),
                                           0.125 + 0.25 * np.arange(4), indexing="ij"))
    ascii_, vtk = read_snapshot(VTP_ASCII), read_snapshot(VTP_VTK)
    for ds in (ascii_, vtk):
        assert ds.attrs["format"] == "sphinxsys" and ds.attrs["ndim"] == 2
        assert ds.attrs["time"] == 0.1 and "z" not in ds and "vz" not in ds
        assert "SortedParticle_ID" not in ds
        np.testing.assert_array_equal(ds.id, np.arange(12)[::-1])
        for name, truth in (("x", x), ("y", y), ("vx", 0.1 * np.sin(2 * np.pi * y)),
                            ("vy", -0.05 * x), ("rho", 1000 + 5 * np.cos(2 * np.pi * x)),
                            ("p", 100 * np.sin(2 * np.pi * y) - 0.0625)):
            np.testing.assert_allclose(ds[name], truth, rtol=F32, atol=0, err_msg=name)
    assert ascii_.attrs["body"] == "WaterBody" and "step" not in ascii_.attrs
    assert vtk.attrs["step"] == 20       # <body>_ite_<step>.vtp


def test_sphinxsys_time_from_the_file_name_when_it_records_none(tmp_path):
    text = VTP_ASCII.read_text()
    start, end = text.index("<FieldData>"), text.index("</FieldData>\n") + len("</FieldData>\n")
    path = tmp_path / "WaterBody_0000250000.vtp"
    path.write_text(text[:start] + text[end:])
    assert read_snapshot(path).attrs["time"] == 0.25


# ---------------------------------------------------------------- round trips of our writers

def snapshot(rng, n=40, ndim=3):
    data = {a: rng.uniform(-1, 2, n) for a in "xyz"[:ndim]}
    data |= {f"v{a}": rng.normal(size=n) for a in "xyz"[:ndim]}
    data |= {"rho": rng.uniform(0.5, 2, n), "p": rng.uniform(1, 3, n), "T": rng.uniform(1, 2, n),
             "m": rng.uniform(0.1, 1, n), "h": np.full(n, 0.3), "id": np.arange(1, n + 1),
             "type": rng.integers(1, 3, n)}
    return xr.Dataset({k: ("particle", v) for k, v in data.items()},
                      attrs={"time": 0.30000000000000004, "step": 7,
                             "box_lo": [-1.0] * ndim, "box_hi": [2.0] * ndim})


@pytest.mark.parametrize("fmt, ext, extras", [
    ("pysph", ".hdf5", {"gid", "pid", "tag"}), ("pysph-npz", ".npz", {"gid", "pid", "tag"}),
    ("lammps", ".lammpstrj", set()), ("csv", ".csv", set()), ("npz", ".npz", set()),
])
@pytest.mark.parametrize("ndim", [2, 3])
def test_round_trip_exact(fmt, ext, extras, ndim, rng, tmp_path):
    ds = snapshot(rng, ndim=ndim)
    path = tmp_path / f"s{ext}"
    write_snapshot(ds, path, fmt)
    back = read_snapshot(path, fmt, allow_pickle=fmt == "pysph-npz")
    assert set(back.data_vars) == set(ds.data_vars) | extras
    for name in ds.data_vars:
        np.testing.assert_array_equal(back[name], ds[name], err_msg=name)
        assert back[name].dtype.kind == ds[name].dtype.kind, name
    assert back.attrs["time"] == ds.attrs["time"] and back.attrs["step"] == 7
    assert back.attrs["ndim"] == ndim and back.attrs["format"] == fmt
    if fmt == "lammps":
        assert list(back.attrs["box_hi"][:ndim]) == [2.0] * ndim


def test_csv_writes_the_shortest_digits_that_read_back(tmp_path):
    """``time = 0.1``, not ``0.10000000000000001``: each float as its shortest repr, which reads
    back to the same float (0.30000000000000004 stays itself: it is not 0.3)."""
    ds = xr.Dataset({"x": ("particle", [0.1, 1 / 3]), "y": ("particle", [0.30000000000000004, 2.0]),
                     "h": ("particle", [0.1, 0.1])}, attrs={"time": np.float64(0.1), "step": 3})
    write_snapshot(ds, tmp_path / "s.csv")
    lines = (tmp_path / "s.csv").read_text().splitlines()
    assert lines == ["# time = 0.1", "# step = 3", "x,y,h", "0.1,0.30000000000000004,0.1",
                     "0.3333333333333333,2.0,0.1"]
    back = read_snapshot(tmp_path / "s.csv")
    assert back.attrs["time"] == 0.1
    for name in ("x", "y", "h"):
        np.testing.assert_array_equal(back[name], ds[name])


def test_a_dump_without_a_box_says_its_box_is_the_extent(rng, tmp_path):
    """A snapshot that records no box (PySPH's do not) gets the particles' extent, which is
    not a period: a warning says so; a 1D snapshot has no LAMMPS dump."""
    ds = snapshot(rng, ndim=2)
    for key in ("box_lo", "box_hi"):
        del ds.attrs[key]
    with pytest.warns(UserWarning, match="records no box .* the particles' extent, not a period"):
        write_snapshot(ds, tmp_path / "s.dump")
    assert read_snapshot(tmp_path / "s.dump").attrs["box_hi"][0] == pytest.approx(float(ds.x.max()))
    with pytest.raises(ValueError, match="LAMMPS runs in 2D or 3D: a 1D snapshot has no dump"):
        write_snapshot(snapshot(rng, ndim=1), tmp_path / "one.dump")


@pytest.mark.parametrize("ndim", [2, 3])
def test_round_trip_vtp_to_float32(ndim, rng, tmp_path):
    ds = snapshot(rng, ndim=ndim)
    write_snapshot(ds, tmp_path / "WaterBody_0000300000.vtp")
    back = read_snapshot(tmp_path / "WaterBody_0000300000.vtp")
    assert set(back.data_vars) == set(ds.data_vars)
    for name in ds.data_vars:
        if ds[name].dtype.kind == "i":
            np.testing.assert_array_equal(back[name], ds[name], err_msg=name)
        else:   # %.9f (SPHinXsys's digits), read as Float32: the nearer of the two resolutions
            np.testing.assert_allclose(back[name], ds[name], rtol=F32, atol=5e-10, err_msg=name)
    assert back.attrs["time"] == pytest.approx(ds.attrs["time"], abs=5e-10)
    assert back.attrs["ndim"] == ndim


def test_a_written_dump_reads_back_step_by_step(rng, tmp_path):
    """Two snapshots of our writer, one after the other, are one LAMMPS file of two steps."""
    a, b = snapshot(rng), snapshot(rng)
    b.attrs |= {"step": 9, "time": 0.9}
    write_snapshot(a, tmp_path / "a.dump")
    write_snapshot(b, tmp_path / "b.dump")
    both = tmp_path / "ab.dump"
    both.write_text((tmp_path / "a.dump").read_text() + (tmp_path / "b.dump").read_text())
    np.testing.assert_array_equal(read_snapshot(both, step=7).x, a.x)
    np.testing.assert_array_equal(read_snapshot(both).x, b.x)
    assert "steps 7, 9" in one_line_error("step=8", read_snapshot, both, step=8)


def test_registry_and_guesses(tmp_path, rng):
    assert set(FORMATS) == {"pysph", "pysph-npz", "lammps", "sphinxsys", "csv", "npz"}
    for path, name in ((PYSPH_H5, "pysph"), (LAMMPS, "lammps"), (VTP_ASCII, "sphinxsys")):
        assert guess_format(path) == name
    nameless = tmp_path / "dump_no_extension"
    shutil.copy(LAMMPS, nameless)
    assert guess_format(nameless) == "lammps"      # by its content, ITEM: TIME / TIMESTEP
    write_snapshot(snapshot(rng), tmp_path / "t.npz")
    assert guess_format(tmp_path / "t.npz") == "npz"


# ---------------------------------------------------------------- bad input

def test_integer_positions_are_numbers(tmp_path):
    (tmp_path / "a.csv").write_text("id,x,y\n1,0,2\n2,1,3\n")
    ds = read_snapshot(tmp_path / "a.csv")
    assert ds.x.dtype == np.float64 and ds.id.dtype == np.int64 and ds.attrs["ndim"] == 2


def test_missing_position_columns(tmp_path):
    (tmp_path / "a.csv").write_text("vx,rho\n1,2\n")
    msg = one_line_error("missing position column", read_snapshot, tmp_path / "a.csv")
    assert "column(s) x " in msg and "vx, rho" in msg
    (tmp_path / "b.csv").write_text("x,z\n1,2\n")
    assert "column(s) y " in one_line_error("missing", read_snapshot, tmp_path / "b.csv")


def test_nan_positions(tmp_path):
    (tmp_path / "a.csv").write_text("x,y\n0,0\n1,1\nnan,2\n3,inf\n4,4\n")
    msg = one_line_error("NaN or infinite position", read_snapshot, tmp_path / "a.csv")
    assert msg.endswith("2 particle(s) with a NaN or infinite position, the first at particle "
                        "index 2 (x = nan)")


def test_columns_of_unequal_length(tmp_path):
    np.savez(tmp_path / "a.npz", x=np.zeros(3), y=np.zeros(3), rho=np.zeros(2))
    assert one_line_error("unequal length", read_snapshot, tmp_path / "a.npz").endswith(
        "columns of unequal length: x, y have 3; rho has 2")
    (tmp_path / "b.csv").write_text("x,y\n1,2\n3\n")
    one_line_error("line 3: 1 values for the 2 columns", read_snapshot, tmp_path / "b.csv")


def test_mismatched_dimension(tmp_path):
    np.savez(tmp_path / "a.npz", x=np.zeros((4, 3)))
    one_line_error("shape \\(4, 3\\).*mismatched dimension", read_snapshot, tmp_path / "a.npz")
    text = VTP_ASCII.read_text().replace(
        'Name="Position" type="Float32"  NumberOfComponents="3"',
        'Name="Position" type="Float32"  NumberOfComponents="2"')
    (tmp_path / "b.vtp").write_text(text)
    one_line_error("Points have 2 components", read_snapshot, tmp_path / "b.vtp")


def test_unknown_format(tmp_path):
    msg = one_line_error("format='lamps': unknown", read_snapshot, LAMMPS, format="lamps")
    assert "did you mean 'lammps'" in msg
    one_line_error("format='vtk': unknown", write_snapshot, read_snapshot(LAMMPS),
                   tmp_path / "a.vtk", "vtk")
    one_line_error("cannot tell the format from the extension '.vtk'", read_snapshot,
                   shutil.copy(VTP_ASCII, tmp_path / "b.vtk"))


@pytest.mark.parametrize("fixture, keep, match", [
    (PYSPH_H5, 2000, "not a readable HDF5 file"),
    (PYSPH_NPZ, 2000, "not a readable .npz"),
    (LAMMPS, 1000, "truncated: the snapshot of step 0 has 1[0-9] of its 27 atom lines"),
    (VTP_ASCII, 1200, "not well-formed XML"),
])
def test_truncated_files(fixture, keep, match, tmp_path):
    path = tmp_path / fixture.name
    path.write_bytes(fixture.read_bytes()[:keep])
    one_line_error(match, read_snapshot, path, allow_pickle=True)   # a permission: moot elsewhere


def test_not_a_snapshot(tmp_path):
    (tmp_path / "a.lammpstrj").write_text("hello\n")
    one_line_error("expected an 'ITEM:' line", read_snapshot, tmp_path / "a.lammpstrj")
    one_line_error("no such file", read_snapshot, tmp_path / "missing.csv")


def test_step_or_time_not_in_the_file():
    msg = one_line_error("step=5: not in the file", read_snapshot, LAMMPS, step=5)
    assert "steps 0, 10" in msg
    msg = one_line_error("time=0.5: not in the file", read_snapshot, LAMMPS, time=0.5)
    assert "t = 0.0, 0.01" in msg
    one_line_error("time=0.5: not in the file \\(it holds t = 0.01\\)", read_snapshot, PYSPH_H5,
                   time=0.5)
    one_line_error("step=3: not in the file \\(it holds step 10\\)", read_snapshot, PYSPH_H5,
                   step=3)
    one_line_error("step=3: the file records no step", read_snapshot, VTP_ASCII, step=3)
    assert read_snapshot(PYSPH_H5, time=0.01, step=10).attrs["step"] == 10
    one_line_error("records no time", read_snapshot, LAMMPS_SCALED, time=0.0)


def test_column_map_naming_an_absent_column():
    msg = one_line_error("'rho': 'c_rh' names no column", read_snapshot, LAMMPS,
                         columns={"rho": "c_rh"})
    assert "did you mean 'c_rho'" in msg and "id, type, x" in msg


def test_options_a_format_does_not_take():
    one_line_error("array='fluid': format 'lammps' takes no array", read_snapshot, LAMMPS,
                   array="fluid")


def test_writer_checks_the_snapshot(tmp_path):
    bad = xr.Dataset({"x": ("particle", [0.0, np.nan])})
    one_line_error("1 particle\\(s\\) with a NaN", write_snapshot, bad, tmp_path / "a.csv")
    one_line_error("file exists", write_snapshot, read_snapshot(LAMMPS), LAMMPS)
