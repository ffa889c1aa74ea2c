"""Time to accuracy of the exponential integrators against explicit RK4 on stiff Taylor–Green runs
(docs/theory/stepping.md#stiff-stepping).

    python benchmarks/stiff.py [--quick] [--repeat 2]

Two low-Reynolds Taylor–Green vortices (cases/taylor_green_2d.toml, Mach 0.3, η = 0.1,
κ = 0.15: Re = U L/ν ≈ 4) whose RK4 step is limited by the viscous rate ``ν k_max²``, several
times the acoustic one:

- ``integral 128²``: the integral model, exponential kernel r0 = 0.02, t = 0.25;
- ``navier-stokes 256²``: the reference at N = 256, t = 0.02

(``--quick``: the integral model to t = 0.1 and the reference at 128²).

Every run is a fixed step ``Δt = t_end / n``.  The reference solution is RK4 at half its largest
stable step; RK4's own error is that of its largest stable step (``cfl = 0.5``: ``0.5 / max
rate``) against it, and the reference's error is estimated as 1/15 of their difference (RK4 is
fourth order).  ETDRK4 and IF-RK4 run at the step of their own CFL rule (``cfl = 0.5`` of the
rates left to the explicit part: advection and the departures of c, ν, χ from the mean state)
and at 1/2 and 1/4 of it, and at shorter steps still (halving, one run each) until they reach
RK4's own error or would take more steps than RK4.  Errors are the largest difference of the state at ``t_end`` from
the reference, relative to the state's largest value; tolerances below the reference's
estimated error are not listed.

Times are split: ``setup`` makes the linearization and the coefficients of the step size (once
per run, per step size), ``stepping`` is the steps; ``total = setup + stepping``.  Each run is
repeated ``--repeat`` times, interleaved with the others, and the fastest kept (the cores are
shared).  The second table is the time to reach each tolerance: for RK4 its run at the largest
stable step whenever that meets the tolerance (a longer step is unstable: it cannot go faster),
else its run at half the step; for an exponential stepper the cheapest of its runs that meets
it (``–`` where none does).  The ratios are RK4's time over the exponential stepper's total.
"""
import argparse
import math
import time

import numpy as np

from inthydro.cases import build, load
from inthydro.exponential import split_equation
from inthydro.simulation import Simulation
from inthydro.integrators.registry import scheme

CASE = "cases/taylor_green_2d.toml"
LOW_RE = ["fluid.viscosity=0.1", "fluid.conductivity=0.15"]
PROBLEMS = {
    "integral 128²": (["grid.shape=[128, 128]", "kernel.r0=0.02", *LOW_RE], 0.25),
    "navier-stokes 256²": (["grid.shape=[256, 256]", "model.equations=navier-stokes", *LOW_RE], 0.02),
}
QUICK = {
    "integral 128²": (["grid.shape=[128, 128]", "kernel.r0=0.02", *LOW_RE], 0.1),
    "navier-stokes 128²": (["grid.shape=[128, 128]", "model.equations=navier-stokes", *LOW_RE], 0.05),
}
EXPONENTIAL = ("etdrk4", "if-rk4")
TOLERANCES = (1e-6, 1e-8, 1e-10)


def _setup(overrides):
    from pathlib import Path

    case, _ = load(Path(__file__).resolve().parents[1] / CASE, overrides)
    return build(case)


def march(model, integrator, y0, t_end, n):
    """``(state, setup s, stepping s)`` of ``n`` fixed steps to ``t_end``."""
    dt = t_end / n
    t0 = time.perf_counter()
    if integrator in EXPONENTIAL:
        step = scheme(integrator)(split_equation(model), dt)
        step.prepare(y0)
    else:
        step = scheme(integrator)(model.rhs, dt)
    t1 = time.perf_counter()
    y = y0
    for _ in range(n):
        y = step(y)
    return y, t1 - t0, time.perf_counter() - t1


