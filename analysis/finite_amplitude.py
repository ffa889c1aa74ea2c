"""Fluctuations at finite amplitude: the static structure factors of a nonlinear fluctuating run
against the cell fluctuation level, per shell and in time, for the integral model at
r0/Δx = 1, 2, 4, the reference, the isothermal laws in pair and in Hamiltonian form — and the
mechanism (docs/theory/fluctuations.md#finite-amplitude, docs/results.md).

Every run: 32² of 2π, gaussian kernel (r0 = Δx, 2Δx, 4Δx), ideal gas γ = 5/3, η = 0.05,
ζ = 0.02, κ = 0.07, ``rk3-stochastic`` at dt = 0.05, equilibrium start, t = 1000 after a discard of
20, frames 0.5 apart, one seed for every level (the same noise scaled by √k_B).  The level is the
expected equilibrium cell rms of δρ/ρ0 (:func:`inthydro.fluctuations.modes.cell_rms`), 0.5 % to
10 %; k_B follows from it.  Per run and per |k| shell (and all k ≠ 0, shell 0): S/S_eq for ρρ, vv
(both components) and TT, over the whole run and over each half (growth in time), with Sokal
standard errors of the frame series (which see only the part of a slow mode's wandering that the
run resolves); the linear Δt prediction of the stepper (``discrete_covariance``); a run that
fails (a negative density) is recorded up to its failure and its time is kept.

The mechanism, on the isothermal laws, whose noise is additive (constant η, ζ at T0: no thermal
drift is missing): the reversible part's rate of change of the free energy H and its phase-space
divergence at an equilibrium sample of 16² at 5 %, for the pair form and the Hamiltonian form
(the latter 0 to round-off); and a control, the interpolant applied to the Navier–Stokes fluxes
(``∂_t q = −I·F(q)``, the reference's code with ``i m(k)`` for ``i k``), at 5 % and r0 = 2Δx.
The isothermal runs are compared with the exact finite-amplitude Gibbs values
(:func:`inthydro.fluctuations.gibbs.isothermal_cell`) besides the linear ones.

About 15 minutes on two cores: its record is kept in analysis/records/finite_amplitude.nc
(``--out analysis/records``); tests/test_finite_amplitude.py asserts docs/results.md's numbers
from it.
"""
import dataclasses
import math
import sys
from multiprocessing import Pool
from pathlib import Path

import numpy as np
import xarray as xr

from common import full_spectrum, parse, save
from inthydro.cases import build, load
from inthydro.fluctuations.gibbs import isothermal_cell
from inthydro.fluctuations.modes import LinearFluctuations, cell_rms, discrete_covariance
from inthydro.fluctuations.noise import RandomFluxes
from inthydro.integrators.equation import Equation
from inthydro.fluctuations.structure import mean_and_error
from inthydro.models.navier_stokes.model import NavierStokesModel
from inthydro.simulation import RunFailure, Simulation

CASE = Path(__file__).resolve().parent.parent / "cases" / "equilibrium_fluctuations_2d.toml"
N, L = 32, 2 * math.pi
DX = L / N
LEVELS = [0.005, 0.01, 0.02, 0.05, 0.10]
RATIOS = [1, 2, 4]
T_END, DISCARD, EVERY, DT, SEED = 1000.0, 20.0, 0.5, 0.05, 7
COMMON = [f"grid.shape=[{N},{N}]", "time.integrator=rk3-stochastic", f"time.dt={DT}",
          f"output.every={EVERY}", "fluid.viscosity=0.05", "fluid.bulk_viscosity=0.02",
          "fluid.conductivity=0.07"]
