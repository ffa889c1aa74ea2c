"""The sound lines at finite amplitude: the density's time correlation of single modes in the
shipped case equilibrium_fluctuations_finite_2d (32², gaussian r0 = Δx, isothermal, Hamiltonian
form, rk3-stochastic dt = 0.05), at a 0.5 % and at its 5 % cell rms, in pair form at 5 %, and
the reference (navier-stokes) at both, against the smoothed linear lines (docs/theory/fluctuations.md#finite-amplitude, docs/results.md).

The isothermal laws have no heat mode: the density spectrum is the Brillouin doublet alone, at
``±ω_B`` with half width ``b``, exactly ``λ = −b ± iω_B``, ``b = Γ m²``,
``ω_B = m √(c_T² − Γ² m²)``, ``Γ = (4η/3 + ζ)/(2ρ0)``, ``m = k f̂(k)`` (the 2×2 block of
docs/theory/laws.md#linear-modes); its correlation is
``F(τ)/F(0) = e^{−b|τ|} (cos ω_B τ + (b/ω_B) sin ω_B|τ|)`` (``F'(0) = 0``: the density has no
noise of its own).  Per |k| = 1, 2, 3, 4, 6 (the axis modes (k, 0), (0, k); f̂ = 0.99 to 0.71) the
run's correlation, averaged over the four modes and every time origin, is fitted for ``(b, ω_B)``
over lags up to ``min(4/b, 40)``; errors by the jackknife over 10 blocks of the frames; the
result is each fitted value over the linear one, less 1.  The three runs share one seed (the same
noise): the change from 0.5 % to 5 % is measured with the paired jackknife (the same blocks),
and the reference's change is the physical one of the fluid's own nonlinearity (its damping is
full at every k), to which the smoothed models' are compared.  Frames 0.5 apart (π/Δt = 6.3 above
ω_B ≤ 3.5), t = 1000 after a discard of 20.

About 5 minutes on one core: its record is kept in analysis/records/finite_dynamics.nc
(``--out analysis/records``); tests/test_finite_amplitude.py asserts docs/results.md's numbers
from it.
"""
import math
import sys
from pathlib import Path

import numpy as np
import xarray as xr
from scipy.optimize import least_squares

from common import parse, save
from inthydro.cases import build, load
from finite_amplitude import boltzmann_for

CASE = Path(__file__).resolve().parent.parent / "cases" / "equilibrium_fluctuations_finite_2d.toml"
WAVENUMBERS = [1, 2, 3, 4, 6]
#: (form, level): the Hamiltonian form at both levels, the pair form and the reference
#: (navier-stokes, m = k: the same fluid, whose lines sit at k) at 5 % and 0.5 %
RUNS = [("hamiltonian", 0.005), ("hamiltonian", 0.05), ("pairs", 0.05),
        ("navier-stokes", 0.005), ("navier-stokes", 0.05)]
DISCARD, BLOCKS = 20.0, 10


def frames(form, level):
    """The density modes (k, 0), (0, k) of every frame after the discard: ``(time, k, 2)``."""
    kB = boltzmann_for([], level, CASE)
    model_sets = (["model.equations=navier-stokes"] if form == "navier-stokes"
                  else [f"integral.form={form}"])
    run = build(load(CASE, model_sets + [f"fluctuations.boltzmann={kB!r}"])[0])
    model = run.model
    out, times = [], []
    y, t, step = run.state, run.times[0], 0
    for target in run.times[1:]:
        y, step = run.simulation.advance(y, t, target, step)
        t = target
        if t >= run.times[0] + DISCARD:
            rho = np.fft.fft2(y[0] - y[0].mean())
            out.append([[rho[k, 0], rho[0, k]] for k in WAVENUMBERS])
            times.append(t)
    return np.array(out), float(times[1] - times[0]), run, kB


def correlation(a, lags):
    """``Re ⟨a(s + τ) a(s)*⟩`` over origins and the modes, normalized at τ = 0: ``(lags,)``."""
    n = a.shape[0]
    c = np.array([np.mean(np.real(a[tau:] * np.conj(a[:n - tau]))) for tau in range(lags)])
    return c / c[0]


def shape(p, tau):
    b, w = p
    return np.exp(-b * tau) * (np.cos(w * tau) + b / w * np.sin(w * tau))


def fit(c, dt, guess):
    tau = dt * np.arange(c.size)
    return least_squares(lambda p: shape(p, tau) - c, guess, x_scale=np.abs(guess)).x


