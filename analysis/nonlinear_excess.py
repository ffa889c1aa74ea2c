"""The nonlinear excess of the static structure factors under rk3-stochastic against the cell
fluctuation level: the shipped case equilibrium_fluctuations_2d (12², gaussian r0 = 0.42, ideal gas
γ = 5/3, η = 0.045, κ = 0.1, dt = 0.5, equilibrium start) run with the nonlinear stepper
``time.integrator = "rk3-stochastic"`` at several k_B (docs/theory/fluctuations.md#fluctuations,
docs/results.md).

The expected equilibrium cell rms of δρ/ρ0 is the sum over the evolved modes of the
equilibrium covariance (flat in k: the equilibrium start and the stationary linear process have
``S_ρρ = ρ0 k_B T0/c_T²`` on every evolved mode, nothing on k = 0 and the Nyquist modes):
``var(δρ_cell) = (n_evolved/N) ρ0 k_B T0/(c_T² ΔV)``
(:func:`inthydro.fluctuations.modes.cell_rms`).  Per run: the all-k mean over the non-Nyquist
modes k ≠ 0 of S/S_eq for ρρ, vv (vx and vy together) and TT, and its shell means, each with its
Sokal standard error; the same means of the linear Δt bias of the stepper
(:func:`~inthydro.fluctuations.modes.discrete_covariance`, what the linearized equations give
at this dt); the *excess* is measured − linear prediction, which removes the Δt part.  Fitted
``excess = a + b (δρ/ρ0)²_rms`` (weighted least squares), the level at which the all-k and the
worst-shell excess pass 1 % is ``√(0.01/b)``.  All runs share one seed (the same noise scaled by
√k_B), t = 2000 after a discard of 100 (3800 frames 0.5 apart).  Controls at the largest k_B:
the exact (linear) Ornstein–Uhlenbeck update, whose excess is the nonlinearity of the observables
v = j/ρ and T(ρ, e) alone, and the reference (model.equations = navier-stokes, dt = 0.1, its
rk3-stochastic limit at this grid) at two k_B.

About 3 minutes on one core: its record is kept in analysis/records/nonlinear_excess.nc
(``--out analysis/records``); tests/test_analysis.py asserts docs/results.md's numbers from it
and tests/test_cases.py the warning level it gives (``inthydro.models.integral.spec.NONLINEAR_LEVEL``).
"""
import sys
from pathlib import Path

import numpy as np
import xarray as xr

from common import full_spectrum, parse, save
from inthydro.cases import build, load
from inthydro.fluctuations import dynamic as dy
from inthydro.fluctuations.modes import LinearFluctuations, cell_rms, discrete_covariance
from inthydro.fluctuations.structure import mean_and_error

CASE = Path(__file__).resolve().parent.parent / "cases" / "equilibrium_fluctuations_2d.toml"
BOLTZMANN = [1e-6, 1e-5, 5e-5, 1e-4, 2e-4, 4e-4, 7e-4]
SEED = 31
T_END, DISCARD = 2000.0, 100.0
#: the chunked PCG64 streams: the record's realizations, bit for bit (the default counter-based
#: normals draw others of the same statistics)
COMMON = [f"time.t_end={T_END}", "output.every=0.5", f"fluctuations.seed={SEED}",
          "fluctuations.generator=pcg64"]
#: (label, extra settings, k_B values): the stepper under study and the two controls
SERIES = [("integral-rk3", ["time.integrator=rk3-stochastic"], BOLTZMANN),
          ("integral-rk3-dt0.1", ["time.integrator=rk3-stochastic", "time.dt=0.1"],
           [1e-6, 1e-4, 4e-4, 7e-4]),
          ("integral-ou", [], BOLTZMANN[-1:]),
          ("navier-stokes-rk3", ["model.equations=navier-stokes", "time.integrator=rk3-stochastic",
                                 "time.dt=0.1"], [1e-4, BOLTZMANN[-1]])]
FIELDS = ["rho", "v", "T"]
THRESHOLD = 0.01


