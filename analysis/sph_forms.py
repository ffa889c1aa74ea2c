"""What each SPH form changes: its continuum limit (docs/theory/particles.md#sph-limits) against the
paper's Eqs. 10–11 and against navier-stokes, and its order in r0.

Two 2D flows, every model on the same grid with the same fixed dt and RK4 (so that they differ
only in their equations), the rms velocity difference ``(⟨|v − v_ref|²⟩)^½`` at the end:
- Taylor–Green as ``taylor_green_wcsph_2d`` sets it (L = 1, U = 1, Re = 100, c0 = 10, linear
  equation of state, isothermal) with PySPH's ``Gaussian`` at h = 1/16, 1/32, 1/64 (r0 = h),
  N = 32, t = 0.1, dt = 1e-3;
- Kelvin–Helmholtz as ``kelvin_helmholtz_2d`` sets it, isothermal (T0 = 2.5, c = 1.58) and
  2/3-dealiased, layers of thickness 0.05, gaussian r0 = 0.02, 0.01, 0.005, N = 48, t = 0.1, dt =
  1e-3.  Its fluid is an ideal gas held at T0, ``p = c² ρ``, for which the two pressure forms are
  one (``p_i/ρ_i² + p_j/ρ_j² = c²(ρ_i + ρ_j)/(ρ_i ρ_j)``), and it starts at uniform density, for
  which continuity density is summation density (docs/theory/particles.md#sph-limits): it runs
  ``sym-cont-morris`` only.

The forms: ``sym-cont-morris`` (symmetric pressure, continuity density, Morris viscosity: the scheme
examples/pysph_taylor_green.py runs in PySPH), ``sop-cont-morris`` (sum-over-product pressure),
``sym-sum-morris`` (summation density), ``sym-cont-monaghan`` (Monaghan's artificial viscosity
alone, α = 8ν/(h c0) = 0.128 so that its unregularized small-k viscosity α h c0/8 is ν at h = 1/16 —
0.990 ν with the regularization kept, docs/theory/particles.md#sph-limits; Taylor–Green only), and
the paper's form.  Morris's limit r0 → 0 is ``ν∇²v``, navier-stokes with ζ = −η/3: against
navier-stokes (ζ = 0) it levels off at that difference, ``error_limit`` (the form with the spectral
kernel against navier-stokes); ``error_own`` is each against its own r0 → 0 limit.
"""
import sys
import warnings
from pathlib import Path

import numpy as np
import xarray as xr

from common import parse, save
from inthydro.cases import load
from inthydro.cases.build import build
from inthydro.integrators import classic_rk4

CASES = Path(__file__).resolve().parent.parent / "cases"

FORMS = {"sym-cont-morris": ("symmetric", "morris", "continuity"),
         "sop-cont-morris": ("sum-over-product", "morris", "continuity"),
         "sym-sum-morris": ("symmetric", "morris", "summation"),
         "sym-cont-monaghan": ("symmetric", "monaghan", "continuity"),
         "paper": None}

FLOWS = {
    "taylor_green": dict(case="taylor_green_wcsph_2d.toml", r0=[1 / 16, 1 / 32, 1 / 64],
                         sets=["grid.shape=[32,32]", "time.t_end=0.1", "time.dt=1e-3",
                               'kernel.name="Gaussian"'], width="kernel.h",
                         forms=list(FORMS)),
    "kelvin_helmholtz": dict(case="kelvin_helmholtz_2d.toml", r0=[0.02, 0.01, 0.005],
                             sets=["grid.shape=[48,48]", "time.t_end=0.1", "time.dt=1e-3",
                                   "initial.thickness=0.05", "model.energy=false"],
                             width="kernel.r0",
                             forms=["sym-cont-morris", "paper"]),
}
MONAGHAN_ALPHA = 0.128


def velocity(case, sets):
    """The velocity at t_end of ``case`` with ``sets``, marched at its fixed dt."""
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")          # fluid keys a form does not use
        run = build(load(CASES / case, sets)[0])
    tc = run.case["time"]
    steps = int(round(tc["t_end"] / tc["dt"]))
    step, y = classic_rk4(run.model.rhs, tc["dt"]), run.state
    for _ in range(steps):
        y = step(y)
    return run.model.primitives(y)[1]


def rms(a, b):
    return float(np.sqrt(np.mean(np.sum((a - b) ** 2, axis=0))))


def form_sets(form):
    if FORMS[form] is None:
        return []
    p, v, d = FORMS[form]
    return ["model.equations=sph", f"sph.pressure={p}", f"sph.viscosity={v}",
            f"sph.density={d}", f"sph.viscosity_alpha={MONAGHAN_ALPHA}"]


