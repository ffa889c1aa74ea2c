"""Time and memory of sampling a run's fields at 10⁶ points: finufft (type 2) against the direct sum.

    python benchmarks/sample.py [--points 1000000] [--repeat 3] [--quick]

For a 2D 64² and a 3D 24³ grid, five fields (ρ, v, p as a run has them), ``--points`` random
points.  Each method is timed interleaved with the other (see timing.py), the ratio
direct/finufft formed round by round and reported as median [quartiles]; the series' coefficients
are computed once outside the timing (both methods share them).  Memory: each method runs once in
a fresh process, which reports the growth of its peak resident memory (VmHWM) over the sampling
call, against the size of the points and of the result.  ``--quick`` takes 10⁵ points.
"""
import argparse
import json
import subprocess
import sys

import numpy as np

from inthydro.particles.sampling import METHODS, fourier_series
from timing import Spread, interleaved, per_round, warnings_for

GRIDS = [(64, 64), (24, 24, 24)]
FIELDS = 5

CHILD = """
import json, sys
import numpy as np
from inthydro.particles.sampling import METHODS, fourier_series

def hwm():
    for line in open("/proc/self/status"):
        if line.startswith("VmHWM:"):
            return int(line.split()[1]) * 1024

shape, n, method = json.loads(sys.argv[1])
rng = np.random.default_rng(0)
coef = fourier_series(rng.standard_normal([%d] + shape))
theta = rng.uniform(-np.pi, np.pi, (len(shape), n))
METHODS[method](coef[:, :2, ...], theta[:, :1000])   # load libraries, plan once
before = hwm()
METHODS[method](coef, theta)
print(json.dumps(hwm() - before))
""" % FIELDS


def peak_memory(shape, n, method):
    out = subprocess.run([sys.executable, "-c", CHILD, json.dumps([list(shape), n, method])],
                         capture_output=True, text=True, check=True)
    return json.loads(out.stdout)


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--points", type=int, default=1_000_000)
    ap.add_argument("--repeat", type=int, default=3, help="timed rounds (default 3)")
    ap.add_argument("--quick", action="store_true", help="10^5 points")
    args = ap.parse_args()
    n = 100_000 if args.quick else args.points
    rng = np.random.default_rng(0)
    print(f"{n:,} points, {FIELDS} fields; memory: growth of peak RSS during the call "
          f"(points {n * 8 * 3 / 2**20:.0f} MiB for 3D, result {n * 8 * FIELDS / 2**20:.0f} MiB)")
    print(f"{'grid':>9} {'finufft s':>10} {'direct s':>9}  {'direct/finufft':<20} "
          f"{'finufft MiB':>11} {'direct MiB':>10} {'max diff':>9}")
    warnings = []
    for shape in GRIDS:
        coef = fourier_series(rng.standard_normal((FIELDS,) + shape))
        theta = rng.uniform(-np.pi, np.pi, (len(shape), n))
        results = {}

        def call(method):
            def go():
                results[method] = METHODS[method](coef, theta)
            return go
        times = interleaved({m: call(m) for m in METHODS}, args.repeat)
        ratios = per_round(times["direct"], times["finufft"])
        ratio = Spread.of(ratios)
        diff = np.abs(results["direct"] - results["finufft"]).max() / np.abs(results["direct"]).max()
        memory = {m: peak_memory(shape, n, m) / 2**20 for m in METHODS}
        label = "x".join(map(str, shape))
        print(f"{label:>9} {np.median(times['finufft']):10.3f} {np.median(times['direct']):9.2f}  "
              f"{ratio.text(digits=1):<20} {memory['finufft']:11.0f} {memory['direct']:10.0f} {diff:9.1e}")
        warnings += warnings_for(f"{label} direct/finufft", ratios)
    for line in warnings:
        print("warning:", line)


if __name__ == "__main__":
    main()
