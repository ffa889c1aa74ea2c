"""Time marching: CFL steps from the effective wavenumbers, landing exactly on output times, and a
run that stops on a non-physical state with where and when."""
import math
import re

import numpy as np
import pytest

import inthydro
from inthydro.fluid import IdealGas, Transport
from inthydro.models.integral import IntegralModel
from inthydro.models.navier_stokes import NavierStokesModel
from inthydro.simulation import RunFailure, Simulation, output_times
from inthydro.integrators import cfl_timestep, next_step


def test_output_times_are_multiples_of_every_and_end_on_t_end():
    assert output_times(1.0, 0.25) == [0.0, 0.25, 0.5, 0.75, 1.0]
    assert output_times(1.0, 0.3) == [0.0, 0.3, 0.6, 3 * 0.3, 1.0]
    assert output_times(0.9, 0.3) == [0.0, 0.3, 0.6, 0.9]   # 3 * 0.3 != 0.9 in floating point
    assert output_times(2.0, 5.0) == [0.0, 2.0]


def test_steps_land_on_the_target_without_sliver_steps():
    t, hs = 0.0, []
    while True:
        h, lands = next_step(t, 0.25, 0.1)
        hs.append(h)
        if lands:
            break
        t += h
    assert hs == pytest.approx([0.1, 0.075, 0.075], rel=1e-15) and t + hs[-1] == pytest.approx(0.25)
    assert next_step(0.2, 0.3, 0.1) == (pytest.approx(0.1), True)   # 0.3 - 0.2 > 0.1 by 3e-17


def _uniform(model, T0=1.0):
    shape = model.grid.shape
    return model.conserved(np.ones(shape), np.zeros((model.ndim,) + shape), np.full(shape, T0))


@pytest.mark.parametrize("name,r0", [("exponential", 0.3), ("gaussian", 0.05), ("wendland-c2", 0.8)])
def test_cfl_step_uses_the_effective_wavenumber(name, r0):
    """At rest, dt = cfl / max(c k_eff, ν k_eff², χ k_eff²) with k_eff = max |k| f̂(|k|) over the
    grid's modes, found here by brute force over every mode (|m_a| < N_a/2)."""
    grid = inthydro.Grid((24, 20), (2 * math.pi, 5.0))
    ker = inthydro.kernel(name, r0)
    eos, tr = IdealGas(1.0, 1.4), Transport(0.3, 0.1, 0.2)
    model = IntegralModel(inthydro.Interpolant(grid, ker), eos, tr)
    mx = np.arange(-11, 12) * 2 * math.pi / 2 / math.pi
    my = np.arange(-9, 10) * 2 * math.pi / 5.0
    K = np.hypot(*np.meshgrid(mx, my, indexing="ij"))
    k_eff = np.max(K * ker.fhat(K, 2))
    assert model.max_wavenumber == pytest.approx(k_eff, rel=1e-12)
    c = math.sqrt(1.4)
    rates = {"acoustic": c * k_eff, "viscous": (4 / 3 * 0.3 + 0.1) * k_eff**2,
             "thermal": 0.2 / 2.5 * k_eff**2}
    got = model.rates(_uniform(model))
    assert got == pytest.approx(rates, rel=1e-12)
    assert Simulation(model, cfl=0.7).dt_limit(_uniform(model)) == pytest.approx(
        0.7 / max(rates.values()), rel=1e-12)


def test_a_wider_kernel_allows_a_longer_step_than_the_reference():
    grid = inthydro.Grid((64, 64), 2 * math.pi)
    eos, tr = IdealGas(), Transport()
    ns = NavierStokesModel(grid, eos, tr)
    y = _uniform(ns)
    dts = [Simulation(IntegralModel(inthydro.Interpolant(grid, inthydro.kernel("gaussian", r0)),
                                    eos, tr), cfl=0.5).dt_limit(y) for r0 in (0.02, 0.1, 0.4)]
    dt_ns = Simulation(ns, cfl=0.5).dt_limit(y)
    assert dt_ns == pytest.approx(0.5 / (math.sqrt(5 / 3) * math.sqrt(2) * 31), rel=1e-12)
    assert dt_ns < dts[0] < dts[1] < dts[2]


