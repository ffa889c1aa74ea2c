"""Run a benchmark and keep what it printed, with when and where it ran, in
``benchmarks/records/NAME.txt``:

    python benchmarks/record.py NAME -- python benchmarks/step.py --repeat 3

The record starts with ``#`` lines naming the command, the date (UTC), the machine (CPU model,
cores, system, Python) and the load average before and after the run; then the command's output
as printed.  Timings move with the machine and its load, so no test can assert them; what README
and docs quote from a benchmark is quoted from its record, and tests/test_benchmark_records.py
checks that every quoted block is the record's text, line for line, and that the record names
the date and machine the quote names.
"""
import datetime
import os
import platform
import subprocess
import sys
from pathlib import Path

RECORDS = Path(__file__).resolve().parent / "records"


def machine():
    """``CPU model, N cores, system machine, Python x.y.z``."""
    model = platform.processor() or "unknown CPU"
    try:
        for line in Path("/proc/cpuinfo").read_text().splitlines():
            if line.startswith("model name"):
                model = line.split(":", 1)[1].strip()
                break
    except OSError:
        pass
    return (f"{model}, {os.cpu_count()} cores, {platform.system()} {platform.machine()}, "
            f"Python {platform.python_version()}")


def load():
    try:
        return " ".join(f"{x:.2f}" for x in os.getloadavg())
    except OSError:
        return "unknown"


def main(argv):
    if len(argv) < 3 or argv[1] != "--":
        sys.exit("usage: python benchmarks/record.py NAME -- COMMAND [ARGS...]")
    name, command = argv[0], argv[2:]
    header = [f"# command: {' '.join(command)}",
              f"# date: {datetime.datetime.now(datetime.timezone.utc):%Y-%m-%d %H:%M} UTC",
              f"# machine: {machine()}",
              f"# load average before (1, 5, 15 min): {load()}"]
    run = subprocess.run(command, stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True)
    sys.stdout.write(run.stdout)
    if run.returncode:
        sys.exit(f"record: {' '.join(command)} exited {run.returncode}; nothing recorded")
    header.append(f"# load average after: {load()}")
    RECORDS.mkdir(exist_ok=True)
    path = RECORDS / f"{name}.txt"
    path.write_text("\n".join(header) + "\n" + run.stdout)
    print(f"record: {path.relative_to(RECORDS.parent.parent)}")


if __name__ == "__main__":
    main(sys.argv[1:])
