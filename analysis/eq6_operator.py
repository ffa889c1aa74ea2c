"""Eq. 6 by operator: the measured c2 of every kernel in 1, 2, 3 D against the predicted one.

On a periodic grid, A = sin(k·x) along the diagonal; the continuum interpolant gives
I[A] - ∇A = c2 r0² ∇∇²A + O(r0⁴ ∇⁵). The ratio q(k r0) = (I[A] - ∇A) / (r0² ∇∇²A) is measured on
the grid for several k r0 and extrapolated to k r0 → 0 by a fit q = c2 + b (k r0)² + c (k r0)⁴; the
prediction is c2 = M3 / (2d(d+2)) from the kernel's moments (Eq. 2).
"""
import sys

import numpy as np
import xarray as xr

import inthydro
from common import parse, save


def measure(name, d, kr0s, n):
    grid = inthydro.Grid((n,) * d, 2 * np.pi)
    X = grid.mesh(sparse=False)
    ratios = []
    for kr0 in kr0s:
        m = 1                                        # one wavelength along each axis
        r0 = kr0 / (m * np.sqrt(d))                  # |k| = m sqrt(d)
        interp = inthydro.Interpolant(grid, inthydro.kernel(name, r0))
        phase = sum(m * x for x in X)
        A = np.sin(phase)
        grad = np.stack([m * np.cos(phase)] * d)     # ∇A
        k2 = d * m * m
        lap_grad = -k2 * grad                        # ∇∇²A
        err = interp.grad(A) - grad
        ratios.append(float(np.sum(err * lap_grad) / np.sum(lap_grad * lap_grad)) / r0**2)
    return np.array(ratios)


def main(argv=None):
    args = parse("eq6_operator", __doc__.splitlines()[0], argv)
    names = [k for k in inthydro.kernels() if k != "spectral"]
    kr0s = np.array([0.025, 0.05, 0.1, 0.15, 0.2])
    n = 16
    ratio = np.full((len(names), 3, len(kr0s)), np.nan)
    measured = np.full((len(names), 3), np.nan)
    predicted = np.full((len(names), 3), np.nan)
    for i, name in enumerate(names):
        for j, d in enumerate((1, 2, 3)):
            ratio[i, j] = measure(name, d, kr0s, n)
            fit = np.polyfit(kr0s**2, ratio[i, j], 2)   # c2 + b (k r0)² + c (k r0)⁴
            measured[i, j] = fit[-1]
            predicted[i, j] = inthydro.kernel(name, 1.0).c2(d)
    ds = xr.Dataset(
        {"ratio": (("kernel", "d", "kr0"), ratio, {"long_name": "(I[A] - grad A)/(r0^2 grad lap A)", "units": "1"}),
         "c2_measured": (("kernel", "d"), measured, {"long_name": "c2 extrapolated to k r0 -> 0", "units": "1"}),
         "c2_predicted": (("kernel", "d"), predicted, {"long_name": "c2 = M3/(2d(d+2))", "units": "1"})},
        coords={"kernel": names, "d": [1, 2, 3], "kr0": kr0s})
    ds["relative_difference"] = (("kernel", "d"), (measured - predicted) / predicted,
                                 {"long_name": "(measured - predicted)/predicted", "units": "1"})
    ds.attrs.update(title="Eq. 6 by operator: measured and predicted c2", grid_cells_per_axis=n)

    import matplotlib.pyplot as plt
    fig, (a, b) = plt.subplots(1, 2, figsize=(11, 4.2))
    for j, d in enumerate((1, 2, 3)):
        a.scatter(predicted[:, j], measured[:, j], label=f"d = {d}", marker="os^"[j])
    lim = [0, 1.05 * np.nanmax(predicted)]
    a.plot(lim, lim, "k--", lw=0.8)
    a.set_xlabel("predicted c2 = M3/(2d(d+2))")
    a.set_ylabel("measured c2 (k r0 -> 0)")
    a.set_title("Eq. 6: c2 of every kernel")
    a.legend()
    for i, name in enumerate(names):
        b.semilogy(np.arange(3) + 1, np.abs(ds.relative_difference.values[i]) + 1e-17, marker="o", label=name)
    b.set_xticks([1, 2, 3])
    b.set_xlabel("d")
    b.set_ylabel("|measured - predicted| / predicted")
    b.legend(fontsize=7)
    fig.tight_layout()
    save(ds, fig, args)
    worst = float(np.nanmax(np.abs(ds.relative_difference.values)))
    print(f"largest relative difference of c2: {worst:.2e}")
    return ds


if __name__ == "__main__":
    main(sys.argv[1:])
