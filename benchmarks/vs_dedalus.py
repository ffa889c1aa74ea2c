"""Time to accuracy against Dedalus: the 2D compressible Taylor–Green vortex of
``cases/taylor_green_2d.toml`` solved by inthydro's navier-stokes model (explicit RK4, and the
exponential ETDRK4 with the linear part about the mean state exact, each at a fixed step) and by
Dedalus 3 (an IMEX Runge–Kutta scheme, RK443 by default), error at t = 1 against a converged
solution versus the wall time of the stepping, both codes in one run.

    python benchmarks/vs_dedalus.py [--quick] [--repeat 3] [--scheme RK443] [--no-dedalus]

Dedalus is optional, not a project dependency; without it the inthydro half runs alone.  It
builds from source (Cython, MPI, FFTW with its MPI library); on Debian::

    apt-get install libopenmpi-dev openmpi-bin libfftw3-dev libfftw3-mpi-dev
    MPI_INCLUDE_PATH=/usr/lib/x86_64-linux-gnu/openmpi/include \\
    MPI_LIBRARY_PATH=/usr/lib/x86_64-linux-gnu \\
    FFTW_INCLUDE_PATH=/usr/include FFTW_LIBRARY_PATH=/usr/lib/x86_64-linux-gnu \\
    pip install dedalus            # 3.0.5; run this script with that environment's python

The equations are the same in both (docs/theory/laws.md#reference, Eqs. 7–9): an ideal gas
``P = ρRT``, constant η, ζ, κ.  inthydro evolves the conserved ``(ρ, j, e)`` in flux form,
pseudo-spectral, Nyquist modes removed, no dealiasing.  Dedalus evolves the primitive ``(ρ, u, T)``
on RealFourier bases (3/2 dealiasing), with the linear part about the rest state ``(ρ0, 0, T0)``
(acoustic and diffusive terms) on the implicit left-hand side and the rest explicit:

    ∂t ρ + ρ0 ∇·u                               = −∇·((ρ − ρ0) u)
    ∂t u + (RT0/ρ0)∇ρ + R∇T − (∇·Π)/ρ0         = −u·∇u − R(T/ρ − T0/ρ0)∇ρ + (1/ρ − 1/ρ0) ∇·Π
    ∂t T + (RT0/c_v)∇·u − κ∇²T/(ρ0 c_v)        = −u·∇T − (R/c_v)(T − T0)∇·u + Π:∇u/(ρ c_v)
                                                  + (κ/c_v)(1/ρ − 1/ρ0)∇²T

with ``∇·Π = η∇²u + (η/3 + ζ)∇(∇·u)`` and ``Π:∇u = η(½ E:E − ⅔(∇·u)²) + ζ(∇·u)²``,
``E = ∇u + ∇uᵀ`` (Eq. 17, constant coefficients).  Both start from the same initial condition
(:func:`inthydro.cases.initial.taylor_green`: ρ = ρ0, T from P(ρ0, T) = p).

inthydro's settings, on each grid N² of :data:`INTHYDRO`: RK4 at the CFL numbers there (the
step of its acoustic, viscous and thermal rates at t = 0), and the exponential integrators of
:data:`EXPONENTIAL` (``time.integrator = "etdrk4"``, docs/theory/stepping.md#stiff-stepping) at the CFL numbers there
of their own CFL step (``cfl`` times the step at CFL 1 of the rates of the nonlinear part at
t = 0: advection less the mean flow; sound and diffusion about the mean state are in the exact
linear part; a CFL number above 1 is allowed, as no explicit limit binds) — each CFL step turned
into a fixed step ``1/steps``, ``steps`` the smallest whole number of steps to t = 1 it allows.
Like Dedalus' implicit acoustics, ETDRK4 steps past the acoustic limit; unlike it, its linear
part is exact per Fourier mode (the linearized sound and diffusion carry no error in Δt).

The converged solution is inthydro at the finest grid and smallest step (64², 800 steps;
``--quick`` 48², 400), checked against a coarser one (48², 400 steps; ``--quick`` 32², 200):
their difference bounds the reference's own error.  The two codes are checked to solve the same
equations: Dedalus' two finest runs at the same N (n and 2n steps) Richardson-extrapolated in
dt (the scheme's order) must meet the reference to the converged level (< 1e-8).

The error of a run is ``max_f max_x |f − f_ref| / max_x |f_ref|`` over ``f = ρ, v_x, v_y, T``
on the run's own grid (the reference resampled to it spectrally).  Only the stepping from
t = 0 to 1 is timed.  inthydro: each (N, steps, integrator) setting is built once (grid, FFTW
plans) and one untimed step taken, which for ETDRK4 also makes its coefficients — the functions
φ_k(c Δt L) of every mode's linear block, and the change of basis to the modes — as Dedalus'
first step factorizes its implicit matrices (both left out; the medians of both are printed at
the end); every timed run starts again from the initial state (the steps are a pure function of
it) and includes, per step, the state check and, for ETDRK4, the check that the mean state is
still the one its coefficients were made for.  Dedalus: a solver is built, untimed, for every
timed run (a solver set back to t = 0 does not repeat its first run); its first step factorizes
the implicit matrices for that dt and plans the transforms, so it is timed apart and left out,
the other ``n − 1`` steps' wall time scaled by ``n/(n − 1)``.  Every setting of both codes is
timed once per round, the order rotated each round; the table gives each wall time's median and
[min–max] over the rounds.  Each code's error–time curve is its Pareto front (settings that no
faster setting beats in error, over all of its integrators); the speed ratio Dedalus/inthydro at
equal error is read off the two fronts, interpolated linearly in log(error)–log(wall), round by
round, and given as median [min–max].
One thread each: ``OMP_NUM_THREADS=1`` (as Dedalus advises) and ``INTHYDRO_THREADS=1`` unless
set otherwise in the environment.
"""
import argparse
import math
import os
import sys
import time
from pathlib import Path

