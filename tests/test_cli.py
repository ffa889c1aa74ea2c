import argparse
import math
import os
import subprocess
import sys

import netCDF4
import pytest

import inthydro
from inthydro.cli import build_parser, main

from test_cases import CASES


def test_kernels_table_lists_every_kernel_in_every_dimension(capsys):
    assert main(["kernels"]) == 0
    out = capsys.readouterr().out
    rows = [line.split() for line in out.splitlines()[2:-1]]
    assert {(r[0], r[1]) for r in rows} == {(n, str(d)) for n in inthydro.kernels() for d in (1, 2, 3)}
    row = {(r[0], int(r[1])): r for r in rows}
    # sigma and c2 columns are the kernel's own values; exponential c2 = 1/d (the paper's kernel)
    for d in (1, 2, 3):
        assert float(row["exponential", d][4]) == round(1 / d, 6)
        assert float(row["gaussian", d][3]) == round(math.sqrt(0.5), 6)
    assert row["cubic-spline", 1][5].startswith("12.56")      # sinc^4 touches zero at 4π
    assert row["cubic-spline", 3][6].startswith("-")           # negative lobe in 3D
    assert row["wendland-c2", 3][5] == "none"                  # positive definite


def test_console_script_runs_and_bad_input_exits_2():
    run = subprocess.run([sys.executable, "-m", "inthydro.cli", "kernels", "--kmax", "5"],
                         capture_output=True, text=True)
    assert run.returncode == 0 and "wendland-c6" in run.stdout
    bad = subprocess.run([sys.executable, "-m", "inthydro.cli", "kernels", "--kmax", "-1"],
                         capture_output=True, text=True)
    assert bad.returncode == 2
    assert bad.stderr.count("\n") == 1 and "kmax=-1" in bad.stderr and "Traceback" not in bad.stderr


def test_kernels_kmax_is_bounded_and_the_search_does_not_depend_on_it(capsys):
    """--kmax 1e6 ran for minutes: refused.  Up to the bound every kernel's search works (the
    gaussian's f̂ underflows, Wendland's decays below round-off: neither is a zero) and finds
    the same zeros below 30 as --kmax 30."""
    import time
    t0 = time.perf_counter()
    assert main(["kernels", "--kmax", "1e6"]) == 2
    assert time.perf_counter() - t0 < 1
    assert capsys.readouterr().err == "inthydro: error: kmax=1000000.0: must be a number > 0 and <= 100\n"
    for name in inthydro.kernels():
        for d in (1, 2, 3):
            ker = inthydro.kernel(name, 1.0)
            near, far = ker.fhat_zero(d, 30.0), ker.fhat_zero(d, 100.0)
            if near.zero is not None:
                assert far.zero == near.zero and far.tolerance == near.tolerance, (name, d)
            if name in ("gaussian", "exponential") or name.startswith("wendland"):
                assert far == (None, None, None), (name, d)


def _output_options(parser):
    """``{command: [option, ...]}``: the options of each subcommand that name a file it writes."""
    sub = next(a for a in parser._actions if isinstance(a, argparse._SubParsersAction))
    return {name: [o for a in p._actions for o in a.option_strings if o in ("--out", "--plot")]
            for name, p in sub.choices.items()}


