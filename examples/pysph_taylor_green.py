"""2D Taylor–Green in PySPH against its scheme's continuum limit
(docs/theory/particles.md#sph-limits) and against navier-stokes: the error decomposition of
docs/particles.md, section 5.

The flow is ``cases/taylor_green_wcsph_2d.toml`` (L = 1, U = 1, Re = 100, c0 = 10, the linear
equation of state ``p = c0² (ρ − ρ0)``, isothermal) with PySPH's ``Gaussian`` kernel at a fixed
``h = 1/16`` and three particle spacings ``Δp = h, h/1.5, h/2``, to t = 0.1.  For each spacing

1. ``inthydro particles CASE --spacing Δp --format pysph`` writes the start (positions, m = ρ Δp²,
   ρ_i = ρ(x_i), v, p, h): PySPH's own particle-file layout, read back here with h5py;
2. PySPH runs the equation set below from it, to t_end at a fixed dt, and dumps its last
   snapshot (PySPH's own ``.hdf5`` output);
3. ``inthydro compare`` measures that snapshot against (a) the inthydro run of the scheme's limit
   (``model.equations = "sph"``, ``sph.pressure = "symmetric"``, ``sph.viscosity = "morris"``,
   ``sph.density = "continuity"``) and (b) navier-stokes, both on a 32² grid with frames at t_end;
   and the limit sampled at the same particles is compared with navier-stokes in the same norm.

The error is the rms velocity error at the particles, volume-weighted
(``(Σ w |v − v_ref|²)^½``, w = m/ρ; ``sqrt(L2(vx)² + L2(vy)²)`` of ``inthydro compare``'s table).
With the same points and weights, the triangle inequality says
``|e_NS − e_limit| ≤ d(limit, NS) ≤ e_NS + e_limit``.

**The equation set, term by term** (PySPH 1.0b2; ``∇_i W_ij`` PySPH's ``DWIJ``, our ``∇f(r_ij)``;
the limits of docs/theory/particles.md#sph-limits):

=====================================================  ============================================
PySPH equation (group)                                 the term of the limit
=====================================================  ============================================
``IsothermalEOS(rho0=1, c0=10, p0=0)`` (group 1,      ``p = P(ρ_SPH) = c0² (ρ − ρ0)``, the case's
  ``real=False``): ``p_i = c0² (ρ_i − ρ0)``            ``fluid.eos = "linear"``
``ContinuityEquation`` (basic_equations, group 2):     continuity density,
  ``dρ_i/dt = Σ_j m_j v_ij·∇_i W_ij``                  ``∂t ρ = −v·∇ρ + v·I[σ] − I·j``
``MomentumEquation(alpha=0, beta=0)`` (wc.basic):      symmetric pressure (Eq. 50, α = 2, β = 0),
  ``−Σ_j m_j (p_i/ρ_i² + p_j/ρ_j²) ∇_i W_ij``          ``a = −(p/ρ²) I[σ] − I[σ p/ρ²]``; with
                                                       α = β = 0 its Π_ij is 0 (no artificial
                                                       viscosity), no tensile correction, no g
``MorrisViscosity(mu=0.01)`` (here, below):            Morris et al. (1997),
  ``Σ_j m_j 2μ r_ij·∇_i W_ij v_ij/(ρ_i ρ_j r_ij²)``    ``a += (μ/ρ)(Δ_F[Z v] − v Δ_F[Z])``, Z = σ/ρ
``XSPHCorrection(eps=0)`` (basic_equations):           ``dr_i/dt = v_i``: SPH's Lagrangian d/dt,
  ``ax = u``                                           exact advection ``∂t + v·∇``
``EPECIntegrator(fluid=WCSPHStep())``:                 midpoint rule in time (order 2) for
                                                       x, v and ρ at the fixed dt
=====================================================  ============================================

The equation of state runs on the periodic ghosts too (``real=False``): PySPH copies the ghosts' ρ
and p from their particles when it updates the domain, before the stage's pressure is computed, so
with ``real=True`` the ghosts carry the pressure of the previous stage — an error of order dt in
every pair across the box's edge (docs/particles.md, section 5).  The particles' masses, fixed, move
with them: ``σ = m n`` obeys exact continuity, the limit's ``∂t σ = −∇·j``. ``MorrisViscosity`` is
Morris's formula with a constant μ, written here because PySPH's ``LaminarViscosity`` is another
pair form (``4ν/(ρ_i + ρ_j)`` for ``(μ_i + μ_j)/(ρ_i ρ_j)``), whose limit is not that of
docs/theory/particles.md#sph-limits; it takes Morris's regularization η = 0, as the limit does (a
lattice of particles has no pair closer than Δp; the self pair, with ``r_ij = 0``, contributes
nothing).  PySPH's ``Gaussian`` is ``exp(−q²)/(π h²)`` truncated at 3h
(``kernel.convention = "pysph"`` maps it to our gaussian with r0 = h, untruncated: the tail dropped
holds ``e^{−9} = 1.2e-4`` of its mass).

Run it with the python that has PySPH, from the repository root::

    PYTHONPATH=src python examples/pysph_taylor_green.py --workdir out/pysph_tg --plot tg.png

(PySPH compiles the equation set once, ~30 s, cached in ~/.pysph.)
"""
from __future__ import annotations

