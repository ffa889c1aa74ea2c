"""``inthydro particles | sample | compare``: a case's own particles compare with zero error in
every exact format; values at a CSV's points; bad snapshots exit 2 with one line."""
import numpy as np
import pytest
import xarray as xr

from inthydro.cli import main
from inthydro.particles import read_snapshot

from test_cases import CASES

TG = str(CASES / "taylor_green_2d.toml")
SMALL = ["--set", "grid.shape=[32, 32]", "--set", "grid.length=1.0", "--set", "kernel.name=gaussian",
         "--set", "kernel.r0=0.04",
         "--set", "time.t_end=0.2", "--set", "output.times=[0.1]"]


@pytest.fixture(scope="module")
def tg_file(tmp_path_factory):
    out = tmp_path_factory.mktemp("run") / "tg.nc"
    assert main(["run", TG, "--quiet", "--out", str(out), *SMALL]) == 0
    return out


def _particles(tmp_path, fmt, ext, *extra):
    out = tmp_path / f"start{ext}"
    assert main(["particles", TG, *SMALL, "--spacing", "0.05", "--format", fmt, "--out", str(out),
                 *extra]) == 0
    return out


@pytest.mark.parametrize("fmt, ext, exact", [("pysph", ".hdf5", True), ("lammps", ".dump", True),
                                             ("csv", ".csv", True), ("npz", ".npz", True),
                                             ("sphinxsys", ".vtp", False)])
def test_a_case_own_particles_compare_with_zero_error(tmp_path, tg_file, capsys, fmt, ext, exact):
    """The round trip: ``compare`` of ``particles`` of the same case at t = 0 is zero
    (≤ 1e-12) in every float64 format; SPHinXsys's .vtp holds float32, its own precision."""
    own = [] if fmt == "pysph" else ["--convention", "inthydro"]   # LAMMPS, SPHinXsys: no gaussian
    start = _particles(tmp_path, fmt, ext, "--layout", "perturbed", "--jitter", "0.5", *own)
    errors = tmp_path / "errors.nc"
    columns = ["--columns", "rho=Density,p=Pressure"] if fmt == "sphinxsys" else []
    assert main(["compare", str(tg_file), str(start), "--time", "0", "--out", str(errors),
                 "--weight", "count", *columns]) == 0
    with xr.open_dataset(errors) as e:
        worst = float(e.rel_linf.max())
        assert worst <= (1e-12 if exact else 1e-6), worst
        assert e.attrs["particles"] == 400 and e.attrs["time"] == 0.0
    assert "SPH Taylor-Green metrics" in capsys.readouterr().out


def test_compare_at_a_listed_time_writes_the_errors_and_the_figure(tmp_path, tg_file, capsys):
    """A snapshot at t = 0.1 (a frame of [output] times): the run's own values there plus a
    known offset in vx, read back from the errors' file and drawn."""
    start = _particles(tmp_path, "pysph", ".hdf5")
    capsys.readouterr()
    ps = read_snapshot(start)
    assert (ps.h == 0.04).all()             # PySPH's Gaussian: h is our r0
    from inthydro.particles import sample, write_snapshot
    at = sample(tg_file, ps, 0.1)
    snap = ps.copy()
    for f in ("rho", "vx", "vy", "p", "T"):
        snap[f] = at[f]
    snap["vx"] = snap.vx + 1e-3
    snap.attrs["time"] = 0.1
    write_snapshot(snap, tmp_path / "later.hdf5", "pysph")
    errors, figure = tmp_path / "e.nc", tmp_path / "e.png"
    assert main(["compare", str(tg_file), str(tmp_path / "later.hdf5"), "--out", str(errors),
                 "--plot", str(figure)]) == 0
    out = capsys.readouterr().out
    assert out.startswith("t = 0.1, 400 particles, volume-weighted")
    with xr.open_dataset(errors) as e:
        vx = list(e.field.values).index("vx")
        assert float(e.l1[vx]) == pytest.approx(1e-3, rel=1e-9)
        assert float(e.linf[vx]) == pytest.approx(1e-3, rel=1e-9)
        rho = list(e.field.values).index("rho")
        assert float(e.linf[rho]) < 1e-13
    assert figure.stat().st_size > 10_000


