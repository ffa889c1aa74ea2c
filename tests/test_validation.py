"""Input validation before any work: a battery of malformed case files, each a one-line message
naming the key and the value, exit status 2, no traceback, nothing written."""
import subprocess
import sys

import pytest

from inthydro.cli import main
from inthydro.fft import _REGISTRY

GOOD = """
[grid]
shape = [16, 16]
[kernel]
name = "gaussian"
r0 = 0.5
[fluid]
viscosity = 0.01
[initial]
type = "taylor_green"
amplitude = 0.3
[time]
t_end = 0.1
"""

BATTERY = [
    # (replace this, with this) in GOOD -> message the error starts with
    (("[grid]", "[grd]"), "[grd]: unknown section (did you mean 'grid'?)"),
    (("viscosity = 0.01", "viscosty = 0.01"), "fluid.viscosty: unknown key (did you mean 'viscosity'?)"),
    (("r0 = 0.5", "r0 = 0.0"), "kernel.r0=0.0: must be > 0"),
    (("r0 = 0.5", "r0 = -1"), "kernel.r0=-1.0: must be > 0"),
    (("r0 = 0.5", "r0 = nan"), "kernel.r0=nan: must be a finite number"),
    (("r0 = 0.5", 'r0 = "wide"'), "kernel.r0='wide': must be a finite number"),
    (("shape = [16, 16]", "shape = [16, 1]"), "grid.shape=[16, 1]: must be 1-3 integers >= 2"),
    (("shape = [16, 16]", "shape = [16.5, 16]"), "grid.shape=[16.5, 16]: must be an integer or a list of integers"),
    (("shape = [16, 16]", "shape = [4, 4, 4, 4]"), "grid.shape=[4, 4, 4, 4]: must be 1-3 integers"),
    (("[grid]", "[grid]\nlength = -1.0"), "grid.length=-1.0: every length must be > 0"),
    (("amplitude = 0.3", "amplitude = 0.3\ndensity = 0"), "initial.density=0.0: must be > 0"),
    (("amplitude = 0.3", "amplitude = 0.3\ntemperature = -2"), "initial.temperature=-2.0: must be > 0"),
    (("name = \"gaussian\"", "name = \"gauss\""), "kernel.name='gauss': must be one of exponential, gaussian"),
    (("viscosity = 0.01", 'eos = "steam"'), "fluid.eos='steam': must be one of ideal, van-der-waals"),
    (("type = \"taylor_green\"", "type = \"vortex\""), "initial.type='vortex': must be one of"),
    (("viscosity = 0.01", "viscosity = -0.01"), "fluid.viscosity=-0.01: must be a finite number >= 0"),
    (("viscosity = 0.01", "gamma = 0.9"), "fluid.gamma=0.9: must be a finite number > 1"),
    (("viscosity = 0.01", 'eos = "van-der-waals"\nb = 1.5'), "fluid.b=1.5: b * initial.density must be < 1"),
    (("t_end = 0.1", "t_end = 0"), "time.t_end=0.0: must be > 0"),
    (("t_end = 0.1", "t_end = 0.1\ndt = 0.01\ncfl = 0.3"), "time.dt=0.01, time.cfl=0.3: give one"),
    (("t_end = 0.1", "t_end = 0.1\nintegrator = \"euler\""), "time.integrator='euler': must be one of rk4, ssp-rk3"),
    (("t_end = 0.1", ""), "time.t_end: missing (required)"),
    (("[initial]\ntype = \"taylor_green\"", "[initial]"), "initial.type: missing (required)"),
    (("shape = [16, 16]", "shape = [16, 16"), "case="),   # broken TOML
    (("[grid]", "grid = 3\n[grd]"), "grid=3: must be a [section]"),
    (("name = \"gaussian\"", "name = \"gaussian\"\nquadrature = \"exact\""), "kernel.quadrature='exact': must be one of continuum, lattice"),
    (("[fluid]", "[model]\ndealias = 1\n[fluid]"), "model.dealias=1: must be true or false"),
    (("viscosity = 0.01", 'viscosity = 0.01\nviscosity_law = "powr"'),
     "fluid.viscosity_law='powr': must be one of power, sutherland"),
]


@pytest.mark.parametrize("edit,message", BATTERY, ids=[m[:40] for _, m in BATTERY])
def test_malformed_case_is_one_line_exit_2_and_writes_nothing(tmp_path, capsys, edit, message):
    case = tmp_path / "case.toml"
    case.write_text(GOOD.replace(*edit))
    out = tmp_path / "out.nc"
    assert main(["run", str(case), "--out", str(out)]) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and err.startswith("inthydro: error: " + message), err
    assert not out.exists()


def test_the_good_case_runs(tmp_path):
    case = tmp_path / "case.toml"
    case.write_text(GOOD)
    assert main(["run", str(case), "--out", str(tmp_path / "out.nc"), "--quiet"]) == 0


