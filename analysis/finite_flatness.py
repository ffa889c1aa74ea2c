"""How flat the shipped finite-amplitude case's structure factors are in k: eight independent
seeds of cases/equilibrium_fluctuations_finite_2d.toml (32², r0 = Δx, isothermal, Hamiltonian
form, 5 % cell rms, t = 1000 after a discard of 20), each shell's S over the Gibbs value
(:func:`inthydro.fluctuations.gibbs.isothermal_cell`) times the stepper's linear Δt prediction,
averaged over the seeds with the error of their scatter (independent runs: no estimate of a
correlation time enters), and the change of S from k = 0 to the largest shell fitted by weighted
least squares, ``S/S_Gibbs − 1 = a + b |k|`` (docs/results.md, ``finite_amplitude``).

About 4 minutes on 2 cores: its record is kept in analysis/records/finite_flatness.nc
(``--out analysis/records``); tests/test_finite_amplitude.py asserts docs/results.md's numbers
from it.
"""
import sys
from multiprocessing import Pool
from pathlib import Path

import numpy as np
import xarray as xr

from common import parse, save
from finite_amplitude import DISCARD, Shells, linear_prediction
from inthydro.cases import build, load
from inthydro.fluctuations.gibbs import isothermal_cell
from inthydro.fluctuations.modes import LinearFluctuations

CASE = Path(__file__).resolve().parent.parent / "cases" / "equilibrium_fluctuations_finite_2d.toml"
SEEDS = [21, 22, 23, 24, 25, 26, 27, 28]
FIELDS = ["rho", "v"]


def measure(seed):
    """One seed's time-averaged S/(Gibbs × linear) per shell (shell 0: all k), ρρ and vv."""
    run = build(load(CASE, [f"fluctuations.seed={seed}"])[0])
    model, grid = run.model, run.grid
    kB = run.case["fluctuations"]["boltzmann"]
    modes = LinearFluctuations(model, kB, 1.0, 1.0)
    eq = np.diag(modes.covariance)
    shells = Shells(grid)
    n = len(shells.shells) + 1
    gibbs = isothermal_cell(kB, grid.cell_volume, modes.dP_drho, ndim=grid.ndim)
    linear = linear_prediction(model, modes, shells, run.simulation.dt)[:2, :n]
    sums, frames = np.zeros((2, n)), 0
    y, t, step = run.state, run.times[0], 0
    for target in run.times[1:]:
        y, step = run.simulation.advance(y, t, target, step)
        t = target
        if t >= run.times[0] + DISCARD:
            rho, v, _ = model.primitives(y)
            sums[0] += shells.means(rho, eq[0])[:n]
            sums[1] += 0.5 * (shells.means(v[0], eq[1]) + shells.means(v[1], eq[2]))[:n]
            frames += 1
    out = sums / frames / (linear * np.array(gibbs)[:, None]) - 1
    print(f"seed {seed}: all-k rho {100 * out[0, 0]:+.2f} %, v {100 * out[1, 0]:+.2f} %", flush=True)
    return out, shells.shells, shells.count


def fit(k, y, e):
    """Weighted least squares ``y = a + b k``: ``(a, b, σ_a, σ_b, χ²/dof)``."""
    A = np.stack([np.ones_like(k), k], axis=1) / e[:, None]
    cov = np.linalg.inv(A.T @ A)
    a, b = cov @ (A.T @ (y / e))
    chi2 = float(np.sum(((y - a - b * k) / e) ** 2) / (k.size - 2))
    return a, b, np.sqrt(cov[0, 0]), np.sqrt(cov[1, 1]), chi2


def main(argv=None):
    args = parse("finite_flatness", __doc__.splitlines()[0], argv)
    with Pool(2) as pool:
        results = pool.map(measure, SEEDS, chunksize=1)
    values = np.array([r[0] for r in results])                 # (seed, field, shell)
    shells, count = results[0][1], results[0][2]
    ds = xr.Dataset(coords={"seed": SEEDS, "field": FIELDS, "shell": np.concatenate([[0], shells])})
    ds["excess"] = (("seed", "field", "shell"), values,
                    {"long_name": "S/(Gibbs x linear dt prediction) - 1 of each seed's run"})
    ds["modes"] = ("shell", np.concatenate([[count.sum()], count]))
    mean = values.mean(axis=0)
    err = values.std(axis=0, ddof=1) / np.sqrt(len(SEEDS))
    ds["mean"] = (("field", "shell"), mean)
    ds["stderr"] = (("field", "shell"), err)
    k = shells.astype(float)
    for i, f in enumerate(FIELDS):
        a, b, sa, sb, chi2 = fit(k, mean[i, 1:], err[i, 1:])
        ds.attrs.update({f"{f}_change": b * k.max(), f"{f}_change_err": sb * k.max(),
                         f"{f}_offset": a, f"{f}_offset_err": sa, f"{f}_chi2": chi2})
        print(f"{f}: all-k {100 * mean[i, 0]:+.3f} ± {100 * err[i, 0]:.3f} %, change over k "
              f"{100 * b * k.max():+.2f} ± {100 * sb * k.max():.2f} %, chi2/dof {chi2:.2f}")
    ds.attrs.update(t_end=1000.0, discard=DISCARD, k_max=float(k.max()))

    import matplotlib.pyplot as plt
    fig, ax = plt.subplots(figsize=(6, 4))
    for i, f in enumerate(FIELDS):
        ax.errorbar(k + 0.1 * i, 100 * mean[i, 1:], 100 * err[i, 1:], fmt="o", ms=3, capsize=2,
                    label=f"S_{f}{f}")
        b = ds.attrs[f"{f}_change"] / k.max()
        ax.plot(k, 100 * (ds.attrs[f"{f}_offset"] + b * k), color=f"C{i}", lw=0.8)
    ax.axhline(0.0, color="k", lw=0.6)
    ax.set_xlabel("|k| shell")
    ax.set_ylabel("S / (Gibbs × linear Δt prediction) − 1 (%)")
    ax.set_title(f"equilibrium_fluctuations_finite_2d, {len(SEEDS)} seeds", fontsize=8)
    ax.legend(fontsize=7)
    fig.tight_layout()
    save(ds, fig, args)


if __name__ == "__main__":
    sys.exit(main())
