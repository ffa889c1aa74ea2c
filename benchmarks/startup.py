"""What a user waits for before anything happens: the whole-process time of the command line's
start-up, beside the interpreter's own, and what its imports cost.

    python benchmarks/startup.py [--repeat 7] [--top 12]

Each row is a fresh process, timed from spawn to exit (median and [min–max] over ``--repeat``
runs, interleaved round by round so that a busy moment hits every row alike):

``python -c pass``            the interpreter alone (the floor of any command)
``import numpy``              what every command needs
``import inthydro``           the package facade
``import inthydro.cli``       the command line's module, as the ``inthydro`` script imports it
``inthydro --help``           the parser built and printed
``inthydro run (32², 1 step)`` ``cases/taylor_green_2d.toml`` on 32² for one fixed step, its
                              frames written to a temporary file: start-up, plans and the
                              kernels' load from numba's cache (a warm-up run first fills it)
``  … to its first frame``      the same runs, up to their frame at t = 0 (the imports, the
                              plans, the initial state and its frame): the seconds since the
                              process started at which the run's summary says it was written
``  … its first step``          the same runs' first step, as their summary says: numba's
                              import and the kernels' load from its cache (its 32² step
                              itself is a millisecond)

with each time against a target of 0.5 s (a command should answer at once) and against
``python -c pass``.  inthydro's modules are byte-compiled first (``compileall``), as an install
from a wheel leaves them and as any first import does where Python may write its cache: this
machine sets ``PYTHONDONTWRITEBYTECODE=1``, under which an editable install would otherwise
compile its sources again in every process (about 0.1 s more of each row that imports them).  Then ``python -X importtime -c "import inthydro.cli"``: the modules with
the largest cumulative import time (one run; its times are the interpreter's own report, in ms).
"""
import argparse
import os
import re
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent
TARGET = 0.5


def _commands(out):
    py = sys.executable
    case = str(ROOT / "cases" / "taylor_green_2d.toml")
    run = [py, "-m", "inthydro.cli", "run", case, "--set", "grid.shape=[32, 32]",
           "--set", "time.dt=0.01", "--set", "time.t_end=0.01", "--out", str(out),
           "--overwrite"]
    return {"python -c pass": [py, "-c", "pass"],
            "import numpy": [py, "-c", "import numpy"],
            "import inthydro": [py, "-c", "import inthydro"],
            "import inthydro.cli": [py, "-c", "import inthydro.cli"],
            "inthydro --help": [py, "-m", "inthydro.cli", "--help"],
            "inthydro run (32², 1 step)": run}


#: a run's own account of its start-up and first step, in its summary line (inthydro.progress)
REPORTED = {"  … to its first frame": re.compile(r"first frame ([0-9.]+) s after the start"),
            "  … its first step": re.compile(r"first step ([0-9.]+) s")}


def _time(argv):
    """``(seconds from spawn to exit, stdout)`` of one process."""
    t0 = time.perf_counter()
    done = subprocess.run(argv, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    elapsed = time.perf_counter() - t0
    if done.returncode != 0:
        raise SystemExit(f"{' '.join(argv)}: exit {done.returncode}: {done.stderr.strip()}")
    return elapsed, done.stdout


def import_times(top):
    """``(module, cumulative ms)`` of the ``top`` slowest imports under ``import inthydro.cli``."""
    done = subprocess.run([sys.executable, "-X", "importtime", "-c", "import inthydro.cli"],
                          capture_output=True, text=True, check=True)
    rows = []
    for line in done.stderr.splitlines():
        if not line.startswith("import time:") or "cumulative" in line:
            continue
        own, cumulative, name = (part.strip() for part in line[len("import time:"):].split("|"))
        rows.append((name.strip(), int(cumulative) / 1000.0))
    return sorted(rows, key=lambda r: -r[1])[:top]


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--repeat", type=int, default=7, help="runs of each row (default 7)")
    ap.add_argument("--top", type=int, default=12, help="modules listed from -X importtime")
    args = ap.parse_args(argv)
    import compileall
    import inthydro
    compileall.compile_dir(Path(inthydro.__file__).parent, quiet=1)
    with tempfile.TemporaryDirectory() as tmp:
        commands = _commands(Path(tmp) / "tg.nc")
        _time(commands["inthydro run (32², 1 step)"])            # numba's cache filled
        times = {name: [] for name in list(commands) + list(REPORTED)}
        for _ in range(args.repeat):
            for name, command in commands.items():
                elapsed, out = _time(command)
                times[name].append(elapsed)
                if "inthydro run" in name:
                    for row, pattern in REPORTED.items():
                        found = pattern.search(out)
                        if found is None:
                            raise SystemExit(f"no {pattern.pattern!r} in the run's summary: {out}")
                        times[row].append(float(found.group(1)))
    floor = statistics.median(times["python -c pass"])
    print(f"{'':<28} {'median s':>9} {'[min-max]':>15} {'/ 0.5 s':>8} {'/ python':>9}")
    for name, values in times.items():
        med = statistics.median(values)
        print(f"{name:<28} {med:>9.3f} {f'[{min(values):.3f}-{max(values):.3f}]':>15} "
              f"{med / TARGET:>8.2f} {med / floor:>9.1f}")
    print(f"\n{args.repeat} interleaved rounds; {os.cpu_count()} cores. "
          "python -X importtime -c 'import inthydro.cli', largest cumulative:")
    for name, ms in import_times(args.top):
        print(f"  {ms:>8.1f} ms  {name}")


if __name__ == "__main__":
    main(sys.argv[1:])
