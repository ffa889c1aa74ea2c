"""Dispersion of the integral laws: k_eff = k f̂(k) per kernel, the sound speed and damping of
the linear modes against k, and the modes a grid cannot see.

Linearized about rest (docs/theory/laws.md#linear-modes), every gradient acts as k_eff = k f̂(k):
the sound modes travel at Im λ / k and decay at -Re λ, with λ the eigenvalues of the longitudinal
matrix M(k_eff) (ideal gas, γ = 5/3, ρ0 = T0 = R = 1, η = 0.01, κ = 0.015, in units of r0 and the
sound speed c). Where f̂ = 0 a mode is frozen (k_eff = 0: it neither travels nor diffuses); where f̂
< 0 it travels backwards, while its damping, ∝ k_eff², stays positive. The exponential kernel's
k_eff rises monotonically to 1/r0 in 2D (f̂ = (1 + k²r0²)^(-1/2)): every short wave travels at about
c/(k r0) and is barely damped.
"""
import sys

import numpy as np
import xarray as xr

import inthydro
from common import parse, save
from inthydro.models import linear

FLUID = dict(rho0=1.0, T0=1.0, gas_constant=1.0, gamma=5 / 3, viscosity=0.01, bulk_viscosity=0.0,
             conductivity=0.015)


def main(argv=None):
    args = parse("dispersion", __doc__.splitlines()[0], argv)
    names = [k for k in inthydro.kernels() if k != "spectral"]
    kr0 = np.linspace(0.0, 30.0, 1201)[1:]
    c = np.sqrt(FLUID["gamma"])
    keff = np.zeros((len(names), 3, kr0.size))
    speed = np.zeros((len(names), 3, kr0.size))
    damping = np.zeros((len(names), 3, kr0.size))
    zero = np.full((len(names), 3), np.nan)
    lobe_min = np.full((len(names), 3), np.nan)
    lobe_at = np.full((len(names), 3), np.nan)
    for i, name in enumerate(names):
        ker = inthydro.kernel(name, 1.0)            # r0 = 1: k in units of 1/r0
        for j, d in enumerate((1, 2, 3)):
            keff[i, j] = kr0 * ker.fhat(kr0, d)
            for n, ke in enumerate(keff[i, j]):
                lam = np.linalg.eigvals(linear.longitudinal_matrix(ke, **FLUID))
                # the branch that runs forward (λ ≈ -i c k_eff in e^{ikx + λt}) at small k
                sound = lam[np.argmin(np.abs(lam + 1j * c * ke))]
                speed[i, j, n] = -sound.imag / kr0[n] / c
                damping[i, j, n] = -sound.real
            z, _, lobe = ker.fhat_zero(d, float(kr0[-1]))
            zero[i, j] = np.nan if z is None else z
            if lobe is not None:
                lobe_at[i, j], lobe_min[i, j] = lobe
    dims = ("kernel", "d", "kr0")
    ds = xr.Dataset(
        {"k_eff": (dims, keff, {"long_name": "effective wavenumber k fhat(k) (units of 1/r0)", "units": "1"}),
         "phase_speed": (dims, speed, {"long_name": "sound phase speed / c", "units": "1"}),
         "damping": (dims, damping, {"long_name": "sound damping rate -Re(lambda)", "units": "1"}),
         "first_zero": (("kernel", "d"), zero, {"long_name": "first zero of fhat, k r0", "units": "1"}),
         "lobe_min": (("kernel", "d"), lobe_min, {"long_name": "most negative fhat", "units": "1"}),
         "lobe_at": (("kernel", "d"), lobe_at, {"long_name": "k r0 of the most negative fhat", "units": "1"}),
         "k_eff_max": (("kernel", "d"), keff.max(axis=2), {"long_name": "max k fhat(k) (1/r0)", "units": "1"}),
         "k_at_max": (("kernel", "d"), kr0[keff.argmax(axis=2)], {"long_name": "k r0 of max k_eff", "units": "1"})},
        coords={"kernel": names, "d": [1, 2, 3], "kr0": kr0})
    # a grid of spacing Δx carries k up to π/Δx along an axis (√d π/Δx on the diagonal): with
    # r0/Δx cells per r0 it holds a mode at the first zero of f̂ when zero < √d π r0/Δx
    r0_dx = np.array([1.0, 2.0, 4.0, 8.0])
    reach = np.sqrt(np.array([1.0, 2.0, 3.0]))[:, None] * np.pi * r0_dx[None, :]
    frozen = np.where(np.isfinite(zero)[:, :, None], zero[:, :, None] < reach[None], False)
    ds["grid_max_kr0"] = (("d", "r0_over_dx"), reach,
                          {"long_name": "largest |k| r0 on a grid with r0/dx cells per r0", "units": "1"})
    ds["grid_has_frozen_mode"] = (("kernel", "d", "r0_over_dx"), frozen.astype("i1"),
                                  {"long_name": "1 where the grid holds a mode at a zero of fhat "
                                   "(k_eff = 0: invisible to the equations)", "units": "1"})
    ds = ds.assign_coords(r0_over_dx=r0_dx)
    ds.attrs.update(title="Dispersion of the integral laws: k_eff, sound speed and damping",
                    fluid=str(FLUID))

    import matplotlib.pyplot as plt
    fig, axes = plt.subplots(1, 3, figsize=(15, 4.3))
    for i, name in enumerate(names):
        axes[0].plot(kr0, keff[i, 1], label=name)
        axes[1].plot(kr0, speed[i, 1], label=name)
        axes[2].semilogy(kr0, np.maximum(damping[i, 1], 1e-12), label=name)
    axes[0].plot(kr0, kr0, "k:", lw=0.8, label="k (Navier-Stokes)")
    for q in r0_dx:   # the largest |k| r0 along an axis of a grid with q cells per r0
        if np.pi * q <= kr0[-1]:
            for ax in axes[:2]:
                ax.axvline(np.pi * q, color="0.6", lw=0.6, ls="--")
            axes[0].text(np.pi * q, 3.85, f" r0/Δx = {q:g}", fontsize=7, color="0.4")
    axes[0].set_ylim(-0.5, 4)
    axes[0].axhline(0, color="k", lw=0.5)
    axes[1].axhline(0, color="k", lw=0.5)
    for ax, title in zip(axes, ["k_eff r0 = k r0 fhat(k)", "sound phase speed / c", "sound damping rate"]):
        ax.set_xlabel("k r0")
        ax.set_title(title + " (d = 2)")
    axes[0].legend(fontsize=7)
    fig.tight_layout()
    save(ds, fig, args)
    frozen_names = [n for n in names if ds.grid_has_frozen_mode.sel(kernel=n).any()]
    print("kernels with a frozen grid mode at r0/dx <= 8: " + (", ".join(frozen_names) or "none"))
    print("max k_eff r0 (d = 2): " + ", ".join(f"{n} {v:.3f} at k r0 = {a:.2f}" for n, v, a in
                                               zip(names, ds.k_eff_max.sel(d=2).values, ds.k_at_max.sel(d=2).values)))
    return ds


if __name__ == "__main__":
    main(sys.argv[1:])
