"""inthydro plot: lines in 1D, images in 2D, mid-plane slices in 3D, diagnostics' time series."""
import matplotlib.image
import pytest

from inthydro.cli import main

from test_cases import CASES

RUNS = {1: ("sound_wave_1d", "[16]"), 2: ("taylor_green_2d", "[16, 16]"),
        3: ("taylor_green_3d", "[8, 8, 8]")}


@pytest.fixture(scope="module")
def files(tmp_path_factory):
    out = {}
    for d, (name, shape) in RUNS.items():
        path = tmp_path_factory.mktemp("plots") / f"{name}.nc"
        assert main(["run", str(CASES / f"{name}.toml"), "--out", str(path), "--quiet",
                     "--set", f"grid.shape={shape}", "--set", "time.t_end=0.5",
                     "--set", "output.every=0.25"]) == 0
        out[d] = path
    return out


@pytest.mark.parametrize("d", [1, 2, 3])
@pytest.mark.parametrize("var", [None, "vx", "T", "diagnostics", "enstrophy"])
def test_each_kind_of_figure_is_drawn(files, tmp_path, capsys, d, var):
    fig = tmp_path / "fig.png"
    argv = ["plot", str(files[d]), "--out", str(fig)] + ([] if var is None else ["--var", var])
    assert main(argv) == 0
    said = capsys.readouterr().out
    assert f"drawn in {fig}" in said
    if var not in ("diagnostics", "enstrophy"):
        assert "at t = 0.5" in said   # the last frame by default
    image = matplotlib.image.imread(fig)
    height, width = image.shape[:2]
    if var not in ("diagnostics", "enstrophy") and d == 3:
        assert width > 2.5 * height   # three slices side by side
    assert image.std() > 0           # not blank


def test_time_picks_the_nearest_frame(files, tmp_path, capsys):
    assert main(["plot", str(files[2]), "--time", "0.3", "--out", str(tmp_path / "a.png")]) == 0
    assert "rho at t = 0.25 drawn" in capsys.readouterr().out


@pytest.mark.parametrize("argv,message", [
    (["--var", "vorticity"], "var='vorticity': not a field of"),
    (["--time", "7"], "time=7.0: outside the file's frames, 0 to 0.5"),
])
def test_bad_plot_requests_are_one_line_errors(files, tmp_path, capsys, argv, message):
    assert main(["plot", str(files[2]), "--out", str(tmp_path / "x.png"), *argv]) == 2
    err = capsys.readouterr().err
    assert err.startswith("inthydro: error: " + message) and err.count("\n") == 1


def test_an_existing_figure_is_kept_without_overwrite(files, tmp_path):
    fig = tmp_path / "kept.png"
    fig.write_bytes(b"mine")
    assert main(["plot", str(files[1]), "--out", str(fig)]) == 2
    assert fig.read_bytes() == b"mine"
    assert main(["plot", str(files[1]), "--out", str(fig), "--overwrite"]) == 0


def test_a_file_that_is_not_netcdf(tmp_path, capsys):
    bad = tmp_path / "bad.nc"
    bad.write_text("not netcdf")
    assert main(["plot", str(bad), "--out", str(tmp_path / "x.png")]) == 2
    assert capsys.readouterr().err.startswith("inthydro: error: file=")


def test_a_study_file_draws_its_errors_and_has_no_diagnostics(tmp_path, capsys):
    from inthydro import study
    out = tmp_path / "s.nc"
    study.converge(str(CASES / "sound_wave_1d.toml"), [0.4, 0.2], reference="analytic",
                   overrides=["time.t_end=0.1", "grid.shape=[16]"], out=out)
    fig = tmp_path / "s.png"
    assert main(["plot", str(out), "--out", str(fig)]) == 0
    assert capsys.readouterr().out == f"inthydro: the study's errors of every field drawn in {fig}\n"
    assert matplotlib.image.imread(fig).std() > 0
    assert main(["plot", str(out), "--var", "vx", "--out", str(tmp_path / "vx.png")]) == 0
    assert main(["plot", str(out), "--var", "diagnostics", "--out", str(tmp_path / "d.png")]) == 2
    assert capsys.readouterr().err.startswith("inthydro: error: var='diagnostics': not a field of "
                                              "the study")