def test_every_output_in_a_directory_where_no_file_can_be_created_is_refused(tmp_path, monkeypatch,
                                                                            capsys):
    """/proc passes ``os.access(W_OK)`` for root, yet no file can be created in it: every command's
    every output there is refused as not writable, naming its key, before anything is read or
    run (no raw ``[Errno 2]``, no disk-space message blaming output.every), and the probe of a
    writable directory leaves nothing behind."""
    if not os.path.isdir("/proc"):
        pytest.skip("needs Linux's /proc")
    monkeypatch.chdir(tmp_path)
    tg = str(CASES / "taylor_green_2d.toml")
    inputs = {"run": [tg], "converge": [tg, "--r0", "0.2"], "plot": ["missing.nc"],
              "sample": ["missing.nc", "missing.csv"], "compare": ["missing.nc", "missing.csv"],
              "structure": ["missing.nc"],
              "particles": [tg, "--spacing", "0.5", "--format", "csv"]}
    extension = {"--plot": ".png", "plot": ".png", "sample": ".csv", "particles": ".csv"}
    outputs = {c: o for c, o in _output_options(build_parser()).items() if o}
    assert set(outputs) == set(inputs)          # a new command with an output is tested here
    for command, options in outputs.items():
        for option in options:
            ext = extension.get(option, extension.get(command, ".nc"))
            others = ["--out", "ok.nc"] if option != "--out" else []
            argv = [command, *inputs[command], *others, option, f"/proc/x{ext}"]
            assert main(argv) == 2, argv
            err = capsys.readouterr().err      # (os.access already says so to a user not root)
            assert err.startswith(f"inthydro: error: {option[2:]}='/proc/x{ext}': directory "
                                  "'/proc' is not writable") and err.count("\n") == 1, (argv, err)
            assert os.listdir(tmp_path) == [], argv


@pytest.mark.parametrize("argv, message", [
    (["particles", "case.toml", "--spacing", "0.1", "--seed", "1.5", "--out", "p.csv"],
     "argument --seed: invalid int value: '1.5'"),
    (["converge", "case.toml", "--r0", "0.4", "--n", "16,abc", "--out", "s.nc"],
     "n='16,abc': expected a comma-separated list"),
    (["run"], "the following arguments are required: case"),
    (["nosuch"], "argument command: invalid choice: 'nosuch'"),
])
def test_an_argument_argparse_refuses_gets_one_line_too(argv, message, capsys):
    """A type or choice argparse checks gets the one-line error of every other bad input, not
    the usage block before it (exit 2 as before)."""
    with pytest.raises(SystemExit) as stop:
        main(argv)
    assert stop.value.code == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and err.startswith("inthydro: error: ") and message in err, err


def test_the_last_frame_line_gives_the_step_taken_not_the_limit(tmp_path):
    """A run's log line at a frame shows the size of the step that landed on it."""
    run = subprocess.run([sys.executable, "-m", "inthydro.cli", "run",
                          str(CASES / "taylor_green_2d.toml"), "--set", "grid.shape=[16, 16]",
                          "--set", "time.t_end=0.01", "--out", str(tmp_path / "tg.nc")],
                         capture_output=True, text=True)
    assert run.returncode == 0, run.stderr
    line = [x for x in run.stderr.splitlines() if x.startswith("frame written: t = 0.01/0.01")]
    assert len(line) == 1 and "dt = 0.01 " in line[0], run.stderr
    assert "1 step, written to" in run.stdout


def test_a_key_set_twice_warns_and_a_run_file_not_nc_is_refused(tmp_path, capsys):
    """Two --set of one key: the last is used, with a warning that says so (it had won without
    a word); a run's --out that is not .nc (netCDF written into a.txt) is refused in one line."""
    case = str(CASES / "taylor_green_2d.toml")
    out = tmp_path / "a.nc"
    assert main(["run", case, "--set", "grid.shape=[8, 8]", "--set", "time.t_end=0.1", "--set",
                 "time.t_end=0.02", "--out", str(out), "--quiet"]) == 0
    assert capsys.readouterr().err == ("inthydro: warning: time.t_end: given twice by --set "
                                       "(0.1, then 0.02); the last, 0.02, is used\n")
    with netCDF4.Dataset(out) as ds:
        assert float(ds["time"][-1]) == 0.02
    assert main(["run", case, "--set", "time.t_end=0.1", "--out", str(tmp_path / "a.txt")]) == 2
    assert capsys.readouterr().err == (f"inthydro: error: out={str(tmp_path / 'a.txt')!r}: a "
                                       "run's file (netCDF) needs one of the extensions .nc\n")
    assert sorted(tmp_path.iterdir()) == [out]
