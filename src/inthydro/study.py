"""Convergence studies: sweeps in r0, grid size, kernel and quadrature, errors against a reference,
fitted orders — an xarray Dataset with dimensions ``(kernel, quadrature, r0, n)``.

References
    ``navier-stokes``  the reference model (Eqs. 7–9) on the same grid: the limit r0 → 0 (Eq. 6);
    ``analytic``       the exact linear Navier–Stokes–Fourier mode (EQUATIONS.md §4 with
                       ``k_eff = k``) of a ``sound_wave`` or ``shear_wave`` case, ideal gas;
    ``finest``         the run with the smallest r0 and the largest n of the same kernel and
                       quadrature, resampled spectrally onto each grid (its own entry is NaN).

Errors are absolute: ``L2 = sqrt(mean((a - b)²))`` and ``L∞ = max |a - b|`` of each field
(``rho, vx…, T, p, e``) at ``t_end``.  Orders are least-squares slopes of ``log(error)``
against ``log(r0)`` (``order_r0_*``, for each n) and against ``-log(n)`` (``order_n_*``, for each
r0), each with its standard error (``*_stderr``).

Runs go to a process pool (one FFT thread each) and each finished run is cached in
``STUDY.runs/`` beside the study file, so that a study run again re-uses what it already did.
"""
from __future__ import annotations

import hashlib
import math
import multiprocessing
import os
import time
from concurrent.futures import ProcessPoolExecutor, as_completed
from pathlib import Path

import numpy as np

from . import __version__
from .cases import build, dumps, load, resolve
from .fft import available_cores

REFERENCES = ("navier-stokes", "analytic", "finest")


# ---- one run ---------------------------------------------------------------------------------
def run_final_state(case):
    """March a resolved case to ``t_end``: ``(final state, seconds)``."""
    t0 = time.perf_counter()
    run = build(case)
    y, _ = run.simulation.advance(run.state, run.times[0], run.times[-1])
    return y, time.perf_counter() - t0


def _worker_init():
    os.environ["INTHYDRO_THREADS"] = "1"


def case_key(case):
    """The cache name of a run: its resolved case and the package version (a new version may
    compute differently, so it never re-uses an older one's runs)."""
    return hashlib.sha1((__version__ + "\n" + dumps(case)).encode()).hexdigest()[:16]


def _cached(cache, case):
    path = cache / f"{case_key(case)}.npz"
    if path.exists():
        with np.load(path) as data:
            return data["state"], float(data["seconds"])
    return None


def _store(cache, case, state, seconds):
    cache.mkdir(parents=True, exist_ok=True)
    path = cache / f"{case_key(case)}.npz"
    tmp = path.with_suffix(".tmp.npz")
    np.savez(tmp, state=state, seconds=seconds, case=dumps(case))
    os.replace(tmp, path)   # never a half-written cache entry


def run_all(cases, cache, workers=None, log=None):
    """Final states of every case (a list of resolved cases), cached in ``cache``."""
    results, todo = {}, []
    for i, case in enumerate(cases):
        hit = _cached(cache, case)
        if hit is None:
            todo.append(i)
        else:
            results[i] = hit
    if log is not None:
        log(f"{len(cases)} runs: {len(cases) - len(todo)} from {cache}, {len(todo)} to do")
    for done, (i, result) in enumerate(_finished(cases, todo, workers or available_cores()), 1):
        results[i] = result
        _store(cache, cases[i], *result)
        if log is not None:
            log(f"run {done}/{len(todo)} done in {result[1]:.1f} s: {_describe(cases[i])}")
    return [results[i] for i in range(len(cases))]


def _finished(cases, todo, workers):
    """``(index, (state, seconds))`` of each case in ``todo`` as it finishes: in a process pool
    when there are workers and runs enough, else one after another here."""
    if workers > 1 and len(todo) > 1:
        # spawned, not forked: a fork would inherit FFTW's thread pool without its threads
        context = multiprocessing.get_context("spawn")
        with ProcessPoolExecutor(max_workers=workers, initializer=_worker_init,
                                 mp_context=context) as pool:
            futures = {pool.submit(run_final_state, cases[i]): i for i in todo}
            for future in as_completed(futures):
                yield futures[future], future.result()
    else:
        for i in todo:
            yield i, run_final_state(cases[i])


