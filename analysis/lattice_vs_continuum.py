"""Eq. 45 made quantitative: the error of the lattice interpolant against Δx/r0 and r0/l (2D).

The paper's discretization (Sec. III) replaces ∫ dr' by a sum over cells; it converges when
(ΔV)^{1/d} < r0 < l (Eq. 45), l a hydrodynamic length. For a plane wave of wavelength l along x
the lattice interpolant is the multiplier m(k) = Σ_{s≠0} ΔV W(|s|) (s_x/|s|) sin(k s_x) (an
infinite lattice, summed directly here, independent of the FFT path), the continuum one k f̂(k)
and the exact gradient k. Two maps:

- quadrature error |m - k f̂| / |k f̂|: the lattice against the continuum interpolant, a function
  of Δx/r0 (and weakly of r0/l);
- total error |m - k| / k: the lattice interpolant against ∇, which needs both Δx/r0 and r0/l
  small — the region Eq. 45 names.
"""
import sys

import numpy as np
import xarray as xr

import inthydro
from common import parse, save


def lattice_multiplier(ker, dx_over_r0, kr0):
    """m(k) r0 for r0 = 1 on a square lattice of spacing Δx (2D), k along x."""
    dx = dx_over_r0
    reach = int(np.ceil(ker.truncation(2) / dx))
    i = np.arange(-reach, reach + 1) * dx
    X, Y = np.meshgrid(i, i, indexing="ij")
    r = np.hypot(X, Y)
    inside = (r > 0) & (r < ker.truncation(2))
    x, r = X[inside], r[inside]
    w = dx * dx * ker.W(r, 2) * x / r                       # ΔV W ŝ_x
    return np.sin(np.outer(kr0, x)) @ w                     # I[e^{ikx}] = i m e^{ikx}


def main(argv=None):
    args = parse("lattice_vs_continuum", __doc__.splitlines()[0], argv)
    names = ["gaussian", "wendland-c4", "exponential"]
    dx_r0 = np.geomspace(0.1, 2.0, 20)
    r0_l = np.geomspace(0.01, 1.0, 20)
    kr0 = 2 * np.pi * r0_l
    quad = np.zeros((len(names), dx_r0.size, r0_l.size))
    total = np.zeros_like(quad)
    for a, name in enumerate(names):
        ker = inthydro.kernel(name, 1.0)
        cont = kr0 * ker.fhat(kr0, 2)
        for b, h in enumerate(dx_r0):
            m = lattice_multiplier(ker, h, kr0)
            quad[a, b] = np.abs(m - cont) / np.abs(cont)
            total[a, b] = np.abs(m - kr0) / kr0
    dims = ("kernel", "dx_over_r0", "r0_over_l")
    ds = xr.Dataset(
        {"quadrature_error": (dims, quad, {"long_name": "|m_lattice - k fhat| / |k fhat|", "units": "1"}),
         "total_error": (dims, total, {"long_name": "|m_lattice - k| / k", "units": "1"})},
        coords={"kernel": names, "dx_over_r0": dx_r0, "r0_over_l": r0_l})
    ds.attrs.update(title="Eq. 45: lattice interpolant error against dx/r0 and r0/l (2D)")
    # the measured order in dx/r0 of the quadrature error at the smallest r0/l
    orders = {}
    for a, name in enumerate(names):
        e = quad[a, :, 0]
        good = e > 1e-13
        orders[name] = float(np.polyfit(np.log(dx_r0[good][:4]), np.log(e[good][:4]), 1)[0]) \
            if good.sum() >= 2 else np.nan
    ds["quadrature_order"] = (("kernel",), [orders[n] for n in names],
                              {"long_name": "slope of log quadrature error vs log(dx/r0), smallest dx/r0", "units": "1"})

    import matplotlib.pyplot as plt
    from matplotlib.colors import LogNorm
    fig, axes = plt.subplots(2, len(names), figsize=(4.6 * len(names), 8), squeeze=False)
    for a, name in enumerate(names):
        for row, (var, title) in enumerate([("total_error", "|m - k| / k"), ("quadrature_error", "|m - k f̂| / |k f̂|")]):
            ax = axes[row, a]
            z = np.clip(ds[var].values[a].T, 1e-12, 10)
            im = ax.pcolormesh(dx_r0, r0_l, z, norm=LogNorm(1e-8, 1), shading="nearest", cmap="viridis")
            cs = ax.contour(dx_r0, r0_l, z, levels=[1e-3, 1e-2, 1e-1], colors="w", linewidths=0.8)
            ax.clabel(cs, fmt="%.0e", fontsize=7)
            ax.set_xscale("log")
            ax.set_yscale("log")
            ax.set_xlabel("Δx / r0")
            ax.set_ylabel("r0 / l")
            ax.set_title(f"{name}: {title}")
            fig.colorbar(im, ax=ax)
    fig.tight_layout()
    save(ds, fig, args)
    print("order of the quadrature error in dx/r0: " + ", ".join(f"{n} {o:.2f}" for n, o in orders.items()))
    return ds


if __name__ == "__main__":
    main(sys.argv[1:])
