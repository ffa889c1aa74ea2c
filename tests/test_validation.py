"""Input validation before any work: a battery of malformed case files, each a one-line message
naming the key and the value, exit status 2, no traceback, nothing written."""
import subprocess
import sys

import pytest

from inthydro.cli import main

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