def _describe(case):
    k, m = case["kernel"], case["model"]
    if m["equations"] != "integral":
        return f"{m['equations']}, n={case['grid']['shape']}"
    return f"{k['name']}, {k['quadrature']}, r0={k['r0']:g}, n={case['grid']['shape']}"


# ---- errors and orders -----------------------------------------------------------------------
def resample(y, shape):
    """Spectral resampling of a periodic state (components first) onto ``shape``: exact for a
    field without modes at or above the coarser grid's Nyquist wavenumber (dropped: it has no
    unique image on the other grid)."""
    src = y.shape[1:]
    if tuple(src) == tuple(shape):
        return y
    axes = tuple(range(1, len(shape) + 1))
    comps = range(y.shape[0])
    src_idx, dst_idx = [], []
    for n_src, n_dst in zip(src, shape):
        keep = (min(n_src, n_dst) - 1) // 2
        modes = list(range(0, keep + 1)) + list(range(-keep, 0))
        src_idx.append([m % n_src for m in modes])
        dst_idx.append([m % n_dst for m in modes])
    out = np.zeros((y.shape[0],) + tuple(shape), dtype=complex)
    out[np.ix_(comps, *dst_idx)] = np.fft.fftn(y, axes=axes)[np.ix_(comps, *src_idx)]
    return np.fft.ifftn(out, axes=axes).real * (math.prod(shape) / math.prod(src))


def fit_order(x, err):
    """Least-squares slope of ``log(err)`` against ``log(x)`` and its standard error; NaN where
    fewer than two finite positive errors (stderr NaN with two: no degrees of freedom)."""
    x, err = np.asarray(x, float), np.asarray(err, float)
    ok = np.isfinite(err) & (err > 0)
    if ok.sum() < 2:
        return math.nan, math.nan
    lx, le = np.log(x[ok]), np.log(err[ok])
    A = np.vstack([lx, np.ones_like(lx)]).T
    coef, res, *_ = np.linalg.lstsq(A, le, rcond=None)
    if ok.sum() == 2:
        return float(coef[0]), math.nan
    resid = le - A @ coef
    s2 = float(resid @ resid) / (ok.sum() - 2)
    cov = s2 * np.linalg.inv(A.T @ A)
    return float(coef[0]), float(math.sqrt(cov[0, 0]))


def analytic_state(case, model):
    """The exact linear NSF solution at ``t_end`` of a sound or shear wave (ideal gas)."""
    from .models import linear

    ic, fc = case["initial"], case["fluid"]
    if ic["type"] not in ("sound_wave", "shear_wave"):
        raise ValueError(f"reference='analytic': no closed form for initial.type={ic['type']!r} "
                         "(sound_wave, shear_wave)")
    if fc["eos"] != "ideal":
        raise ValueError(f"reference='analytic': needs fluid.eos='ideal', not {fc['eos']!r}")
    from .cases.initial import background

    eos, grid = model.eos, model.grid
    rho0, T0, _ = background(eos, ic)
    c = float(eos.sound_speed(rho0, T0))
    k = 2 * math.pi * ic["mode"] / grid.length[0]
    X = grid.mesh(sparse=False)[0]
    phase = np.exp(1j * k * X)
    t = case["time"]["t_end"]
    A = ic["amplitude"]
    v = np.zeros((grid.ndim,) + grid.shape)
    if ic["type"] == "sound_wave":
        amps = linear.evolve(k, t, [A * rho0, A * c, (eos.gamma - 1) * T0 * A], rho0=rho0, T0=T0,
                             gas_constant=eos.gas_constant, gamma=eos.gamma,
                             viscosity=fc["viscosity"], bulk_viscosity=fc["bulk_viscosity"],
                             conductivity=fc["conductivity"])
        rho = rho0 + (amps[0] * phase).real
        v[0] = (amps[1] * phase).real
        T = T0 + (amps[2] * phase).real
    else:
        rho, T = np.full(grid.shape, rho0), np.full(grid.shape, T0)
        v[1] = A * c * math.exp(linear.transverse_rate(k, rho0, fc["viscosity"]) * t) * np.cos(k * X)
    return model.conserved(rho, v, T)


