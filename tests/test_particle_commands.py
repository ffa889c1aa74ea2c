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
    """The issue's test: ``compare`` of ``particles`` of the same case at t = 0 is zero
    (≤ 1e-12) in every float64 format; SPHinXsys's .vtp holds float32, its own precision."""
    start = _particles(tmp_path, fmt, ext, "--layout", "perturbed", "--jitter", "0.5")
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
    assert "must end in .nc or .csv" in _error(capsys)
    assert main(["particles", TG, *SMALL, "--spacing", "0.3", "--format", "csv",
                 "--out", str(tmp_path / "p.csv")]) == 2
    assert "spacing=0.3: must divide the box length x" in _error(capsys)
    assert not (tmp_path / "p.csv").exists() and not (tmp_path / "e.nc").exists()
