"""Restart: a run continued from its file's last frame agrees with an uninterrupted one, also
after the first run was killed with SIGKILL mid-way."""
import os
import signal
import subprocess
import sys

import netCDF4
import numpy as np
import pytest
import xarray as xr

from inthydro.cli import main

from test_cases import CASES

CASE = str(CASES / "taylor_green_2d.toml")
SMALL = ["--set", "grid.shape=[24, 24]", "--set", "output.every=0.1", "--set", "kernel.r0=0.2",
         "--set", "output.diagnostics_every=4"]


def _run(*args):
    return main(["run", CASE, "--quiet", *SMALL, *args])


def _assert_same_run(a_path, b_path):
    with xr.open_dataset(a_path) as a, xr.open_dataset(b_path) as b:
        np.testing.assert_array_equal(a.time.values, b.time.values)
        np.testing.assert_array_equal(a.step.values, b.step.values)
        np.testing.assert_array_equal(a.diagnostics_step.values, b.diagnostics_step.values)
        for name in ("rho", "vx", "vy", "T", "p", "e"):
            scale = float(np.abs(a[name]).max())
            assert float(np.abs(a[name] - b[name]).max()) <= 1e-12 * scale, name
        for name in ("energy", "kinetic_energy", "enstrophy", "max_mach", "min_T"):
            np.testing.assert_allclose(a[name].values, b[name].values, rtol=1e-12, atol=1e-15)


@pytest.mark.parametrize("cfl", [True, False])
def test_restart_appends_and_agrees_with_an_uninterrupted_run(tmp_path, cfl):
    step = [] if cfl else ["--set", "time.dt=0.03"]
    whole, part = tmp_path / "whole.nc", tmp_path / "part.nc"
    assert _run("--out", str(whole), "--set", "time.t_end=1.0", *step) == 0
    assert _run("--out", str(part), "--set", "time.t_end=0.4", *step) == 0
    assert _run("--restart", str(part), "--set", "time.t_end=1.0", *step) == 0
    _assert_same_run(whole, part)
    with netCDF4.Dataset(part) as ds:
        assert ds.status == "completed" and ds.history.count("\n") == 1 and "--restart" in ds.history


def test_restart_into_another_file_starts_with_the_restart_frame(tmp_path):
    part, rest = tmp_path / "part.nc", tmp_path / "rest.nc"
    assert _run("--out", str(part), "--set", "time.t_end=0.3") == 0
    assert _run("--restart", str(part), "--out", str(rest), "--set", "time.t_end=0.6") == 0
    with xr.open_dataset(part) as a, xr.open_dataset(rest) as b:
        assert b.time.values[0] == a.time.values[-1]
        np.testing.assert_array_equal(b.rho.isel(time=0), a.rho.isel(time=-1))
        assert list(a.time.values) == pytest.approx([0, 0.1, 0.2, 0.3])   # untouched
        assert b.time.values[-1] == 0.6


def test_restart_refuses_a_changed_case(tmp_path, capsys):
    part = tmp_path / "part.nc"
    assert _run("--out", str(part), "--set", "time.t_end=0.2") == 0
    assert _run("--restart", str(part), "--set", "fluid.viscosity=0.5") == 2
    assert "fluid.viscosity=0.5: differs from the restart file's 0.02" in capsys.readouterr().err
    assert main(["run", CASE, "--restart", str(tmp_path / "none.nc")]) == 2
    assert "restart=" in capsys.readouterr().err


#: the end of a run stopped mid-way: its log (not a terminal) writes a line each twentieth of
#: it, t = 2, 4, ..., each just after that time's frame; its 2000 steps take some seconds
LONG = 40


def _after_frame_lines(proc, lines):
    """Read ``proc``'s log until its ``lines``-th "frame written" line: just after a frame, the
    next one some steps away."""
    frames = 0
    for line in proc.stderr:
        frames += line.startswith("frame written")
        if frames == lines:
            return
    raise AssertionError(f"the run ended after {frames} frame lines (exit {proc.wait()})")


