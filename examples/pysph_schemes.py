"""PySPH's own Taylor–Green example, scheme by scheme, against each scheme's continuum limit at
fixed h (docs/theory/particles.md#pysph-schemes): the particle error, the smoothing error and
their sum, as PySPH's particles get finer and its time step smaller (docs/particles.md, section 6).

For each scheme (``wcsph``, ``tvf``, ``edac``, ``isph``, ``gtvf``) this runs

1. the limit, ``cases/pysph_taylor_green_<scheme>.toml`` to t_end with a frame at t_end (for the
   transport-velocity schemes once per time step: their limit holds PySPH's shift time, dt/2 for
   tvf and gtvf, dt for edac, and gtvf's its density correction, once a step), and its
   navier-stokes reference (``--set model.equations=navier-stokes``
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
#: scheme -> the keys of its limit that hold PySPH's dt, each per unit of dt: the shift time
#: (tvf dt/2, edac dt, gtvf dt/2) and GTVF's density correction, once a step (none: one limit for
#: every dt)
PER_DT = {"wcsph": {}, "tvf": {"shift_time": 0.5}, "edac": {"shift_time": 1.0}, "isph": {},
          "gtvf": {"shift_time": 0.5, "density_correction": 1.0}}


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


def continuum(scheme, workdir, dt=None, grid=64, t_end=T_END, shift=None, correction=None):
    """The limit of ``scheme`` at PySPH's ``dt`` (its :data:`PER_DT` keys; ``shift``,
    ``correction``: the shift time, the density correction's interval given instead; a scheme
    without such keys has one limit for every dt) and, with ``dt = None``, its navier-stokes
    reference: the run's path (a run this process made already is not made again)."""
    sets = [f"time.t_end={t_end!r}", f"output.times=[{t_end!r}]", f"grid.shape=[{grid},{grid}]"]
    if dt is None:
        name, sets = "ns", sets + ["model.equations=navier-stokes"]
    else:
        keys = {key: factor * dt for key, factor in PER_DT[scheme].items()}
        for key, value in (("shift_time", shift), ("density_correction", correction)):
            if value is not None:
                keys[key] = value
        name = "limit" + "".join(f"_{key}_{value:.6e}" for key, value in keys.items())
        sets += [f"sph.{key}={value!r}" for key, value in keys.items()]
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


def gtvf_limits(workdir, halvings=5, grid=64, t_end=T_END, parts=True):
    """GTVF's limit at dt0, dt0/2, …, dt0/2^halvings (no particles: the limit as dt falls,
    docs/theory/particles.md#gtvf): ``{"rows": per dt, at t_end, the grid rms distance of its
    velocity to navier-stokes' and to the limit at the dt before, and the largest |ρ − σ|;
    "parts": (with ``parts``) how far from the limit at dt0 dt0/8's correction alone moves it
    (every dt0/8, the shift τ = dt0/2 kept) and dt0/8's shift alone (τ = dt0/16, the correction
    every dt0 kept)}``."""
    import numpy as np

    def last(path):
        with xr.open_dataset(path) as ds:
            return ds.isel(time=-1).load()

    def rms(a, b):
        return float(np.sqrt(sum(((a[c] - b[c]) ** 2).mean() for c in ("vx", "vy"))))

    Path(workdir).mkdir(parents=True, exist_ok=True)
    ns = last(continuum("gtvf", workdir, None, grid, t_end))
    rows, before = [], None
    for k in range(halvings + 1):
        limit = last(continuum("gtvf", workdir, DT / 2 ** k, grid, t_end))
        rows.append({"dt_factor": 2.0 ** -k, "navier_stokes": rms(limit, ns),
                     "previous": None if before is None else rms(limit, before),
                     "density_gap": float(np.abs(limit.rho - limit.sigma).max())})
        before = limit
    out = {"rows": rows}
    if parts:
        first = last(continuum("gtvf", workdir, DT, grid, t_end))
        out["parts"] = {
            "correction": rms(last(continuum("gtvf", workdir, DT, grid, t_end,
                                             correction=DT / 8)), first),
            "shift": rms(last(continuum("gtvf", workdir, DT, grid, t_end, shift=DT / 16)),
                         first)}
    return out


