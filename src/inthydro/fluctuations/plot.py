"""Figures of structure factors (docs/theory/fluctuations.md#structure-factors): static ``S_AB(k)``
against k with error bars and the expected values as horizontal lines; dynamic ``S(k, ω)`` curves,
one per shell or mode."""
from __future__ import annotations

import numpy as np

from .._checks import did_you_mean, figure_path


def _pyplot():
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    return plt


def _units(var):
    u = var.attrs.get("units", "1")
    return "" if u in ("", "1") else f" [{u}]"


def check_expected(expected, fields, kind="static"):
    """``expected`` (``{field: value}``) as :func:`plot_structure` draws it on structure factors
    of ``fields`` and ``kind``: a copy, or ``ValueError`` naming a field they do not have (or
    any, for a dynamic one, whose figure has no line of S_AA).  What ``inthydro structure``
    checks before it computes anything."""
    expected = dict(expected or {})
    if not expected:
        return expected
    if kind == "dynamic":
        raise ValueError(f"expected={', '.join(expected)}: lines of S_AA are drawn on a static "
                         "figure only, not with --dynamic")
    for name in expected:
        if name not in fields:
            raise ValueError(f"expected={name!r}: not a field of the structure factors (fields: "
                             f"{', '.join(fields)}){did_you_mean(name, fields)}")
    return expected


def plot_structure(S, out, expected=None, overwrite=False):
    """Draw the Dataset ``S`` of :func:`~inthydro.fluctuations.structure.static_structure` or
    :func:`~inthydro.fluctuations.structure.dynamic_structure` into the image ``out``.
    ``expected``: ``{field: value}``, a horizontal line on ``S_field_field`` (static)."""
    out = figure_path("plot", out, overwrite)
    expected = check_expected(expected, S.attrs.get("fields", "").split(), S.attrs.get("kind"))
    plt = _pyplot()
    if S.attrs.get("kind") == "dynamic":
        return _dynamic(S, out, plt)
    fields = S.attrs["fields"].split()
    panels = len(fields) + (len(fields) > 1)
    cols = min(panels, 3)
    rows = -(-panels // cols)
    fig, axes = plt.subplots(rows, cols, figsize=(4.2 * cols, 3.3 * rows), squeeze=False)
    axes = axes.ravel()
    k = S.k.values
    for ax, f in zip(axes, fields):
        name = f"S_{f}_{f}"
        ax.errorbar(k, S[name].values, yerr=S[f"{name}_stderr"].values, fmt="o", ms=3, capsize=2,
                    label="measured ± 1 s.e.")
        if f in expected:
            ax.axhline(expected[f], color="k", lw=1, ls="--", label=f"expected {expected[f]:.4g}")
        ax.set_xlabel(f"|k|{_units(S.k)}")
        ax.set_ylabel(f"{name}{_units(S[name])}")
        ax.legend(fontsize=7)
    if len(fields) > 1:
        ax = axes[len(fields)]
        for i, a in enumerate(fields):
            for b in fields[i + 1:]:
                name = f"S_{a}_{b}"
                ax.errorbar(k, S[name].values, yerr=S[f"{name}_stderr"].values, fmt=".",
                            capsize=1, label=f"Re S_{a}{b}")
        ax.axhline(0.0, color="k", lw=1, ls="--")
        ax.set_xlabel(f"|k|{_units(S.k)}")
        ax.set_ylabel("cross terms (real parts)")
        ax.legend(fontsize=6, ncol=2)
    for ax in axes[panels:]:
        ax.set_visible(False)
    fig.suptitle(f"static structure factors, {S.attrs['frames']} frames, t = "
                 f"{S.attrs['time_first']:.4g} to {S.attrs['time_last']:.4g}", fontsize=9)
    return _save(fig, out, plt)


def _save(fig, out, plt):
    fig.tight_layout()
    fig.savefig(out, dpi=110)
    plt.close(fig)
    return out


def _dynamic(S, out, plt):
    f = S.attrs["field"]
    name = f"S_{f}_{f}"
    dim = S[name].dims[0]
    fig, ax = plt.subplots(figsize=(6.5, 4.2))
    omega = S.omega.values
    for i in range(S.sizes[dim]):
        y, e = S[name].values[i], S[f"{name}_stderr"].values[i]
        if dim == "k":
            label = f"|k| = {float(S.k[i]):.4g}"
        else:
            label = "m = (" + ", ".join(str(int(S[v][i])) for v in S.data_vars
                                       if v.startswith("m_")) + ")"
        line, = ax.plot(omega, y, lw=1, label=label)
        if np.isfinite(e).any():
            ax.fill_between(omega, y - e, y + e, color=line.get_color(), alpha=0.25, lw=0)
    ax.set_yscale("log")
    ax.set_xlabel(f"ω{_units(S.omega)}")
    ax.set_ylabel(f"{name}(k, ω){_units(S[name])}")
    ax.legend(fontsize=6, ncol=2)
    ax.set_title(f"dynamic structure factor of {f}: {S.attrs['segments']} {S.attrs['window']} "
                 f"segments of {S.attrs['segment']} frames", fontsize=9)
    return _save(fig, out, plt)