os.environ.setdefault("OMP_NUM_THREADS", "1")
os.environ.setdefault("INTHYDRO_THREADS", "1")

import numpy as np  # noqa: E402

from inthydro.cases import build, load  # noqa: E402
from inthydro.integrators.registry import names  # noqa: E402

sys.path.insert(0, str(Path(__file__).resolve().parent))
from timing import Spread  # noqa: E402

CASE = Path(__file__).resolve().parents[1] / "cases" / "taylor_green_2d.toml"
T_END = 1.0
FIELDS = ("rho", "vx", "vy", "T")
#: order of accuracy in dt of the Dedalus schemes offered (for the Richardson check)
ORDERS = {"RK443": 3, "RK222": 2, "SBDF2": 2, "SBDF3": 3, "SBDF4": 4}
#: (N, steps) of the reference and of its check, full and --quick
REFERENCE = {False: ((64, 800), (48, 400)), True: ((48, 400), (32, 200))}
#: inthydro: grids and CFL numbers of RK4 (steps from the CFL step at t = 0)
INTHYDRO = {False: ((12, 16, 20, 24, 32, 40, 48), (0.9, 0.5, 0.25)),
            True: ((12, 16, 24, 32), (0.9, 0.5))}
# : inthydro's exponential integrators on the same grids: ``{integrator: CFL numbers}`` of their :
# own CFL step (advection less the mean flow; sound and diffusion are exact,
# docs/theory/stepping.md#stiff-stepping)
EXPONENTIAL = {False: {"etdrk4": (0.9, 2.0, 4.0)}, True: {"etdrk4": (0.9, 2.0)}}
#: the label of each integrator in the table
SCHEMES = {"rk4": "RK4", "etdrk4": "ETDRK4", "if-rk4": "IF-RK4"}
#: Dedalus: (N, steps); the last two share N, n and 2n steps (the Richardson check)
DEDALUS = {False: ((16, 5), (16, 10), (16, 20), (24, 20), (24, 40), (24, 80), (32, 80),
                   (32, 160), (32, 320)),
           True: ((16, 10), (24, 20), (32, 40), (32, 80))}