def test_sample_writes_values_at_the_points_of_a_csv(tmp_path, tg_file, capsys):
    points = tmp_path / "points.csv"
    points.write_text("x,y\n0.1,0.2\n1.35,-0.4\n0.5,0.5\n")
    out = tmp_path / "values.csv"
    assert main(["sample", str(tg_file), str(points), "--time", "0.1", "--out", str(out),
                 "--var", "vx,p"]) == 0
    assert capsys.readouterr().out.startswith("inthydro: 3 points at t = 0.1 (direct), written to")
    values = read_snapshot(out)
    with xr.open_dataset(tg_file) as ds:
        # the points at grid nodes (0.5, 0.5) and their images: the frame's own values
        node = float(ds.vx.sel(time=0.1, x=0.5, y=0.5, method="nearest"))
        assert float(values.vx[2]) == pytest.approx(node, abs=1e-13)
    assert set(values.data_vars) == {"x", "y", "vx", "p"}
    nc = tmp_path / "values.nc"
    assert main(["sample", str(tg_file), str(points), "--time", "0.1", "--out", str(nc)]) == 0
    with xr.open_dataset(nc) as v:
        assert np.allclose(v.vx.values, values.vx.values, rtol=0, atol=1e-15)
        assert v.vx.attrs["units"] == "1"


def _error(capsys):
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1, err
    return err[0]


def test_bad_snapshots_exit_2_with_one_line(tmp_path, tg_file, capsys):
    out = str(tmp_path / "e.nc")
    cases = {
        "x,vx\n0.1,0.2\n": "no y column",                                        # missing columns
        "x,y,vx\n0.1,nan,0.2\n0.2,0.3,0.1\n": "1 particle(s) with a NaN or infinite position",
        "x,y,z,vx\n0.1,0.2,0.3,0.2\n": "3D positions (x, y, z) for a 2D run",    # dimension
    }
    for text, message in cases.items():
        snap = tmp_path / "bad.csv"
        snap.write_text(text)
        assert main(["compare", str(tg_file), str(snap), "--time", "0", "--weight", "count",
                     "--out", out]) == 2
        assert message in _error(capsys), text
    start = _particles(tmp_path, "csv", ".csv")
    assert main(["compare", str(tg_file), str(start), "--time", "0.5", "--out", out]) == 2
    assert _error(capsys) == "inthydro: error: time=0.5: outside the run's frames, t = 0 to 0.2"
    assert main(["compare", str(tg_file), str(start), "--time", "0.15", "--out", out]) == 2
    assert "no frame at that time (frames at 0.1 and 0.2)" in _error(capsys)
    assert main(["sample", str(tg_file), str(start), "--out", str(tmp_path / "v.txt")]) == 2
    assert "the values (netCDF or CSV) needs one of the extensions .nc, .csv" in _error(capsys)
    assert main(["particles", TG, *SMALL, "--spacing", "0.3", "--format", "csv",
                 "--out", str(tmp_path / "p.csv")]) == 2
    assert "spacing=0.3: must divide the box length x" in _error(capsys)
    assert not (tmp_path / "p.csv").exists() and not (tmp_path / "e.nc").exists()


def test_compare_checks_every_option_before_it_writes(tmp_path, tg_file, capsys):
    """A field the figure cannot draw, or a figure's field without a figure, is refused before
    the errors' file is written (which would block the corrected rerun)."""
    start = _particles(tmp_path, "csv", ".csv")
    out, fig = tmp_path / "c.nc", tmp_path / "c.png"
    base = ["compare", str(tg_file), str(start), "--time", "0", "--out", str(out)]
    capsys.readouterr()
    assert main(base + ["--field", "nosuch", "--plot", str(fig)]) == 2
    assert "field='nosuch': not compared; one of" in _error(capsys)
    assert main(base + ["--field", "vx"]) == 2
    assert _error(capsys) == ("inthydro: error: field='vx': the field of the figure, which needs "
                              "--plot")
    assert not out.exists() and not fig.exists()
    assert main(base + ["--field", "vx", "--plot", str(fig), "--quiet"]) == 0
    assert out.exists() and fig.exists()


def test_a_cell_that_is_not_a_number_is_named_by_file_line_and_column(tmp_path, tg_file, capsys):
    """A typo or a hole in a CSV of points or of particles: one line naming the file, the line
    and the column, not the column's dtype, and not a silently dropped column."""
    cases = {
        "x,y,vx\n0.1,0.2,0.3\n0.1,abc,0.3\n": "line 3, column 'y': 'abc' is not a number",
        "x,y,vx\n0.1,0.2,0.3\n0.1,,0.3\n": "line 3, column 'y': an empty cell",
        "# time = 0\nx,y,vx\n0.1,0.2,0.3\n0.2,0.3,0.1\n0.1,0.2,\n":
            "line 5, column 'vx': an empty cell",
        "x,y,rho\n0.1,0.2,one\n": "line 2, column 'rho': 'one' is not a number",
    }
    for text, message in cases.items():
        points = tmp_path / "bad.csv"
        points.write_text(text)
        for command in ("sample", "compare"):
            out = tmp_path / ("v.csv" if command == "sample" else "e.nc")
            weight = ["--weight", "count"] if command == "compare" else []
            assert main([command, str(tg_file), str(points), "--time", "0", "--out", str(out),
                         *weight]) == 2, (command, text)
            assert _error(capsys) == f"inthydro: error: {points}: {message}", (command, text)
            assert not out.exists()
    labels = tmp_path / "labels.csv"            # a column of text is a column of text
    labels.write_text("x,y,kind\n0.1,0.2,fluid\n0.3,0.4,wall\n")
    assert main(["sample", str(tg_file), str(labels), "--time", "0", "--out",
                 str(tmp_path / "l.csv")]) == 0


