"""Aliasing: how far the pair form (f̂ = 1) and the flux form differ on the grid, with and without
the 2/3 rule, on a random state filling the kept band and along every documented case.

With the `spectral` kernel the integral laws in pair form and the navier-stokes reference in flux
form are the same equations (the pair identity); on a grid they differ only by how their products
alias (docs/theory/laws.md#reference).  The 2/3 rule removes that difference for quadratic products,
but v = j/ρ, T(ρ, e), a van der Waals pressure and the energy fluxes are not quadratic: a residual
remains wherever the state has energy near the cut-off.  Measured here as

    residual = ‖(R_pair − R_flux)/s‖ / ‖R_flux/s‖

over all components of the tendency R, each scaled by its natural size s (mean ρ for ρ, mean ρ
times the mean sound speed for j, mean e for e, so that they count alike), (1) on random states
whose modes fill the kept band (|m_a| < N/3), with relative variations of ρ and T of 10 % and
30 %, and (2) on the states each shipped case goes through (run as shipped, to t_end, at its
frames), both models plain and both dealiased.  The largest residual along a case is the floor below which an
r0 study of that case against navier-stokes cannot go.
"""
import sys
from pathlib import Path

import numpy as np
import xarray as xr

import inthydro
from common import parse, save
from inthydro.cases import build, load
from inthydro.models.integral import IntegralModel
from inthydro.models.navier_stokes import NavierStokesModel

CASES = Path(__file__).resolve().parent.parent / "cases"
NAMES = ["sound_wave_1d", "vdw_sound_wave_1d", "shear_wave_2d", "heat_pulse_2d", "taylor_green_2d",
         "kelvin_helmholtz_2d", "taylor_green_3d"]
SEEDS = 8


def residual(pair, flux, y):
    """‖(R_pair − R_flux)/s‖ / ‖R_flux/s‖ at state y, s the natural size of each component."""
    rho, _, T = flux.primitives(y)
    d = flux.ndim
    s = np.array([rho.mean()] + [rho.mean() * flux.eos.sound_speed(rho, T).mean()] * d
                 + [y[d + 1].mean()]).reshape((-1,) + (1,) * d)
    want = flux.rhs(y) / s
    return float(np.linalg.norm(pair.rhs(y) / s - want) / np.linalg.norm(want))


def models(grid, eos, transport, dealias):
    """The pair form with f̂ = 1 and the flux form on one grid and one set of transforms."""
    interp = inthydro.Interpolant(grid, inthydro.kernel("spectral", 1.0), dealias=dealias)
    return (IntegralModel(interp, eos, transport),
            NavierStokesModel(grid, eos, transport, transforms=interp.transforms, dealias=dealias))


AMPLITUDES = (0.1, 0.3)


def random_band(n, seeds, amplitude):
    """Residuals of the dealiased forms on random 2D states filling the kept band, n² cells,
    with ρ and T varying by ``amplitude`` (relative) and v by 0.3 c."""
    case, _ = load(CASES / "taylor_green_2d.toml", [f"grid.shape=[{n}, {n}]"])
    run = build(case)
    pair, flux = models(run.grid, run.model.eos, run.model.transport, dealias=True)
    out = []
    for seed in range(seeds):
        rng = np.random.default_rng(seed)
        mask = run.grid.dealias_mask
        F = pair.transforms

        def field(scale):
            noise = F.forward(rng.standard_normal(run.grid.shape)) * mask
            a = F.inverse(noise)
            return scale * a / np.abs(a).max()

        rho = 1.0 + field(amplitude)
        v = np.stack([field(0.3 * np.sqrt(5 / 3)) for _ in range(2)])
        T = 1.0 + field(amplitude)
        y = pair.project(pair.conserved(rho, v, T))
        out.append(residual(pair, flux, y))
    return np.array(out)


def along_case(name):
    """The largest residual, plain and dealiased, over the frames of a shipped case."""
    case, _ = load(CASES / f"{name}.toml")
    run = build(case)
    grid, eos, tr = run.grid, run.model.eos, run.model.transport
    forms = {dealias: models(grid, eos, tr, dealias) for dealias in (False, True)}
    worst = {False: 0.0, True: 0.0}
    y, t, step = run.state, 0.0, 0
    for target in run.times:
        if target > t:
            y, step = run.simulation.advance(y, t, target, step)
            t = target
        for dealias, (pair, flux) in forms.items():
            worst[dealias] = max(worst[dealias], residual(pair, flux, pair.project(y)))
    return worst[False], worst[True], grid.shape


def main(argv=None):
    args = parse("aliasing", __doc__.splitlines()[0], argv)
    band = np.stack([random_band(32, SEEDS, a) for a in AMPLITUDES])
    names = NAMES
    plain, dealiased, cells = [], [], []
    for name in names:
        a, b, shape = along_case(name)
        plain.append(a)
        dealiased.append(b)
        cells.append("x".join(map(str, shape)))
        print(f"{name} ({cells[-1]}): plain {a:.2e}, dealiased {b:.2e}", flush=True)
    ds = xr.Dataset(
        {"band_residual": (("amplitude", "seed"), band,
                           {"long_name": "pair vs flux residual, dealiased, random state filling "
                                         "the kept band (32^2)", "units": "1"}),
         "case_residual": (("case", "dealias"), np.stack([plain, dealiased], axis=1),
                           {"long_name": "largest pair vs flux residual along the case", "units": "1"}),
         "cells": (("case",), cells, {"long_name": "the case's grid"})},
        coords={"amplitude": list(AMPLITUDES), "seed": np.arange(band.shape[1]), "case": names,
                "dealias": [False, True]})
    ds.attrs.update(title="Aliasing: pair form (f = 1) against flux form, plain and 2/3-dealiased")

    import matplotlib.pyplot as plt
    fig, axes = plt.subplots(1, 2, figsize=(12, 4.3), gridspec_kw={"width_ratios": [1, 2.2]})
    for a, row in zip(AMPLITUDES, band):
        axes[0].plot(row * 100, "o", label=f"ρ, T vary by {a:.0%}")
    axes[0].legend(fontsize=8)
    axes[0].set_xlabel("random state (seed)")
    axes[0].set_ylabel("residual [%]")
    axes[0].set_title("dealiased, random state filling the kept band")
    x = np.arange(len(names))
    axes[1].bar(x - 0.2, np.maximum(plain, 1e-17), 0.4, label="plain")
    axes[1].bar(x + 0.2, np.maximum(dealiased, 1e-17), 0.4, label="2/3-dealiased")
    axes[1].set_yscale("log")
    axes[1].set_xticks(x, [f"{n.replace('_', ' ')}\n{c}" for n, c in zip(names, cells)],
                       fontsize=7, rotation=25, ha="right")
    axes[1].set_ylabel("largest residual along the case")
    axes[1].legend()
    axes[1].set_title("the shipped cases, run as shipped")
    fig.tight_layout()
    save(ds, fig, args)
    for a, row in zip(AMPLITUDES, band):
        print(f"random band (32^2, dealiased, rho and T vary by {a:.0%}): residual "
              f"{row.min():.4f} to {row.max():.4f}")
    return ds


if __name__ == "__main__":
    main(sys.argv[1:])