def main(argv=None):
    args = parse("finite_dynamics", __doc__.splitlines()[0], argv)
    results = []
    for form, level in RUNS:
        modes, dt, run, kB = frames(form, level)
        model = run.model
        tr = model.transport
        gamma = (4 * tr.viscosity / 3 + tr.bulk_viscosity) / 2.0
        c2 = model.eos.pressure_terms[0].g_per_density
        row = []
        for i, k in enumerate(WAVENUMBERS):
            m = k * (1.0 if model.interp is None
                     else float(model.interp.kernel.fhat(np.array(float(k)), 2)))
            b, w = gamma * m * m, m * math.sqrt(c2 - (gamma * m) ** 2)
            lags = int(min(4 / b, 40.0) / dt) + 1
            a = modes[:, i, :]
            full = fit(correlation(a, lags), dt, [b, w])
            size = a.shape[0] // BLOCKS
            jack = np.array([fit(correlation(np.delete(a, np.s_[j * size:(j + 1) * size], axis=0),
                                             lags), dt, full) for j in range(BLOCKS)])
            err = np.sqrt((BLOCKS - 1) / BLOCKS * ((jack - jack.mean(axis=0)) ** 2).sum(axis=0))
            row.append([full[0] / b - 1, err[0] / b, full[1] / w - 1, err[1] / w, b, w, m,
                        jack[:, 0] / b - 1, jack[:, 1] / w - 1])
            print(f"{form:11s} {100 * level:4.1f} % k={k}: width {full[0]:.4f} (linear {b:.4f}, "
                  f"{100 * (full[0] / b - 1):+.1f} ± {100 * err[0] / b:.1f} %), frequency "
                  f"{full[1]:.4f} (linear {w:.4f}, {100 * (full[1] / w - 1):+.2f} ± "
                  f"{100 * err[1] / w:.2f} %)", flush=True)
        results.append((form, level, kB, row))
    ds = xr.Dataset(coords={"run": np.arange(len(results)), "k": WAVENUMBERS})
    ds["form"] = ("run", [r[0] for r in results])
    ds["level"] = ("run", [r[1] for r in results])
    ds["boltzmann"] = ("run", [r[2] for r in results])
    names = ["width_shift", "width_shift_err", "frequency_shift", "frequency_shift_err",
             "width_linear", "frequency_linear", "m"]
    for j, name in enumerate(names):
        ds[name] = (("run", "k"), np.array([[row[j] for row in r[3]] for r in results]))
    # the fits without each block: the runs share their seed (the same noise), so a difference
    # of two runs' shifts takes its jackknife error from the paired blocks
    for j, name in ((7, "width_shift_jackknife"), (8, "frequency_shift_jackknife")):
        ds[name] = (("run", "k", "block"), np.array([[row[j] for row in r[3]] for r in results]))
    ds.attrs.update(discard=DISCARD, blocks=BLOCKS,
                    note="shifts: fitted/linear - 1 of the Brillouin half width b and frequency")

    figure(ds, args)


#: the paired changes of the record: (run at 5 %, its run at 0.5 %)
PAIRS = {"hamiltonian": (1, 0), "pairs": (2, 0), "navier-stokes": (4, 3)}


def change(ds, name, run, base):
    """The change of a shift from the run ``base`` to ``run`` (the same seed) and its paired
    jackknife error, per k."""
    blocks = ds.block.size
    d = ds[name].values[run] - ds[name].values[base]
    jd = ds[name + "_jackknife"].values[run] - ds[name + "_jackknife"].values[base]
    err = np.sqrt((blocks - 1) / blocks * ((jd - jd.mean(axis=1, keepdims=True)) ** 2).sum(axis=1))
    return d, err


def figure(ds, args):
    import matplotlib.pyplot as plt
    fig, axes = plt.subplots(1, 3, figsize=(14, 4))
    for r in range(ds.run.size):
        if ds.level.values[r] > 0.01:
            continue
        axes[0].errorbar(ds.m.values[r], 100 * ds.frequency_shift.values[r],
                         100 * ds.frequency_shift_err.values[r], fmt="o-", capsize=3,
                         label=f"{ds.form.values[r]}, 0.5 %: frequency")
        axes[0].errorbar(ds.m.values[r], 100 * ds.width_shift.values[r],
                         100 * ds.width_shift_err.values[r], fmt="s:", capsize=3,
                         label=f"{ds.form.values[r]}, 0.5 %: half width")
    for ax, name in zip(axes[1:], ("frequency_shift", "width_shift")):
        for form, (run, base) in PAIRS.items():
            d, err = change(ds, name, run, base)
            ax.errorbar(ds.m.values[run], 100 * d, 100 * err, fmt="o-", capsize=3,
                        label=f"{form}: 5 % less 0.5 %")
    axes[0].set_ylabel("fitted / linear − 1 (%)")
    axes[1].set_ylabel("change of ω_B/linear from 0.5 % to 5 % (%)")
    axes[2].set_ylabel("change of b/linear from 0.5 % to 5 % (%)")
    for ax in axes:
        ax.axhline(0.0, color="k", lw=0.6)
        ax.set_xlabel("m (k f̂(k); k for navier-stokes)")
        ax.legend(fontsize=7)
    fig.tight_layout()
    save(ds, fig, args)


if __name__ == "__main__":
    sys.exit(main())
