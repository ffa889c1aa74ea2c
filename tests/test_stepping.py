import numpy as np
import pytest

import inthydro
from inthydro.fluid import IdealGas, Transport

from inthydro.integrators.registry import scheme


@pytest.mark.parametrize("name,order", [("rk4", 4), ("ssp-rk3", 3), ("ssp-rk43", 3)])
def test_measured_order_on_a_rotating_oscillator(name, order):
    """y' = A y with A a damped rotation: exact solution expm(A t) y0."""
    A = np.array([[-0.3, 2.0], [-2.0, -0.3]])
    rhs = lambda y: A @ y
    y0 = np.array([1.0, 0.5])
    t_end = 2.0
    w, V = np.linalg.eig(A)
    exact = (V @ np.diag(np.exp(w * t_end)) @ np.linalg.solve(V, y0)).real
    errors = []
    steps = [20, 40, 80, 160]
    for n in steps:
        step = scheme(name)(rhs, t_end / n)
        y = y0
        for _ in range(n):
            y = step(y)
        errors.append(np.linalg.norm(y - exact))
    slope = -np.polyfit(np.log(steps), np.log(errors), 1)[0]
    assert slope == pytest.approx(order, abs=0.1)


def test_unknown_integrator_names_the_key():
    with pytest.raises(ValueError, match="^integrator='euler'"):
        scheme("euler")


def _butcher_step(tableau, rhs, y, dt):
    """One step of an explicit Runge–Kutta method from its Butcher tableau ``(A, b, c)``."""
    A, b, _ = tableau
    ks = []
    for row in A:
        ks.append(rhs(y + dt * sum(a * k for a, k in zip(row, ks))))
    return y + dt * sum(w * k for w, k in zip(b, ks))


def _shu_osher_step(stages, rhs, y, dt):
    previous = y
    for a, c in stages:
        previous = a * y + c * (previous + dt * rhs(previous))
    return previous


def test_the_registered_tableaus_are_the_steppers():
    """The tableau each deterministic scheme registers is the scheme it steps: one step of the
    generic method from the data equals the written-out stepper to round-off."""
    A = np.array([[-0.3, 2.0], [-2.0, -0.3]])
    rhs = lambda y: A @ y
    y0, dt = np.array([1.0, 0.5]), 0.1
    rk4, ssp = scheme("rk4"), scheme("ssp-rk3")
    np.testing.assert_allclose(rk4(rhs, dt)(y0), _butcher_step(rk4.tableau, rhs, y0, dt),
                               rtol=1e-15, atol=1e-15)
    np.testing.assert_allclose(ssp(rhs, dt)(y0), _shu_osher_step(ssp.tableau, rhs, y0, dt),
                               rtol=1e-15, atol=1e-15)


def test_every_scheme_is_registered_with_its_kind_and_a_reference():
    """The registry lists each scheme once, by kind, with the parts of the equation its kind
    needs, and each factory's docstring names its literature (a year in it)."""
    import re

    from inthydro.integrators.base import KINDS
    from inthydro.integrators.registry import SCHEMES, names

    assert names() == ("rk4", "ssp-rk3", "ssp-rk43", "etdrk4", "if-rk4", "euler-maruyama",
                       "rk3-stochastic", "ornstein-uhlenbeck")
    assert names("exponential") == ("etdrk4", "if-rk4")
    for name, found in SCHEMES.items():
        assert found.name == name and found.needs == KINDS[found.kind]
        assert (found.linear is not None) == ("linear" in found.needs)
        assert re.search(r"\b(19|20)\d\d\b", found.make.__doc__), name
        assert (found.kept_steps is not None) == (found.kind == "exponential")
    with pytest.raises(ValueError, match="registered twice"):
        from inthydro.integrators.base import add_scheme
        add_scheme("rk4", kind="deterministic")(lambda rhs, dt: None)
    with pytest.raises(ValueError, match="names the linear part"):
        from inthydro.integrators.base import add_scheme
        add_scheme("etd-new", kind="exponential")(lambda equation, dt: None)
    assert "etd-new" not in SCHEMES


