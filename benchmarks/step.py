"""Time one RK4 step of the integral and navier-stokes models beside its FFT floor.

    python benchmarks/step.py [--repeat 5] [--backend NAME] [--quick]

For 2D 256², 3D 64³ and 128³ (``--quick``: the first two), an ideal gas with constant η, ζ, κ,
the gaussian kernel in the continuum quadrature.  The FFT floor of a step is (FFTs per step, the
model's own count) × (time of one single-field forward or inverse transform of the same
backend), all measured in this run; the ratio step/floor says how much the pointwise work and
the stepper add on top of the transforms.
"""
import argparse

import numpy as np

import inthydro
from inthydro.fft import make_transforms
from inthydro.fluid import IdealGas, Transport
from inthydro.models.integral import IntegralModel
from inthydro.models.navier_stokes import NavierStokesModel
from inthydro.stepping import classic_rk4
from timing import best_of


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--repeat", type=int, default=5)
    ap.add_argument("--backend", default=None, help="FFT backend (default: the registry's choice)")
    ap.add_argument("--quick", action="store_true", help="256² and 64³ only")
    args = ap.parse_args()
    shapes = [(256, 256), (64, 64, 64)] + ([] if args.quick else [(128, 128, 128)])
    eos, transport = IdealGas(1.0, 5 / 3), Transport(0.01, 0.005, 0.02)
    print(f"{'grid':>12} {'model':>13} {'backend':>8} {'FFTs/step':>9} {'1 fwd ms':>8} "
          f"{'1 inv ms':>8} {'floor ms':>9} {'step ms':>9} {'step/floor':>10}")
    for shape in shapes:
        d = len(shape)
        grid = inthydro.Grid(shape, 2 * np.pi)
        transforms = make_transforms(shape, args.backend)
        rng = np.random.default_rng(0)
        a = rng.standard_normal(shape)
        ahat = transforms.forward(a)
        t_fwd = best_of(lambda: transforms.forward(a), args.repeat)
        t_inv = best_of(lambda: transforms.inverse(ahat), args.repeat)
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
            floor = n_fwd * t_fwd + n_inv * t_inv
            t_step = best_of(lambda: step(y), args.repeat)
            print(f"{'x'.join(map(str, shape)):>12} {name:>13} {transforms.name:>8} "
                  f"{n_fwd + n_inv:>9} {1e3 * t_fwd:8.3f} {1e3 * t_inv:8.3f} {1e3 * floor:9.2f} "
                  f"{1e3 * t_step:9.2f} {t_step / floor:10.2f}")


if __name__ == "__main__":
    main()