import argparse
import contextlib
import glob
import io
import json
import math
import subprocess
import sys
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parent.parent
CASE = ROOT / "cases" / "taylor_green_wcsph_2d.toml"
H = 1.0 / 16
#: particles per box side: Δp = h, h/1.5, h/2
SIDES = (16, 24, 32)
T_END = 0.1
#: the fixed PySPH time step as a fraction of ``h/(c0 + U)``
CFL = 0.25
C0, RHO0, MU, U = 10.0, 1.0, 0.01, 1.0
GRID = 32
CASE_SETS = ['kernel.name="Gaussian"', f"kernel.h={H!r}", f"time.t_end={T_END!r}",
             f"output.times=[{T_END!r}]"]
LIMIT_SETS = ['model.equations="sph"', 'sph.pressure="symmetric"', 'sph.viscosity="morris"',
              'sph.density="continuity"']
NS_SETS = ['model.equations="navier-stokes"']


def inthydro(*args):
    """``inthydro ARGS``: the command line's own entry point, in this process (its table, which
    this script reads back from the ``--out`` file, is not printed)."""
    from inthydro.cli import main

    with contextlib.redirect_stdout(io.StringIO()):
        status = main([str(a) for a in args])
    if status:
        raise RuntimeError(f"inthydro {' '.join(map(str, args))}: exit status {status}")


def _sets(sets):
    return [a for s in sets for a in ("--set", s)]


def continuum_runs(workdir, grid=GRID, cut=False):
    """The scheme's limit and navier-stokes, frames at t_end: ``(limit.nc, ns.nc)``; ``cut``:
    the limit of PySPH's gaussian as PySPH cuts it at 3h (``kernel.cutoff = 3``)."""
    out = []
    limit = LIMIT_SETS + (["kernel.cutoff=3.0"] if cut else [])
    for name, sets in (("limit", limit), ("ns", NS_SETS)):
        path = workdir / f"{name}.nc"
        inthydro("run", CASE, *_sets(CASE_SETS + [f"grid.shape=[{grid},{grid}]"] + sets),
                 "--out", path, "--quiet", "--overwrite")
        out.append(path)
    return tuple(out)


# ---- PySPH -----------------------------------------------------------------------------------
try:                                  # the module imports without PySPH (for its table code)
    from pysph.sph.equation import Equation
except ImportError:                   # pragma: no cover - exercised where PySPH is absent
    Equation = object