def test_a_restart_continues_the_files_run_without_repeating_its_set_options(tmp_path):
    """A restart need not repeat the first run's --set of a key it may not change: the case file
    says what it said then, so the difference is that --set, and the file's value continues —
    time.dt over the case file's time.cfl (its exclusive partner), the grid, the kernel, the
    fluid.  The output's cadence may change, and comes from the case as on any run."""
    first = [*SMALL, "--set", "time.dt=0.03", "--set", "fluid.viscosity=0.05"]
    whole, part = tmp_path / "whole.nc", tmp_path / "part.nc"
    for out, t_end in ((whole, "1.0"), (part, "0.4")):
        assert main(["run", CASE, "--quiet", "--out", str(out), "--set", f"time.t_end={t_end}",
                     *first]) == 0
    assert main(["run", CASE, "--quiet", "--restart", str(part), "--set", "time.t_end=1.0",
                 "--set", "output.every=0.1", "--set", "output.diagnostics_every=4"]) == 0
    _assert_same_run(whole, part)
    with netCDF4.Dataset(part) as ds:
        case = __import__("tomllib").loads(ds.case)      # the case that ran, recorded
    assert case["time"]["dt"] == 0.03 and "cfl" not in case["time"]
    assert case["grid"]["shape"] == [24, 24] and case["fluid"]["viscosity"] == 0.05


def test_a_restart_continues_a_cfl_the_case_file_does_not_give(tmp_path):
    """A case file with neither dt nor cfl runs at cfl 0.5: a run made with --set time.cfl=0.3
    continues at 0.3, not at the 0.5 its case file alone would take."""
    case = tmp_path / "tg.toml"
    case.write_text(open(CASE).read().replace("cfl = 0.5\n", ""))
    first = [*SMALL, "--set", "time.cfl=0.3"]
    whole, part = tmp_path / "whole.nc", tmp_path / "part.nc"
    for out, t_end in ((whole, "0.8"), (part, "0.4")):
        assert main(["run", str(case), "--quiet", "--out", str(out), "--set", f"time.t_end={t_end}",
                     *first]) == 0
    assert main(["run", str(case), "--quiet", *SMALL, "--restart", str(part),
                 "--set", "time.t_end=0.8"]) == 0
    _assert_same_run(whole, part)


def test_a_restart_refuses_what_its_set_or_an_edit_of_the_case_file_changes(tmp_path, capsys):
    """What this restart --sets, and what the case file says otherwise than when the restart
    file was written, must agree with the file: an error naming the key, and what the file ran
    with when that is the exclusive partner (time.cfl given, the file ran with time.dt)."""
    case = tmp_path / "tg.toml"
    case.write_text(open(CASE).read())
    part = tmp_path / "part.nc"
    assert main(["run", str(case), "--quiet", "--out", str(part), *SMALL, "--set", "time.t_end=0.2",
                 "--set", "time.dt=0.03"]) == 0
    before = part.read_bytes()
    restart = ["run", str(case), "--quiet", "--restart", str(part), "--set", "time.t_end=0.4"]
    how = "a restart may change only time.t_end, model.backend and output.every"
    assert main(restart + ["--set", "time.cfl=0.5"]) == 2
    assert capsys.readouterr().err == ("inthydro: error: time.cfl=0.5: the restart file's run has "
                                       f"time.dt=0.03 instead ({how}, times, diagnostics_every, "
                                       "title)\n")
    assert main(restart + ["--set", "time.dt=0.02"]) == 2
    err = capsys.readouterr().err
    assert "time.dt=0.02: differs from the restart file's 0.03 (a restart" in err
    case.write_text(open(CASE).read().replace("viscosity = 0.02", "viscosity = 0.05"))
    assert main(restart) == 2
    assert capsys.readouterr().err == ("inthydro: error: fluid.viscosity=0.05: differs from the "
                                       "restart file's 0.02 (the case file says otherwise than "
                                       f"when the restart file was written; {how}, times, "
                                       "diagnostics_every, title)\n")
    assert part.read_bytes() == before