@pytest.mark.parametrize("dt,cfl", [(0.07, None), (None, 0.9)])
def test_advance_lands_exactly_on_each_target(dt, cfl):
    grid = inthydro.Grid((16, 16), 2 * math.pi)
    model = IntegralModel(inthydro.Interpolant(grid, inthydro.kernel("gaussian", 0.2)),
                          IdealGas(), Transport(0.02, 0, 0.02))
    X, Y = grid.mesh()
    y = model.conserved(1 + 0.1 * np.sin(X) + 0 * Y, np.stack([0.2 * np.cos(Y) + 0 * X, 0 * X + 0 * Y]),
                        1 + 0 * X * Y)
    sim = Simulation(model, "ssp-rk3", dt=dt, cfl=cfl)
    times, seen, t, step = output_times(1.0, 0.3), [], 0.0, 0
    before = [y]

    def record(y_new, t_new, s, h):   # the step taken and the limit of the state it started from
        seen.append((t_new, h, sim.dt_limit(before[0])))
        before[0] = y_new

    for target in times[1:]:
        y, step = sim.advance(y, t, target, step, on_step=record)
        assert seen[-1][0] == target
        t = target
    assert all(h <= limit * (1 + 1e-6) for _, h, limit in seen)
    assert step == len(seen) >= 1.0 / max(limit for *_, limit in seen)
    if cfl is not None:   # the limit follows the state
        assert len({limit for *_, limit in seen}) > 1


def test_non_physical_state_stops_the_run_naming_time_step_and_place():
    grid = inthydro.Grid((16, 16), 2 * math.pi)
    model = NavierStokesModel(grid, IdealGas(), Transport())
    X, Y = grid.mesh()
    y0 = model.conserved(1 + 0 * X * Y, np.stack([0.9 * np.sin(X) + 0 * Y, 0 * X + 0 * Y]),
                         1 + 0 * X * Y)
    sim = Simulation(model, dt=0.6)   # far beyond the acoustic limit
    with pytest.raises(RunFailure) as info:
        sim.advance(y0, 0.0, 100.0)
    failure = info.value
    msg = str(failure)
    m = re.match(r"t=(\S+), step (\d+): non-physical state, (rho|T|j\w|e) = \S+ at x=\S+, y=\S+ "
                 r"\(grid index \(\d+, \d+\)\); last good state at t=(\S+), step (\d+)$", msg)
    assert m, msg
    assert int(m.group(2)) == failure.step + 1 and float(m.group(4)) == pytest.approx(failure.time)
    assert model.bad_state(failure.state) is None
    assert failure.time == pytest.approx(0.6 * failure.step)
    assert model.bad_state(Simulation(model, dt=0.6).advance(y0, 0.0, failure.time)[0]) is None


@pytest.mark.parametrize("component,value,what", [(0, -1e-3, "rho = -0.001"), (3, np.nan, "e = nan")])
def test_bad_state_names_the_field_and_the_point(component, value, what):
    grid = inthydro.Grid((8, 6), 1.0)
    model = NavierStokesModel(grid, IdealGas(), Transport())
    y = _uniform(model)
    y[component, 5, 2] = value
    assert model.bad_state(y) == (what, (5, 2))
    y = _uniform(model, T0=1.0)
    y[3, 1, 4] = -0.5   # negative internal energy: T < 0
    assert model.bad_state(y)[0].startswith("T = -") and model.bad_state(y)[1] == (1, 4)


def test_cfl_of_a_state_at_rest_without_transport_is_unbounded():
    assert cfl_timestep({"acoustic": 0.0, "viscous": 0.0, "thermal": 0.0}, 0.5) == math.inf


@pytest.mark.parametrize("equations", ["integral", "navier-stokes"])
def test_a_run_that_enters_the_spinodal_stops_naming_it(equations):
    """van der Waals (a = 3, b = 0.2) at c² = 0.05: the rarefaction of a small velocity wave
    takes c² below 0.  Before, the NaN sound speed made dt infinite and the run 'succeeded' in
    one step; now it stops, naming the point and the cause, with the last good state."""
    from inthydro.fluid import VanDerWaals
    grid = inthydro.Grid((32,), 2 * math.pi)
    eos = VanDerWaals(1.0, 5 / 3, a=3.0, b=0.2)
    T0 = 6.05 / (5 / 3 / 0.64)                # c² = RT/(1-bρ)² (1 + R/c_v) − 2aρ = 0.05
    tr = Transport(0.01, 0.0, 0.01)
    model = (IntegralModel(inthydro.Interpolant(grid, inthydro.kernel("gaussian", 0.3)), eos, tr)
             if equations == "integral" else NavierStokesModel(grid, eos, tr))
    (X,) = grid.mesh()
    y = model.conserved(np.ones(32), (0.05 * np.sin(X))[None], np.full(32, T0))
    assert model.bad_state(y) is None
    with pytest.raises(RunFailure, match=r"non-physical state, c\^2 = -\S+ \(no real sound speed\) "
                                         r"at x=") as info:
        Simulation(model, cfl=0.5).advance(y, 0.0, 20.0)
    assert info.value.time < 1.0 and model.bad_state(info.value.state) is None


def test_a_rate_that_is_not_a_number_gives_no_step():
    assert math.isnan(cfl_timestep({"acoustic": math.nan, "viscous": 1.0, "thermal": 0.0}, 0.5))
