"""PySPH's own Taylor–Green example, scheme by scheme, against each scheme's continuum limit at
fixed h (docs/theory/particles.md#pysph-schemes): the particle error, the smoothing error and
their sum, as PySPH's particles get finer and its time step smaller (docs/particles.md, section 6).

For each scheme (``wcsph``, ``tvf``, ``edac``, ``isph``) this runs

1. the limit, ``cases/pysph_taylor_green_<scheme>.toml`` to t_end with a frame at t_end (for the
   transport-velocity schemes once per time step: their limit holds PySPH's shift time, dt/2 for
   tvf, dt for edac), and its navier-stokes reference (``--set model.equations=navier-stokes``
   of the same file);
2. PySPH's ``pysph/examples/taylor_green.py`` itself, unchanged, in a process of its own:
   ``python -m pysph.examples.taylor_green --scheme S --nx N --hdx N h --tf t_end --timestep dt``
   at h = 1/16 and N = 16, 24, 32, 48 (Δp = h, h/1.5, h/2, h/3), at the example's own
   ``dt = 0.25 h/(c0 + U)`` (isph: ``0.25 h/U``) and at dt/2, dt/4;
3. ``inthydro compare LIMIT.nc SNAPSHOT --reference NS.nc`` on PySPH's last output file: the rms
   velocity error at the particles (volume weights) against the limit (the particle error),
   of the limit against navier-stokes (the smoothing error) and against navier-stokes (total).

Run it with the python that has PySPH, from the repository root::

    PYTHONPATH=src python examples/pysph_schemes.py --workdir out/pysph_schemes --json t.json

(PySPH compiles each scheme's equations once, ~30 s, cached in ~/.pysph.)
"""
from __future__ import annotations

import argparse
import contextlib
import glob
import io
import json
import subprocess
import sys
from pathlib import Path

import xarray as xr

ROOT = Path(__file__).resolve().parent.parent
H = 1.0 / 16
C0, U = 10.0, 1.0
#: PySPH's example: ``dt = 0.25 h/(c0 + U)`` (its viscous and force limits are larger here) for
#: the weakly compressible schemes, ``0.25 h/U`` for the incompressible ones
DT = 0.25 * H / (C0 + U)
DT_INCOMPRESSIBLE = 0.25 * H / U
T_END = 0.1
SIDES = (16, 24, 32, 48)
FACTORS = (1.0, 0.5, 0.25)
#: scheme -> the shift time of its limit per unit of PySPH's dt (None: the limit has none)
SHIFT = {"wcsph": None, "tvf": 0.5, "edac": 1.0, "isph": None}


def dt0(scheme):
    """The example's own time step for ``scheme``."""
    return DT_INCOMPRESSIBLE if scheme.endswith("isph") else DT


def case(scheme):
    return ROOT / "cases" / f"pysph_taylor_green_{scheme}.toml"


def inthydro(*args):
    """``inthydro ARGS`` in this process (the command line's own entry point), quietly."""
    from inthydro.cli import main

    with contextlib.redirect_stdout(io.StringIO()):
        status = main([str(a) for a in args])
    if status:
        raise RuntimeError(f"inthydro {' '.join(map(str, args))}: exit status {status}")


#: the runs made in this process: (path, its --set list) -> path
_RUNS = {}


def continuum(scheme, workdir, dt=None, grid=64, t_end=T_END, shift=None):
    """The limit of ``scheme`` at PySPH's ``dt`` (or at the given ``shift`` time; a scheme
    without a shift has one limit for every dt) and, with ``dt = None``, its navier-stokes
    reference: the run's path (a run this process made already is not made again)."""
    sets = [f"time.t_end={t_end!r}", f"output.times=[{t_end!r}]", f"grid.shape=[{grid},{grid}]"]
    if dt is None:
        name, sets = "ns", sets + ["model.equations=navier-stokes"]
    else:
        tau = shift if shift is not None else (None if SHIFT[scheme] is None
                                               else SHIFT[scheme] * dt)
        name = "limit" if tau is None else f"limit_tau_{tau:.6e}"
        if tau is not None:
            sets.append(f"sph.shift_time={tau!r}")
    path = Path(workdir) / f"{scheme}_{name}.nc"
    if _RUNS.get((path, tuple(sets))) is None:
        inthydro("run", case(scheme), *[a for s in sets for a in ("--set", s)], "--out", path,
                 "--quiet", "--overwrite")
        _RUNS[(path, tuple(sets))] = path
    return path


def run_started(argv):
    """PySPH's example with its particles' transport velocity started at their velocity
    (``uhat = u``, ``vhat = v``; the example leaves it at 0): ``--started`` of :func:`main`."""
    from pysph.examples.taylor_green import TaylorGreen

    class Started(TaylorGreen):
        def create_particles(self):
            arrays = super().create_particles()
            for fluid in arrays:
                if "uhat" in fluid.properties:
                    fluid.uhat[:] = fluid.u
                    fluid.vhat[:] = fluid.v
            return arrays

    Started(fname="taylor_green").run(argv)           # its files named as the example's