def test_a_restart_records_the_files_case_for_every_key_it_may_not_change(tmp_path):
    """A run in PySPH's convention (kernel.h) restarted with our r0 for the same kernel, the
    convention and name left to the case file's: the run continues, and records the file's
    kernel as it was (h with the r0 it gives), not our r0 under PySPH's convention."""
    part = tmp_path / "part.nc"
    pysph = ["--set", "kernel.convention=pysph", "--set", "kernel.name=CubicSpline",
             "--set", "kernel.h=0.1"]
    assert _run("--out", str(part), "--set", "time.t_end=0.2", *pysph) == 0
    with netCDF4.Dataset(part) as ds:
        first = __import__("tomllib").loads(ds.case)["kernel"]
    assert _run("--restart", str(part), "--set", "time.t_end=0.3") == 0    # SMALL's r0 = 0.2
    with netCDF4.Dataset(part) as ds:
        assert __import__("tomllib").loads(ds.case)["kernel"] == first
        assert (ds.kernel_h, ds.kernel_r0) == (0.1, 0.2)


def test_a_run_killed_with_sigkill_keeps_its_frames_and_restarts(tmp_path):
    """Kill mid-run (a long t_end), read the file as it was left, restart from it to a nearer
    t_end, and compare with an uninterrupted run to the same end."""
    killed, whole = tmp_path / "killed.nc", tmp_path / "whole.nc"
    cmd = [sys.executable, "-m", "inthydro.cli", "run", CASE, "--out", str(killed), *SMALL,
           "--set", f"time.t_end={LONG}", "--set", "time.dt=0.02"]
    proc = subprocess.Popen(cmd, stderr=subprocess.PIPE, text=True,
                            env=dict(os.environ, PYTHONUNBUFFERED="1"))
    _after_frame_lines(proc, 3)
    with xr.open_dataset(killed) as live:   # readable while the run goes on (no HDF5 lock)
        assert live.sizes["time"] >= 4 and live.attrs["status"] == "running"
    proc.send_signal(signal.SIGKILL)
    proc.wait()
    assert proc.returncode == -signal.SIGKILL
    with xr.open_dataset(killed) as ds:
        assert ds.attrs["status"] == "running"      # it never got to say otherwise
        n = ds.sizes["time"]
        assert n >= 4 and ds.rho.isel(time=-1).notnull().all()
        t_last = float(ds.time[-1])
    t_end = round(t_last + 0.2, 10)
    assert main(["run", CASE, "--quiet", *SMALL, "--restart", str(killed), "--set", "time.dt=0.02",
                 "--set", f"time.t_end={t_end}"]) == 0
    assert main(["run", CASE, "--quiet", *SMALL, "--out", str(whole), "--set", "time.dt=0.02",
                 "--set", f"time.t_end={t_end}"]) == 0
    _assert_same_run(whole, killed)


def test_a_restart_with_nothing_to_run_is_refused(tmp_path, capsys):
    part = tmp_path / "part.nc"
    assert _run("--out", str(part), "--set", "time.t_end=0.4") == 0
    before = part.read_bytes()
    for t_end in ("0.1", "0.4"):
        assert _run("--restart", str(part), "--set", f"time.t_end={t_end}") == 2
        assert capsys.readouterr().err == (f"inthydro: error: time.t_end={float(t_end)!r}: not after "
                                           "the restart file's last frame at t=0.4; nothing to run\n")
    assert part.read_bytes() == before


