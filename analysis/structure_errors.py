"""Coverage of the static structure factor's standard errors on the shipped case
equilibrium_fluctuations_2d (12², t = 2000, 4001 frames 0.5 apart) over many seeds: per shell and
field, the exact integrated autocorrelation time of the shell's S_AA series (linear theory), the
estimated one, the z-scores' variance against the Student-like ν/(ν − 2) that the error's own
uncertainty predicts, and how often the flag fires (docs/theory/fluctuations.md#structure-factors).

Each seed is the case as shipped (the exact Ornstein–Uhlenbeck update from an equilibrium start, so
every frame is a sample of the stationary process), recorded in memory.  The exact τ: for a circular
Gaussian mode ``cov(|Â(t)|², |Â(0)|²) = |F_AA(k, t)|²`` with ``F(k, t) = e^{L t} C``
(fluctuations.dynamic), so the shell's series has ``ρ(t) = Σ_k |F_AA(k, t)|² / Σ_k |F_AA(k, 0)|²``
over its modes, and ``τ = ½ + Σ_{t ≥ 1} ρ(t)`` in frames.  The z-score of a shell value is
``(S − S_eq)/stderr`` with S_eq the thermodynamic value
(docs/theory/fluctuations.md#structure-factors).  Each seed's error's relative uncertainty ``u`` is
static_structure's ``_u``, so ``z`` is Student-like with ``ν = 1/(2u²)`` and ``E z² ≈ ν/(ν − 2)``,
averaged over the seeds (``z_var_expected``).  ``stderr_exact``: the exact error of the n-frame
mean (linear theory), ``z_exact`` the z-scores with it (their variance is 1 but for the seeds'
sampling); ``z_log = ln(S/S_eq)/(stderr/S)``, the error judged as relative; ``z_about_mean =
(S − S̄)/stderr`` about the mean over the seeds (scaled by ``√(N/(N − 1))`` for the mean's own
share), which judges the error as what it claims to be, the scatter of S, apart from any
difference between the run's mean and S_eq (the temperature's nonlinearity at this k_B).
``static_structure``'s errors are its default, the Markov estimate from each mode's lag-0 and
lag-1 moments (the fields hold the state); ``--errors window`` reruns the study with Sokal's
window (records ``structure_errors[_t<t_end>]_window.nc``), ``--boltzmann`` at another k_B
(``structure_errors_kB<k_B>[...].nc``: the case's former 1e-4, where the frames' T is nonlinear
enough to show).  ``--t-end`` reruns
the study on runs of another length (record ``structure_errors_t<t_end>.nc``).

Too slow for the analysis tests at its default 800 seeds (about 12 minutes on 2 cores; ``--t-end
500`` about 3): its record is kept in analysis/records/structure_errors.nc (``--out
analysis/records``) and tests/test_analysis.py asserts docs/results.md's numbers from it and
re-derives two of its seeds.
"""
import argparse
import multiprocessing
import os
import sys
from pathlib import Path

import matplotlib
import numpy as np
import xarray as xr

matplotlib.use("Agg")

from inthydro.cases import build, load  # noqa: E402
from inthydro.fluctuations import dynamic as dy  # noqa: E402
from inthydro.fluctuations.modes import LinearFluctuations  # noqa: E402
from inthydro.fluctuations.structure import FLAG_U, Wavevectors, static_structure  # noqa: E402
from inthydro.io.frames import GridFrames  # noqa: E402

CASE = Path(__file__).resolve().parent.parent / "cases" / "equilibrium_fluctuations_2d.toml"
FIELDS = ["rho", "vx", "vy", "T"]
FIRST_SEED = 100
LAGS = 40000                       # frames: ρ(t) < 1e-30 beyond, for the slowest shell
#: the records were made with the chunked PCG64 streams, which this setting reproduces bit for
#: bit (the default counter-based normals draw other realizations of the same statistics)
GENERATOR = "fluctuations.generator=pcg64"


def seed_values(seed, sets=(), errors="auto"):
    """S_AA, stderr, tau, window, flag, u of every shell and field for one seed: (6, field, k);
    ``sets``: further ``key=value`` settings of the case (``time.t_end``); ``errors``:
    static_structure's."""
    run = build(load(CASE, [GENERATOR, f"fluctuations.seed={seed}", *sets])[0])
    S = static_structure(dy.record(run, FIELDS), per_mode=False, errors=errors)
    return np.array([[S[f"S_{f}_{f}{x}"].values for f in FIELDS]
                     for x in ("", "_stderr", "_tau", "_window", "_flag", "_u")], dtype=float), S


def _one_thread():
    """A worker's runs take one thread each (the cores are the workers')."""
    os.environ["INTHYDRO_THREADS"] = "1"


def _quiet_values(seed, sets, errors):
    """:func:`seed_values`' array, without the flag's warning (once per seed)."""
    import warnings
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        return seed_values(seed, sets, errors)[0]


