"""Time RK4 steps of a distributed run: the strong-scaling points of docs/performance.md (Scaling).

    mpirun -n P python benchmarks/mpi_step.py [--shape 128,128] [--model integral]
        [--backend NAME] [--steps 5] [--repeat 3]

The 2D or 3D Taylor–Green case (cases/taylor_green_*d.toml) on ``--shape``, built as
``inthydro run`` builds it, one thread per rank (``INTHYDRO_THREADS=1`` unless set); prints, from
rank 0, the ranks, the decomposition, the backend and the median over ``--repeat`` rounds of the
seconds per RK4 step (``--steps`` steps a round, every rank waiting for the others before and
after).  One rank without ``--backend`` is the serial code (pyfftw); ``--backend mpi4py-fft`` runs
the distributed code on one rank.
"""
import argparse
import os
import statistics
import sys
import time
from pathlib import Path

os.environ.setdefault("INTHYDRO_THREADS", "1")

from inthydro.cases import build, load  # noqa: E402

CASES = Path(__file__).resolve().parent.parent / "cases"


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--shape", default="128,128")
    ap.add_argument("--model", default="integral", choices=("integral", "navier-stokes"))
    ap.add_argument("--backend", default="")
    ap.add_argument("--steps", type=int, default=5)
    ap.add_argument("--repeat", type=int, default=3)
    args = ap.parse_args()
    shape = [int(n) for n in args.shape.split(",")]
    case_file = CASES / f"taylor_green_{len(shape)}d.toml"
    case, _ = load(case_file, [f"grid.shape={shape}", f"model.equations='{args.model}'",
                               f"model.backend='{args.backend}'", "time.dt=1e-3"])
    run = build(case)
    layout = run.grid.layout
    step = run.simulation._stepper(1e-3)
    y = step(run.state)               # plans made, caches warm
    rounds = []
    for _ in range(args.repeat):
        layout.barrier()
        t0 = time.perf_counter()
        for _ in range(args.steps):
            y = step(y)
        layout.barrier()
        rounds.append((time.perf_counter() - t0) / args.steps)
    if layout.is_root:
        print(f"{args.model:13s} {'x'.join(map(str, shape)):>12s} ranks {layout.size} "
              f"{layout.decomposition:7s} {run.model.transforms.name:10s} "
              f"threads {run.model.transforms.threads}  {statistics.median(rounds):.4f} s/step",
              flush=True)
    return 0


if __name__ == "__main__":
    sys.exit(main())