def case_of(N, steps=None, cfl=None, integrator="rk4"):
    """The resolved Taylor–Green case with the navier-stokes model on N², to t = 1, with
    ``integrator`` and a fixed step ``1/steps`` or a CFL number."""
    step = f"time.dt={T_END / steps!r}" if steps else f"time.cfl={cfl!r}"
    case, _ = load(CASE, ["model.equations=navier-stokes", f"grid.shape=[{N}, {N}]",
                          f"time.t_end={T_END!r}", step, f"time.integrator={integrator!r}"])
    return case


def fluid_of(case):
    """The constants both codes use, from the case; refuses what the Dedalus equations above
    do not cover (another equation of state, state-dependent coefficients)."""
    fc, ic = case["fluid"], case["initial"]
    if fc["eos"] != "ideal" or ic["type"] != "taylor_green":
        raise ValueError(f"fluid.eos={fc['eos']!r}: the comparison is written for an ideal gas "
                         "Taylor–Green case")
    for key, value in fc.items():
        if key.endswith(("temperature_exponent", "density_exponent")) and value:
            raise ValueError(f"fluid.{key}={value!r}: the comparison takes constant η, ζ, κ")
    R, rho0 = fc["gas_constant"], ic["density"]
    p0 = ic.get("pressure", rho0 * R * ic["temperature"])
    return dict(R=R, gamma=fc["gamma"], eta=fc["viscosity"], zeta=fc["bulk_viscosity"],
                kappa=fc["conductivity"], U=ic["amplitude"], rho0=rho0, p0=p0,
                L=case["grid"]["length"][0])


class InthydroRun:
    """One (N, steps, integrator) setting of inthydro's navier-stokes model, built once (the
    untimed warm-up step plans the transforms and, for an exponential integrator, makes its
    φ-function coefficients); :meth:`time` steps it from t = 0 to 1 and returns the wall time of
    the stepping."""

    def __init__(self, N, steps, integrator="rk4"):
        self.N, self.steps, self.integrator = N, steps, integrator
        self.run = build(case_of(N, steps, integrator=integrator))
        t0 = time.perf_counter()
        self.run.simulation.advance(self.run.state, 0.0, T_END / steps)   # untimed warm-up
        self.first = time.perf_counter() - t0
        self.fields = None

    def time(self):
        sim, y0 = self.run.simulation, self.run.state
        t0 = time.perf_counter()
        y, steps = sim.advance(y0, 0.0, T_END)
        wall = time.perf_counter() - t0
        if steps != self.steps:
            raise RuntimeError(f"{steps} steps taken, {self.steps} asked")
        model = self.run.model
        v, T = model.state.velocity_and_temperature(model.eos, y)
        self.fields = np.stack([y[0], v[0], v[1], T])
        return wall


def inthydro_steps(N, cfl, integrator="rk4"):
    """Steps to t = 1 at CFL number ``cfl`` of ``integrator``: the smallest number the CFL step
    of the initial state allows — for an exponential integrator ``cfl`` times its step at
    CFL 1 (from the rates of its nonlinear part; a case's ``time.cfl`` stops at 1, the
    explicit steppers' bound)."""
    exponential = integrator in names("exponential")
    run = build(case_of(N, cfl=1.0 if exponential else cfl, integrator=integrator))
    dt = run.simulation.dt_limit(run.state) * (cfl if exponential else 1.0)
    return math.ceil(T_END / dt - 1e-9)


def dedalus_available():
    try:
        import dedalus.public  # noqa: F401
    except ImportError:
        return False
    return True