#: the ensemble of the slow kernels (r0 = 2Δx, 4Δx at 5 %), whose slowest modes a run does not
#: resolve: independent seeds, each run shorter
ENSEMBLE_SEEDS, ENSEMBLE_T_END = [11, 12, 13, 14, 15, 16], 300.0
ISOTHERMAL = ["model.energy=false", "fluid.conductivity=0"]
#: (label, settings, r0/Δx values or [None] for the reference)
SERIES = [("integral", [], RATIOS),
          ("navier-stokes", ["model.equations=navier-stokes"], [None]),
          ("integral-isothermal", ISOTHERMAL, RATIOS),
          ("hamiltonian", ISOTHERMAL + ["integral.form=hamiltonian"], RATIOS),
          ("navier-stokes-isothermal", ISOTHERMAL + ["model.equations=navier-stokes"], [None])]
FIELDS = ["rho", "v", "T"]
WINDOWS = ["all", "first", "second"]
#: bands of f̂(|k|) (upper edges first): the modes the kernel resolves, then ever less
BANDS = [1.0, 0.5, 0.1, 1e-2, 1e-3, 0.0]


def boltzmann_for(sets, level, case=CASE):
    """k_B whose expected equilibrium cell rms of δρ/ρ0 is ``level`` for ``case`` with ``sets``:
    the rms goes as √k_B, so one probe built at k_B = 1 (a uniform start) gives it."""
    probe = build(load(case, list(sets) + ["fluctuations.boltzmann=1.0",
                                           "fluctuations.start=initial", "time.t_end=0.5"])[0])
    return (level / cell_rms(LinearFluctuations(probe.model, 1.0, 1.0, 1.0), probe.grid)) ** 2


def settings(sets, ratio, level):
    """The case overrides of one run, and its k_B (from the level)."""
    out = COMMON + list(sets) + [f"kernel.r0={(ratio or 1) * DX!r}"]
    kB = boltzmann_for(out, level)
    return out + [f"fluctuations.boltzmann={kB!r}"], kB


def linear_prediction(model, modes, shells, dt):
    """The stepper's linear Δt prediction of S/S_eq (``discrete_covariance``, its nearly
    neutral modes at C) as :meth:`Shells.of_modes` rows for ρρ, vv and TT (NaN when
    isothermal)."""
    eq = np.diag(modes.covariance)
    cdt = discrete_covariance(modes, "rk3-stochastic", dt, neutral=True)
    pred = np.real(np.diagonal(cdt, axis1=-2, axis2=-1)) / eq
    rows = [shells.of_modes(full_spectrum(model, pred[..., 0])),
            shells.of_modes(full_spectrum(model, 0.5 * (pred[..., 1] + pred[..., 2])))]
    rows.append(shells.of_modes(full_spectrum(model, pred[..., 3])) if model.energy
                else np.full(rows[0].shape, np.nan))
    return np.array(rows)