# ---- the study -------------------------------------------------------------------------------
def _grid_shape(n, d):
    return [n] * d


def converge(case_path, r0s, ns=None, kernels=None, quadratures=("continuum",),
             reference="navier-stokes", overrides=(), out=None, workers=None, log=None):
    """Run the sweep and return its Dataset (written to ``out`` when given)."""
    import xarray as xr

    if reference not in REFERENCES:
        raise ValueError(f"reference={reference!r}: must be one of {', '.join(REFERENCES)}")
    base, _ = load(case_path, overrides)
    d = len(base["grid"]["shape"])
    ns = list(ns) if ns else [base["grid"]["shape"][0]]
    kernels = list(kernels) if kernels else [base["kernel"]["name"]]
    r0s, quadratures = sorted(r0s, reverse=True), list(quadratures)
    for name, values in (("r0", r0s), ("n", ns)):
        if not values:
            raise ValueError(f"{name}=[]: give at least one value")
    if any(not (math.isfinite(r) and r > 0) for r in r0s):
        raise ValueError(f"r0={r0s!r}: every r0 must be a finite number > 0")
    if any(n < 2 for n in ns):
        raise ValueError(f"n={ns!r}: every n must be >= 2")

    def variant(equations, *changes):
        c = {s: dict(v) for s, v in base.items()}
        c["model"]["equations"] = equations
        for (section, key), value in (item for change in changes for item in change.items()):
            c[section][key] = value
        return resolve(c)

    grid_case = {n: {("grid", "shape"): _grid_shape(n, d)} for n in ns}
    integral = [(kn, q, r0, n) for kn in kernels for q in quadratures for r0 in r0s for n in ns]
    cases = [variant("integral", grid_case[n], {("kernel", "name"): kn, ("kernel", "quadrature"): q,
                                                ("kernel", "r0"): r0})
             for kn, q, r0, n in integral]
    ref_cases = {}
    if reference == "navier-stokes":
        ref_cases = {n: variant("navier-stokes", grid_case[n]) for n in ns}
    all_cases = cases + list(ref_cases.values())
    for c in all_cases:   # validate every case before any run starts
        build(c)
    cache = Path(f"{os.fspath(out)}.runs") if out is not None else Path(".inthydro-study.runs")
    results = run_all(all_cases, cache, workers, log)
    finals = dict(zip(integral, results[:len(cases)]))
    ref_finals = dict(zip(ref_cases, results[len(cases):]))

    models = {n: build(variant("navier-stokes", grid_case[n])).model for n in ns}
    names = list(models[ns[0]].fields(results[0][0]))
    shape = (len(kernels), len(quadratures), len(r0s), len(ns))
    data = {f"error_{norm}_{f}": np.full(shape, np.nan) for norm in ("l2", "linf") for f in names}
    seconds = np.full(shape, np.nan)
    for (kn, q, r0, n), (y, secs) in finals.items():
        i = (kernels.index(kn), quadratures.index(q), r0s.index(r0), ns.index(n))
        seconds[i] = secs
        if reference == "navier-stokes":
            ref = ref_finals[n][0]
        elif reference == "analytic":
            ref = analytic_state(variant("navier-stokes", grid_case[n]), models[n])
        else:
            finest = (kn, q, min(r0s), max(ns))
            if (kn, q, r0, n) == finest:
                continue
            ref = resample(finals[finest][0], _grid_shape(n, d))
        a, b = models[n].fields(y), models[n].fields(ref)
        for f in names:
            diff = a[f] - b[f]
            data[f"error_l2_{f}"][i] = math.sqrt(float(np.mean(diff * diff)))
            data[f"error_linf_{f}"][i] = float(np.max(np.abs(diff)))

    dims = ("kernel", "quadrature", "r0", "n")
    ds = xr.Dataset({name: (dims, value, {"long_name": name.replace("_", " "), "units": "1"})
                     for name, value in data.items()},
                    coords={"kernel": kernels, "quadrature": quadratures, "r0": r0s, "n": ns})
    ds["run_time"] = (dims, seconds, {"long_name": "wall time of the run", "units": "s"})
    for name in list(data):
        if len(r0s) > 1:
            _add_orders(ds, name, "r0", np.asarray(r0s, float), "r0")
        if len(ns) > 1:
            _add_orders(ds, name, "n", 1.0 / np.asarray(ns, float), "1/n")
    ds.attrs.update({"Conventions": "CF-1.10", "title": f"inthydro convergence study of {case_path}",
                     "reference": reference, "case": dumps(base),
                     "source": "inthydro converge"})
    if out is not None:
        tmp = Path(f"{os.fspath(out)}.tmp")
        ds.to_netcdf(tmp)
        os.replace(tmp, out)
    return ds


