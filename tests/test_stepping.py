import numpy as np
import pytest

from inthydro.integrators.registry import scheme


@pytest.mark.parametrize("name,order", [("rk4", 4), ("ssp-rk3", 3)])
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
    """The registry lists each scheme once, by kind, with the equation interface of its kind,
    and each factory's docstring names its literature (a year in it)."""
    import re

    from inthydro.integrators.base import KINDS
    from inthydro.integrators.registry import SCHEMES, names

    assert names() == ("rk4", "ssp-rk3", "etdrk4", "if-rk4", "euler-maruyama", "rk3-stochastic",
                       "ornstein-uhlenbeck")
    assert names("exponential") == ("etdrk4", "if-rk4")
    for name, found in SCHEMES.items():
        assert found.name == name and found.equation == KINDS[found.kind]
        assert re.search(r"\b(19|20)\d\d\b", found.make.__doc__), name
        assert (found.kept_steps is not None) == (found.kind == "exponential")
    with pytest.raises(ValueError, match="registered twice"):
        from inthydro.integrators.base import add_scheme
        add_scheme("rk4", kind="deterministic")(lambda rhs, dt: None)
