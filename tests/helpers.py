"""Helpers shared by the tests."""
import numpy as np


def assert_conserved(model, y, dt, steps, stepper=None):
    """March ``steps`` RK4 steps (or ``stepper``) and assert that the box totals of ρ, j, e
    drift by <= 1e-12 relative to the sum of |component|; returns the final state."""
    from inthydro.stepping import classic_rk4

    totals0 = model.totals(y)
    step = (stepper or classic_rk4)(model.rhs, dt)
    for _ in range(steps):
        y = step(y)
    scale = np.abs(y).reshape(y.shape[0], -1).sum(axis=1) * model.grid.cell_volume
    drift = np.abs(model.totals(y) - totals0) / scale
    assert np.all(drift <= 1e-12), drift
    return y
