"""Eq. 6 in nonlinear flow: the integral solution approaches navier-stokes as r0², every kernel.

Two 2D flows, each run with the integral laws at four r0 and with the reference on the same grid,
same fixed dt and stepper (so that the models differ only in the operator):
- Taylor–Green (box 2π, Mach 0.3, η = 0.02, κ = 0.03), N = 32, t = 1;
- Kelvin–Helmholtz (unit box, two layers of thickness 0.05, Mach 0.27), N = 64, t = 0.5, both
  models 2/3-dealiased: this flow is not resolved to round-off at N = 64, and without dealiasing
  the pair form and the flux form differ by their aliasing, an r0-independent floor (about 1e-4
  in the L2 error of vx) that hides the r0² law below r0 ≈ 0.005.
The fitted order of the L2 error in r0 should be 2, and the error constant should scale with the
kernel's c2 (Eq. 6): error / (c2 r0²) about the same for every kernel.

Both studies keep the grid and shrink r0 below the spacing (``cells_per_r0`` = r0/Δx from 1.02 to
0.13 and from 0.64 to 0.08): the interpolant is then a spectral filter of the resolved modes
(docs/theory/interpolant.md#r0-regimes), which tests the continuum limit of the integral laws, not
the paper's discretization; eq45_window.py stays inside Eq. 45's window.
"""
import sys
from pathlib import Path

import numpy as np
import xarray as xr

import inthydro
from common import parse, save
from inthydro.cases import load
from inthydro.study import converge

CASES = Path(__file__).resolve().parent.parent / "cases"

FLOWS = {
    "taylor_green": dict(case="taylor_green_2d.toml", r0=[0.2, 0.1, 0.05, 0.025], n=32,
                         sets=["time.t_end=1.0", "time.dt=0.01"]),
    "kelvin_helmholtz": dict(case="kelvin_helmholtz_2d.toml", r0=[0.01, 0.005, 0.0025, 0.00125],
                             n=64, sets=["time.t_end=0.5", "time.dt=5e-4", "initial.thickness=0.05",
                                         "model.dealias=true"]),
}


def main(argv=None):
    args = parse("r0_convergence", __doc__.splitlines()[0], argv)
    kernels = [k for k in inthydro.kernels() if k != "spectral"]
    parts = []
    for flow, spec in FLOWS.items():
        ds = converge(str(CASES / spec["case"]), spec["r0"], ns=[spec["n"]], kernels=kernels,
                      reference="navier-stokes", overrides=spec["sets"],
                      out=args.out / f"r0_convergence_{flow}.study.nc", resume=True,
                      log=lambda line: print(f"{flow}: {line}", flush=True))
        dx = min(load(CASES / spec["case"], spec["sets"])[0]["grid"]["length"]) \
            / spec["n"]
        ds = ds.isel(quadrature=0, n=0, drop=True)
        ds["cells_per_r0"] = ("r0", ds.r0.values / dx, {"long_name": "r0 / dx", "units": "1"})
        ds = ds.assign_coords(r0_index=("r0", np.arange(ds.sizes["r0"]))).swap_dims(r0="r0_index")
        ds = ds.rename(r0="r0_value").drop_vars("r0_index")
        parts.append(ds.expand_dims(flow=[flow]))
    ds = xr.concat(parts, dim="flow", combine_attrs="drop_conflicts", join="outer", coords="different")
    c2 = np.array([inthydro.kernel(k, 1.0).c2(2) for k in kernels])
    ds["c2"] = (("kernel",), c2, {"long_name": "c2 of Eq. 6 (d = 2)", "units": "1"})
    ds["scaled_error"] = ds["error_l2_vx"] / (ds["c2"] * ds["r0_value"] ** 2)
    ds["scaled_error"].attrs = {"long_name": "L2 error of vx / (c2 r0^2)", "units": "1"}
    ds.attrs.update(title="r0 -> 0: integral against navier-stokes, order 2, every kernel")

    import matplotlib.pyplot as plt
    fig, axes = plt.subplots(2, 2, figsize=(11, 8.5))
    for col, flow in enumerate(FLOWS):
        sub = ds.sel(flow=flow)
        for kn in kernels:
            s = sub.sel(kernel=kn)
            order = float(s["order_r0_l2_vx"])
            axes[0, col].loglog(s.r0_value, s.error_l2_vx, marker="o", label=f"{kn}: {order:.2f}")
            axes[1, col].semilogx(s.r0_value, s.scaled_error, marker="o", label=kn)
        axes[0, col].set_title(f"{flow.replace('_', '-')}: L2 error of vx vs navier-stokes")
        axes[0, col].legend(fontsize=7, title="fitted order", title_fontsize=7)
        axes[1, col].set_title("error / (c2 r0²): Eq. 6's constant")
        for row in (0, 1):
            axes[row, col].set_xlabel("r0")
            axes[row, col].grid(True, which="both", alpha=0.3)
    fig.tight_layout()
    save(ds, fig, args)
    for flow in FLOWS:
        orders = ds["order_r0_l2_vx"].sel(flow=flow).values.ravel()
        q = ds["cells_per_r0"].sel(flow=flow).values
        print(f"{flow} (r0/dx from {q[0]:.2f} to {q[-1]:.2f}): orders "
              + ", ".join(f"{k} {o:.3f}" for k, o in zip(kernels, orders)))
    return ds


if __name__ == "__main__":
    main(sys.argv[1:])
