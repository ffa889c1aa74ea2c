"""r0 → 0 inside Eq. 45's window: Δx < r0 < l, with r0/Δx held fixed as the grid is refined.

The r0 studies of r0_convergence.py keep the grid and shrink r0 below the spacing (r0/Δx from about
1 down to 0.1): the interpolant acts there as a spectral filter of the resolved modes
(docs/theory/interpolant.md#r0-regimes), a test of the integral laws' continuum limit, not of the
paper's discretization.  Here the kernel spans 2 or 4 cells (r0 = 2Δx, 4Δx) on N = 32, 64, 128 — r0
from
0.79 down to 0.098 on the 2π box of the Taylor–Green vortex, whose length scale is l = 1 — in
both quadratures, for three kernels, each run against navier-stokes on the same grid with the
same fixed dt (t = 1).

The continuum quadrature converges as r0² whatever r0/Δx.  The lattice sum adds its quadrature
error, a function of Δx/r0 alone (docs/theory/interpolant.md#lattice-quadrature): at fixed r0/Δx it
does not shrink as the grid is refined, so the lattice scheme converges only while that error stays
below the smoothing error — Eq. 45's "the lattice must be refined faster than the kernel narrows".
"""
import sys
from pathlib import Path

import numpy as np
import xarray as xr

from common import parse, save
from inthydro.study import converge, fit_order

CASE = Path(__file__).resolve().parent.parent / "cases" / "taylor_green_2d.toml"
NS = [32, 64, 128]
CELLS_PER_R0 = [2.0, 4.0]
KERNELS = ["gaussian", "wendland-c4", "exponential"]
QUADRATURES = ["continuum", "lattice"]
SETS = ["time.t_end=1.0", "time.dt=0.005"]


def main(argv=None):
    args = parse("eq45_window", __doc__.splitlines()[0], argv)
    ns = NS
    error = np.full((len(KERNELS), len(QUADRATURES), len(CELLS_PER_R0), len(ns)), np.nan)
    r0 = np.array([[q * 2 * np.pi / n for n in ns] for q in CELLS_PER_R0])
    for j, n in enumerate(ns):
        ds = converge(str(CASE), list(r0[:, j]), ns=[n], kernels=KERNELS, quadratures=QUADRATURES,
                      reference="navier-stokes", overrides=SETS,
                      out=args.out / f"eq45_window_{n}.study.nc", resume=True,
                      log=lambda line: print(f"N = {n}: {line}", flush=True))
        for i, q in enumerate(CELLS_PER_R0):
            error[:, :, i, j] = ds["error_l2_vx"].sel(r0=r0[i, j], n=n).values
    order = np.full(error.shape[:3], np.nan)
    stderr = np.full(error.shape[:3], np.nan)
    for index in np.ndindex(order.shape):
        order[index], stderr[index] = fit_order(r0[index[2]], error[index])
    dims = ("kernel", "quadrature", "cells_per_r0")
    ds = xr.Dataset(
        {"error_l2_vx": (dims + ("n",), error, {"long_name": "L2 error of vx against navier-stokes "
                                                             "at t = 1", "units": "1"}),
         "r0": (("cells_per_r0", "n"), r0, {"long_name": "kernel width", "units": "1"}),
         "order": (dims, order, {"long_name": "fitted order of the error in r0 (r0/dx fixed)",
                                 "units": "1"}),
         "order_stderr": (dims, stderr, {"long_name": "standard error of order", "units": "1"})},
        coords={"kernel": KERNELS, "quadrature": QUADRATURES, "cells_per_r0": CELLS_PER_R0, "n": ns})
    ds.attrs.update(title="r0 -> 0 inside Eq. 45's window (r0/dx fixed), both quadratures")

    import matplotlib.pyplot as plt
    fig, axes = plt.subplots(1, len(KERNELS), figsize=(14, 4.3), sharey=True)
    for ax, kn in zip(axes, KERNELS):
        for q in QUADRATURES:
            for c in CELLS_PER_R0:
                s = ds.sel(kernel=kn, quadrature=q, cells_per_r0=c)
                ax.loglog(s.r0, s.error_l2_vx, marker="o" if q == "continuum" else "s",
                          ls="-" if q == "continuum" else "--",
                          label=f"{q}, r0 = {c:g} dx: {float(s.order):.2f}")
        ax.set_title(kn)
        ax.set_xlabel("r0 (N = " + ", ".join(map(str, ns)) + ")")
        ax.grid(True, which="both", alpha=0.3)
        ax.legend(fontsize=7, title="fitted order", title_fontsize=7)
    axes[0].set_ylabel("L2 error of vx against navier-stokes")
    fig.suptitle("Taylor–Green, r0 -> 0 with r0/dx fixed: inside Eq. 45's window")
    fig.tight_layout()
    save(ds, fig, args)
    for kn in KERNELS:
        print(f"{kn}: orders " + ", ".join(
            f"{q} r0={c:g}dx {float(ds.order.sel(kernel=kn, quadrature=q, cells_per_r0=c)):.2f}"
            for q in QUADRATURES for c in CELLS_PER_R0))
    return ds


if __name__ == "__main__":
    main(sys.argv[1:])