def pysph(scheme, n, dt, outdir, t_end=T_END, started=False):
    """PySPH's own Taylor–Green example at ``n`` particles a side, h = 1/16, the fixed ``dt``,
    started in a process of its own (``started``: with its transport velocity at v,
    :func:`run_started`): a function that waits for it and returns the path of its last output
    file."""
    outdir = Path(outdir)
    entry = [__file__, "--started"] if started else ["-m", "pysph.examples.taylor_green"]
    cmd = [sys.executable, *entry, "--scheme", scheme,
           "--nx", str(n), "--hdx", repr(n * H), "--tf", repr(t_end), "--timestep", repr(dt),
           "-d", str(outdir), "-q", "--no-openmp"]
    proc = subprocess.Popen(cmd, stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True)

    def result():
        out, _ = proc.communicate()
        if proc.returncode:
            raise RuntimeError(f"{' '.join(cmd)}: exit status {proc.returncode}\n{out}")
        files = sorted(glob.glob(str(outdir / "taylor_green_*.hdf5")),
                       key=lambda p: int(Path(p).stem.rsplit("_", 1)[1]))
        return Path(files[-1])
    return result


def budget(limit, ns, snapshot, out):
    """``(particle, smoothing, total)`` rms velocity errors of ``compare --reference``."""
    inthydro("compare", limit, snapshot, "--reference", ns, "--out", out, "--overwrite",
             "--quiet")
    with xr.open_dataset(out) as e:
        return tuple(float(e[f"velocity_{k}"]) for k in ("particle", "smoothing", "total"))


def table(scheme, workdir, sides=SIDES, factors=FACTORS, t_end=T_END, grid=64, started=False):
    """The rows of one scheme: per time step (a fraction of PySPH's) and spacing, the three
    errors (``started``: PySPH's transport velocity started at v, :func:`run_started`)."""
    workdir = Path(workdir)
    workdir.mkdir(parents=True, exist_ok=True)
    # PySPH's runs go on beside the limits' (the first compiles the scheme; the rest wait for it)
    tag = "_started" if started else ""
    first = pysph(scheme, sides[0], dt0(scheme) * factors[0], workdir / f"{scheme}_{sides[0]}_"
                  f"{factors[0]:g}{tag}", t_end, started)
    ns = continuum(scheme, workdir, None, grid, t_end)
    first = first()
    runs = {(n, f): pysph(scheme, n, dt0(scheme) * f, workdir / f"{scheme}_{n}_{f:g}{tag}", t_end,
                          started)
            for f in factors for n in sides if (n, f) != (sides[0], factors[0])}
    rows = []
    for factor in factors:
        dt = dt0(scheme) * factor
        limit = continuum(scheme, workdir, dt, grid, t_end)
        for n in sides:
            snap = first if (n, factor) == (sides[0], factors[0]) else runs[n, factor]()
            e, d, total = budget(limit, ns, snap, workdir / f"{scheme}_{n}_{factor:g}{tag}.nc")
            rows.append({"scheme": scheme, "particles_per_side": n, "h_over_spacing": n * H,
                         "dt": dt, "dt_factor": factor, "particle": e, "smoothing": d,
                         "total": total})
    return rows


def format_table(rows):
    lines = [f"PySPH's Taylor-Green example at h = {H:g}, t = {T_END:g}: rms velocity error at "
             "the particles",
             f"{'scheme':<6} {'h/dp':>5} {'dt/dt0':>7} {'particle':>10} {'smoothing':>10} "
             f"{'total':>10}"]
    for r in rows:
        lines.append(f"{r['scheme']:<6} {r['h_over_spacing']:5.2f} {r['dt_factor']:7.3f} "
                     f"{r['particle']:10.3e} {r['smoothing']:10.3e} {r['total']:10.3e}")
    return "\n".join(lines)


def main(argv=None):
    argv = sys.argv[1:] if argv is None else argv
    if argv[:1] == ["--started"]:          # one run of PySPH's example, ũ started at v
        run_started(argv[1:])
        return 0
    p = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    p.add_argument("--workdir", default="out/pysph_schemes", help="where the runs go")
    p.add_argument("--schemes", default=",".join(SHIFT), help="comma-separated (default: all)")
    p.add_argument("--sides", default=",".join(map(str, SIDES)),
                   help="particles per box side, comma-separated (default 16,24,32,48)")
    p.add_argument("--factors", default=",".join(map(repr, FACTORS)),
                   help="PySPH's dt in units of its example's, comma-separated (default 1,0.5,0.25)")
    p.add_argument("--json", help="write the rows as JSON")
    p.add_argument("--start-transport-velocity", action="store_true",
                   help="start PySPH's transport velocity at v (its example leaves it at 0)")
    args = p.parse_args(argv)
    rows = []
    for scheme in args.schemes.split(","):
        rows += table(scheme, args.workdir, tuple(int(s) for s in args.sides.split(",")),
                      tuple(float(f) for f in args.factors.split(",")),
                      started=args.start_transport_velocity)
    print(format_table(rows))
    if args.json:
        Path(args.json).write_text(json.dumps(rows, indent=1))
    return 0


if __name__ == "__main__":
    sys.exit(main())

