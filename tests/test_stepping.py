import numpy as np
import pytest

from inthydro.stepping import stepper_named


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
        step = stepper_named(name)(rhs, t_end / n)
        y = y0
        for _ in range(n):
            y = step(y)
        errors.append(np.linalg.norm(y - exact))
    slope = -np.polyfit(np.log(steps), np.log(errors), 1)[0]
    assert slope == pytest.approx(order, abs=0.1)


def test_unknown_integrator_names_the_key():
    with pytest.raises(ValueError, match="^integrator='euler'"):
        stepper_named("euler")