def measure(label, sets, kB):
    run = build(load(CASE, COMMON + sets + [f"fluctuations.boltzmann={kB!r}"])[0])
    model, grid = run.model, run.grid
    ds = dy.record(run, ("rho", "vx", "vy", "T"))
    keep = ds.time.values >= ds.time.values[0] + DISCARD
    # back to the model's (x, y) array order, rfft along the last axis like its spectra
    x = {f: np.swapaxes(ds[f].values[keep], 1, 2) for f in ("rho", "vx", "vy", "T")}
    modes = LinearFluctuations(model, kB, 1.0, 1.0)
    eq = dict(zip(("rho", "vx", "vy", "T"), np.diag(modes.covariance)))
    N, dV = grid.size, grid.cell_volume
    power = {}
    for f, a in x.items():
        ahat = np.fft.fftn(a - a.mean(axis=(1, 2), keepdims=True), axes=(1, 2))
        power[f] = dV * np.abs(ahat) ** 2 / N / eq[f]
    power["v"] = 0.5 * (power.pop("vx") + power.pop("vy"))
    m = [np.rint(np.fft.fftfreq(n) * n).astype(int) for n in grid.shape]
    mesh = np.meshgrid(*m, indexing="ij")
    nyq = np.zeros(grid.shape, bool)
    for mi, n in zip(mesh, grid.shape):
        nyq |= (n % 2 == 0) & (mi == -(n // 2))
    kmag = np.sqrt(sum((2 * np.pi * mi / L) ** 2 for mi, L in zip(mesh, grid.length)))
    shell = np.rint(kmag / (2 * np.pi / max(grid.length))).astype(int)
    use = (shell > 0) & ~nyq
    shells = np.unique(shell[use])
    if run.case["time"]["integrator"] == "ornstein-uhlenbeck":
        pred_half = np.broadcast_to(np.diag(modes.covariance), modes.evolved.shape + (modes.size,))
    else:
        Cdt = discrete_covariance(modes, "rk3-stochastic", run.simulation.dt)
        pred_half = np.real(np.diagonal(Cdt, axis1=-2, axis2=-1))
    cov = np.diag(modes.covariance)
    pred_full = {f: full_spectrum(model, pred_half[..., i] / cov[i]) for i, f in enumerate(
        ("rho", "vx", "vy", "T"))}
    pred_full["v"] = 0.5 * (pred_full.pop("vx") + pred_full.pop("vy"))
    out = {}
    for f in FIELDS:
        p = power[f]
        series = np.stack([p[:, use].mean(axis=1)] + [p[:, shell == s].mean(axis=1) for s in shells],
                          axis=1)
        mean, err, _, _ = mean_and_error(series)
        pred = np.array([pred_full[f][use].mean()] + [pred_full[f][shell == s].mean() for s in shells])
        out[f] = (mean, err, pred)
    rms_measured = float(np.sqrt(np.mean(x["rho"].var(axis=(1, 2)))))
    return out, shells, cell_rms(modes, grid), rms_measured, float(x["T"].mean())


def fit(level2, excess, err):
    """Weighted least squares ``excess = a + b level²``: ``(a, b, σ_a, σ_b)``."""
    A = np.stack([np.ones_like(level2), level2], axis=1) / err[:, None]
    cov = np.linalg.inv(A.T @ A)
    a, b = cov @ (A.T @ (excess / err))
    return a, b, np.sqrt(cov[0, 0]), np.sqrt(cov[1, 1])


def main(argv=None):
    args = parse("nonlinear_excess", __doc__.splitlines()[0], argv)
    runs = []
    for label, sets, values in SERIES:
        for kB in values:
            out, shells, rms, rms_meas, Tmean = measure(label, sets, kB)
            runs.append((label, kB, out, rms, rms_meas, Tmean))
            print(f"{label:18s} k_B={kB:.0e} cell rms {100 * rms:.3f} % (measured "
                  f"{100 * rms_meas:.3f} %) " + "  ".join(
                      f"{f}: {out[f][0][0]:.4f}±{out[f][1][0]:.4f} (lin {out[f][2][0]:.4f})"
                      for f in FIELDS), flush=True)
    n = len(runs)
    coords = {"run": np.arange(n), "field": FIELDS, "shell": np.concatenate([[0], shells])}
    ds = xr.Dataset(coords=coords)
    ds["series"] = ("run", [r[0] for r in runs])
    ds["boltzmann"] = ("run", [r[1] for r in runs])
    ds["cell_rms"] = ("run", [r[3] for r in runs], {"long_name": "expected equilibrium cell rms "
                                                                 "of drho/rho0"})
    ds["cell_rms_measured"] = ("run", [r[4] for r in runs])
    ds["T_mean"] = ("run", [r[5] for r in runs])
    for j, name in enumerate(("ratio", "ratio_stderr", "linear")):
        ds[name] = (("run", "field", "shell"), np.array([[r[2][f][j] for f in FIELDS] for r in runs]))
    ds["excess"] = ds.ratio - ds.linear
    ds.attrs.update(seed=SEED, t_end=T_END, discard=DISCARD, threshold=THRESHOLD,
                    note="shell 0 is the all-k mean over the non-Nyquist modes k != 0")
    for series in ("integral-rk3", "integral-rk3-dt0.1"):
        rk3 = ds.series.values == series
        lv2 = ds.cell_rms.values[rk3] ** 2
        for kind in ("all", "worst"):
            for f in FIELDS:
                if kind == "all":
                    ex, er = ds.excess.sel(field=f, shell=0).values[rk3], \
                        ds.ratio_stderr.sel(field=f, shell=0).values[rk3]
                else:
                    e = ds.excess.sel(field=f).values[rk3][:, 1:]
                    worst = np.argmax(e[-1] - e[0])       # the shell worst at the largest k_B
                    ex = e[:, worst]
                    er = ds.ratio_stderr.sel(field=f).values[rk3][:, 1 + worst]
                    ds.attrs[f"{series}_worst_shell_{f}"] = int(shells[worst])
                a, b, sa, sb = fit(lv2, ex, er)
                key = f"{series}_{kind}_{f}"
                ds.attrs.update({f"{key}_a": a, f"{key}_b": b, f"{key}_a_err": sa,
                                 f"{key}_b_err": sb,
                                 f"{key}_level": float(np.sqrt(THRESHOLD / b)) if b > 0 else np.inf})
                print(f"{series:18s} {kind:5s} {f:3s}: excess = {a:+.4f}±{sa:.4f} + ({b:.2f}±"
                      f"{sb:.2f}) (drho/rho)^2; 1 % at cell rms {100 * ds.attrs[key + '_level']:.2f} %")
    for kind in ("all", "worst"):
        ds.attrs[f"level_{kind}"] = min(ds.attrs[f"{s}_{kind}_{f}_level"] for f in FIELDS
                                        for s in ("integral-rk3", "integral-rk3-dt0.1"))
    print(f"the all-k excess passes 1 % at cell rms {100 * ds.attrs['level_all']:.2f} %, the "
          f"worst shell's at {100 * ds.attrs['level_worst']:.2f} %")

    import matplotlib.pyplot as plt
    fig, ax = plt.subplots(figsize=(6, 4))
    r = 100 * ds.cell_rms.values
    rk3 = ds.series.values == "integral-rk3"
    for f, c in zip(FIELDS, ("C0", "C1", "C2")):
        ax.errorbar(r[rk3], 100 * ds.excess.sel(field=f, shell=0).values[rk3],
                    100 * ds.ratio_stderr.sel(field=f, shell=0).values[rk3], fmt="o-", color=c,
                    label=f"integral rk3, all-k {f}")
        for s, mk in (("integral-rk3-dt0.1", "D"), ("integral-ou", "s"), ("navier-stokes-rk3", "^")):
            sel = ds.series.values == s
            ax.errorbar(r[sel], 100 * ds.excess.sel(field=f, shell=0).values[sel],
                        100 * ds.ratio_stderr.sel(field=f, shell=0).values[sel], fmt=mk,
                        color=c, mfc="none")
    ax.axhline(100 * THRESHOLD, color="k", lw=0.8, ls=":")
    ax.set_xlabel("expected cell rms δρ/ρ0 (%)")
    ax.set_ylabel("S/S_eq − linear Δt prediction (%)")
    ax.set_title("open: dt = 0.1 (diamonds), OU (squares), navier-stokes (triangles)", fontsize=8)
    ax.legend(fontsize=7)
    fig.tight_layout()
    save(ds, fig, args)


if __name__ == "__main__":
    sys.exit(main())
