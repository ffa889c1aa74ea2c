"""The figure of a study: log–log errors with their fitted slopes, one panel per field."""
from __future__ import annotations

import math
import os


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


def draw_study_file(ds, var, path, out):
    """``inthydro plot`` of a study's file ``path`` (its Dataset ``ds``): the errors of ``var``
    (default every field) into ``out``; what was drawn."""
    fields = [v[len("error_l2_"):] for v in ds.data_vars if v.startswith("error_l2_")]
    if var is not None and var not in fields:
        raise ValueError(f"var={var!r}: not a field of the study {os.fspath(path)!r}; one of "
                         f"{', '.join(fields)}")
    plot_study(ds, out, field=var)
    return f"the study's errors of {var or 'every field'}"
