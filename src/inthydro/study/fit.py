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
                      {"long_name": f"fitted order in {label} of {name}", "units": "1"})
    ds[order_name + "_stderr"] = (dims, np.take(fits, 1, axis=axis),
                                  {"long_name": f"standard error of {order_name}", "units": "1"})