def study(flow):
    spec = FLOWS[flow]
    base = spec["sets"]
    ns = velocity(spec["case"], base + ["model.equations=navier-stokes"])
    inviscid = velocity(spec["case"], base + ["model.equations=navier-stokes", "fluid.viscosity=0"])
    forms, r0 = spec["forms"], spec["r0"]
    shape = (len(forms), len(r0))
    err_ns, err_paper, err_own = np.zeros(shape), np.zeros(shape), np.zeros(shape)
    err_limit = np.zeros(len(forms))
    paper = [velocity(spec["case"], base + [f"{spec['width']}={w}"]) for w in r0]
    for i, form in enumerate(forms):
        limit = None
        if form == "paper":                    # the paper's r0 → 0 limit is navier-stokes
            limit = ns
            err_limit[i] = 0.0
        elif form != "sym-cont-monaghan":     # Monaghan's has no spectral-kernel limit
            kernel = ['kernel.convention="inthydro"'] if spec["width"] == "kernel.h" else []
            limit = velocity(spec["case"], base + form_sets(form) + kernel
                             + ['kernel.name="spectral"', "kernel.r0=0.1"])
            err_limit[i] = rms(limit, ns)
        else:
            err_limit[i] = np.nan
        for n, w in enumerate(r0):
            v = paper[n] if form == "paper" else velocity(
                spec["case"], base + form_sets(form) + [f"{spec['width']}={w}"])
            err_ns[i, n], err_paper[i, n] = rms(v, ns), rms(v, paper[n])
            err_own[i, n] = np.nan if limit is None else rms(v, limit)
        print(f"{flow} {form}: vs navier-stokes {err_ns[i]}, vs paper {err_paper[i]}, "
              f"vs own limit {err_own[i]}, limit vs navier-stokes {err_limit[i]:.3e}", flush=True)
    order = np.log(err_own[:, -2] / err_own[:, -1]) / np.log(r0[-2] / r0[-1])
    constant = err_own[:, -1] / np.array(r0[-1]) ** 2
    return xr.Dataset(
        {"error_ns": (("form", "r0"), err_ns, {"long_name": "rms |v - v_NS|", "units": "1"}),
         "error_paper": (("form", "r0"), err_paper,
                         {"long_name": "rms |v - v_paper| at the same r0", "units": "1"}),
         "error_own": (("form", "r0"), err_own,
                       {"long_name": "rms |v - v(r0 -> 0)| of the same form", "units": "1"}),
         "error_limit": (("form",), err_limit,
                         {"long_name": "rms |v(r0 -> 0) - v_NS|", "units": "1"}),
         "error_inviscid": ((), rms(inviscid, ns),
                            {"long_name": "rms |v_NS(eta = 0) - v_NS|", "units": "1"}),
         "order": (("form",), order,
                   {"long_name": "order of error_own between the two smallest r0"}),
         "constant": (("form",), constant,
                      {"long_name": "error_own / r0^2 at the smallest r0", "units": "1"})},
        coords={"form": forms, "r0_index": ("r0", np.arange(len(r0))),
                "r0_value": ("r0", np.array(r0))}).drop_vars("r0_index")


def main(argv=None):
    args = parse("sph_forms", __doc__.splitlines()[0], argv)
    parts = [study(flow).expand_dims(flow=[flow]) for flow in FLOWS]
    ds = xr.concat(parts, dim="flow", join="outer", coords="different", compat="equals")
    ds.attrs["title"] = __doc__.splitlines()[0]
    import matplotlib.pyplot as plt
    fig, axes = plt.subplots(1, 2, figsize=(10, 4))
    for ax, flow in zip(axes, FLOWS):
        sub = ds.sel(flow=flow)
        for form in sub.form.values:
            e = sub.error_ns.sel(form=form)
            if np.isnan(e).all():
                continue
            ax.loglog(sub.r0_value.sel(flow=flow) if "flow" in sub.r0_value.dims
                      else sub.r0_value, e, "o-", label=f"{form} vs NS")
            own = sub.error_own.sel(form=form)
            if not np.isnan(own).all():
                ax.loglog(sub.r0_value, own, "x--", label=f"{form} vs own limit")
        ax.set(title=flow, xlabel="r0", ylabel="rms velocity difference")
        ax.legend(fontsize=6)
    fig.tight_layout()
    save(ds, fig, args)


if __name__ == "__main__":
    sys.exit(main())
