"""A particle snapshot against the continuum solution at the particles' positions and time
(docs/theory/particles.md#particle-codes): per-field L1, L2 and L∞ errors, and the Taylor–Green
metrics SPH papers report (PySPH's ``examples/taylor_green.py``).

The norms are weighted by each particle's volume ``m/ρ`` (``volume``), its mass (``mass``) or
equally (``count``); with weights ``w``:

* ``l1 = Σ w |a − a_ref| / Σ w``, ``l2 = (Σ w (a − a_ref)² / Σ w)^½``, ``linf = max |a − a_ref|``,
  and each relative to the same norm of ``a_ref`` (``rel_l1`` …; NaN where that norm is 0);
* PySPH's metrics, with its equal weights (``np.average``) whatever the norms' weights; of the
  speed ``s = |v|``: ``speed_l1 = ⟨|s − s_ref|⟩ / ⟨|s_ref|⟩`` and
  ``speed_linf = |max s − max s_ref| / max s_ref`` (PySPH's ``l1`` and ``linf``, with the reference
  sampled at the particles, so that an exact snapshot scores 0);
* of the pressure, each with its mean removed: ``p_l1 = ⟨|p' − p'_ref|⟩ / max |p'_ref|``
  (PySPH's ``p_l1``; its ``p − pavg`` removes a local average, here the box mean).
"""
from __future__ import annotations

import numpy as np
import xarray as xr

from .._checks import did_you_mean
from .sampling import sample

WEIGHTS = ("volume", "mass", "count")
#: the fields compared when both the snapshot and the run have them
FIELDS = ("rho", "vx", "vy", "vz", "p", "T")


def weights_of(snapshot, weight):
    """The averaging weights of ``snapshot``'s particles, normalised to sum 1."""
    if weight not in WEIGHTS:
        raise ValueError(f"weight={weight!r}: must be one of {', '.join(WEIGHTS)}"
                         f"{did_you_mean(weight, WEIGHTS)}")
    n = snapshot.sizes["particle"]
    need = {"volume": ("m", "rho"), "mass": ("m",), "count": ()}[weight]
    missing = [c for c in need if c not in snapshot]
    if missing:
        raise ValueError(f"weight={weight!r}: the snapshot has no {' or '.join(missing)} column; "
                         f"read one of another name with --columns ({missing[0]}=NAME), or use "
                         "weight='count' for equal weights")
    if weight == "count":
        w = np.ones(n)
    elif weight == "mass":
        w = np.asarray(snapshot["m"], dtype=float)
    else:
        with np.errstate(divide="ignore", invalid="ignore"):
            w = np.asarray(snapshot["m"], dtype=float) / np.asarray(snapshot["rho"], dtype=float)
    if not (np.isfinite(w).all() and (w >= 0).all() and w.sum() > 0):
        raise ValueError(f"weight={weight!r}: the snapshot's weights are not finite and >= 0")
    return w / w.sum()


def _norms(err, w):
    return (float(np.dot(w, np.abs(err))), float(np.sqrt(np.dot(w, err * err))),
            float(np.max(np.abs(err))))


