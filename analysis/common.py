"""What every analysis script shares: its command line and where it writes.

    python analysis/NAME.py --out DIR

writes ``DIR/NAME.nc`` (an xarray Dataset) and ``DIR/NAME.png``; the tests run each script as
it is and assert what docs/results.md says of it.  A study a script runs keeps its finished
runs beside its file in DIR (``*.study.nc.runs/``): run again, it resumes.
"""
import argparse
import os
from pathlib import Path

import matplotlib
import numpy as np

matplotlib.use("Agg")


def parse(name, description, argv=None):
    ap = argparse.ArgumentParser(prog=f"analysis/{name}.py", description=description)
    ap.add_argument("--out", required=True, type=Path, help="folder for NAME.nc and NAME.png")
    args = ap.parse_args(argv)
    args.out.mkdir(parents=True, exist_ok=True)
    args.nc = args.out / f"{name}.nc"
    args.png = args.out / f"{name}.png"
    return args


def save(ds, fig, args):
    """Write the Dataset and the figure (replacing earlier ones: scripts are reproducible)."""
    tmp = Path(f"{args.nc}.tmp")
    ds.to_netcdf(tmp)
    os.replace(tmp, args.nc)
    fig.savefig(args.png, dpi=110)
    print(f"wrote {args.nc} and {args.png}")


def full_spectrum(model, half):
    """A real per-mode quantity of the half spectrum (rfft along the last axis) on every grid
    mode (its value at −k is its value at k)."""
    n = model.grid.shape[-1]
    idx = [np.arange(s) for s in model.grid.shape]
    mesh = np.meshgrid(*idx, indexing="ij")
    last = mesh[-1]
    upper = last > n // 2                          # only −k is in the half spectrum
    index = tuple(np.where(upper, (-m) % s, m) for m, s in zip(mesh[:-1], model.grid.shape[:-1]))
    return half[index + (np.where(upper, n - last, last),)]
