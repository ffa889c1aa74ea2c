"""Figures of a run's file: what ``inthydro plot`` draws.

A field at one frame — a line in 1D, an image in 2D, the three mid-plane slices in 3D — or the
diagnostics' time series (``var="diagnostics"``, or one diagnostic by name); for a study's file
(``inthydro converge``) its log–log errors (:func:`~inthydro.study.plot_study`).  Colour maps:
diverging and centred on 0 for velocities, perceptually uniform sequential maps otherwise; axes
and colour bars carry the variables' long names and units.
"""
from __future__ import annotations

import os

import numpy as np

from .._checks import did_you_mean, figure_path
from ..diagnostics import names as diagnostic_names
from .netcdf import STUDY_SOURCE

COLORMAPS = {"rho": "viridis", "T": "inferno", "p": "magma", "e": "cividis"}


def _label(var):
    units = var.attrs.get("units", "")
    name = var.attrs.get("long_name", var.name)
    return name if units in ("", "1") else f"{name} [{units}]"


def _pyplot():
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    return plt


def plot_file(path, out, var=None, time=None, overwrite=False, study=None):
    """Draw ``var`` (default ``rho``) of the file ``path`` at the frame nearest ``time`` (default
    the last) into the image ``out``; returns ``(what, time)``: what was drawn and the frame's
    time (None for time series and studies).  A convergence study's file is drawn by ``study``,
    ``(ds, var, path, out) -> what`` (:func:`inthydro.study.plot.draw_study_file`, which the
    command passes: the study sits above this module)."""
    import xarray as xr

    out = figure_path("out", out, overwrite)
    try:
        ds = xr.open_dataset(path)
    except (OSError, ValueError) as exc:
        first = str(exc).strip().splitlines()[0] if str(exc).strip() else type(exc).__name__
        raise ValueError(f"file={os.fspath(path)!r}: cannot open as netCDF ({first})") from None
    with ds:
        if ds.attrs.get("source") == STUDY_SOURCE:
            if time is not None:
                raise ValueError(f"time={time!r}: a study has no frames; draw a run's file")
            if study is None:
                raise ValueError(f"file={os.fspath(path)!r}: a convergence study; draw it with "
                                 "inthydro plot or inthydro.study.plot.draw_study_file")
            return study(ds, var, path, out), None
        if "time" not in ds.dims:
            raise ValueError(f"file={os.fspath(path)!r}: not a file written by inthydro run or "
                             "inthydro converge")
        axes = tuple(ax for ax in ("x", "y", "z") if ax in ds.dims)
        series = [name for name in diagnostic_names(axes) if name in ds]
        fields = [name for name in ds.data_vars
                  if ds[name].dims[:1] == ("time",) and set(ds[name].dims[1:]) == set(axes)]
        var = var or "rho"
        if var == "diagnostics" and not series:
            raise ValueError(f"var='diagnostics': {os.fspath(path)!r} has no diagnostics")
        if var == "diagnostics" or var in series:
            _series(ds, series if var == "diagnostics" else [var], out)
            return var, None
        if var not in fields:
            known = fields + ["diagnostics"] + series
            raise ValueError(f"var={var!r}: not a field of {os.fspath(path)!r}"
                             f"{did_you_mean(var, known)}; one of {', '.join(known)}")
        times = ds["time"].values
        if time is None:
            n = len(times) - 1
        else:
            if not times[0] - 1e-12 <= time <= times[-1] + 1e-12:
                raise ValueError(f"time={time!r}: outside the file's frames, "
                                 f"{times[0]:.6g} to {times[-1]:.6g}")
            n = int(np.argmin(np.abs(times - time)))
        frame = ds[var].isel(time=n).load()
        _field(ds, frame, var, axes, float(times[n]), out)
        return var, float(times[n])


