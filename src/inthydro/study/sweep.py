"""The sweep of a convergence study: the cases of every (kernel, quadrature, r0, n), their errors
against the reference at ``t_end`` and the fitted orders, as one xarray Dataset.

Everything is checked before the first run: the keys the sweep sets (refused in ``overrides``),
a fluctuating case (one random sample has no order), repeated values, the reference, every case,
the output file and figure.  A study whose output exists is continued only when asked
(``resume``: the finished runs cached in ``STUDY.nc.runs/`` are re-used and the study and the
figure it drew written again) or started afresh (``overwrite``: the cache is cleared); nothing
else replaces a file.  Runs go to as many workers as there are cores, fewer when their memory
would not fit; under ``mpirun`` they are split between the ranks, each run on one process
(:func:`~.runs.run_all`), and rank 0 writes the study.  A case of an SPH form
(``model.equations = "sph"``) is swept and read by its own model; its navier-stokes reference
is the same fluid without the form.
"""
from __future__ import annotations

import math
import os
import warnings
from pathlib import Path

import numpy as np

from .._checks import figure_path, writable_path
from ..cases import build, dumps, load, parse_set, resolve
from ..cases.resources import available_memory, size
from ..fft import available_cores
from ..parallel import World
from ..smoothing import conventions
from ..io.netcdf import STUDY_SOURCE as SOURCE
from .fit import add_orders
from .references import analytic_state, check_reference, resample
from .runs import RunCache, run_all, user_cache


def _distinct(name, values):
    values = list(values)
    if not values:
        raise ValueError(f"{name}=[]: give at least one value")
    for v in values:
        if values.count(v) > 1:
            raise ValueError(f"{name}={values!r}: {v!r} is given twice")
    return values


#: the values of a swept key that an override may still choose: the model the sweep runs, the
#: paper's integral equations or an SPH scheme's limit, against its reference
FREE = {("model", "equations"): ("integral", "sph")}


def _swept_keys(overrides, swept):
    """Refuse an override of a key the sweep sets itself (it would be silently replaced), but
    for the values of :data:`FREE`."""
    for item in overrides:
        section, key, value = parse_set(item) if isinstance(item, str) else item
        option = swept.get((section, key))
        if option is not None and value not in FREE.get((section, key), ()):
            raise ValueError(f"--set {section}.{key}: set by the study itself ({option}); "
                             "not an override here")


def _study_attrs(path):
    """The global attributes of ``path`` if it is a file written by :func:`converge`, else None."""
    import netCDF4
    try:
        with netCDF4.Dataset(path) as ds:
            attrs = {name: ds.getncattr(name) for name in ds.ncattrs()}
    except OSError:
        return None
    return attrs if attrs.get("source") == SOURCE else None


def is_study(path):
    """Whether ``path`` is a file written by :func:`converge`."""
    return _study_attrs(path) is not None


def _check_outputs(out, plot, resume, overwrite):
    """Refuse, before anything runs, a study output or figure that is not safe to write: an
    existing file is replaced only with ``overwrite``, or with ``resume`` when it is this study
    (the study file, and the figure that study file says it drew)."""
    if resume and overwrite:
        raise ValueError("resume and overwrite: give one of them, not both")
    if out is None:
        if plot is not None:
            figure_path("plot", plot, overwrite)
        return RunCache(user_cache())
    out = os.fspath(out)
    cache = RunCache(f"{out}.runs")
    writable_path("out", out, overwrite=True)            # its folder, and not a folder itself
    previous = _study_attrs(out) if os.path.exists(out) else None
    if os.path.exists(out) and not overwrite:
        if previous is None:
            raise ValueError(f"out={out!r}: not a study written by inthydro converge; refusing to "
                             "replace it (--overwrite would)")
        if not resume:
            raise ValueError(f"out={out!r}: file exists (pass --resume to continue this study, "
                             "--overwrite to start it afresh)")
    if plot is not None:
        drew = previous is not None and previous.get("figure") == os.path.abspath(plot)
        figure_path("plot", plot, overwrite=overwrite or (resume and drew))
    held = len(cache.entries())
    if held and not (resume or overwrite):
        raise ValueError(f"out={out!r}: {held} finished runs of an earlier study are cached in "
                         f"{os.fspath(cache.folder)!r} (pass --resume to re-use them, --overwrite "
                         "to start afresh)")
    return cache


