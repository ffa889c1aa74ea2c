"""The threads a run takes by default, against one thread and against every core, per grid.

    python benchmarks/threads.py [--repeat 5] [--quick]

A model's transforms and fused kernels run on :func:`inthydro.fft.threads_for` threads of its
grid (one per ``POINTS_PER_THREAD`` points, at most the cores; ``$INTHYDRO_THREADS`` unset).
For 32² to 512² (192², beside the rule's step from one thread to two) and 32³ to 128³
(``--quick``: up to 256² and 64³), both models (ideal gas, constant η, ζ, κ, the gaussian
kernel in the continuum quadrature, pyfftw), one ``classic_rk4`` step is timed with the
default threads, with one, and with all the cores (the default before the rule), interleaved
round by round (timing.py): ``default/1`` and ``all/1`` are the per-round ratios, median
[quartiles] (where the default is one thread, ``default/1`` is 1 by construction and ``all/1``
says what the rule saves).  The rule holds where ``default/1`` ≤ 1 (within the rounds' spread)
on every grid and ``default/all`` ≤ 1 on every grid where the two differ.  A step too short
to time alone is repeated for at least ~0.2 s per call.
"""
import argparse
import math
import os
import time

os.environ.pop("INTHYDRO_THREADS", None)     # the rule itself, not a setting, is measured

import numpy as np

import inthydro
from inthydro.fft import available_cores, make_transforms, threads_for
from inthydro.fluid import IdealGas, Transport
from inthydro.integrators import classic_rk4
from inthydro.models.integral import IntegralModel
from inthydro.models.navier_stokes import NavierStokesModel
from timing import Spread, interleaved, per_round, warnings_for

SHAPES = [(32, 32), (64, 64), (128, 128), (192, 192), (256, 256), (512, 512),
          (32, 32, 32), (64, 64, 64), (128, 128, 128)]
QUICK = [(32, 32), (64, 64), (128, 128), (256, 256), (32, 32, 32), (64, 64, 64)]


def stepper(name, grid, threads):
    """A ``classic_rk4`` step of model ``name`` on ``threads`` threads, timed over enough
    repetitions for ~0.2 s, as a call returning seconds per step."""
    eos, transport = IdealGas(1.0, 5 / 3), Transport(0.01, 0.005, 0.02)
    transforms = make_transforms(grid.shape, "pyfftw", threads=threads)
    if name == "integral":
        model = IntegralModel(inthydro.Interpolant(grid, inthydro.kernel("gaussian", 0.1),
                                                   transforms=transforms), eos, transport)
    else:
        model = NavierStokesModel(grid, eos, transport, transforms=transforms)
    X = grid.mesh(sparse=False)
    d = grid.ndim
    y = model.conserved(1.0 + 0.1 * np.sin(X[0]) * np.cos(X[1]),
                        np.stack([0.3 * np.sin(X[0]) * np.cos(X[1])] * d),
                        1.0 + 0.1 * np.cos(X[0] + X[1]))
    out = np.empty_like(y)
    step = classic_rk4(model.rhs, 1e-4)
    step(y, out)
    t0 = time.perf_counter()
    step(y, out)
    n = max(1, int(0.2 / max(time.perf_counter() - t0, 1e-6)))

    def call():
        t0 = time.perf_counter()
        for _ in range(n):
            step(y, out)
        return (time.perf_counter() - t0) / n
    return call


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--repeat", type=int, default=5, help="timed rounds (default 5)")
    ap.add_argument("--quick", action="store_true", help="up to 256² and 64³")
    args = ap.parse_args()
    cores = available_cores()
    print(f"{cores} cores; threads_for: one per {inthydro.fft.POINTS_PER_THREAD} points")
    print(f"{'grid':>11} {'model':>13} {'thr':>3} {'1 thr ms':>9} {'default ms':>10} "
          f"{'all ms':>9}  {'default/1 [q1-q3]':<18} {'all/1 [q1-q3]':<18} "
          f"{'default/all [q1-q3]':<18}")
    warnings, slower = [], []
    for shape in QUICK if args.quick else SHAPES:
        grid = inthydro.Grid(shape, 2 * np.pi)
        label = "x".join(map(str, shape))
        default = threads_for(math.prod(shape))
        for name in ("integral", "navier-stokes"):
            counts = sorted({1, default, cores})
            calls = {n: stepper(name, grid, n) for n in counts}
            t = interleaved(calls, args.repeat)
            vs_one = per_round(t[default], t[1])
            vs_all = per_round(t[default], t[cores])
            warnings += warnings_for(f"{label} {name} default/1", vs_one)
            if Spread.of(vs_one).q1 > 1:
                slower.append(f"{label} {name}: default/1 = {Spread.of(vs_one).text()}")
            print(f"{label:>11} {name:>13} {default:>3} {1e3 * Spread.of(t[1]).median:9.2f} "
                  f"{1e3 * Spread.of(t[default]).median:10.2f} "
                  f"{1e3 * Spread.of(t[cores]).median:9.2f}  {Spread.of(vs_one).text():<18} "
                  f"{Spread.of(per_round(t[cores], t[1])).text():<18} "
                  f"{Spread.of(vs_all).text():<18}", flush=True)
    for line in warnings + [f"SLOWER THAN ONE THREAD {s}" for s in slower]:
        print(line)
    print(f"{len(warnings)} warning(s), {len(slower)} grid(s) slower by default than on one "
          f"thread (their quartiles above 1); {args.repeat} interleaved rounds per (grid, model)")


if __name__ == "__main__":
    main()