def test_an_appended_file_describes_the_run_that_wrote_it_last(tmp_path, capsys):
    part = tmp_path / "part.nc"
    assert _run("--out", str(part), "--set", "time.t_end=0.2", "--set", "output.title=first") == 0
    assert _run("--restart", str(part), "--set", "time.t_end=0.3", "--set", "output.units=SI") == 2
    assert "output.units='SI': differs from the restart file's 'nondimensional'" in \
        capsys.readouterr().err            # the variables carry their units: not changeable
    assert _run("--restart", str(part), "--set", "time.t_end=0.5", "--set", "output.every=0.15",
                "--set", "output.title=second", "--set", "model.backend=scipy") == 0
    with netCDF4.Dataset(part) as ds:
        assert ds.time_t_end == 0.5 and ds.output_every == 0.15
        assert ds.title == "second" and ds.output_title == "second" and ds.model_backend == "scipy"
        case = __import__("tomllib").loads(ds.case)
        assert case["time"]["t_end"] == 0.5 and case["output"]["every"] == 0.15
        assert list(ds["time"][:]) == pytest.approx([0, 0.1, 0.2, 0.3, 0.45, 0.5])


def test_a_restart_file_that_cannot_be_appended_to_says_so(tmp_path, capsys, monkeypatch):
    part = tmp_path / "part.nc"
    assert _run("--out", str(part), "--set", "time.t_end=0.2") == 0
    real = os.access
    monkeypatch.setattr(os, "access", lambda p, mode: False if os.fspath(p) == str(part) and
                        mode == os.W_OK else real(p, mode))
    assert _run("--restart", str(part), "--set", "time.t_end=0.4") == 2
    assert capsys.readouterr().err == (f"inthydro: error: restart={str(part)!r}: not writable, and a "
                                       "restart appends to it; give --out NEW.nc to continue into a "
                                       "new file\n")
    other = tmp_path / "other.nc"                  # into another file it continues
    assert _run("--restart", str(part), "--out", str(other), "--set", "time.t_end=0.4") == 0


def test_sigterm_ends_a_run_like_ctrl_c(tmp_path):
    """What cluster schedulers send: a message, status 'interrupted', every finished frame
    kept, exit status 143 (128 + SIGTERM)."""
    out = tmp_path / "term.nc"
    cmd = [sys.executable, "-m", "inthydro.cli", "run", CASE, "--out", str(out), *SMALL,
           "--set", f"time.t_end={LONG}", "--set", "time.dt=0.02"]
    proc = subprocess.Popen(cmd, stderr=subprocess.PIPE, text=True,
                            env=dict(os.environ, PYTHONUNBUFFERED="1"))
    _after_frame_lines(proc, 2)
    proc.send_signal(signal.SIGTERM)
    rest = proc.stderr.read()
    proc.wait()
    assert proc.returncode == 143, rest
    assert "inthydro: interrupted (SIGTERM); the finished frames are kept" in rest
    assert "Traceback" not in rest
    with xr.open_dataset(out) as ds:
        assert ds.attrs["status"] == "interrupted"
        assert ds.sizes["time"] >= 3 and ds.rho.isel(time=-1).notnull().all()
        # no diagnostics past the last frame: a restart continues from that frame
        assert int(ds.diagnostics_step[-1]) == int(ds.step[-1])


def test_a_study_is_not_a_restart_file(tmp_path, capsys):
    from inthydro import study
    out = tmp_path / "s.nc"
    study.converge(str(CASES / "sound_wave_1d.toml"), [0.4, 0.2], reference="analytic",
                   overrides=["time.t_end=0.1", "grid.shape=[16]"], out=out)
    assert main(["run", CASE, "--restart", str(out)]) == 2
    assert capsys.readouterr().err == (f"inthydro: error: restart={str(out)!r}: a convergence "
                                       "study, not a run's file\n")