def _add_orders(ds, name, dim, x, label):
    """``order_<dim>_…`` and its ``_stderr``: the slope of ``log ds[name]`` against ``log x``
    along ``dim``, for every value of the other dimensions."""
    fits = np.apply_along_axis(lambda err: fit_order(x, err), ds[name].dims.index(dim),
                               ds[name].values)
    dims = tuple(dm for dm in ds[name].dims if dm != dim)
    order_name = name.replace("error_", f"order_{dim}_")
    axis = ds[name].dims.index(dim)
    ds[order_name] = (dims, np.take(fits, 0, axis=axis),
                      {"long_name": f"fitted order in {label} of {name}", "units": "1"})
    ds[order_name + "_stderr"] = (dims, np.take(fits, 1, axis=axis),
                                  {"long_name": f"standard error of {order_name}", "units": "1"})


def plot_study(ds, out, field=None):
    """Log–log errors against r0 (or n when r0 is a single value), one line per kernel,
    quadrature and n (or r0), fitted slopes in the legend; one panel per field."""
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    names = [v[len("error_l2_"):] for v in ds.data_vars if v.startswith("error_l2_")]
    if field is not None:
        names = [field]
    along_r0 = ds.sizes["r0"] > 1
    cols = min(3, len(names))
    rows = math.ceil(len(names) / cols)
    fig, panels = plt.subplots(rows, cols, figsize=(4.4 * cols, 3.8 * rows), squeeze=False)
    for ax in panels.flat[len(names):]:
        ax.set_visible(False)
    for ax, f in zip(panels.flat, names):
        err = ds[f"error_l2_{f}"]
        for kn in ds.kernel.values:
            for q in ds.quadrature.values:
                other = ds.n.values if along_r0 else ds.r0.values
                for o in other:
                    sel = dict(kernel=kn, quadrature=q, **({"n": o} if along_r0 else {"r0": o}))
                    y = err.sel(**sel).values
                    x = ds.r0.values if along_r0 else ds.n.values
                    order_name = f"order_r0_l2_{f}" if along_r0 else f"order_n_l2_{f}"
                    slope = float(ds[order_name].sel(**sel)) if order_name in ds else math.nan
                    label = f"{kn} {q}" + (f" n={o}" if len(other) > 1 else "") + \
                        (f": {slope:.2f}" if math.isfinite(slope) else "")
                    ax.loglog(x, y, marker="o", label=label)
        ax.set_xlabel("r0" if along_r0 else "n")
        ax.set_ylabel(f"L2 error of {f}")
        ax.set_title(f)
        ax.grid(True, which="both", alpha=0.3)
        ax.legend(fontsize=7, title="slope", title_fontsize=7)
    fig.suptitle(f"errors against {ds.attrs.get('reference', 'the reference')}")
    fig.tight_layout()
    fig.savefig(out, dpi=110)
    plt.close(fig)