def format_limits(record):
    rows = record["rows"]
    lines = [f"GTVF's limit at h = {H:g}, t = {T_END:g}, as PySPH's dt falls (no particles)",
             f"{'dt/dt0':>8} {'to NS':>10} {'to dt*2':>10} {'max|rho-sigma|':>15}"]
    for r in rows:
        previous = "-" if r["previous"] is None else f"{r['previous']:.3e}"
        lines.append(f"{r['dt_factor']:8.5f} {r['navier_stokes']:10.3e} {previous:>10} "
                     f"{r['density_gap']:15.4f}")
    parts = record.get("parts")
    if parts:
        lines.append(f"dt0/8's correction alone moves the dt0 limit {parts['correction']:.3e}, "
                     f"its shift alone {parts['shift']:.3e}")
    return "\n".join(lines)


#: PySPH's other incompressible schemes, which share ISPH's limit as far as their solves are exact
#: (docs/theory/particles.md#pysph-schemes)
INCOMPRESSIBLE = ("iisph", "pcisph", "sisph")


def incompressible_family(workdir, sides=SIDES, factors=(1.0, 0.5, 0.25, 0.125), t_end=T_END,
                          grid=64, schemes=INCOMPRESSIBLE):
    """PySPH's IISPH, PCISPH and SISPH (``schemes``) at the example's dt0 and the ``factors`` of
    it against the ISPH limit (one for every dt): a row per scheme, dt and spacing with the three
    errors, or, where PySPH stops, ``failure``, the last line of its error."""
    workdir = Path(workdir)
    workdir.mkdir(parents=True, exist_ok=True)
    runs = {(s, f, n): pysph(s, n, DT_INCOMPRESSIBLE * f, workdir / f"{s}_{n}_{f:g}", t_end)
            for s in schemes for f in factors for n in sides}
    ns = continuum("isph", workdir, None, grid, t_end)
    limit = continuum("isph", workdir, DT_INCOMPRESSIBLE, grid, t_end)
    rows = []
    for (scheme, factor, n), result in runs.items():
        row = {"scheme": scheme, "particles_per_side": n, "h_over_spacing": n * H,
               "dt": DT_INCOMPRESSIBLE * factor, "dt_factor": factor}
        try:
            snap = result()
        except RuntimeError as exc:
            errors = [line for line in str(exc).splitlines() if "Error" in line]
            row["failure"] = (errors or str(exc).splitlines())[-1].strip()
        else:
            e, d, total = budget(limit, ns, snap, workdir / f"{scheme}_{n}_{factor:g}.nc")
            row.update(particle=e, smoothing=d, total=total)
        rows.append(row)
    return rows


def format_family(rows):
    lines = [f"PySPH's other incompressible schemes against the ISPH limit, h = {H:g}, "
             f"t = {T_END:g}, dt0 = 0.25 h/U",
             f"{'scheme':<6} {'h/dp':>5} {'dt/dt0':>7}  {'particle':>10} {'smoothing':>10} "
             f"{'total':>10}"]
    for r in rows:
        head = f"{r['scheme']:<6} {r['h_over_spacing']:5.2f} {r['dt_factor']:7.3f}"
        if "failure" in r:
            lines.append(f"{head}  PySPH stops: {r['failure'][:50]}")
        else:
            lines.append(f"{head}  {r['particle']:10.3e} {r['smoothing']:10.3e} "
                         f"{r['total']:10.3e}")
    return "\n".join(lines)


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
    p.add_argument("--schemes", default=",".join(PER_DT), help="comma-separated (default: all)")
    p.add_argument("--sides", default=",".join(map(str, SIDES)),
                   help="particles per box side, comma-separated (default 16,24,32,48)")
    p.add_argument("--factors", default=",".join(map(repr, FACTORS)),
                   help="PySPH's dt in units of its example's, comma-separated (default 1,0.5,0.25)")
    p.add_argument("--json", help="write the rows as JSON")
    p.add_argument("--gtvf-limits", metavar="JSON",
                   help="instead of the table: GTVF's limit as dt falls (dt0 … dt0/32), as JSON")
    p.add_argument("--incompressible", metavar="JSON",
                   help="instead of the table: IISPH, PCISPH and SISPH against the ISPH limit")
    p.add_argument("--start-transport-velocity", action="store_true",
                   help="start PySPH's transport velocity at v (its example leaves it at 0)")
    args = p.parse_args(argv)
    if args.incompressible:
        rows = incompressible_family(args.workdir, tuple(int(s) for s in args.sides.split(",")),
                                     (1.0, 0.5, 0.25, 0.125))
        print(format_family(rows))
        Path(args.incompressible).write_text(json.dumps(rows, indent=1))
        return 0
    if args.gtvf_limits:
        rows = gtvf_limits(args.workdir)
        print(format_limits(rows))
        Path(args.gtvf_limits).write_text(json.dumps(rows, indent=1))
        return 0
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

