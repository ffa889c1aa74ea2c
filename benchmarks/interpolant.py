"""Time Interpolant.grad / .div on 2D 1024² and 3D 128³ with every FFT backend.

    python benchmarks/interpolant.py [--repeat 5] [--quick]

Prints one table; ratios are measured in the same run against plain numpy.fft (the `numpy`
backend) and against a bare numpy.fft.rfftn/irfftn pair (the FFT floor of one grad: 1 forward +
d inverse transforms).
"""
import argparse

import numpy as np

import inthydro
from inthydro import fft
from timing import best_of


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--repeat", type=int, default=5)
    ap.add_argument("--quick", action="store_true", help="256² and 64³ instead")
    args = ap.parse_args()
    cases = [(256, 256), (64, 64, 64)] if args.quick else [(1024, 1024), (128, 128, 128)]
    rng = np.random.default_rng(0)
    print(f"{'grid':>12} {'backend':>8} {'threads':>7} {'grad ms':>9} {'div ms':>9} "
          f"{'grad/numpy':>10} {'div/numpy':>10} {'grad/floor':>10}")
    for shape in cases:
        d = len(shape)
        grid = inthydro.Grid(shape, 2 * np.pi)
        a = rng.standard_normal(shape)
        v = rng.standard_normal((d,) + shape)
        ker = inthydro.kernel("gaussian", 0.1)
        ahat = np.fft.rfftn(a)
        floor = best_of(lambda: (np.fft.rfftn(a), [np.fft.irfftn(ahat, s=shape, axes=tuple(range(d))) for _ in range(d)]),
                        args.repeat)
        rows = {}
        for name in fft.backends():
            I = inthydro.Interpolant(grid, ker, backend=name)
            rows[name] = (1 if name == "numpy" else I.transforms.threads, best_of(lambda: I.grad(a), args.repeat),
                          best_of(lambda: I.div(v), args.repeat))
        ref = rows["numpy"]
        for name, (threads, tg, td) in rows.items():
            print(f"{'x'.join(map(str, shape)):>12} {name:>8} {threads:>7} {1e3 * tg:9.2f} {1e3 * td:9.2f} "
                  f"{tg / ref[1]:10.2f} {td / ref[2]:10.2f} {tg / floor:10.2f}")


if __name__ == "__main__":
    main()