class MorrisViscosity(Equation):
    """Morris, Fox & Zhu (1997) with a constant μ and η = 0:
    ``dv_i/dt += Σ_j m_j (μ_i + μ_j) r_ij·∇_i W_ij v_ij / (ρ_i ρ_j r_ij²)``.

    (At module level: PySPH translates an equation's source to Cython, one class at a time.)"""

    def __init__(self, dest, sources, mu):
        self.mu = mu
        super().__init__(dest, sources)

    def loop(self, d_idx, s_idx, s_m, d_rho, s_rho, d_au, d_av, d_aw, DWIJ, XIJ, VIJ, R2IJ):
        Fij = 0.0
        tmp = 0.0
        if R2IJ > 1e-14:
            Fij = DWIJ[0] * XIJ[0] + DWIJ[1] * XIJ[1] + DWIJ[2] * XIJ[2]
            tmp = s_m[s_idx] * 2.0 * self.mu * Fij / (d_rho[d_idx] * s_rho[s_idx] * R2IJ)
        d_au[d_idx] += tmp * VIJ[0]
        d_av[d_idx] += tmp * VIJ[1]
        d_aw[d_idx] += tmp * VIJ[2]


def equations():
    """The equation set of the module doc, as PySPH Groups."""
    from pysph.sph.basic_equations import ContinuityEquation, IsothermalEOS, XSPHCorrection
    from pysph.sph.equation import Group
    from pysph.sph.wc.basic import MomentumEquation

    return [
        Group(equations=[IsothermalEOS("fluid", None, rho0=RHO0, c0=C0, p0=0.0)], real=False),
        Group(equations=[
            ContinuityEquation("fluid", ["fluid"]),
            MomentumEquation("fluid", ["fluid"], c0=C0, alpha=0.0, beta=0.0),
            MorrisViscosity("fluid", ["fluid"], mu=MU),
            XSPHCorrection("fluid", ["fluid"], eps=0.0),
        ]),
    ]


def read_start(path):
    """The particle arrays of ``inthydro particles --format pysph`` (PySPH's dump layout)."""
    import h5py

    with h5py.File(path, "r") as f:
        arrays = f["particles/fluid/arrays"]
        return {name: np.array(arrays[name]) for name in ("x", "y", "u", "v", "m", "rho", "h")}


def run_pysph(start, outdir, t_end=T_END, cfl=CFL):
    """PySPH from the start file to ``t_end`` at the fixed ``dt = t_end/ceil(t_end/(cfl h/(c0+U)))``;
    the path of its last snapshot."""
    from pysph.base.kernels import Gaussian
    from pysph.base.nnps import DomainManager
    from pysph.base.utils import get_particle_array_wcsph
    from pysph.solver.application import Application
    from pysph.solver.solver import Solver
    from pysph.sph.integrator import EPECIntegrator
    from pysph.sph.integrator_step import WCSPHStep

    props = read_start(start)
    h = float(props["h"][0])
    steps = math.ceil(t_end / (cfl * h / (C0 + U)))
    dt = t_end / steps

    class TaylorGreen(Application):
        def create_domain(self):
            return DomainManager(xmin=0.0, xmax=1.0, ymin=0.0, ymax=1.0,
                                 periodic_in_x=True, periodic_in_y=True)

        def create_particles(self):
            fluid = get_particle_array_wcsph(name="fluid", **props)
            fluid.cs[:] = C0
            return [fluid]

        def create_equations(self):
            return equations()

        def create_solver(self):
            return Solver(kernel=Gaussian(dim=2), dim=2,
                          integrator=EPECIntegrator(fluid=WCSPHStep()), dt=dt, tf=t_end,
                          pfreq=10**9, output_at_times=[t_end])

    outdir = Path(outdir)
    app = TaylorGreen(fname="tg", output_dir=str(outdir))
    app.run(["--no-openmp", "-q"])
    files = sorted(glob.glob(str(outdir / "tg_*.hdf5")),
                   key=lambda p: int(Path(p).stem.rsplit("_", 1)[1]))
    return Path(files[-1]), dt


