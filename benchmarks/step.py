"""Time one RK4 step of the integral and navier-stokes models beside its FFT floor.

    python benchmarks/step.py [--repeat 5] [--backend NAME] [--quick]

For 2D 256², 3D 64³ and 128³ (``--quick``: the first two), an ideal gas with constant η, ζ, κ,
the gaussian kernel in the continuum quadrature.  The FFT floor of a step is its transforms
alone: for each of the 4 RHS evaluations, one forward batch of the model's forward count of
fields and one inverse batch of its inverse count (the model's own count, ``fft_count``), run
in the transforms' workspaces as the models run theirs, with the same backend; the table
gives it per single-field transform too.  Floor and step are timed interleaved, one of each
per round (see timing.py), and step/floor is formed round by round: the table gives its median
and [quartiles] over the rounds, the timings their medians.  step/floor says how much the
pointwise work and the stepper add on top of the transforms.  A warning follows for a ratio
whose quartiles lie far apart, or that fell below 1 in some round: a step does these
transforms and more, so a step faster than its floor means the machine was busy during it.
"""
import argparse
import time

import numpy as np

import inthydro
from inthydro.fft import make_transforms
from inthydro.fluid import IdealGas, Transport
from inthydro.models.integral import IntegralModel
from inthydro.models.navier_stokes import NavierStokesModel
from inthydro.stepping import classic_rk4
from timing import Spread, interleaved, per_round, summed, warnings_for


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--repeat", type=int, default=5, help="timed rounds (default 5)")
    ap.add_argument("--backend", default=None, help="FFT backend (default: the registry's choice)")
    ap.add_argument("--quick", action="store_true", help="256² and 64³ only")
    args = ap.parse_args()
    shapes = [(256, 256), (64, 64, 64)] + ([] if args.quick else [(128, 128, 128)])
    eos, transport = IdealGas(1.0, 5 / 3), Transport(0.01, 0.005, 0.02)
    print(f"{'grid':>11} {'model':>13} {'backend':>7} {'thr':>3} {'FFTs/step':>9} {'1 fwd ms':>8} "
          f"{'1 inv ms':>8} {'floor ms':>9} {'step ms':>9}  step/floor [q1-q3]")
    warnings = []
    for shape in shapes:
        d = len(shape)
        grid = inthydro.Grid(shape, 2 * np.pi)
        transforms = make_transforms(shape, args.backend)
        rng = np.random.default_rng(0)
        interp = inthydro.Interpolant(grid, inthydro.kernel("gaussian", 0.1), transforms=transforms)
        models = {"integral": IntegralModel(interp, eos, transport),
                  "navier-stokes": NavierStokesModel(grid, eos, transport, transforms=transforms)}
        X = grid.mesh(sparse=False)
        rho = 1.0 + 0.1 * np.sin(X[0]) * np.cos(X[1])
        v = np.stack([0.3 * np.sin(X[0]) * np.cos(X[1]) for _ in range(d)])
        T = 1.0 + 0.1 * np.cos(X[0] + X[1])
        for name, model in models.items():
            y = model.conserved(rho, v, T)
            step = classic_rk4(model.rhs, 1e-4)
            count = model.fft_count()
            n_fwd, n_inv = 4 * count["forward"], 4 * count["inverse"]
            f_src, f_dst = transforms.workspace("forward", (count["forward"],))
            i_src, i_dst = transforms.workspace("inverse", (count["inverse"],))
            f_src[...] = rng.standard_normal(f_src.shape)
            spectrum = transforms.forward(f_src[:1]).repeat(count["inverse"], axis=0)

            def forwards():
                for _ in range(4):
                    transforms.forward(f_src, out=f_dst)

            def inverses():  # an inverse destroys its input: refill it, untimed
                took = 0.0
                for _ in range(4):
                    np.copyto(i_src, spectrum)
                    t0 = time.perf_counter()
                    transforms.inverse(i_src, out=i_dst)
                    took += time.perf_counter() - t0
                return took

            t = interleaved({"fwd": forwards, "inv": inverses, "step": lambda: step(y)},
                            args.repeat)
            floor = summed(t["fwd"], t["inv"])
            ratio = per_round(t["step"], floor)
            label = f"{'x'.join(map(str, shape))} {name} ({transforms.name})"
            print(f"{'x'.join(map(str, shape)):>11} {name:>13} {transforms.name:>7} "
                  f"{transforms.threads:>3} {n_fwd + n_inv:>9} "
                  f"{1e3 * Spread.of(t['fwd']).median / n_fwd:8.3f} "
                  f"{1e3 * Spread.of(t['inv']).median / n_inv:8.3f} "
                  f"{1e3 * Spread.of(floor).median:9.2f} {1e3 * Spread.of(t['step']).median:9.2f}"
                  f"  {Spread.of(ratio).text()}", flush=True)
            warnings += warnings_for(f"{label} step/floor", ratio, at_least=1.0)
    for line in warnings:
        print(line)
    print(f"{len(warnings)} warning(s); {args.repeat} interleaved rounds per row")


if __name__ == "__main__":
    main()
