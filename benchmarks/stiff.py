"""Time to accuracy of the exponential integrators against explicit RK4 on stiff Taylor–Green runs
(docs/theory.md §15).

    python benchmarks/stiff.py [--quick] [--repeat 2]

Two low-Reynolds Taylor–Green vortices (cases/taylor_green_2d.toml, Mach 0.3), where RK4's step
is limited by the viscous rate ``ν k_max²`` and not by sound or advection:

- ``integral 128²``: the integral model, exponential kernel r0 = 0.05, η = 0.1, κ = 0.15, t = 0.25;
- ``navier-stokes 256²``: the reference at N = 256, η = 0.02, κ = 0.03 (the case's fluid), t = 0.1
  (``--quick``: 128², t = 0.1).

Each run is a fixed step ``Δt = t_end / n``.  RK4 runs at the largest stable step of its CFL rule
(``cfl = 0.5``: ``0.5 / max rate``) and at half of it; ETDRK4 and IF-RK4 at the step of their own
CFL rule (``cfl = 0.5`` of the rates left to the explicit part: advection and the departures of
c, ν, χ from the mean state) and at 1/2 and 1/4 of it.  The error is the largest difference of
the state at ``t_end`` from ETDRK4 at a quarter of RK4's step, relative to the state's largest
value.  Wall times include making the exponential coefficients (once per run: one step size);
each configuration runs ``--repeat`` times, interleaved with the others, and the fastest is
kept (the machine's cores are shared).  The last column: RK4's time at its largest step over the
time the exponential stepper needs to reach the same error (log-log interpolation between its
runs; ``> x`` when even its finest run does not reach it, from the finest); the column before
it, RK4's time at its largest step over each run's, is the gain where an error above RK4's (which
RK4 cannot trade for speed: a longer step is unstable) is enough.
"""
import argparse
import math
import time

import numpy as np

from inthydro.cases import build, load
from inthydro.simulation import Simulation

CASE = "cases/taylor_green_2d.toml"
PROBLEMS = {
    "integral 128²": (["grid.shape=[128, 128]", "kernel.r0=0.05", "fluid.viscosity=0.1",
                       "fluid.conductivity=0.15", "time.t_end=0.25"], 0.25),
    "navier-stokes 256²": (["grid.shape=[256, 256]", "model.equations=navier-stokes",
                            "time.t_end=0.1"], 0.1),
}
QUICK = {"navier-stokes 128²": (["grid.shape=[128, 128]", "model.equations=navier-stokes",
                                 "time.t_end=0.1"], 0.1)}


def _setup(overrides):
    from pathlib import Path

    case, _ = load(Path(__file__).resolve().parents[1] / CASE, overrides)
    return build(case)


def _march(model, integrator, y0, t_end, n):
    t0 = time.perf_counter()
    y, _ = Simulation(model, integrator, dt=t_end / n).advance(y0, 0.0, t_end)
    return y, time.perf_counter() - t0


def problem(name, overrides, t_end, repeat):
    run = _setup(overrides)
    model, y0 = run.model, run.state
    rates = model.rates(y0)
    rk4_limit = 0.5 / max(rates.values())
    exp_limit = Simulation(model, "etdrk4", cfl=0.5).dt_limit(y0)
    n_rk4 = math.ceil(t_end / rk4_limit)
    n_exp = math.ceil(t_end / exp_limit)
    configs = [("rk4", n_rk4), ("rk4", 2 * n_rk4)]
    for integrator in ("etdrk4", "if-rk4"):
        configs += [(integrator, n_exp * f) for f in (1, 2, 4)]
    reference, _ = _march(model, "etdrk4", y0, t_end, 4 * n_rk4)
    scale = float(np.abs(reference).max())
    best = {}
    for _ in range(repeat):
        for config in configs:
            y, wall = _march(model, config[0], y0, t_end, config[1])
            error = float(np.abs(y - reference).max()) / scale
            best[config] = (min(wall, best.get(config, (math.inf,))[0]), error)
    print(f"\n{name}: RK4 rates at t = 0 " + ", ".join(f"{k} {v:.4g}" for k, v in rates.items())
          + f"; exponential step {exp_limit:.4g} vs RK4's {rk4_limit:.4g} "
          f"({exp_limit / rk4_limit:.1f}×)")
    print(f"{'stepper':<8} {'steps':>6} {'dt':>10} {'wall s':>8} {'error':>10} "
          f"{'RK4 wall / this':>16} {'RK4 time / this at RK4 error':>30}")
    target_wall, target_error = best[("rk4", n_rk4)]
    for config in configs:
        wall, error = best[config]
        ratio = ""
        if config[0] != "rk4" and config[1] == n_exp:
            runs = sorted((best[(config[0], n_exp * f)] for f in (1, 2, 4)), key=lambda r: r[0])
            ratio = _speedup(runs, target_wall, target_error)
        print(f"{config[0]:<8} {config[1]:>6} {t_end / config[1]:>10.3e} {wall:>8.3f} "
              f"{error:>10.2e} {target_wall / wall:>16.2f} {ratio:>30}")


def _speedup(runs, target_wall, target_error):
    """RK4's wall over the exponential stepper's interpolated wall at RK4's error: ``runs``
    ``(wall, error)`` from fastest to slowest."""
    for (w0, e0), (w1, e1) in zip(runs, runs[1:]):
        if e0 <= target_error:
            return f"{target_wall / w0:.1f}× (at a smaller error)"
        if e1 <= target_error:
            s = (math.log(target_error) - math.log(e0)) / (math.log(e1) - math.log(e0))
            wall = math.exp(math.log(w0) + s * (math.log(w1) - math.log(w0)))
            return f"{target_wall / wall:.1f}×"
    if runs[-1][1] <= target_error:
        return f"{target_wall / runs[-1][0]:.1f}×"
    return f"> {target_wall / runs[-1][0]:.1f}× not reached"


def main():
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--quick", action="store_true")
    parser.add_argument("--repeat", type=int, default=2)
    args = parser.parse_args()
    for name, (overrides, t_end) in (QUICK if args.quick else PROBLEMS).items():
        problem(name, overrides, t_end, args.repeat)


if __name__ == "__main__":
    main()