def pysph_process(start, outdir, t_end=T_END, cfl=CFL):
    """:func:`run_pysph` in a process of its own: PySPH names each Group by a counter global to
    the process, so a second run in one process generates other code and compiles it again
    (~25 s); a fresh process reuses the compiled module."""
    out = subprocess.run([sys.executable, __file__, "--pysph-run", str(start), str(outdir),
                          "--t-end", repr(t_end), "--cfl", repr(cfl)],
                         check=True, capture_output=True, text=True)
    snapshot, dt = out.stdout.strip().splitlines()[-1].split()
    return Path(snapshot), float(dt)


# ---- the comparison --------------------------------------------------------------------------
def velocity_error(run, snapshot, workdir, name):
    """``(Σ w |v − v_ref|²)^½`` of ``inthydro compare RUN SNAPSHOT`` (volume weights)."""
    import xarray as xr

    out = workdir / f"{name}.nc"
    inthydro("compare", run, snapshot, "--out", out, "--overwrite")
    with xr.open_dataset(out) as errors:
        l2 = errors.l2.sel(field=["vx", "vy"]).values
    return float(np.sqrt(np.sum(l2 ** 2)))


def limit_at(limit, snapshot, workdir, name):
    """The limit sampled at the snapshot's particles and time, written as a PySPH snapshot
    with the snapshot's m and ρ (so that ``compare`` weighs it as the particles)."""
    from inthydro.particles import read_snapshot, sample, write_snapshot

    snap = read_snapshot(snapshot)
    ref = sample(limit, snap, time=float(snap.attrs["time"]))
    out = snap.copy()
    for field in ("vx", "vy"):
        out[field] = ref[field]
    path = workdir / f"{name}.hdf5"
    if path.exists():
        path.unlink()
    write_snapshot(out, path, "pysph")
    return path


def decomposition(workdir, sides=SIDES, t_end=T_END, cfl=CFL, grid=GRID, cut=False):
    """The table: per spacing, the particle run's error against the limit (``cut``: of the
    kernel cut at 3h) and against navier-stokes, and the limit's own distance to navier-stokes
    at the same particles."""
    workdir = Path(workdir)
    workdir.mkdir(parents=True, exist_ok=True)
    limit, ns = continuum_runs(workdir, grid, cut)
    rows = []
    for n in sides:
        dp = 1.0 / n
        start = workdir / f"start_{n}.hdf5"
        inthydro("particles", CASE, *_sets(CASE_SETS), "--spacing", repr(dp), "--format",
                 "pysph", "--out", start, "--overwrite")
        snapshot, dt = pysph_process(start, workdir / f"pysph_{n}", t_end, cfl)
        stand_in = limit_at(limit, snapshot, workdir, f"limit_at_{n}")
        rows.append({"particles_per_side": n, "spacing": dp, "h_over_spacing": H / dp, "dt": dt,
                     "error_limit": velocity_error(limit, snapshot, workdir, f"err_limit_{n}"),
                     "error_ns": velocity_error(ns, snapshot, workdir, f"err_ns_{n}"),
                     "limit_ns": velocity_error(ns, stand_in, workdir, f"limit_ns_{n}")})
    e = [r["error_limit"] for r in rows]
    dps = [r["spacing"] for r in rows]
    orders = [math.log(e[i] / e[i + 1]) / math.log(dps[i] / dps[i + 1]) for i in range(len(e) - 1)]
    overall = math.log(e[0] / e[-1]) / math.log(dps[0] / dps[-1]) if len(e) > 1 else math.nan
    return {"h": H, "t_end": t_end, "cfl": cfl, "grid": grid, "rows": rows, "orders": orders,
            "order": overall}


#: the floor study: particles per side, PySPH's dt in units of CFL h/(c0 + U)
FLOOR_SIDES, FLOOR_CFLS = (32, 48), (CFL, CFL / 2)