def test_nothing_read_or_written_is_lost(tmp_path, tg_file, capsys):
    """An output that is an input, or the other output, is refused even with --overwrite; an
    output's extension must be its format's."""
    start = _particles(tmp_path, "csv", ".csv")
    capsys.readouterr()
    copy = tmp_path / "copy.nc"
    copy.write_bytes(tg_file.read_bytes())
    same = tmp_path / "same.png"
    runs = {
        ("compare", str(copy), str(start), "--out", str(copy), "--overwrite"):
            f"out={str(copy)!r}: the same file as file",
        ("compare", str(copy), str(start), "--out", str(tmp_path / "e.nc"), "--plot",
         str(tmp_path / "e.nc")): "plot=",
        ("compare", str(copy), str(start), "--out", str(same)): "the errors' file (netCDF) needs one of the extensions .nc",
        ("sample", str(copy), str(start), "--time", "0", "--out", str(start), "--overwrite"):
            "the same file as points",
        ("particles", TG, *SMALL, "--spacing", "0.05", "--format", "pysph", "--out",
         str(tmp_path / "p.csv")): "format 'pysph' needs one of the extensions .hdf5, .h5",
        ("particles", TG, *SMALL, "--spacing", "0.05", "--format", "csv", "--h", "-1", "--out",
         str(tmp_path / "p.csv")): "h=-1.0: must be a number > 0",
        ("particles", TG, *SMALL, "--spacing", "0.05", "--format", "csv", "--layout", "perturbed",
         "--jitter", "0.1", "--seed", "-1", "--out", str(tmp_path / "p.csv")):
            "seed=-1: must be an integer >= 0",
        ("particles", TG, *SMALL, "--spacing", "0.05", "--format", "pysp", "--out",
         str(tmp_path / "p.csv")): "format='pysp': must be one of pysph, pysph-npz, lammps",
    }
    for argv, message in runs.items():
        assert main(list(argv)) == 2, argv
        assert message in _error(capsys), argv
    assert copy.read_bytes() == tg_file.read_bytes() and not same.exists()
    assert not (tmp_path / "e.nc").exists() and not (tmp_path / "p.csv").exists()


def test_h_is_written_in_a_convention_the_code_has(tmp_path, capsys):
    """A kernel the format's code does not have is an error (PySPH has no exponential kernel);
    --convention inthydro writes h = r0; a navier-stokes case writes no h, and says so."""
    exponential = SMALL + ["--set", "kernel.name=exponential"]
    out = tmp_path / "p.hdf5"
    assert main(["particles", TG, *exponential, "--spacing", "0.05", "--format", "pysph",
                 "--out", str(out)]) == 2
    assert "not a kernel of kernel.convention='pysph'" in _error(capsys)
    assert main(["particles", TG, *exponential, "--spacing", "0.05", "--format", "pysph",
                 "--convention", "inthydro", "--out", str(out)]) == 0
    assert (read_snapshot(out).h == 0.04).all()
    ns = tmp_path / "ns.csv"
    assert main(["particles", TG, *SMALL, "--set", "model.equations=navier-stokes", "--spacing",
                 "0.05", "--format", "csv", "--out", str(ns)]) == 0
    assert "no kernel: no h written (give --h)" in capsys.readouterr().err
    assert "h" not in read_snapshot(ns)


def test_a_snapshot_must_say_its_time_and_have_the_run_box(tmp_path, tg_file, capsys):
    """A LAMMPS dump without ITEM: TIME is not read as the last frame; a box of another period
    is refused; a 1D case's particles read back as 1D."""
    start = _particles(tmp_path, "lammps", ".dump", "--h", "0.04")
    capsys.readouterr()
    text = start.read_text()
    untimed = tmp_path / "untimed.dump"
    untimed.write_text(text.replace("ITEM: TIME\n0\n", ""))
    e = str(tmp_path / "e.nc")
    assert main(["compare", str(tg_file), str(untimed), "--out", e]) == 2
    assert _error(capsys).endswith("the run has 3 frames, t = 0 to 0.2 (give --time)")
    assert main(["compare", str(tg_file), str(untimed), "--time", "0", "--quiet", "--out", e]) == 0
    wide = tmp_path / "wide.dump"
    wide.write_text(text.replace("0.0000000000000000e+00 1.0000000000000000e+00\n",
                                 "0.0000000000000000e+00 2.0000000000000000e+00\n", 1))
    assert main(["compare", str(tg_file), str(wide), "--out", str(tmp_path / "w.nc")]) == 2
    assert ("snapshot: its box along x, 0 to 2 (period 2), is not the run's period 1"
            in _error(capsys))
    sound = str(CASES / "sound_wave_1d.toml")
    one = tmp_path / "one.hdf5"
    assert main(["particles", sound, "--set", "kernel.name=gaussian", "--spacing",
                 repr(2 * np.pi / 32), "--format", "pysph", "--out", str(one)]) == 0
    assert read_snapshot(one).attrs["ndim"] == 1 and "y" not in read_snapshot(one)


