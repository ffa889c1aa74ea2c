"""Structure factors of the fluctuating equations in equilibrium: static S/S_eq flat in |k| for
every kernel and the reference, and the density's S(k, ω) at three k with the smoothed and the
unsmoothed predictions (docs/theory/fluctuations.md).

All runs are the case equilibrium_fluctuations_2d (ideal gas, γ = 5/3, η = 0.045, κ = 0.1,
k_B = 1e-6, the exact Ornstein-Uhlenbeck update from an equilibrium start), recorded in memory.
Static: 32² cells, 1001 frames 2 apart, k_B = 1e-8, the integral model with the exponential, gaussian and
Wendland C4 kernels at r0 = 0.42 and the navier-stokes reference; S/S_eq of ρ, v_x, v_y, T on
the |k| shells, S_eq = ρ0 k_B T0/c_T², k_B T0/ρ0, k_B T0²/(ρ0 c_v). Dynamic: the case as shipped
(12², gaussian r0 = 0.42) for t = 4000, 16 blocks, Welch segments of 250 frames; the lines
fitted by their expected Welch estimate (fluctuations.dynamic) with jackknife errors, at
|k|² = 5, 10, 25 (4, 4, 6 independent modes).
"""
import math
import sys
from pathlib import Path

import numpy as np
import xarray as xr

from common import parse, save
from inthydro.cases import build, load
from inthydro.fluctuations import dynamic as dy
from inthydro.fluctuations.modes import LinearFluctuations
from inthydro.fluctuations.structure import static_structure

CASE = Path(__file__).resolve().parent.parent / "cases" / "equilibrium_fluctuations_2d.toml"
MODELS = ["exponential", "gaussian", "wendland-c4", "navier-stokes"]
FIELDS = ["rho", "vx", "vy", "T"]
#: k_B = 1e-8: the OU update evolves the conserved amplitudes exactly, but v = j/ρ and T(ρ, e) of
#: the frames are nonlinear in them, which biases S_vv and S_TT by O(k_B/(ΔV ρ0 c²)): 0.8 % at
#: k_B = 1e-4 on 32² cells (the case's former k_B), 1e-6 % here; generator = pcg64: the chunked
#: PCG64 streams, whose realizations docs/results.md quotes, bit for bit (the default
#: counter-based normals draw others of the same statistics)
STATIC = ["grid.shape=[32, 32]", "time.t_end=2000.0", "time.dt=2.0", "output.every=2.0",
          "fluctuations.boltzmann=1e-8", "fluctuations.generator=pcg64"]
#: a shell enters the statistics when the run is this many of its slowest decay times long
RELAXED = 50.0
GROUPS = {5: [(1, 2), (2, 1), (1, -2), (2, -1)],
          10: [(1, 3), (3, 1), (1, -3), (3, -1)],
          25: [(5, 0), (0, 5), (3, 4), (4, 3), (3, -4), (4, -3)]}
T_END, BLOCKS, SEGMENT = 4000.0, 16, 250
LINES = ["S", "thermal", "frequency", "damping", "ratio"]


def static_run(name, seed):
    sets = STATIC + [f"fluctuations.seed={seed}"]
    sets += ["model.equations=navier-stokes"] if name == "navier-stokes" else [f"kernel.name={name}"]
    run = build(load(CASE, sets)[0])
    S = static_structure(dy.record(run, FIELDS), per_mode=False)
    modes = LinearFluctuations(run.model, run.case["fluctuations"]["boltzmann"], 1.0, 1.0)
    eq = np.diag(modes.covariance)
    return S, dict(zip(FIELDS, eq)), slowest_rate(run.model, modes, S)


