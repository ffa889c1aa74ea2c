import math
import subprocess
import sys

import inthydro
from inthydro.cli import main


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
