"""What a command imports before it does anything: a run writes its first frame without numba
(its import and its first kernel's load cost more than the start-up target of 0.5 s: they
come with the first step), scipy's linear algebra or fftpack, xarray or matplotlib
(benchmarks/startup.py times the whole process)."""
import json
import subprocess
import sys
from pathlib import Path

from inthydro.models import fused

CASE = Path(__file__).resolve().parent.parent / "cases" / "taylor_green_2d.toml"
#: modules the run of an rk4 case on one process has no use for before its first step
HEAVY = ["numba", "scipy.linalg", "scipy.fftpack", "scipy.fft", "scipy.special",
         "scipy.integrate", "xarray", "matplotlib", "pandas", "h5py", "mpi4py"]

CODE = """
import json, sys
from inthydro.cases import parse_set
from inthydro.driver import run_case
from inthydro.progress import Progress
heavy, seen = {heavy!r}, {{}}
class Watch(Progress):
    def ready(self):
        super().ready()
        seen["first frame"] = [m for m in heavy if m in sys.modules]
sets = [parse_set(s) for s in ("grid.shape=[32, 32]", "time.dt=0.01", "time.t_end=0.01")]
run_case({case!r}, sets, {out!r}, progress=Watch(quiet=True))
seen["end"] = [m for m in heavy if m in sys.modules]
print(json.dumps(seen))
"""


def _imported(tmp_path):
    code = CODE.format(heavy=HEAVY, case=str(CASE), out=str(tmp_path / "tg.nc"))
    run = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True)
    assert run.returncode == 0, run.stderr
    return json.loads(run.stdout.strip().splitlines()[-1])


def test_a_run_writes_its_first_frame_before_importing_numba_or_scipy(tmp_path):
    seen = _imported(tmp_path)
    assert seen["first frame"] == []
    if fused.AVAILABLE:         # the kernels ran at the first step: numba came then
        assert "numba" in seen["end"]


def test_the_command_line_imports_nothing_heavy_for_its_help():
    code = ("import sys\nfrom inthydro.cli import main\ntry:\n    main(['--help'])\n"
            "except SystemExit:\n    pass\n"
            f"print([m for m in {HEAVY!r} if m in sys.modules], file=sys.stderr)")
    run = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True)
    assert run.returncode == 0, run.stderr
    assert run.stderr.strip().splitlines()[-1] == "[]"