class Shells:
    """The |k| shells of the grid (rounded to integers: L = 2π), the Nyquist modes and k = 0 left
    out, and the per-frame shell means of ``ΔV |δÂ|²/N / S_eq``."""

    def __init__(self, grid, fhat=None):
        m = [np.rint(np.fft.fftfreq(n) * n).astype(int) for n in grid.shape]
        mesh = np.meshgrid(*m, indexing="ij")
        nyq = np.zeros(grid.shape, bool)
        for mi, n in zip(mesh, grid.shape):
            nyq |= (n % 2 == 0) & (mi == -(n // 2))
        shell = np.rint(np.sqrt(sum(mi ** 2 for mi in mesh))).astype(int)
        self.use = (shell > 0) & ~nyq
        self.index = shell[self.use]
        self.shells = np.unique(self.index)
        self.count = np.bincount(self.index)[self.shells]
        self.dV, self.N = grid.cell_volume, grid.size
        # the f̂ bands: 0 (above BANDS[1]) … len(BANDS) − 2; none without a kernel
        nb = len(BANDS) - 1
        self.band = (np.full(self.index.shape, -1) if fhat is None else
                     np.clip(np.searchsorted(-np.array(BANDS), -fhat[self.use], side="right") - 1,
                             0, nb - 1))
        self.band_count = np.bincount(self.band[self.band >= 0], minlength=nb)

    def means(self, field, eq):
        """Shell 0 (all k ≠ 0) and each shell's mean of the normalized power of one frame."""
        a = np.fft.fftn(field - field.mean())
        return self.of_modes(self.dV * np.abs(a) ** 2 / self.N / eq)

    def of_modes(self, values):
        """The same means of a per-mode quantity on the full grid."""
        v = values[self.use]
        sums = np.bincount(self.index, weights=v)[self.shells]
        nb = len(BANDS) - 1
        if (self.band >= 0).any():
            bands = np.bincount(self.band, weights=v, minlength=nb) / np.maximum(self.band_count, 1)
            bands = np.where(self.band_count > 0, bands, np.nan)
        else:
            bands = np.full(nb, np.nan)
        return np.concatenate([[v.mean()], sums / self.count, bands])


def flux_form(run):
    """The control: the interpolant on the Navier–Stokes fluxes, ``∂_t q = −I·F(q)`` — the
    reference's code with the integral model's multiplier — started from the same state."""
    m = run.model
    model = NavierStokesModel(m.grid, m.eos, m.transport, transforms=m.transforms,
                              isothermal=m.state.temperature, multiplier=m.interp.multiplier)
    eq = run.simulation.noise
    noise = Equation(model.rhs, RandomFluxes(model, eq.fluxes.boltzmann), eq.rng)
    sim = Simulation(model, "rk3-stochastic", dt=DT, noise=noise)
    return dataclasses.replace(run, model=model, simulation=sim)


def measure(job):
    """One run: its series of per-frame shell means, split into the windows."""
    label, sets, ratio, level, control, seed, t_end = job
    case_sets, kB = settings(list(sets) + [f"fluctuations.seed={seed}", f"time.t_end={t_end}"],
                             ratio, level)
    run = build(load(CASE, case_sets)[0])
    grid = run.grid
    fhat = np.full(grid.shape, np.nan)
    if ratio is not None:
        k = np.sqrt(sum(kk ** 2 for kk in np.meshgrid(
            *[np.fft.fftfreq(n, 1.0 / n) for n in grid.shape], indexing="ij")))
        fhat = run.model.interp.kernel.fhat(k, grid.ndim)
    if control:
        run = flux_form(run)
    model = run.model
    modes = LinearFluctuations(model, kB, 1.0, 1.0)
    eq = np.diag(modes.covariance)
    shells = Shells(grid, None if ratio is None else fhat)
    width = len(shells.shells) + len(BANDS)               # all k, the shells, the bands
    energy = model.energy
    def row(y):
        rho, v, T = model.primitives(y)
        out = [shells.means(rho, eq[0]),
               0.5 * (shells.means(v[0], eq[1]) + shells.means(v[1], eq[2]))]
        return out + [shells.means(T, eq[3]) if energy else np.full(width, np.nan)]

    rows, times, failed = [], [], np.nan
    y, t, step = run.state, run.times[0], 0
    start = np.array(row(y))                  # the equilibrium start's own sample
    for target in run.times[1:]:
        try:
            y, step = run.simulation.advance(y, t, target, step)
        except RunFailure:
            failed = target
            break
        t = target
        if t >= run.times[0] + DISCARD:
            rows.append(row(y))
            times.append(t)
    series = np.array(rows)                                    # (frames, field, shell)
    times = np.array(times)
    out = np.full((len(WINDOWS), 2, len(FIELDS), width), np.nan)
    half = times[0] + 0.5 * (times[-1] - times[0]) if len(times) else 0.0
    for w, sel in enumerate((np.ones(len(times), bool), times <= half, times > half)):
        if sel.sum() < 20:
            continue
        for f in range(len(FIELDS)):
            if np.isnan(series[sel, f, 0]).any():
                continue
            have = ~np.isnan(series[0, f])
            mean, err, _, _ = mean_and_error(series[sel, f][:, have])
            out[w, 0, f, have], out[w, 1, f, have] = mean, err
    linear = linear_prediction(model, modes, shells, DT)
    gibbs = isothermal_cell(kB, grid.cell_volume, modes.dP_drho, ndim=2) if not energy \
        else (np.nan, np.nan)
    rms = float(np.sqrt(np.mean((y[0] - y[0].mean()) ** 2)))
    print(f"{label + (' (flux form)' if control else ''):26s} r0/dx={ratio} level {100 * level:5.1f} %"
          f" k_B={kB:.3g}: all-k rho {out[0, 0, 0, 0]:.4f}±{out[0, 1, 0, 0]:.4f} "
          f"v {out[0, 0, 1, 0]:.4f} T {out[0, 0, 2, 0]:.4f}"
          + (f"  failed at t={failed}" if np.isfinite(failed) else ""), flush=True)
    return dict(label=label + ("-flux" if control else ""), ratio=ratio or 0, level=level,
                boltzmann=kB, ratio_values=out, linear=linear, failed=failed,
                start=start,
                fhat=shells.of_modes(fhat), gibbs=np.array(gibbs), rms_end=rms,
                shells=shells.shells, count=shells.count, band_count=shells.band_count)


def mechanism():
    """The reversible part's dH/dt and phase-space divergence (trace of its Jacobian by central
    differences) at one equilibrium sample, 16², 5 %, r0 = 2Δx of that grid: pair form, the
    Hamiltonian bracket and the Hamiltonian form with its momentum projection, each relative to
    the sum of the magnitudes of its terms."""
    n = 16
    sets = [f"grid.shape=[{n},{n}]", f"kernel.r0={2 * L / n!r}", "fluid.viscosity=0",
            "fluid.bulk_viscosity=0", "fluid.conductivity=0", "model.energy=false",
            "time.integrator=rk3-stochastic", "time.dt=0.05", "fluctuations.seed=5"]
    out = {}
    for form in ("pairs", "bracket", "hamiltonian"):
        form_sets = sets + [f"integral.form={'hamiltonian' if form == 'bracket' else form}"]
        kB = boltzmann_for(form_sets, 0.05)
        run = build(load(CASE, form_sets + [f"fluctuations.boltzmann={kB!r}"])[0])
        model, y = run.model, run.state
        model.conserve_momentum = form != "bracket"
        f = model.rhs(y)
        rho, j = y[0], y[1:]
        c = model.eos.pressure_terms[0].g_per_density
        v = j / rho                      # H's gradient (φ, v), on the evolved modes
        phi = model.project(c * np.log(rho) - 0.5 * np.sum(v * v, axis=0))
        v = model.project(v)
        terms = np.concatenate([(phi * f[0]).ravel(), (v * f[1:]).ravel()])
        h, flat = 1e-6, y.reshape(-1)
        diag = np.empty(flat.size)
        for i in range(flat.size):
            e = np.zeros_like(flat)
            e[i] = h
            diag[i] = (model.rhs((flat + e).reshape(y.shape)).reshape(-1)[i]
                       - model.rhs((flat - e).reshape(y.shape)).reshape(-1)[i]) / (2 * h)
        out[form] = (terms.sum() / np.abs(terms).sum(), diag.sum() / np.abs(diag).sum())
        print(f"mechanism {form:12s}: dH/dt / sum|terms| = {out[form][0]:.3g}, "
              f"div f / sum|diag| = {out[form][1]:.3g}", flush=True)
    return out


def main(argv=None):
    args = parse("finite_amplitude", __doc__.splitlines()[0], argv)
    jobs = [(label, sets, ratio, level, False, SEED, T_END) for label, sets, ratios in SERIES
            for ratio in ratios for level in LEVELS]
    jobs.append(("integral-isothermal", ISOTHERMAL, 2, 0.05, True, SEED, T_END))
    ensemble = [(label, sets, ratio, 0.05, False, seed, ENSEMBLE_T_END)
                for label, sets, _ in SERIES[2:4] for ratio in RATIOS[1:]
                for seed in ENSEMBLE_SEEDS]
    with Pool(2) as pool:
        results = pool.map(measure, jobs + ensemble, chunksize=1)
    results, members = results[:len(jobs)], results[len(jobs):]
    mech = mechanism()
    shells = results[0]["shells"]
    n, ns = len(results), len(shells) + 1
    ds = xr.Dataset(coords={"run": np.arange(n), "window": WINDOWS, "field": FIELDS,
                            "shell": np.concatenate([[0], shells]),
                            "band": np.arange(len(BANDS) - 1)})
    ds["band_upper"] = ("band", BANDS[:-1])
    ds["band_lower"] = ("band", BANDS[1:])
    for key in ("label", "ratio", "level", "boltzmann", "failed", "rms_end"):
        ds[key] = ("run", [r[key] for r in results])
    ds = ds.rename({"label": "series"})
    ds["ratio"].attrs["long_name"] = "r0/dx (0: the reference)"
    ds["level"].attrs["long_name"] = "expected equilibrium cell rms of drho/rho0"
    ds["failed"].attrs["long_name"] = "time of the first non-physical state (nan: none)"
    values = np.array([r["ratio_values"] for r in results])     # (run, window, 2, field, bin)
    for name, part in (("", slice(0, ns)), ("_band", slice(ns, None))):
        dim = "shell" if not name else "band"
        ds["S" + name] = (("run", "window", "field", dim), values[:, :, 0, :, part])
        ds["S" + name + "_stderr"] = (("run", "window", "field", dim), values[:, :, 1, :, part])
        ds["linear" + name] = (("run", "field", dim), np.array([r["linear"] for r in results])[
            ..., part])
        ds["S" + name + "_start"] = (("run", "field", dim), np.array([r["start"] for r in results])[
            ..., part], {"long_name": "S/S_eq of the equilibrium start (t = 0)"})
        ds["fhat" + name] = (("run", dim), np.array([r["fhat"] for r in results])[:, part])
    ds["gibbs"] = (("run", "gibbs_field"), np.array([r["gibbs"] for r in results]))
    ds = ds.assign_coords(gibbs_field=["rho", "v"])
    ds["modes"] = ("shell", np.concatenate([[results[0]["count"].sum()], results[0]["count"]]))
    ds["band_modes"] = (("run", "band"), np.array([r["band_count"] for r in results]))
    ds["excess"] = ds.S - ds.linear
    ds["departure"] = ds.S - ds.S_start
    ds["departure_band"] = ds.S_band - ds.S_band_start
    # the ensemble: (series, ratio, seed, field, band) of the whole run's band means
    shape = (2, len(RATIOS) - 1, len(ENSEMBLE_SEEDS))
    ens = np.array([m["ratio_values"][0, 0, :, ns:] for m in members]).reshape(
        shape + (len(FIELDS), len(BANDS) - 1))
    ds["ensemble"] = (("ensemble_series", "ensemble_ratio", "seed", "field", "band"), ens,
                      {"long_name": "S_band/S_eq of each seed's run (t = 300, 5 %)"})
    ds = ds.assign_coords(ensemble_series=[label for label, _, _ in SERIES[2:4]],
                          ensemble_ratio=RATIOS[1:], seed=ENSEMBLE_SEEDS)
    for form, (dh, div) in mech.items():
        ds.attrs[f"{form}_dH_dt"] = dh
        ds.attrs[f"{form}_divergence"] = div
    ds.attrs.update(seed=SEED, t_end=T_END, discard=DISCARD, dt=DT, grid=N,
                    ensemble_t_end=ENSEMBLE_T_END,
                    note="shell 0 is the all-k mean over the non-Nyquist modes k != 0; "
                         "window first/second: the halves of the run after the discard")
    figure(ds, args)


def _run(ds, series, ratio, level):
    return int(np.flatnonzero((ds.series.values == series) & (ds.ratio.values == ratio)
                              & np.isclose(ds.level.values, level))[0])


def figure(ds, args):
    import matplotlib.pyplot as plt
    fig, axes = plt.subplots(1, 3, figsize=(15, 4.4))
    ax = axes[0]
    for series, style, ratio in (("integral-isothermal", "o-", 1), ("hamiltonian", "s-", 1),
                                 ("navier-stokes-isothermal", "^-", 0)):
        runs = [_run(ds, series, ratio, level) for level in LEVELS]
        for f, color in (("rho", "C0"), ("v", "C1")):
            g = ds.gibbs.sel(gibbs_field=f).values[runs]
            S = ds.S.sel(window="all", field=f, shell=0).values[runs]
            lin = ds.linear.sel(field=f, shell=0).values[runs]
            err = ds.S_stderr.sel(window="all", field=f, shell=0).values[runs]
            failed = np.isfinite(ds.failed.values[runs])
            label = f"{series}{', r0 = Δx' if ratio else ''}: S_{f}{f}"
            ax.errorbar(100 * np.array(LEVELS), 100 * (S / (lin * g) - 1), 100 * err / (lin * g),
                        fmt=style, color=color, mfc="none" if series == "hamiltonian" else color,
                        ms=4, capsize=2, label=label)
            if failed.any():
                ax.plot(100 * np.array(LEVELS)[failed], 100 * (S / (lin * g) - 1)[failed], "kx",
                        ms=9)
    ax.axhline(0.0, color="k", lw=0.6)
    ax.set_xscale("log")
    ax.set_yscale("symlog", linthresh=1.0)
    ax.set_xlabel("cell rms δρ/ρ0 (%)")
    ax.set_ylabel("all-k S / (Gibbs × linear Δt prediction) − 1 (%)")
    ax.set_title("isothermal, 32², r0 = Δx (x: the run failed)", fontsize=8)
    ax.legend(fontsize=6)
    upper = ds.band_upper.values
    centers = np.sqrt(upper * np.maximum(ds.band_lower.values, upper / 10))    # the last: ÷√10
    ax = axes[1]
    for i, series in enumerate(ds.ensemble_series.values):
        for j, ratio in enumerate(ds.ensemble_ratio.values):
            e = ds.ensemble.sel(field="v").values[i, j]
            ax.errorbar(centers * (1.08 if j else 1.0), e.mean(axis=0),
                        e.std(axis=0, ddof=1) / np.sqrt(e.shape[0]), fmt="o-" if i == 0 else "s:",
                        color=f"C{j + 1}", capsize=2, ms=4,
                        label=f"{series}, r0 = {ratio}Δx, {e.shape[0]} seeds")
    _band_axes(ax, "S_vv/S_eq, 5 %, t = 300 after 20")
    ax = axes[2]
    for series, style in (("integral", "-"), ("integral-isothermal", "--"), ("hamiltonian", ":")):
        r = _run(ds, series, 2, 0.05)
        for w, mk in (("first", "o"), ("second", "s")):
            ax.plot(centers, ds.S_band.sel(window=w, field="v").values[r], style, marker=mk, ms=4,
                    label=f"{series}, {w} half")
    _band_axes(ax, "S_vv/S_eq by half of the run, r0 = 2Δx, 5 %")
    fig.tight_layout()
    save(ds, fig, args)


def _band_axes(ax, ylabel):
    """A panel of S/S_eq against the f̂ bands: both axes logarithmic, 1 marked."""
    ax.axhline(1.0, color="k", lw=0.6)
    ax.set_xscale("log")
    ax.set_yscale("log")
    ax.set_xlabel("f̂ in the band (geometric centre)")
    ax.set_ylabel(ylabel)
    ax.legend(fontsize=6)


if __name__ == "__main__":
    sys.exit(main())