def compare(run, snapshot, time=None, *, weight="volume", interpolate=None, reference=None):
    """Errors of ``snapshot`` (a particle Dataset) against ``run`` (a run's file or Dataset):
    a Dataset with ``l1, l2, linf, rel_l1, rel_l2, rel_linf`` on the ``field`` dimension, the SPH
    metrics ``speed_l1, speed_linf, p_l1`` where the fields exist, and per particle the positions,
    the reference values ``<f>_ref`` and the errors ``<f>_error``.

    Its attributes: ``time`` (the snapshot's), ``frames`` (the indices of the run's frames the
    reference was read from: one where a frame is at ``time``, two or four where ``interpolate``
    reads between them), ``method`` (how the fields were evaluated at the particles),
    ``interpolation`` (``none``, ``linear`` or ``cubic``), ``weight`` (of the norms),
    ``particles`` (their count) and ``not_compared`` (the run's fields the snapshot lacks).

    ``reference`` (a second run, e.g. navier-stokes beside the limit of the particle code's
    scheme in ``run``) adds the error budget at the same particles and weights, per field on the
    ``field`` dimension and for the velocity vector (``velocity_*``, ``√Σ_a L2(v_a)²``):
    ``budget_particle`` (the snapshot against ``run``: the ``l2`` column), ``budget_smoothing``
    (``run`` against ``reference``) and ``budget_total`` (the snapshot against ``reference``), three
    distances between the same points, so ``|total − particle| ≤ smoothing ≤ total + particle``."""
    ref = sample(run, snapshot, time, interpolate=interpolate)
    other = None if reference is None else sample(reference, snapshot, time,
                                                  interpolate=interpolate)
    fields = [f for f in FIELDS if f in ref and f in snapshot]
    if not fields:
        raise ValueError(f"snapshot: none of the run's fields {', '.join(f for f in FIELDS if f in ref)} "
                         "is a column of the snapshot")
    w = weights_of(snapshot, weight)
    axes = [ax for ax in ("x", "y", "z") if ax in ref]
    out = xr.Dataset({ax: ref[ax] for ax in axes})
    table = {key: [] for key in ("l1", "l2", "linf", "rel_l1", "rel_l2", "rel_linf")}
    if other is not None:
        fields = [f for f in fields if f in other]
        table.update({key: [] for key in BUDGET})
    for f in fields:
        a = np.asarray(snapshot[f], dtype=float)
        b = ref[f].values
        if not np.isfinite(a).all():
            bad = ~np.isfinite(a)
            raise ValueError(f"snapshot: {int(bad.sum())} value(s) of {f} not finite, the first "
                             f"at particle {int(np.argmax(bad))}")
        err = a - b
        absolute, scale = _norms(err, w), _norms(b, w)
        for key, e, s in zip(("l1", "l2", "linf"), absolute, scale):
            table[key].append(e)
            table[f"rel_{key}"].append(e / s if s > 0 else np.nan)
        out[f"{f}_ref"] = ("particle", b, ref[f].attrs)
        out[f"{f}_error"] = ("particle", err, ref[f].attrs)
        if other is not None:
            c = other[f].values
            for key, e in zip(BUDGET, (err, b - c, a - c)):
                table[key].append(_norms(e, w)[1])
    out = out.assign_coords(field=fields)
    for key, values in table.items():
        out[key] = ("field", np.array(values))
    vel = [f"v{ax}" for ax in axes]
    if other is not None and all(v in fields for v in vel):
        rows = [fields.index(v) for v in vel]
        for key in BUDGET:
            out[key.replace("budget", "velocity")] = float(np.sqrt(sum(table[key][i] ** 2
                                                                       for i in rows)))
    if all(v in fields for v in vel):        # PySPH's metrics: equal weights, np.average
        s = np.sqrt(sum(np.asarray(snapshot[v], dtype=float) ** 2 for v in vel))
        s_ref = np.sqrt(sum(ref[v].values ** 2 for v in vel))
        out["speed_l1"] = np.mean(np.abs(s - s_ref)) / np.mean(s_ref)
        out["speed_linf"] = abs(s.max() - s_ref.max()) / s_ref.max()
        out["speed_ref"] = ("particle", s_ref)
        out["speed_error"] = ("particle", s - s_ref)
    if "p" in fields:
        p = np.asarray(snapshot["p"], dtype=float)
        p_ref = ref["p"].values
        p, p_ref = p - p.mean(), p_ref - p_ref.mean()
        top = np.abs(p_ref).max()
        out["p_l1"] = np.mean(np.abs(p - p_ref)) / top if top > 0 else np.nan
    for key, text in METRICS.items():
        if key in out:
            out[key].attrs["long_name"] = text
    out.attrs.update({k: v for k, v in ref.attrs.items() if k in ("time", "frames", "method",
                                                                  "interpolation")})
    if reference is not None:
        out.attrs["reference"] = str(reference) if not isinstance(reference, xr.Dataset) else \
            reference.attrs.get("source", "dataset")
    out.attrs.update(weight=weight, particles=int(snapshot.sizes["particle"]),
                     not_compared=", ".join(f for f in FIELDS if f in ref and f not in snapshot))
    return out


#: the error budget's columns with a ``reference`` (:func:`compare`)
BUDGET = ("budget_particle", "budget_smoothing", "budget_total")

METRICS = {
    "budget_particle": "L2 of the snapshot against the run (the particle error)",
    "budget_smoothing": "L2 of the run against the reference at the particles (the smoothing error)",
    "budget_total": "L2 of the snapshot against the reference (the whole error)",
    "velocity_particle": "sqrt(sum over axes of budget_particle(v)^2)",
    "velocity_smoothing": "sqrt(sum over axes of budget_smoothing(v)^2)",
    "velocity_total": "sqrt(sum over axes of budget_total(v)^2)",
    "l1": "weighted mean of |a - a_ref|", "l2": "weighted rms of a - a_ref",
    "linf": "max |a - a_ref|", "rel_l1": "l1 / weighted mean |a_ref|",
    "rel_l2": "l2 / weighted rms a_ref", "rel_linf": "linf / max |a_ref|",
    "speed_l1": "PySPH l1: mean |s - s_ref| / mean s_ref, s the speed",
    "speed_linf": "PySPH linf: |max s - max s_ref| / max s_ref",
    "p_l1": "PySPH p_l1: mean |p' - p'_ref| / max |p'_ref|, p' without its mean",
}
