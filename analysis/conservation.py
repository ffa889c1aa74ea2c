"""Exact discrete conservation: drift of mass, momentum and energy against steps, both quadratures.

Nonlinear 2D flow of a van der Waals fluid with η, κ ∝ T^0.7 (the conservation test's flow, run
longer): every term of Eqs. 10–12 is a pair Y I[X] + X I[Y] whose grid sum vanishes because the
interpolant is antisymmetric, so the totals move only by round-off — a random walk of about
ε √(steps) relative drift.
"""
import sys

import numpy as np
import xarray as xr

import inthydro
from common import parse, save
from inthydro.fluid import Transport, VanDerWaals
from inthydro.models.integral import IntegralModel
from inthydro.integrators import classic_rk4


def main(argv=None):
    args = parse("conservation", __doc__.splitlines()[0], argv)
    steps, every = 3000, 30
    grid = inthydro.Grid((32, 24), (2 * np.pi, 1.5 * np.pi))
    X, Y = grid.mesh()
    quads = ["continuum", "lattice"]
    names = ["mass", "momentum_x", "momentum_y", "energy"]
    samples = np.arange(0, steps + 1, every)
    drift = np.zeros((len(quads), len(names), samples.size))
    for q, quad in enumerate(quads):
        interp = inthydro.Interpolant(grid, inthydro.kernel("wendland-c4", 1.2), quad)
        model = IntegralModel(interp, VanDerWaals(1.0, 1.4, a=0.3, b=0.2),
                              Transport(0.05, 0.02, 0.08, 0.7, 1.0))
        rho = 1.0 + 0.2 * np.sin(X) * np.cos(4 * Y / 3)
        v = np.stack([0.3 + 0.2 * np.cos(Y * 4 / 3) + 0 * X, 0.1 + 0.25 * np.sin(X) + 0 * Y])
        T = 1.0 + 0.15 * np.cos(X + 4 * Y / 3)
        y = model.conserved(rho, v, T)
        scale = np.abs(y).reshape(y.shape[0], -1).sum(axis=1) * grid.cell_volume
        totals0 = model.totals(y)
        step = classic_rk4(model.rhs, 0.01)
        for n in range(steps + 1):
            if n % every == 0:
                drift[q, :, n // every] = (model.totals(y) - totals0) / scale
            if n < steps:
                y = step(y)
    ds = xr.Dataset({"drift": (("quadrature", "quantity", "step"), drift,
                               {"long_name": "(total - initial total) / sum |component|", "units": "1"})},
                    coords={"quadrature": quads, "quantity": names, "step": samples})
    ds["max_drift"] = (("quadrature", "quantity"), np.abs(drift).max(axis=2),
                       {"long_name": "largest |drift| over the run", "units": "1"})
    ds.attrs.update(title="Conservation to round-off: drift against steps", dt=0.01,
                    kernel="wendland-c4, r0 = 1.2", grid="32 x 24")

    import matplotlib.pyplot as plt
    fig, axes = plt.subplots(1, 2, figsize=(11, 4), sharey=True)
    eps = np.finfo(float).eps
    for q, ax in enumerate(axes):
        for k, name in enumerate(names):
            ax.semilogy(samples[1:], np.abs(drift[q, k, 1:]) + 1e-20, label=name, lw=1)
        ax.semilogy(samples[1:], eps * np.sqrt(samples[1:]), "k--", lw=0.8, label="ε √steps")
        ax.set_xlabel("step")
        ax.set_title(f"{quads[q]} quadrature")
        ax.set_ylim(1e-19, 1e-12)
    axes[0].set_ylabel("|relative drift|")
    axes[0].legend(fontsize=8)
    fig.tight_layout()
    save(ds, fig, args)
    print("largest drift: " + ", ".join(f"{q} {float(ds.max_drift.sel(quadrature=q).max()):.1e}" for q in quads))
    return ds


if __name__ == "__main__":
    main(sys.argv[1:])