def test_unreadable_case_file(tmp_path, capsys):
    assert main(["run", str(tmp_path / "missing.toml")]) == 2
    err = capsys.readouterr().err
    assert err.startswith("inthydro: error: case=") and "cannot read" in err and err.count("\n") == 1


def test_debug_shows_the_traceback(tmp_path):
    case = tmp_path / "case.toml"
    case.write_text(GOOD.replace("r0 = 0.5", "r0 = -1"))
    run = subprocess.run([sys.executable, "-m", "inthydro.cli", "--debug", "run", str(case)],
                         capture_output=True, text=True)
    assert run.returncode != 0 and "Traceback" in run.stderr and "kernel.r0=-1.0" in run.stderr


def test_lattice_with_r0_below_the_spacing_warns_eq45(tmp_path, capsys):
    case = tmp_path / "case.toml"
    case.write_text(GOOD.replace("r0 = 0.5", "r0 = 0.3\nquadrature = \"lattice\""))
    assert main(["run", str(case), "--out", str(tmp_path / "out.nc"), "--quiet"]) == 0
    err = capsys.readouterr().err
    assert err.startswith("inthydro: warning: kernel.r0=0.3: the lattice quadrature needs r0 > "
                          "the grid spacing 0.3927 (Eq. 45)")


# ---- what passed the up-front checks and then failed, or ran and was wrong -------------------
REFUSED = [
    # (replace this, with this) in GOOD -> message the error starts with
    (("t_end = 0.1", "t_end = 0.1\n[output]\nevery = 1e-9"),
     "output.every=1e-09: 1e+08 frames to time.t_end=0.1; at most 1,000,000"),
    (("shape = [16, 16]", "shape = [4096, 4096, 4096]"),
     "grid.shape=[4096, 4096, 4096]: the run needs about"),
    (("amplitude = 0.3", "amplitude = 1e300"), "initial.amplitude=1e+300: the initial state overflows"),
    (("r0 = 0.5", "r0 = 7.0"), "kernel.r0=7.0: the kernel is wider than half the box (3.14159)"),
    (("[initial]\ntype = \"taylor_green\"\namplitude = 0.3",
      "eos = \"van-der-waals\"\na = 3.0\nb = 0.2\n[initial]\ntype = \"uniform\"\ntemperature = 2.0"),
     # c² = RT/(1-bρ)² (1 + R/c_v) − 2aρ = 2/0.64 · 5/3 − 6
     "initial.type='uniform': non-physical initial state, c^2 = -0.791667 (no real sound speed) "
     "at x=0, y=0 (grid index (0, 0))"),
    (("t_end = 0.1", "t_end = 10.0\ndt = 1e-12"),
     "time.dt=1e-12: a first step of 1e-12 needs 1e+13 steps to time.t_end=10.0; at most 1e+12"),
    (("viscosity = 0.01", "viscosity = 1e300"),
     "time.cfl=0.5: a first step of 1.27e-301 needs 7.85e+299 steps to time.t_end=0.1"),
    (("t_end = 0.1", "t_end = 0.1\ncfl = 1.5"), "time.cfl=1.5: must be <= 1"),
    (("[fluid]", "[model]\nbackend = \"fftw\"\n[fluid]"),
     # the registered backends: mpi4py-fft among them where mpi4py-fft is installed
     f"model.backend='fftw': must be one of {', '.join(sorted(_REGISTRY))} (did you mean "
     "'pyfftw'?)"),
    (("name = \"gaussian\"", "name = \"gausian\""),
     "kernel.name='gausian': must be one of exponential, gaussian, cubic-spline, quartic-spline, quintic-spline, "
     "wendland-c2, wendland-c4, wendland-c6, lucy, spectral (did you mean 'gaussian'?)"),
]


@pytest.mark.parametrize("edit,message", REFUSED, ids=[m[:40] for _, m in REFUSED])
def test_what_cannot_run_is_refused_before_any_work(tmp_path, capsys, edit, message):
    """One line, exit 2, nothing written, and at once: no array of the run is allocated."""
    import time
    case = tmp_path / "case.toml"
    case.write_text(GOOD.replace(*edit))
    out = tmp_path / "out.nc"
    t0 = time.perf_counter()
    assert main(["run", str(case), "--out", str(out)]) == 2
    assert time.perf_counter() - t0 < 5
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and err.startswith("inthydro: error: " + message), err
    assert not out.exists()