def exact(run, frames, n=None):
    """S_eq per field, and the exact τ (frames) and run length in slowest decay times per shell;
    with ``n`` (frames) also the exact standard error of an ``n``-frame mean of the shell's
    series, ``√((A(0)/n)[1 + 2 Σ_{t=1}^{n-1} (1 − t/n) ρ(t)])``, ``A(0) = S_eq²/m_eff``."""
    model = run.model
    modes = LinearFluctuations(model, run.case["fluctuations"]["boltzmann"], 1.0, 1.0)
    C = modes.covariance
    wv = Wavevectors(GridFrames(frames))
    fhat = model.interp.kernel.fhat
    dt = float(run.case["output"]["every"])
    lags = np.arange(LAGS) * dt
    tau = np.zeros((len(FIELDS), wv.shells.size))
    stderr = np.zeros((len(FIELDS), wv.shells.size))
    slowest = np.zeros(wv.shells.size)
    _, column, weight = wv.distinct()
    for j, shell in enumerate(wv.shells):
        acov, rate = np.zeros((len(FIELDS), LAGS)), np.inf
        for ix in np.argwhere(wv.shell == shell):
            k = np.array([wv.k[a][tuple(ix)] for a in range(2)])
            lam, V = np.linalg.eig(modes.drift(k * fhat(np.array([np.hypot(*k)]), 2)[0]))
            rate = min(rate, float((-lam.real).min()))
            F = np.einsum("ij,tj,jk->tik", V, np.exp(np.outer(lags, lam)), np.linalg.inv(V)) @ C
            acov += np.abs(np.diagonal(F, axis1=1, axis2=2).T) ** 2
        tau[:, j] = 0.5 + acov[:, 1:].sum(axis=1) / acov[:, 0]
        slowest[j] = rate
        if n is not None:
            w = weight[column == j]
            a0 = np.diag(C) ** 2 * (w ** 2).sum()          # S_eq^2 / m_eff for equal weights
            t = np.arange(1, n)
            rho = acov[:, 1:n] / acov[:, :1]
            stderr[:, j] = np.sqrt(a0 / n * (1 + 2 * (rho * (1 - t / n)).sum(axis=1)))
    if n is None:
        return np.diag(C).copy(), tau, slowest
    return np.diag(C).copy(), tau, slowest, stderr


