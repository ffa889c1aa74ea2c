"""Time Interpolant.grad / .div on 2D 1024² and 3D 128³ with every FFT backend.

    python benchmarks/interpolant.py [--repeat 9] [--quick]

Everything of one grid is timed interleaved, one call of each per round (see timing.py): with
every backend, grad, div and their FFT floors, the transforms that grad (1 forward + a batch of
d inverse) and div (a batch of d forward + 1 inverse) perform, alone, with the same backend.  Ratios are formed round
by round, against the `numpy` backend's grad/div of the same round and against the floor; the
table gives timings as medians and ratios as median [quartiles] over the rounds.  A warning
follows for a ratio whose quartiles lie far apart.  No lower bound is claimed for op/floor:
grad and div do their floor's transforms and a multiply, but on small grids their spectra stay
in cache between the two transforms while the floor's are read cold (scipy's div at 256²: 0.92
[0.85-1.00] of its floor in one run, 1.11 [0.98-1.23] in the next).  ``*`` marks the backend the registry picks
when none is named.
"""
import argparse

import numpy as np

import inthydro
from inthydro import fft
from timing import Spread, interleaved, per_round, warnings_for


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--repeat", type=int, default=9, help="timed rounds (default 9)")
    ap.add_argument("--quick", action="store_true", help="256² and 64³ instead")
    args = ap.parse_args()
    cases = [(256, 256), (64, 64, 64)] if args.quick else [(1024, 1024), (128, 128, 128)]
    rng = np.random.default_rng(0)
    print(f"{'grid':>11} {'backend':>8} {'thr':>3} {'grad ms':>8} {'div ms':>8}  "
          f"{'grad/numpy':<17} {'div/numpy':<17} {'grad/floor':<17} {'div/floor':<17}")
    warnings = []
    for shape in cases:
        d = len(shape)
        grid = inthydro.Grid(shape, 2 * np.pi)
        a = rng.standard_normal(shape)
        v = rng.standard_normal((d,) + shape)
        ker = inthydro.kernel("gaussian", 0.1)
        default = fft.make_transforms(shape).name
        calls, threads = {}, {}
        for name in fft.backends():
            I = inthydro.Interpolant(grid, ker, backend=name)
            t = I.transforms
            ahat, vhat = t.forward(a), t.forward(v)
            threads[name] = 1 if name == "numpy" else t.threads
            calls[f"{name} grad"] = lambda I=I: I.grad(a)
            calls[f"{name} div"] = lambda I=I: I.div(v)
            # the operators' own transforms, in their batches: grad 1 forward + a batch of d
            # inverse, div a batch of d forward + 1 inverse
            calls[f"{name} grad floor"] = lambda t=t, vhat=vhat: (t.forward(a), t.inverse(vhat))
            calls[f"{name} div floor"] = lambda t=t, ahat=ahat: (t.forward(v), t.inverse(ahat))
        times = interleaved(calls, args.repeat)
        grid_name = "x".join(map(str, shape))
        for name in threads:
            cols = []
            for op in ("grad", "div"):
                r = per_round(times[f"{name} {op}"], times[f"numpy {op}"])
                cols.append(r)
                if name != "numpy":
                    warnings += warnings_for(f"{grid_name} {name} {op}/numpy", r)
            for op in ("grad", "div"):
                r = per_round(times[f"{name} {op}"], times[f"{name} {op} floor"])
                cols.append(r)
                warnings += warnings_for(f"{grid_name} {name} {op}/floor", r)
            mark = "*" if name == default else " "
            print(f"{grid_name:>11} {name + mark:>8} {threads[name]:>3} "
                  f"{1e3 * Spread.of(times[f'{name} grad']).median:8.2f} "
                  f"{1e3 * Spread.of(times[f'{name} div']).median:8.2f}  "
                  + " ".join(f"{Spread.of(c).text():<17}" for c in cols), flush=True)
    for line in warnings:
        print(line)
    print(f"{len(warnings)} warning(s); {args.repeat} interleaved rounds per grid")


if __name__ == "__main__":
    main()