def test_a_grid_that_does_not_fit_in_memory_is_refused(tmp_path, capsys, monkeypatch):
    """8192² needs about 55 GB: refused on a machine with 24 GB (as this project's)."""
    from inthydro.cases import resources
    monkeypatch.setattr(resources, "available_memory", lambda: 24 * 10**9)
    case = tmp_path / "case.toml"
    case.write_text(GOOD.replace("shape = [16, 16]", "shape = [8192, 8192]"))
    assert main(["run", str(case), "--out", str(tmp_path / "out.nc")]) == 2
    err = capsys.readouterr().err
    assert err.startswith("inthydro: error: grid.shape=[8192, 8192]: the run needs about ")
    assert err.rstrip().endswith("of memory, 24 GB available")
    need = float(err.split("about ")[1].split(" GB")[0])
    assert 45 < need < 70
    case.write_text(GOOD.replace("shape = [16, 16]", "shape = [2048, 2048]"))   # 3.5 GB: fits
    assert resources.check_memory(__import__("inthydro").cases.load(case)[0], 25) < 24e9


def test_an_output_that_cannot_fit_on_the_disk_is_refused(tmp_path, capsys, monkeypatch):
    import shutil
    from collections import namedtuple
    usage = namedtuple("usage", "total used free")
    monkeypatch.setattr(shutil, "disk_usage", lambda path: usage(10**9, 0, 10**6))
    case = tmp_path / "case.toml"
    case.write_text(GOOD.replace("t_end = 0.1", "t_end = 0.1\n[output]\nevery = 0.001"))
    assert main(["run", str(case), "--out", str(tmp_path / "out.nc")]) == 2
    err = capsys.readouterr().err
    assert err.startswith("inthydro: error: output.every=0.001: 101 frames of 12.3 kB need up to "
                          "1.24 MB (uncompressed);") and err.rstrip().endswith("has 1 MB free")
    assert not (tmp_path / "out.nc").exists()


def test_a_kernel_that_smooths_the_flow_away_warns(tmp_path, capsys):
    case = tmp_path / "case.toml"
    case.write_text(GOOD.replace("r0 = 0.5", "r0 = 2.0").replace("t_end = 0.1", "t_end = 0.01"))
    assert main(["run", str(case), "--out", str(tmp_path / "out.nc"), "--quiet"]) == 0
    err = capsys.readouterr().err
    assert err.startswith("inthydro: warning: kernel.r0=2.0: f^(2 pi/L) = 0.368: the kernel removes "
                          "most of the box's longest wave")


@pytest.mark.parametrize("argv,message", [
    (["--out", "{tmp}/missing/out.nc"], "out='{tmp}/missing/out.nc': directory '{tmp}/missing' does not exist"),
    (["--out", "{tmp}"], "out='{tmp}': is a directory"),
])
def test_an_output_path_that_cannot_be_written_says_why(tmp_path, capsys, argv, message):
    case = tmp_path / "case.toml"
    case.write_text(GOOD)
    argv = [a.format(tmp=tmp_path) for a in argv]
    assert main(["run", str(case), *argv]) == 2
    err = capsys.readouterr().err
    assert err == f"inthydro: error: {message.format(tmp=tmp_path)}\n"


def test_a_binary_case_file_is_named(tmp_path, capsys):
    case = tmp_path / "case.toml"
    case.write_bytes(bytes(range(256)))
    assert main(["run", str(case)]) == 2
    assert capsys.readouterr().err == (f"inthydro: error: case={str(case)!r}: not a text file "
                                       "(a case is UTF-8 TOML)\n")


def test_debug_after_the_command_shows_the_traceback(tmp_path):
    case = tmp_path / "case.toml"
    case.write_text(GOOD.replace("r0 = 0.5", "r0 = -1"))
    run = subprocess.run([sys.executable, "-m", "inthydro.cli", "run", str(case), "--debug"],
                         capture_output=True, text=True)
    assert run.returncode != 0 and "Traceback" in run.stderr and "kernel.r0=-1.0" in run.stderr
    run = subprocess.run([sys.executable, "-m", "inthydro.cli", "--debug", "kernels", "--kmax", "5"],
                         capture_output=True, text=True)
    assert run.returncode == 0   # before the command it still works, and is not reset


def test_an_initial_state_in_the_rest_of_the_spinodal_warns(tmp_path, capsys):
    """(∂P/∂ρ)_T = RT/(1-bρ)² − 2aρ = 3/0.64 − 6 < 0 with c² > 0: it runs, with a warning."""
    case = tmp_path / "case.toml"
    case.write_text(GOOD.replace("[initial]\ntype = \"taylor_green\"\namplitude = 0.3",
                                 "eos = \"van-der-waals\"\na = 3.0\nb = 0.2\n[initial]\n"
                                 "type = \"uniform\"\ntemperature = 3.0")
                    .replace("t_end = 0.1", "t_end = 0.01"))
    assert main(["run", str(case), "--out", str(tmp_path / "out.nc"), "--quiet"]) == 0
    assert capsys.readouterr().err.startswith(
        "inthydro: warning: initial.type='uniform': (dP/drho)_T = -1.3125 < 0: inside the spinodal, "
        "mechanically unstable at x=0, y=0 (grid index (0, 0))")