def test_a_run_with_listed_output_times_restarts_onto_the_same_frames(tmp_path, capsys):
    times = ["--set", "output.times=[0.07, 0.3, 0.55, 0.9]", "--set", "time.dt=0.03"]

    def _run(*args):   # SMALL without its output.every
        pairs = [SMALL[i:i + 2] for i in range(0, len(SMALL), 2)]
        small = [a for pair in pairs if pair[1] != "output.every=0.1" for a in pair]
        return main(["run", CASE, "--quiet", *small, *args])

    whole, part = tmp_path / "whole.nc", tmp_path / "part.nc"
    assert _run("--out", str(whole), "--set", "time.t_end=1.0", *times) == 0
    assert _run("--out", str(part), "--set", "time.t_end=0.3", *times) == 0
    assert ("output.times: 2 of the times are after time.t_end=0.3, the first 0.55"
            in capsys.readouterr().err)
    assert _run("--restart", str(part), "--set", "time.t_end=1.0", *times) == 0
    _assert_same_run(whole, part)
    with xr.open_dataset(whole) as ds:
        assert list(ds.time.values) == [0.0, 0.07, 0.3, 0.55, 0.9, 1.0]


def test_every_and_times_are_one_or_the_other(tmp_path, capsys):
    quick = ["--set", "grid.shape=[16, 16]", "--set", "time.t_end=0.2"]
    assert main(["run", CASE, "--quiet", *quick, "--out", str(tmp_path / "a.nc"),
                 "--set", "output.times=[0.1]"]) == 0          # replaces the file's every
    case = tmp_path / "both.toml"
    case.write_text(open(CASE).read().replace("[output]", "[output]\ntimes = [0.5]"))
    assert main(["run", str(case), "--quiet", *quick, "--out", str(tmp_path / "b.nc")]) == 2
    assert "output.every=0.25, output.times=[0.5]: give one of them, not both" in capsys.readouterr().err
    assert main(["run", CASE, "--quiet", "--out", str(tmp_path / "c.nc"),
                 "--set", "output.times=[0.5, 0.5]"]) == 2
    assert "output.times=[0.5, 0.5]: must be increasing times >= 0" in capsys.readouterr().err


def test_a_file_written_before_the_keys_moved_restarts_in_todays_keys(tmp_path, capsys):
    """A file recorded before the SPH scheme's keys moved to [sph] (``model_form``,
    ``model_viscosity``, ..., ``fluctuations_form``) restarts as the run it records: its case is
    read in today's keys (``fluctuations.form`` is ``fluctuations.noise``), the continued run
    agrees with an uninterrupted one, and the file then records today's keys only."""
    import tomllib

    from inthydro.cases import dumps

    whole, part = tmp_path / "whole.nc", tmp_path / "part.nc"
    assert _run("--out", str(whole), "--set", "time.t_end=0.8") == 0
    assert _run("--out", str(part), "--set", "time.t_end=0.4") == 0

    def make_old(noise):
        with netCDF4.Dataset(part, "a") as ds:
            case = tomllib.loads(ds.case)
            case["model"].update(form="paper", pressure="symmetric", viscosity="none",
                                 density="continuity", viscosity_alpha=1.0)
            case["fluctuations"]["form"] = noise
            del case["fluctuations"]["noise"]
            ds.case = dumps(case)
            ds.delncattr("fluctuations_noise")
            for key in ("form", "pressure", "viscosity", "density", "viscosity_alpha"):
                ds.setncattr(f"model_{key}", case["model"][key])
            ds.fluctuations_form = noise

    make_old("pair")            # read as fluctuations.noise = "pair", and continued so
    before = part.read_bytes()
    assert _run("--restart", str(part), "--set", "time.t_end=0.8",
                "--set", "fluctuations.noise=interpolant") == 2
    assert ("fluctuations.noise='interpolant': differs from the restart file's 'pair'"
            in capsys.readouterr().err)
    assert part.read_bytes() == before
    assert _run("--restart", str(part), "--set", "time.t_end=0.8") == 0
    _assert_same_run(whole, part)
    with netCDF4.Dataset(part) as ds:
        attrs = set(ds.ncattrs())
        assert ds.fluctuations_noise == "pair" and not {"model_form", "model_viscosity",
                                                         "fluctuations_form"} & attrs
        case = tomllib.loads(ds.case)
        assert "form" not in case["model"] and "sph" not in case