def slowest_rate(model, modes, S):
    """Per shell, the slowest decay rate of its grid modes, min −Re λ of L(m) over their |k|
    (m = k f̂(k) for the integral model, k for the reference)."""
    fhat = (lambda k: 1.0) if model.interp is None else \
        (lambda k: float(model.interp.kernel.fhat(np.array([k]), 2)[0]))
    n, length = model.grid.shape[0], model.grid.length[0]
    labels = np.arange(-(n // 2) + 1, n // 2)           # the Nyquist modes are in no shell
    dk = 2 * np.pi / length
    kmag = np.unique(np.round(np.hypot(*np.meshgrid(labels, labels)).ravel(), 12)) * dk
    rates = []
    for lo, hi in zip(S.k_lower.values, S.k_upper.values):
        ks = kmag[(kmag >= lo) & (kmag < hi)]
        rates.append(min(float(np.min(-np.linalg.eigvals(
            dy.drift_at(modes, np.array([k * fhat(k), 0.0]))).real)) for k in ks))
    return np.array(rates)


def main(argv=None):
    args = parse("structure_factors", __doc__.splitlines()[0], argv)
    shells = None
    ratio, ratio_err, relaxed = [], [], []
    t_run = float(load(CASE, STATIC)[0]["time"]["t_end"])
    for i, name in enumerate(MODELS):
        S, eq, rate = static_run(name, seed=20 + i)
        relaxed.append(rate * t_run >= RELAXED)
        if shells is None:
            shells = S.k.values
        ratio.append([S[f"S_{f}_{f}"].values / eq[f] for f in FIELDS])
        ratio_err.append([S[f"S_{f}_{f}_stderr"].values / eq[f] for f in FIELDS])
    ratio, ratio_err, relaxed = np.array(ratio), np.array(ratio_err), np.array(relaxed)
    z = (ratio - 1) / ratio_err
    used = np.broadcast_to(relaxed[:, None, :], z.shape)
    ds = xr.Dataset(
        {"static_ratio": (("model", "field", "k"), ratio,
                          {"long_name": "S_AA / S_eq on the |k| shells", "units": "1"}),
         "static_ratio_stderr": (("model", "field", "k"), ratio_err,
                                 {"long_name": "standard error of static_ratio", "units": "1"}),
         "static_z": (("model", "field", "k"), z, {"long_name": "(S/S_eq - 1)/stderr", "units": "1"}),
         "relaxed": (("model", "k"), relaxed.astype("i1"),
                     {"long_name": f"1 where the run is >= {RELAXED:g} slowest decay times of "
                                   "the shell (a time average of the others is not the "
                                   "ensemble's)", "units": "1"})},
        coords={"model": MODELS, "field": FIELDS, "k": shells})

    run = build(load(CASE, [f"time.t_end={T_END}", "fluctuations.generator=pcg64"])[0])
    kernel = run.model.interp.kernel
    modes = LinearFluctuations(run.model, run.case["fluctuations"]["boltzmann"], 1.0, 1.0)
    keys = list(GROUPS)
    kk = np.sqrt(np.array(keys, dtype=float))
    m = kk * kernel.fhat(kk, 2)
    guesses = {key: dy.landau_placzek(modes, mm) for key, mm in zip(keys, m)}
    fits = dy.fit_mode_groups(dy.record(run), GROUPS, BLOCKS, SEGMENT, guesses)
    dt = float(run.case["output"]["every"])
    fitted = np.array([[getattr(fits[key][0], x) for x in LINES] for key in keys])
    errors = np.array([[fits[key][1][x] for x in LINES] for key in keys])
    smooth = np.array([[getattr(dy.landau_placzek(modes, mm), x) for x in LINES] for mm in m])
    exact = np.array([[getattr(dy.exact_lines(modes, mm), x) for x in LINES] for mm in m])
    bare = np.array([[getattr(dy.landau_placzek(modes, k), x) for x in LINES] for k in kk])
    omega = fits[keys[0]][2]
    estimate = np.array([fits[key][3] for key in keys])
    expect = lambda lines: dy.welch_expectation(lines.correlation, dt, SEGMENT)[1]   # noqa: E731
    predicted = np.array([expect(dy.landau_placzek(modes, mm)) for mm in m])
    unsmoothed = np.array([expect(dy.landau_placzek(modes, k)) for k in kk])
    ds = ds.assign_coords(k2=keys, line=LINES, omega=omega)
    ds["k_eff"] = ("k2", m, {"long_name": "k fhat(k) of the group", "units": "1"})
    ds["fhat"] = ("k2", m / kk, {"long_name": "fhat(k)", "units": "1"})
    for var, values, what in (("fitted", fitted, "fitted line parameter"),
                              ("fitted_stderr", errors, "jackknife error of fitted"),
                              ("hydrodynamic", smooth, "Landau-Placzek at m = k fhat"),
                              ("exact", exact, "the linear process's own lines"),
                              ("unsmoothed", bare, "Landau-Placzek at m = k")):
        ds[var] = (("k2", "line"), values, {"long_name": what, "units": "1"})
    ds["z_hydrodynamic"] = (("k2", "line"), (fitted - smooth) / errors,
                            {"long_name": "(fitted - hydrodynamic)/stderr", "units": "1"})
    ds["z_unsmoothed"] = (("k2", "line"), (fitted - bare) / errors,
                          {"long_name": "(fitted - unsmoothed)/stderr", "units": "1"})
    ds["S_omega"] = (("k2", "omega"), estimate, {"long_name": "Welch estimate of S_rho_rho(k, omega), "
                                                 "mean over the group's modes", "units": "1"})
    ds["S_omega_smoothed"] = (("k2", "omega"), predicted,
                              {"long_name": "its expectation, Landau-Placzek at m = k fhat", "units": "1"})
    ds["S_omega_unsmoothed"] = (("k2", "omega"), unsmoothed,
                                {"long_name": "its expectation, Landau-Placzek at m = k", "units": "1"})
    ds.attrs.update(title="Equilibrium structure factors: static flat in k, S_rho_rho(k, omega) "
                          "with the smoothing's lines", case=CASE.name)

    import matplotlib.pyplot as plt
    fig, axes = plt.subplots(1, 4, figsize=(17, 4.2))
    markers = dict(zip(FIELDS, "osD^"))
    for i, name in enumerate(MODELS):
        for j, f in enumerate(FIELDS):
            x = shells + 0.06 * (4 * i + j - 8)
            ok = relaxed[i]
            axes[0].errorbar(x[ok], ratio[i, j, ok], ratio_err[i, j, ok], fmt=markers[f], ms=3,
                             lw=0.6, color=f"C{i}", label=name if j == 0 else None)
            axes[0].plot(x[~ok], ratio[i, j, ~ok], markers[f], ms=3, mfc="none", color=f"C{i}")
    axes[0].axhline(1.0, color="k", lw=0.8)
    axes[0].set_xlabel("|k|")
    axes[0].set_title("S/S_eq: ρ o, v_x s, v_y D, T ^ (open: not relaxed)")
    axes[0].set_ylim(0.8, 1.2)
    axes[0].legend(fontsize=7)
    S0 = modes.covariance[0, 0]
    for ax, key, kv, mv, est, pr, un in zip(axes[1:], keys, kk, m, estimate, predicted, unsmoothed):
        ax.plot(omega, est / S0, ".", ms=3, color="k", label="OU run")
        ax.plot(omega, pr / S0, "-", color="C0", label="m = k f̂ (smoothed)")
        ax.plot(omega, un / S0, "--", color="C3", label="m = k (unsmoothed)")
        ax.set_xlim(0, 1.1 * np.pi / dt)
        ax.set_yscale("log")
        ax.set_xlabel("ω")
        ax.set_title(f"S_ρρ(k, ω)/S, |k| = {kv:.2f}, f̂ = {mv / kv:.2f}")
    axes[1].legend(fontsize=7)
    fig.tight_layout()
    save(ds, fig, args)
    print(f"static: largest |z| {np.abs(z[used]).max():.2f} over {int(used.sum())} relaxed shell "
          f"values; mean S/S_eq {ratio[used].mean():.4f}; unrelaxed shells: "
          + ", ".join(f"{n} {int((~r).sum())}" for n, r in zip(MODELS, relaxed)))
    for key, row, err in zip(keys, fitted, errors):
        print(f"|k|^2 = {key}: " + ", ".join(f"{x} {v:.4g} ± {e:.2g}" for x, v, e in zip(LINES, row, err)))
    return ds


if __name__ == "__main__":
    main(sys.argv[1:])
