"""Fitted orders of convergence: least-squares slopes of ``log(error)`` with standard errors."""
from __future__ import annotations

import math

import numpy as np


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


def add_orders(ds, name, dim, x, label):
    """``order_<dim>_…`` and its ``_stderr``: the slope of ``log ds[name]`` against ``log x``
    along ``dim``, for every value of the other dimensions."""
    fits = np.apply_along_axis(lambda err: fit_order(x, err), ds[name].dims.index(dim),
                               ds[name].values)
    dims = tuple(dm for dm in ds[name].dims if dm != dim)
    order_name = name.replace("error_", f"order_{dim}_")
    axis = ds[name].dims.index(dim)
    ds[order_name] = (dims, np.take(fits, 0, axis=axis),
                      {"long_name": f"fitted order in {label} of {name}", "units": "1",
                       "comment": "NaN where fewer than two errors are finite and > 0"})
    ds[order_name + "_stderr"] = (dims, np.take(fits, 1, axis=axis),
                                  {"long_name": f"standard error of {order_name}", "units": "1",
                                   "comment": "NaN where the fit has two points (the line through "
                                              "them leaves no residual to estimate an error from) "
                                              "or the order is NaN"})


def summary(ds):
    """The fitted orders of a study as lines to print, one per axis and per value of the other
    dimensions: ``order in r0 (gaussian/continuum/64): rho 2.001±0.004, vx …``.  An order
    without standard error (a fit of two points) is shown without ±, and the line says why; a
    field without an order (fewer than two errors > 0) is named at the end, never shown as
    'nan'."""
    lines = []
    for axis in ("r0", "n"):
        names = [n for n in ds.data_vars
                 if n.startswith(f"order_{axis}_l2_") and not n.endswith("_stderr")]
        if not names:
            continue
        dims = ds[names[0]].dims
        for index in np.ndindex(ds[names[0]].shape):
            label = "/".join(f"{ds[dim].values[i]}" for dim, i in zip(dims, index))
            parts, bare, none = [], [], []
            for name in names:
                field = name[len(f"order_{axis}_l2_"):]
                order = float(ds[name].values[index])
                stderr = float(ds[name + "_stderr"].values[index])
                if not math.isfinite(order):
                    none.append(field)
                elif math.isfinite(stderr):
                    parts.append(f"{field} {order:.3f}±{stderr:.3f}")
                else:
                    parts.append(f"{field} {order:.3f}")
                    bare.append(field)
            notes = []
            if bare:
                notes.append("2 points: no standard error" if len(bare) == len(parts) else
                             f"{', '.join(bare)}: 2 points, no standard error")
            if none:
                notes.append(f"no order for {', '.join(none)}: fewer than 2 errors > 0")
            head = f"order in {axis} ({label}): "
            if not parts:
                lines.append(head + "none (fewer than 2 errors > 0)")
            else:
                lines.append(head + ", ".join(parts) + (f" ({'; '.join(notes)})" if notes else ""))
    return lines