def test_every_scheme_steps_one_equation_with_the_parts_it_needs():
    """Simulation makes one :class:`Equation` from the model (and the run's noise) through the
    scheme: the model's drift for every scheme, the noise only for the stochastic ones and the
    mean-state linear part only for the exponential ones; a model whose linear modes are not
    models.linear's (the SPH forms) is refused by the linear part at once."""
    from inthydro.exponential import MeanStateSplit
    from inthydro.fluctuations.noise import RandomFluxes
    from inthydro.fluctuations.stream import generator
    from inthydro.integrators import Equation
    from inthydro.integrators.registry import SCHEMES
    from inthydro.models.integral import IntegralModel
    from inthydro.simulation import Simulation

    grid = inthydro.Grid((8, 8), (2 * np.pi, 2 * np.pi))
    model = IntegralModel(inthydro.Interpolant(grid, inthydro.kernel("gaussian", 0.5)),
                          IdealGas(), Transport(0.01, conductivity=0.01))
    y = model.conserved(np.ones(grid.shape), np.zeros((2,) + grid.shape), np.ones(grid.shape))
    for name, found in SCHEMES.items():
        noise = (Equation(model.rhs, RandomFluxes(model, 1e-6), generator(1))
                 if found.stochastic else None)
        equation = Simulation(model, name, dt=0.01, noise=noise).equation
        assert isinstance(equation, Equation) and equation.drift == model.rhs, name
        assert (equation.fluxes is not None) == found.stochastic, name
        assert isinstance(equation.linear, MeanStateSplit) == (found.kind == "exponential"), name
        np.testing.assert_array_equal(equation(y), model.rhs(y))
    from inthydro.fluid import LinearEOS
    from inthydro.models.sph import SPHModel

    sph = SPHModel(model.interp, LinearEOS(), Transport(0.01), 1.0)
    assert not sph.linear_modes
    with pytest.raises(ValueError, match="linearize the integral model or the reference, not SPHModel"):
        Simulation(sph, "etdrk4", dt=0.01)


def test_a_method_from_its_tableau_alone():
    """explicit_rk of RK4's tableau is the written-out classic_rk4 to round-off; SSP-RK(4,3)'s
    tableau has the order conditions of order 3 and not 4 (Butcher), and its stability
    polynomial reaches the bounds its docstring states; a tableau that is not explicit is
    refused."""
    from inthydro.integrators.explicit import explicit_rk
    from inthydro.tableaus import RK4, SSP_RK43

    A = np.array([[-0.3, 2.0], [-2.0, -0.3]])
    rhs = lambda y: A @ y
    y0, dt = np.array([1.0, 0.5]), 0.1
    np.testing.assert_allclose(explicit_rk(RK4)(rhs, dt)(y0), scheme("rk4")(rhs, dt)(y0),
                               rtol=1e-15, atol=1e-15)
    a, b, c = (np.array(x) for x in SSP_RK43)
    assert np.allclose(a.sum(axis=1), c)
    conditions = [b.sum() - 1, b @ c - 1 / 2, b @ c**2 - 1 / 3, b @ a @ c - 1 / 6]
    assert np.allclose(conditions, 0.0, atol=1e-15)
    assert abs(b @ c**3 - 1 / 4) > 1e-3 or abs(b @ a @ a @ c - 1 / 24) > 1e-3   # not order 4
    R = lambda z: abs(1 + z * (b @ np.linalg.solve(np.eye(4) - z * a, np.ones(4))))
    assert R(2.156j) <= 1.0 < R(2.157j) and R(-5.149) <= 1.0 < R(-5.150)
    with pytest.raises(ValueError, match="strictly lower triangular"):
        explicit_rk(((((0.0, 1.0), (0.5, 0.0))), (0.5, 0.5), (0.0, 0.5)))


def test_the_new_method_runs_a_case():
    """A registered method is a case's time.integrator at once: SSP-RK(4,3) steps Taylor–Green,
    and agrees with RK4 at the same dt to its order's error."""
    from inthydro.cases import build, load
    from pathlib import Path

    case = Path(__file__).resolve().parent.parent / "cases" / "taylor_green_2d.toml"
    ends = {}
    for name in ("rk4", "ssp-rk43"):
        run = build(load(case, ["grid.shape=[16, 16]", "time.dt=0.01", f"time.integrator={name}",
                                "time.t_end=0.2"])[0])
        ends[name], _ = run.simulation.advance(run.state, 0.0, 0.2, 0)
    scale = np.abs(ends["rk4"]).max()
    assert 0 < np.abs(ends["ssp-rk43"] - ends["rk4"]).max() < 1e-6 * scale