def _field(ds, frame, var, axes, t, out):
    plt = _pyplot()
    velocity = var.startswith("v")
    cmap = "RdBu_r" if velocity else COLORMAPS.get(var, "viridis")
    limit = float(np.max(np.abs(frame.values))) or 1.0
    norm = dict(vmin=-limit, vmax=limit) if velocity else {}
    title = f"{_label(frame)}, t = {t:.6g}"
    if len(axes) == 1:
        fig, ax = plt.subplots(figsize=(7, 4))
        ax.plot(ds[axes[0]].values, frame.values)
        ax.set_xlabel(_label(ds[axes[0]]))
        ax.set_ylabel(_label(frame))
        ax.set_title(title)
    else:
        if len(axes) == 2:
            cuts = [(axes, frame)]
        else:  # mid-plane slices
            mid = {ax: ds.sizes[ax] // 2 for ax in axes}
            cuts = [(("x", "y"), frame.isel(z=mid["z"])), (("x", "z"), frame.isel(y=mid["y"])),
                    (("y", "z"), frame.isel(x=mid["x"]))]
        fig, panels = plt.subplots(1, len(cuts), figsize=(5.2 * len(cuts), 4.4), squeeze=False)
        for ax, ((h, v), cut) in zip(panels[0], cuts):
            image = ax.pcolormesh(ds[h].values, ds[v].values, cut.transpose(v, h).values,
                                  cmap=cmap, shading="nearest", **norm)
            ax.set_aspect("equal")
            ax.set_xlabel(_label(ds[h]))
            ax.set_ylabel(_label(ds[v]))
            if len(axes) == 3:
                other = ({"x", "y", "z"} - {h, v}).pop()
                ax.set_title(f"{other} = {float(ds[other][ds.sizes[other] // 2]):.4g}")
            fig.colorbar(image, ax=ax, label=_label(frame))
        fig.suptitle(title)
    fig.tight_layout()
    fig.savefig(out, dpi=120)
    plt.close(fig)


def _series(ds, names, out):
    plt = _pyplot()
    fig, panels = plt.subplots(len(names), 1, figsize=(7, 1.9 * len(names) + 0.6), sharex=True,
                               squeeze=False)
    t = ds["diagnostics_time"]
    for ax, name in zip(panels[:, 0], names):
        ax.plot(t.values, ds[name].values, marker="." if ds.sizes["diagnostics_time"] < 50 else None)
        ax.set_ylabel(name)
        ax.set_title(_label(ds[name]), fontsize=9)
        ax.ticklabel_format(axis="y", useOffset=False)
    panels[-1, 0].set_xlabel(_label(t))
    fig.tight_layout()
    fig.savefig(out, dpi=120)
    plt.close(fig)


def comparison_field(errors, field=None):
    """The field :func:`plot_comparison` draws of ``errors`` (``compare``'s Dataset): ``field``,
    by default the speed, else the first compared field; ``ValueError`` for a field not compared
    or a 1D comparison (no map).  What ``inthydro compare`` checks before it writes anything."""
    if "y" not in errors:
        raise ValueError("plot: a 1D comparison has no map; read the errors' file instead")
    field = field or ("speed" if "speed_error" in errors else str(errors["field"].values[0]))
    if f"{field}_error" not in errors:
        known = [n[:-len("_error")] for n in errors.data_vars if n.endswith("_error")]
        raise ValueError(f"field={field!r}: not compared; one of {', '.join(known)}"
                         f"{did_you_mean(field, known)}")
    return field


def plot_comparison(errors, run, out, field=None, overwrite=False):
    """The figure of ``inthydro compare``: the particles coloured by their error in ``field``
    (default the speed, else the first compared field), under the contours of the reference field
    at the snapshot's time (2D; in 3D the mid-plane ``z`` slice and the particles within a grid spacing of it)."""
    from .frames import GridFrames

    out = figure_path("out", out, overwrite)
    field = comparison_field(errors, field)
    frames = GridFrames(run)
    names = [f"v{ax}" for ax in frames.axes] if field == "speed" else [field]
    ref = frames.fields_at(names, errors.attrs["time"], _interpolation(errors))
    ref = np.sqrt(np.sum(ref * ref, axis=0)) if field == "speed" else ref[0]
    x, y = (frames.ds[ax].values for ax in ("x", "y"))
    px, py = errors["x"].values, errors["y"].values
    err = errors[f"{field}_error"].values
    title = (f"{field}: the reference at t = {errors.attrs['time']:.6g} (contours), "
             "the particles coloured by their error")
    if frames.ndim == 3:
        k = frames.shape[2] // 2
        z0, dz = float(frames.ds["z"].values[k]), frames.length[2] / frames.shape[2]
        ref = ref[:, :, k]
        near = np.abs(errors["z"].values - z0) <= dz
        px, py, err = px[near], py[near], err[near]
        title += f", z = {z0:.4g}"
    plt = _pyplot()
    fig, ax = plt.subplots(figsize=(6.6, 5.6))
    limit = float(np.max(np.abs(err))) if err.size else 1.0
    dots = ax.scatter(np.mod(px - x[0], frames.length[0]) + x[0],
                      np.mod(py - y[0], frames.length[1]) + y[0], c=err, cmap="RdBu_r",
                      vmin=-(limit or 1.0), vmax=limit or 1.0, s=min(60.0, max(2.0, 6.0e4 / max(err.size, 1))),
                      edgecolors="none")
    lines = ax.contour(x, y, ref.T, levels=8, colors="k", linewidths=0.7)
    ax.clabel(lines, fontsize=7, fmt="%.3g")
    ax.set_xlim(x[0], x[0] + frames.length[0])
    ax.set_ylim(y[0], y[0] + frames.length[1])
    ax.set_aspect("equal")
    ax.set_xlabel(_label(frames.ds["x"]))
    ax.set_ylabel(_label(frames.ds["y"]))
    fig.colorbar(dots, ax=ax, label=f"{field} error (particle - reference)", fraction=0.046, pad=0.03)
    ax.set_title(title, fontsize=9)
    fig.savefig(out, dpi=120, bbox_inches="tight")
    plt.close(fig)
    return field


def _interpolation(errors):
    method = errors.attrs.get("interpolation", "none")
    return None if method == "none" else method