class DedalusRun:
    """One (N, steps) setting of the same equations in Dedalus 3 (see the module doc);
    :meth:`time` builds a solver (untimed), sets the initial condition and steps to t = 1,
    returning the wall time of the stepping with the first step left out (see the module doc).

    A solver is built anew for every timed run: one whose state is set back to t = 0 after
    stepping does not repeat its first run (Dedalus 3.0.5; the difference is 1e-6 after one
    step at 32²), so the warm-up cannot be an untimed step followed by a reset."""

    def __init__(self, fluid, N, steps, scheme="RK443"):
        self.fluid, self.N, self.steps, self.scheme = fluid, N, steps, scheme
        self.dt = T_END / steps
        self.fields = None
        self.first = []          # the first step's wall time, per timed run

    def build(self):
        """A new solver with the initial condition: ``(solver, (rho, u, T))``."""
        import logging

        from dedalus.tools.config import config
        config["logging"]["stdout_level"] = "warning"
        import dedalus.public as d3
        logging.getLogger("subsystems").setLevel(logging.WARNING)
        f, N = self.fluid, self.N
        R, eta, zeta, kappa, rho0 = f["R"], f["eta"], f["zeta"], f["kappa"], f["rho0"]
        cv = R / (f["gamma"] - 1.0)
        T0 = f["p0"] / (rho0 * R)
        coords = d3.CartesianCoordinates("x", "y")
        dist = d3.Distributor(coords, dtype=np.float64)
        bases = tuple(d3.RealFourier(coords[c], size=N, bounds=(0.0, f["L"]), dealias=3 / 2)
                      for c in "xy")
        rho = dist.Field(name="rho", bases=bases)
        T = dist.Field(name="T", bases=bases)
        u = dist.VectorField(coords, name="u", bases=bases)
        grad, div, lap, trace, trans = d3.grad, d3.div, d3.lap, d3.trace, d3.trans
        theta = div(u)
        E = grad(u) + trans(grad(u))
        divPi = eta * lap(u) + (eta / 3.0 + zeta) * grad(theta)
        heating = eta * (0.5 * trace(E @ E) - (2.0 / 3.0) * theta**2) + zeta * theta**2
        dt = d3.dt
        problem = d3.IVP([rho, u, T], namespace=locals())
        problem.add_equation("dt(rho) + rho0*div(u) = -div((rho - rho0)*u)")
        problem.add_equation("dt(u) + (R*T0/rho0)*grad(rho) + R*grad(T) - divPi/rho0 = "
                             "-u@grad(u) - R*(T/rho - T0/rho0)*grad(rho) + (1/rho - 1/rho0)*divPi")
        problem.add_equation("dt(T) + (R*T0/cv)*div(u) - (kappa/(rho0*cv))*lap(T) = "
                             "-u@grad(T) - (R/cv)*(T - T0)*theta + heating/(rho*cv) "
                             "+ (kappa/cv)*(1/rho - 1/rho0)*lap(T)")
        solver = problem.build_solver(getattr(d3, self.scheme))
        x, y = dist.local_grids(*bases)
        k, U = 2 * math.pi / f["L"], f["U"]
        rho["g"] = rho0
        u["g"][0] = U * np.sin(k * x) * np.cos(k * y)
        u["g"][1] = -U * np.cos(k * x) * np.sin(k * y)
        T["g"] = (f["p0"] + rho0 * U**2 / 4 * (np.cos(2 * k * x) + np.cos(2 * k * y))) / (rho0 * R)
        return solver, (rho, u, T)

    def time(self):
        solver, (rho, u, T) = self.build()
        dt = self.dt
        t0 = time.perf_counter()
        solver.step(dt)                  # factorizes the implicit matrices, plans transforms
        t1 = time.perf_counter()
        for _ in range(self.steps - 1):
            solver.step(dt)
        t2 = time.perf_counter()
        if abs(solver.sim_time - T_END) > 1e-9:
            raise RuntimeError(f"Dedalus ended at t = {solver.sim_time!r}")
        for field in (rho, u, T):
            field.change_scales(1)
        self.fields = np.stack([np.array(rho["g"]), np.array(u["g"][0]), np.array(u["g"][1]),
                                np.array(T["g"])])
        self.first.append(t1 - t0)
        return (t2 - t1) * self.steps / (self.steps - 1)


def resample(fields, M):
    """Periodic fields ``(..., N, N)`` on the ``M × M`` grid by their Fourier series (modes
    with ``|m| < min(N, M)/2`` kept: the Nyquist entries are dropped)."""
    N = fields.shape[-1]
    if N == M:
        return fields
    spectrum = np.fft.fft2(fields) / N**2
    m = np.fft.fftfreq(N, 1.0 / N).astype(int)
    keep = np.nonzero(np.abs(m) < min(N, M) / 2)[0]
    to = m[keep] % M
    out = np.zeros(fields.shape[:-2] + (M, M), dtype=complex)
    out[..., to[:, None], to[None, :]] = spectrum[..., keep[:, None], keep[None, :]]
    return np.real(np.fft.ifft2(out)) * M**2