def _in_our_terms(kc, ndim):
    """The case's kernel stated as ours (convention ``inthydro``, our name, r0): a sweep's
    ``--r0`` and ``--kernel`` are ours, whatever convention the case file is written in."""
    if kc["convention"] != "inthydro" or "h" in kc:
        if "h" in kc:
            kc["name"], kc["r0"] = conventions.resolve(kc["convention"], kc["name"], kc.pop("h"), ndim)
        else:
            kc["name"] = conventions.entry(kc["convention"], kc["name"], ndim).kernel
        kc["convention"] = "inthydro"


def converge(case_path, r0s, ns=None, kernels=None, quadratures=None, reference="navier-stokes",
             overrides=(), out=None, plot=None, resume=False, overwrite=False, workers=None,
             log=None):
    """Run the sweep and return its Dataset (written to ``out``, its figure to ``plot``).

    ``ns``, ``kernels``, ``quadratures`` default to the case's own grid (any shape; ``n`` is its
    first axis), kernel and quadrature; given, ``n`` sets every axis to ``n`` cells.  Without
    ``out`` the runs are cached in the user cache (:func:`~inthydro.study.runs.user_cache`)."""
    import xarray as xr

    base, _ = load(case_path, overrides)
    swept = {("model", "equations"): f"integral or sph runs against reference={reference!r}",
             ("kernel", "r0"): "--r0", ("kernel", "h"): "--r0"}
    swept.update({key: option for key, option, given in (
        (("kernel", "name"), "--kernel", kernels), (("kernel", "quadrature"), "--quadrature", quadratures),
        (("grid", "shape"), "--n", ns)) if given})
    _swept_keys(overrides, swept)
    if base["fluctuations"]["enabled"]:
        raise ValueError("fluctuations.enabled=true: a study fits orders to each run's error at "
                         "t_end, and a fluctuating run's is that of one random sample, which does "
                         "not fall with r0 or n (an order needs averages over many runs); set "
                         "fluctuations.enabled=false")
    check_reference(reference, base)
    cache = _check_outputs(out, plot, resume, overwrite)
    d = len(base["grid"]["shape"])
    _in_our_terms(base["kernel"], d)
    r0s = sorted(_distinct("r0", r0s), reverse=True)
    if any(not (isinstance(r, (int, float)) and math.isfinite(r) and r > 0) for r in r0s):
        raise ValueError(f"r0={r0s!r}: every r0 must be a finite number > 0")
    shapes = {n: [n] * d for n in _distinct("n", ns)} if ns else \
        {base["grid"]["shape"][0]: list(base["grid"]["shape"])}
    ns = list(shapes)
    if any(n < 2 for n in ns):
        raise ValueError(f"n={ns!r}: every n must be >= 2")
    kernels = _distinct("kernel", kernels) if kernels else [base["kernel"]["name"]]
    quadratures = _distinct("quadrature", quadratures) if quadratures else \
        [base["kernel"]["quadrature"]]

    def variant(equations, *changes):
        c = {s: dict(v) for s, v in base.items()}
        for (section, key), value in (item for change in changes for item in change.items()):
            c[section][key] = value
        # the model as an override: resolve drops the other models' own sections ([sph],
        # [integral]), so the reference runs the same fluid without them (model.energy kept)
        return resolve(c, [("model", "equations", equations)])

    grid_case = {n: {("grid", "shape"): shapes[n]} for n in ns}
    integral = [(kn, q, r0, n) for kn in kernels for q in quadratures for r0 in r0s for n in ns]
    own = "sph" if base["model"]["equations"] == "sph" else "integral"   # the swept model
    cases = [variant(own, grid_case[n], {("kernel", "name"): kn, ("kernel", "quadrature"): q,
                                         ("kernel", "r0"): r0})
             for kn, q, r0, n in integral]
    ref_cases = {n: variant("navier-stokes", grid_case[n]) for n in ns} \
        if reference == "navier-stokes" else {}
    all_cases = cases + list(ref_cases.values())
    if reference == "finest" and len(r0s) == len(ns) == 1:
        raise ValueError("reference='finest': the study has one run per kernel and quadrature, "
                         "its own finest; give more than one r0 or n")
    models, memory = {}, 0
    for c in all_cases:   # validate every case before any run starts
        run = build(c, serial=True)
        memory = max(memory, run.memory)
        if c["model"]["equations"] == "navier-stokes":
            models[c["grid"]["shape"][0]] = run.model
        del run
    models.update({n: build(variant("navier-stokes", grid_case[n]), serial=True).model
                   for n in ns if n not in models})
    world = World()
    if not world.is_root:
        log = None                                   # rank 0 tells
    if overwrite and world.is_root:
        cache.clear()                                # before any rank looks in it (run_all)
    workers = workers or (available_cores() if world.size == 1 else 1)
    room = available_memory()
    if room is not None and workers > 1 and workers * memory > room:
        workers = max(1, int(room // memory))
        if log is not None:
            log(f"{workers} worker(s): a run needs about {size(memory)}, {size(room)} available")
    results = run_all(all_cases, cache, workers, log, world)
    finals = dict(zip(integral, results[:len(cases)]))
    ref_finals = dict(zip(ref_cases, results[len(cases):]))

    own = {}

    def fields(run, y):
        """The fields of a state ``y`` of the integral ``run`` (its key), read as that run's
        model reads them: the paper's form as navier-stokes does, an SPH form's state
        ``(σ, j[, ρ_SPH])`` by its own model (ρ_SPH = f * σ with summation density)."""
        if base["model"]["equations"] != "sph":
            return models[run[3]].fields(y)
        if run not in own:
            with warnings.catch_warnings():     # the build's warnings were shown before the runs
                warnings.simplefilter("ignore")
                own[run] = build(cases[integral.index(run)], serial=True).model
        return own[run].fields(y)

    shape = (len(kernels), len(quadratures), len(r0s), len(ns))
    data, names = {}, None
    seconds = np.full(shape, np.nan)
    for (kn, q, r0, n), (y, secs) in finals.items():
        i = (kernels.index(kn), quadratures.index(q), r0s.index(r0), ns.index(n))
        seconds[i] = secs
        if reference == "finest":
            finest = (kn, q, min(r0s), max(ns))
            if (kn, q, r0, n) == finest:
                continue
            # the finest run's state on this grid, read by that run's model on this grid
            b = fields((kn, q, min(r0s), n), resample(finals[finest][0], shapes[n]))
        elif reference == "navier-stokes":
            b = models[n].fields(ref_finals[n][0])
        else:
            b = models[n].fields(analytic_state(variant("navier-stokes", grid_case[n]), models[n]))
        a = fields((kn, q, r0, n), y)
        if names is None:     # the run's fields that the reference has too (an SPH form's σ)
            names = [f for f in a if f in b]
            data = {f"error_{norm}_{f}": np.full(shape, np.nan)
                    for norm in ("l2", "linf") for f in names}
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
            add_orders(ds, name, "r0", np.asarray(r0s, float), "r0")
        if len(ns) > 1:
            add_orders(ds, name, "n", 1.0 / np.asarray(ns, float), "1/n")
    ds.attrs.update({"Conventions": "CF-1.10", "title": f"inthydro convergence study of {case_path}",
                     "reference": reference, "case": dumps(base), "source": SOURCE})
    if plot is not None:
        ds.attrs["figure"] = os.path.abspath(plot)     # what a resumed study may draw again
    if out is not None and world.is_root:
        tmp = Path(f"{os.fspath(out)}.tmp")
        ds.to_netcdf(tmp)
        os.replace(tmp, out)
    if plot is not None and world.is_root:
        from .plot import plot_study
        plot_study(ds, plot)
    world.barrier()                                  # the files are there when any rank returns
    return ds