def floor(workdir, sides=FLOOR_SIDES, cfls=FLOOR_CFLS):
    """What is left finer than h/2: the particle error against the limit of the untruncated
    gaussian and of PySPH's cut one, at PySPH's dt and at dt/2 — ``{"untruncated"|"cut":
    {cfl: [error per side]}}``."""
    out = {}
    for cut in (False, True):
        key = "cut" if cut else "untruncated"
        out[key] = {}
        for cfl in cfls:
            t = decomposition(Path(workdir) / f"{key}_{cfl}", sides, cfl=cfl, cut=cut)
            out[key][repr(cfl)] = [r["error_limit"] for r in t["rows"]]
    return {"sides": list(sides), "cfls": [repr(c) for c in cfls], "errors": out}


def format_table(table):
    lines = [f"PySPH Taylor-Green, Gaussian h = {table['h']:.4g}, t = {table['t_end']:.4g}: "
             "rms velocity error at the particles",
             f"{'spacing':>9} {'h/dp':>5} {'N':>5} {'dt':>9} {'vs limit':>10} {'vs NS':>10} "
             f"{'limit-NS':>10}"]
    for r in table["rows"]:
        lines.append(f"{r['spacing']:9.5f} {r['h_over_spacing']:5.2f} "
                     f"{r['particles_per_side'] ** 2:5d} {r['dt']:9.3e} {r['error_limit']:10.3e} "
                     f"{r['error_ns']:10.3e} {r['limit_ns']:10.3e}")
    lines.append("order of the error vs limit: " + ", ".join(f"{o:.2f}" for o in table["orders"])
                 + f" (overall {table['order']:.2f})")
    return "\n".join(lines)


def plot(table, path):
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    rows = table["rows"]
    x = [r["h_over_spacing"] for r in rows]
    fig, ax = plt.subplots(figsize=(5.5, 4))
    ax.semilogy(x, [r["error_limit"] for r in rows], "o-", label="PySPH vs its limit (particle)")
    ax.semilogy(x, [r["error_ns"] for r in rows], "s-", label="PySPH vs navier-stokes (total)")
    ax.semilogy(x, [r["limit_ns"] for r in rows], "k--", label="limit vs navier-stokes (smoothing)")
    ax.set_xlabel("h / Δp  (h = 1/16 fixed)")
    ax.set_ylabel("rms velocity error at t = %g" % table["t_end"])
    ax.set_xticks(x)
    ax.legend(fontsize=8)
    ax.set_title("Taylor–Green, PySPH Gaussian: the error decomposition", fontsize=9)
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)


def main(argv=None):
    p = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    p.add_argument("--workdir", default="out/pysph_taylor_green", help="where the runs go")
    p.add_argument("--sides", default=",".join(map(str, SIDES)),
                   help="particles per box side, comma-separated (default 16,24,32)")
    p.add_argument("--cfl", type=float, default=CFL, help="PySPH's dt in units of h/(c0 + U)")
    p.add_argument("--t-end", type=float, default=T_END, help=argparse.SUPPRESS)
    p.add_argument("--pysph-run", nargs=2, metavar=("START", "OUTDIR"), help=argparse.SUPPRESS)
    p.add_argument("--json", help="write the table as JSON")
    p.add_argument("--floor", metavar="JSON", help="run the floor study instead (h/2, h/3 at "
                                                   "dt and dt/2, both limits) and write it")
    p.add_argument("--plot", help="write the figure (PNG)")
    args = p.parse_args(argv)
    if args.pysph_run:                 # one PySPH run (pysph_process): print its snapshot, dt
        snapshot, dt = run_pysph(*args.pysph_run, t_end=args.t_end, cfl=args.cfl)
        print(snapshot, repr(dt))
        return 0
    if args.floor:
        study = floor(args.workdir)
        Path(args.floor).write_text(json.dumps(study, indent=1))
        print(json.dumps(study["errors"], indent=1))
        return 0
    sides = tuple(int(s) for s in args.sides.split(","))
    table = decomposition(args.workdir, sides, t_end=args.t_end, cfl=args.cfl)
    print(format_table(table))
    if args.json:
        Path(args.json).write_text(json.dumps(table, indent=1))
    if args.plot:
        plot(table, args.plot)
    return 0


if __name__ == "__main__":
    sys.exit(main())