def error(fields, reference):
    """``max_f max_x |f − f_ref| / max_x |f_ref|`` on the grid of ``fields``."""
    ref = resample(reference, fields.shape[-1])
    return max(float(np.max(np.abs(a - b)) / np.max(np.abs(b))) for a, b in zip(fields, ref))


def pareto(points):
    """The settings on the error–time front: ``[(wall, error, label), ...]`` by wall, each
    with an error below every faster one's."""
    front = []
    for wall, err, label in sorted(points):
        if not front or err < front[-1][1]:
            front.append((wall, err, label))
    return front


def wall_at(front, target):
    """The wall time at error ``target`` on a front, linear in log–log between its two
    neighbouring points; None outside the front's range of errors."""
    for (w0, e0, _), (w1, e1, _) in zip(front, front[1:]):
        if e1 <= target <= e0:
            s = math.log(target / e0) / math.log(e1 / e0)
            return math.exp(math.log(w0) + s * math.log(w1 / w0))
    return None


def measure(runs, repeat):
    """Time every run once per round, ``repeat`` rounds, the order rotated by one each round:
    ``{key: [wall per round]}``."""
    keys = list(runs)
    walls = {key: [] for key in keys}
    for r in range(repeat):
        k = r % len(keys)
        for key in keys[k:] + keys[:k]:
            walls[key].append(runs[key].time())
    return walls