def test_columns_of_other_names_are_named_not_dropped_silently(tmp_path, tg_file, capsys):
    snap = tmp_path / "uv.csv"
    snap.write_text("x,y,u,v,rho\n0.1,0.2,0.0,0.0,1.0\n0.3,0.4,0.0,0.0,1.0\n")
    assert main(["compare", str(tg_file), str(snap), "--time", "0", "--weight", "count",
                 "--out", str(tmp_path / "e.nc")]) == 0
    assert ("not in the snapshot, not compared: vx, vy, p, T (read a column of another name with "
            "--columns, e.g. vx=u)") in capsys.readouterr().out
    assert main(["compare", str(tg_file), str(snap), "--time", "0", "--weight", "count",
                 "--columns", "vx=u,vy=v", "--out", str(tmp_path / "f.nc")]) == 0
    assert "speed_l1" in capsys.readouterr().out


def test_the_error_budget_is_three_distances_at_the_same_particles(tmp_path, tg_file, capsys):
    """``compare RUN SNAPSHOT --reference REF``: ``budget_particle`` is compare's own L2 against RUN,
    ``budget_total`` the L2 of ``compare REF SNAPSHOT`` (each field, to 1e-14), ``budget_smoothing``
    the L2 of RUN sampled at the particles against REF; the velocity's is ``√Σ L2²``, and the
    three obey the triangle inequality.  RUN is the integral laws' Taylor–Green, REF the same
    flow's navier-stokes (``--set model.equations=navier-stokes`` of the same case), the snapshot
    the integral run's start jittered (so every distance is nonzero); RUN at the particles is
    written as a snapshot with the particles' weights ``m/ρ``."""
    ns = tmp_path / "ns.nc"
    assert main(["run", TG, "--quiet", "--out", str(ns), *SMALL,
                 "--set", "model.equations=navier-stokes"]) == 0
    start = _particles(tmp_path, "pysph", ".hdf5", "--layout", "perturbed", "--jitter", "0.5")
    out, alone, lim = tmp_path / "budget.nc", tmp_path / "total.nc", tmp_path / "lim.nc"
    common = ["--time", "0.1", "--weight", "volume"]
    assert main(["compare", str(tg_file), str(start), *common, "--out", str(out),
                 "--reference", str(ns)]) == 0
    printed = capsys.readouterr().out
    assert main(["compare", str(ns), str(start), *common, "--out", str(alone), "--quiet"]) == 0
    from inthydro.particles import sample, write_snapshot
    snap = read_snapshot(start)
    stand_in = snap.copy()
    values = sample(str(tg_file), snap, time=0.1)
    for f in ("rho", "vx", "vy", "p", "T"):
        stand_in[f] = values[f]
    stand_in["m"] = snap["m"] * values["rho"] / snap["rho"]          # the same weights m/ρ
    write_snapshot(stand_in, tmp_path / "at.hdf5", "pysph")
    assert main(["compare", str(ns), str(tmp_path / "at.hdf5"), *common, "--out", str(lim),
                 "--quiet"]) == 0
    with xr.open_dataset(out) as b, xr.open_dataset(alone) as t, xr.open_dataset(lim) as s:
        fields = list(b.field.values)
        assert fields == ["rho", "vx", "vy", "p", "T"]
        np.testing.assert_allclose(b.budget_particle, b.l2, rtol=1e-14)
        np.testing.assert_allclose(b.budget_total, t.l2.sel(field=fields), rtol=1e-14)
        np.testing.assert_allclose(b.budget_smoothing, s.l2.sel(field=fields), rtol=1e-14)
        v = [fields.index("vx"), fields.index("vy")]
        for key in ("particle", "smoothing", "total"):
            want = np.sqrt(np.sum(b[f"budget_{key}"].values[v] ** 2))
            assert float(b[f"velocity_{key}"]) == pytest.approx(want, rel=1e-14)
        e, d, total = (float(b[f"velocity_{k}"]) for k in ("particle", "smoothing", "total"))
        assert min(e, d, total) > 0 and abs(total - e) <= d <= total + e
        assert b.attrs["reference"] == str(ns)
    assert "error budget against" in printed and "velocity" in printed.splitlines()[-2]