def main(argv=None):
    ap = argparse.ArgumentParser(prog="analysis/structure_errors.py", description=__doc__.splitlines()[0])
    ap.add_argument("--out", required=True, type=Path, help="folder for structure_errors.nc and .png")
    ap.add_argument("--seeds", type=int, default=800, help="how many seeds")
    ap.add_argument("--first-seed", type=int, default=FIRST_SEED, help="the first (default 100)")
    ap.add_argument("--processes", type=int, default=os.cpu_count(),
                    help="runs at a time (default: the cores)")
    ap.add_argument("--t-end", type=float, default=None,
                    help="the run's length (default: the case's, 2000); the record is named "
                         "structure_errors_t<t_end>.nc when given")
    ap.add_argument("--boltzmann", type=float, default=None,
                    help="the case's k_B instead of its own (record structure_errors_kB<k_B>...)")
    ap.add_argument("--errors", choices=("auto", "window"), default="auto",
                    help="static_structure's errors (default: auto, the Markov estimate here)")
    args = ap.parse_args(argv)
    args.out.mkdir(parents=True, exist_ok=True)
    seeds = np.arange(args.first_seed, args.first_seed + args.seeds)
    sets = [] if args.t_end is None else [f"time.t_end={args.t_end!r}"]
    kB = [] if args.boltzmann is None else [f"fluctuations.boltzmann={args.boltzmann!r}"]
    sets += kB
    import warnings
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")          # the flag's warning
        first = seed_values(int(seeds[0]), sets, args.errors)[1]
    # each seed a run of its own, in processes started afresh (a fork of this one, which has
    # run FFTW's and numba's threads, can deadlock), each on one thread
    spawn = multiprocessing.get_context("spawn")
    with spawn.Pool(args.processes, initializer=_one_thread) as pool:
        rows = pool.starmap(_quiet_values, [(int(seed), sets, args.errors) for seed in seeds])
    values = np.array(rows)                                    # (seed, 6, field, k)
    run = build(load(CASE, [GENERATOR, *kB])[0])
    n = int(first.attrs["frames"])
    S_eq, tau_exact, slowest, stderr_exact = exact(
        run, dy.record(build(load(CASE, [GENERATOR, "time.t_end=2.0", *kB])[0]), FIELDS), n)
    z = (values[:, 0] - S_eq[None, :, None]) / values[:, 1]
    flag = values[:, 4].astype(np.int8)
    m_eff = first.independent_modes.values
    u2 = values[:, 5] ** 2
    nu = 1 / (2 * u2)
    student = np.where(nu > 2, nu / np.where(nu > 2, nu - 2, 1.0), np.inf)
    ds = xr.Dataset(
        {"S": (("seed", "field", "k"), values[:, 0]), "stderr": (("seed", "field", "k"), values[:, 1]),
         "tau": (("seed", "field", "k"), values[:, 2]), "window": (("seed", "field", "k"), values[:, 3]),
         "flag": (("seed", "field", "k"), flag), "z": (("seed", "field", "k"), z),
         "S_eq": ("field", S_eq), "tau_exact": (("field", "k"), tau_exact,
                                                 {"long_name": "exact integrated time, frames"}),
         "run_over_tau": (("field", "k"), n / tau_exact),
         "slowest_rate": ("k", slowest),
         "z_var": (("field", "k"), (z ** 2).mean(axis=0), {"long_name": "mean z^2 over seeds"}),
         "z_var_stderr": (("field", "k"), (z ** 2).std(axis=0) / np.sqrt(len(seeds))),
         "flagged": (("field", "k"), (flag > 0).mean(axis=0), {"long_name": "fraction flagged"}),
         "u": (("seed", "field", "k"), np.sqrt(u2), {"long_name": "the error's relative "
                                                      "uncertainty (static_structure's _u)"}),
         "independent_modes": ("k", m_eff),
         "z_var_expected": (("field", "k"), student.mean(axis=0),
                            {"long_name": "mean over seeds of nu/(nu - 2), nu = 1/(2u^2)"}),
         "tau_ratio_median": (("field", "k"), np.median(values[:, 2], axis=0) / tau_exact),
         "stderr_exact": (("field", "k"), stderr_exact,
                          {"long_name": "exact standard error of the n-frame mean (linear theory)"}),
         "z_exact": (("seed", "field", "k"), (values[:, 0] - S_eq[None, :, None]) / stderr_exact,
                     {"long_name": "(S - S_eq)/stderr_exact"}),
         "z_log": (("seed", "field", "k"), np.log(values[:, 0] / S_eq[None, :, None])
                   / (values[:, 1] / values[:, 0]),
                   {"long_name": "ln(S/S_eq)/u_S, u_S = stderr/S: the error judged as relative"}),
         "z_about_mean": (("seed", "field", "k"),
                          (values[:, 0] - values[:, 0].mean(axis=0)) / values[:, 1]
                          * np.sqrt(len(seeds) / (len(seeds) - 1.0)),
                          {"long_name": "(S - mean over seeds)/stderr * sqrt(N/(N - 1))"})},
        coords={"seed": seeds, "field": FIELDS, "k": first.k.values})
    ds.attrs.update(title="Coverage of the static structure factor's errors on the shipped case",
                    case=CASE.name, frames=n, flag_u=FLAG_U, errors=first.attrs["errors"],
                    boltzmann=float(run.case["fluctuations"]["boltzmann"]),
                    t_end=float(run.case["time"]["t_end"] if args.t_end is None else args.t_end))
    import matplotlib.pyplot as plt
    fig, ax = plt.subplots(1, 2, figsize=(11, 4))
    for i, f in enumerate(FIELDS):
        ax[0].errorbar(ds.run_over_tau.values[i], ds.z_var.values[i], ds.z_var_stderr.values[i],
                       fmt="osD^"[i], label=f)
        ax[1].plot(ds.run_over_tau.values[i], ds.tau_ratio_median.values[i], "osD^"[i], label=f)
    for a, what in zip(ax, ("mean z² over seeds", "median τ estimated / exact")):
        a.axhline(1.0, color="k", lw=0.8)
        a.set_xscale("log")
        a.set_xlabel("frames / exact τ of the shell")
        a.set_ylabel(what)
    ax[0].legend()
    fig.tight_layout()
    stem = ("structure_errors" + ("" if args.boltzmann is None else f"_kB{args.boltzmann:g}")
            + ("" if args.t_end is None else f"_t{args.t_end:g}")
            + ("" if args.errors == "auto" else f"_{args.errors}"))
    nc, png = args.out / f"{stem}.nc", args.out / f"{stem}.png"
    ds.to_netcdf(nc)
    fig.savefig(png, dpi=110)
    print(f"wrote {nc} and {png}")
    np.set_printoptions(precision=2, suppress=True, linewidth=140)
    print("k", ds.k.values)
    print("frames/exact tau\n", ds.run_over_tau.values)
    print("mean z^2\n", ds.z_var.values)
    print("expected nu/(nu-2)\n", ds.z_var_expected.values)
    print("flagged\n", ds.flagged.values)
    print("mean z^2 with the exact error\n", (ds.z_exact ** 2).mean("seed").values)
    print("mean z_log^2\n", (ds.z_log ** 2).mean("seed").values)
    print("mean z^2 about the seeds' mean\n", (ds.z_about_mean ** 2).mean("seed").values)
    return ds


if __name__ == "__main__":
    main(sys.argv[1:])