def ratios_at(levels, fronts_ih, fronts_dd):
    """Per error level, the Dedalus/inthydro wall ratio on each round's fronts (None where a
    front does not reach the level)."""
    out = {}
    for level in levels:
        values = []
        for fi, fd in zip(fronts_ih, fronts_dd):
            wi, wd = wall_at(fi, level), wall_at(fd, level)
            if wi is not None and wd is not None:
                values.append(wd / wi)
        out[level] = values
    return out


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--quick", action="store_true", help="fewer settings, one round (≤ 1 min)")
    ap.add_argument("--repeat", type=int, default=None, help="timed rounds (default 3; --quick 1)")
    ap.add_argument("--scheme", default="RK443", choices=sorted(ORDERS),
                    help="Dedalus timestepper (default RK443)")
    ap.add_argument("--no-dedalus", action="store_true", help="the inthydro half only")
    args = ap.parse_args(argv)
    repeat = args.repeat or (1 if args.quick else 3)
    with_dedalus = not args.no_dedalus and dedalus_available()
    if not with_dedalus:
        print("Dedalus: " + ("not asked for" if args.no_dedalus else
                             "not installed (see this script's docstring): inthydro half only"))
    began = time.perf_counter()
    (n_ref, s_ref), (n_chk, s_chk) = REFERENCE[args.quick]
    print(f"threads: INTHYDRO_THREADS={os.environ['INTHYDRO_THREADS']}, "
          f"OMP_NUM_THREADS={os.environ['OMP_NUM_THREADS']}")
    ref_run, chk_run = InthydroRun(n_ref, s_ref), InthydroRun(n_chk, s_chk)
    ref_run.time()
    chk_run.time()
    reference = ref_run.fields
    print(f"reference: inthydro {n_ref}², {s_ref} RK4 steps; against {n_chk}², {s_chk} steps: "
          f"{error(chk_run.fields, reference):.2e}")

    runs, labels = {}, {}
    grids, cfls = INTHYDRO[args.quick]
    settings = {"rk4": cfls, **EXPONENTIAL[args.quick]}
    for N in grids:
        for integrator, numbers in settings.items():
            for cfl in numbers:
                steps = inthydro_steps(N, cfl, integrator)
                key = "inthydro", N, steps, integrator
                if key not in runs:          # two CFL numbers may round to the same steps
                    runs[key] = InthydroRun(N, steps, integrator)
                    labels[key] = f"{SCHEMES[integrator]} cfl {cfl:g}"
    if with_dedalus:
        fluid = fluid_of(ref_run.run.case)
        for N, steps in DEDALUS[args.quick]:
            runs["dedalus", N, steps, args.scheme] = DedalusRun(fluid, N, steps, args.scheme)
            labels["dedalus", N, steps, args.scheme] = args.scheme
    walls = measure(runs, repeat)
    errors = {key: error(run.fields, reference) for key, run in runs.items()}

    print(f"\n{'code':>8} {'N':>4} {'steps':>5} {'dt':>8} {'scheme':>14} {'error':>9} "
          f"{'wall s [min-max]':>26} {'front':>5}")
    fronts = {}
    for code in ("inthydro", "dedalus"):
        keys = [key for key in runs if key[0] == code]
        if not keys:
            continue
        medians = [(Spread.of(walls[key]).median, errors[key], key) for key in keys]
        on_front = {key for _, _, key in pareto(medians)}
        fronts[code] = [pareto([(walls[key][r], errors[key], key) for key in keys])
                        for r in range(repeat)]
        for key in sorted(keys, key=lambda k: (k[1], k[3], k[2])):
            s = Spread.of(walls[key])
            spread = f"{s.median:.4f} [{s.low:.4f}-{s.high:.4f}]"
            print(f"{code:>8} {key[1]:>4} {key[2]:>5} {T_END / key[2]:>8.5f} {labels[key]:>14} "
                  f"{errors[key]:>9.2e} {spread:>26} {'*' if key in on_front else '':>5}")

    if with_dedalus:
        (N1, n1), (N2, n2) = DEDALUS[args.quick][-2:]
        p = ORDERS[args.scheme]
        coarse = runs["dedalus", N1, n1, args.scheme].fields
        fine = runs["dedalus", N2, n2, args.scheme].fields
        extrapolated = (2**p * fine - coarse) / (2**p - 1)
        agreement = error(extrapolated, reference)
        print(f"\nsame equations: Dedalus {N2}², {n1} and {n2} steps extrapolated in dt "
              f"(order {p}) against the reference: {agreement:.2e} "
              f"({'agree' if agreement < 1e-8 else 'DISAGREE'} at 1e-8); "
              f"{n2} steps alone: {errors['dedalus', N2, n2, args.scheme]:.2e}")
        levels = [10.0**-k for k in range(3, 12)]
        ratios = ratios_at(levels, fronts["inthydro"], fronts["dedalus"])
        print(f"\n{'error':>8} {'inthydro s':>11} {'Dedalus s':>10} {'Dedalus/inthydro [min-max]':>27}")
        for level in levels:
            if not ratios[level]:
                continue
            wi = wall_at(pareto([(Spread.of(walls[k]).median, errors[k], k) for k in runs
                                 if k[0] == "inthydro"]), level)
            wd = wall_at(pareto([(Spread.of(walls[k]).median, errors[k], k) for k in runs
                                 if k[0] == "dedalus"]), level)
            s = Spread.of(ratios[level])
            wi_text = f"{wi:.4f}" if wi else "-"
            wd_text = f"{wd:.4f}" if wd else "-"
            print(f"{level:>8.0e} {wi_text:>11} {wd_text:>10} "
                  f"{f'{s.median:.1f} [{s.low:.1f}-{s.high:.1f}]':>27}")
        firsts = [t for key, run in runs.items() if key[0] == "dedalus" for t in run.first]
        print(f"\nDedalus' first steps (factorization, plans; left out above): median "
              f"{Spread.of(firsts).median:.3f} s")
    warm = [run.first for key, run in runs.items() if key[0] == "inthydro" and key[3] != "rk4"]
    if warm:
        print(f"inthydro's exponential warm-up steps (plans, φ-function coefficients; left out "
              f"above): median {Spread.of(warm).median:.3f} s")
    print(f"\n{repeat} round(s); stepping only (build, plans, factorization excluded); "
          f"script {time.perf_counter() - began:.0f} s")


if __name__ == "__main__":
    main()