def problem(name, overrides, t_end, repeat):
    run = _setup(overrides)
    model, y0 = run.model, run.state
    rates = model.rates(y0)
    n_rk4 = math.ceil(t_end / (0.5 / max(rates.values())))
    n_exp = math.ceil(t_end / Simulation(model, "etdrk4", cfl=0.5).dt_limit(y0))
    reference, _, ref_time = march(model, "rk4", y0, t_end, 2 * n_rk4)
    scale = float(np.abs(reference).max())
    configs = [("rk4", n_rk4)] + [(s, n_exp * f) for f in (1, 2, 4) for s in EXPONENTIAL]
    best = {}

    def run(config):
        """March ``config`` once; keep its fastest setup and stepping so far, and its error."""
        y, setup, stepping = march(model, config[0], y0, t_end, config[1])
        old = best.get(config, (math.inf, math.inf))
        best[config] = (min(setup, old[0]), min(stepping, old[1]),
                        float(np.abs(y - reference).max()) / scale)

    for _ in range(repeat):
        for config in configs:
            run(config)
    rk4_error = best[("rk4", n_rk4)][2]
    ladders = {s: [n_exp * f for f in (1, 2, 4)] for s in EXPONENTIAL}
    for s in EXPONENTIAL:   # halve the step until RK4's own error is met (at most RK4's steps)
        while best[(s, ladders[s][-1])][2] > rk4_error and 2 * ladders[s][-1] <= n_rk4:
            n = 2 * ladders[s][-1]
            ladders[s].append(n)
            configs.append((s, n))
            run((s, n))             # once: these runs are the long ones
    ref_error = rk4_error / 15.0
    print(f"\n{name}, t = {t_end}: rates at t = 0 " + ", ".join(f"{k} {v:.4g}" for k, v in rates.items())
          + f"; RK4 {n_rk4} steps, exponential {n_exp} ({n_rk4 / n_exp:.1f}× longer); "
          f"reference error ≈ {ref_error:.1e}")
    print(f"{'stepper':<8} {'steps':>5} {'dt':>9} {'ms/step':>8} {'× RK4':>6} {'setup s':>8} "
          f"{'stepping s':>10} {'total s':>8} {'error':>9}")
    rk4_step = best[("rk4", n_rk4)][1] / n_rk4
    for config in configs:
        setup, stepping, error = best[config]
        per = stepping / config[1]
        print(f"{config[0]:<8} {config[1]:>5} {t_end / config[1]:>9.3e} {1e3 * per:>8.2f} "
              f"{per / rk4_step:>6.2f} {setup:>8.3f} {stepping:>10.3f} {setup + stepping:>8.3f} "
              f"{error:>9.2e}")
    tolerances = [t for t in TOLERANCES if t >= ref_error] + [rk4_error]
    half = (ref_time, ref_error)       # RK4 at half the step: the reference run, its error estimated
    print(f"time to accuracy (s; ratio = RK4 / exponential total, setup included)")
    print(f"{'tolerance':>10} {'rk4':>8} " + " ".join(f"{s + ' total':>14} {'(setup)':>8} {'ratio':>6}"
                                                      for s in EXPONENTIAL))
    for tol in tolerances:
        if rk4_error <= tol:
            rk4 = best[("rk4", n_rk4)][1]
        else:
            rk4 = half[0] if half[1] <= tol else math.nan
        cells = []
        for s in EXPONENTIAL:
            runs = [best[(s, n)] for n in ladders[s] if best[(s, n)][2] <= tol]
            if runs:
                setup, stepping, _ = min(runs, key=lambda r: r[0] + r[1])
                cells.append(f"{setup + stepping:>14.3f} {f'({setup:.3f})':>8} "
                             f"{rk4 / (setup + stepping):>6.1f}")
            else:
                cells.append(f"{'–':>14} {'':>8} {'':>6}")
        label = f"{tol:.1e}" + ("*" if tol == rk4_error else " ")
        print(f"{label:>10} {rk4:>8.3f} " + " ".join(cells))
    print("* RK4's own error at its largest stable step.  Below it RK4's time is the reference "
          "run's (half the step, one run), its error taken as the reference's estimate")


def main():
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--quick", action="store_true")
    parser.add_argument("--repeat", type=int, default=None,
                        help="runs of each configuration, the fastest kept (default 2, 1 with --quick)")
    args = parser.parse_args()
    repeat = args.repeat or (1 if args.quick else 2)
    for name, (overrides, t_end) in (QUICK if args.quick else PROBLEMS).items():
        problem(name, overrides, t_end, repeat)


if __name__ == "__main__":
    main()
