"""Helpers shared by the tests."""
import numpy as np


def assert_conserved(model, y, dt, steps, stepper=None):
    """March ``steps`` RK4 steps (or ``stepper``) and assert that the box totals of ρ, j, e
    drift by <= 1e-12 relative to the sum of |component|; returns the final state."""
    from inthydro.integrators import classic_rk4

    totals0 = model.totals(y)
    step = (stepper or classic_rk4)(model.rhs, dt)
    for _ in range(steps):
        y = step(y)
    scale = np.abs(y).reshape(y.shape[0], -1).sum(axis=1) * model.grid.cell_volume
    drift = np.abs(model.totals(y) - totals0) / scale
    assert np.all(drift <= 1e-12), drift
    return y


def mass_momentum_drift(model, y, dt, steps=10):
    """The relative drifts of ``∫σ`` (or ∫ρ) and ``∫j`` over ``steps`` RK4 steps from ``y``, each
    relative to ``∫|component|`` at the end: ``(d + 1,)``."""
    from inthydro.integrators import classic_rk4

    n = model.grid.ndim + 1
    before = model.totals(y)[:n]
    step = classic_rk4(model.rhs, dt)
    for _ in range(steps):
        y = step(y)
    scale = np.abs(y[:n]).reshape(n, -1).sum(axis=1) * model.grid.cell_volume
    return np.abs(model.totals(y)[:n] - before) / scale


def run_mode_1d(model, k, amplitudes, dt, steps):
    """Start a 1D model at rest plus ``(δρ, δv, δT) cos(kx)`` about ρ0 = T0 = 1, march ``steps``
    RK4 steps of ``dt``, and return the complex amplitudes of δρ, δv, δT (e^{ikx} convention)."""
    from inthydro.integrators import classic_rk4

    (X,) = model.grid.mesh()
    wave = np.cos(k * X)
    y = model.conserved(1.0 + amplitudes[0] * wave, (amplitudes[1] * wave)[None],
                        1.0 + amplitudes[2] * wave)
    step = classic_rk4(model.rhs, dt)
    for _ in range(steps):
        y = step(y)
    r, v, T = model.primitives(y)
    return np.array([2 * np.mean(f * np.exp(-1j * k * X)) for f in (r - 1.0, v[0], T - 1.0)])


#: the fluid of the linear-mode tests, as docs/theory/laws.md#linear-modes's parameters …
LINEAR_PARAMS = dict(rho0=1.0, T0=1.0, gas_constant=1.0, gamma=5 / 3, viscosity=0.05,
                     bulk_viscosity=0.01, conductivity=0.07)


def linear_fluid():
    """… and as the models' equation of state and transport."""
    from inthydro.fluid import IdealGas, Transport

    p = LINEAR_PARAMS
    return (IdealGas(p["gas_constant"], p["gamma"]),
            Transport(p["viscosity"], p["bulk_viscosity"], p["conductivity"]))


def smooth_state(model):
    """A band-limited 2D state (modes |k| <= 2) with flow, density and temperature variation."""
    X, Y = model.grid.mesh()
    rho = 1.0 + 0.1 * np.sin(X) * np.cos(Y)
    v = np.stack([0.3 * np.sin(X) * np.cos(Y) + 0.1, -0.3 * np.cos(X) * np.sin(Y) + 0.05 * np.cos(2 * X)])
    T = 1.0 + 0.1 * np.cos(X + Y)
    return model.conserved(rho, v, T)


def printed(value, text):
    """``value`` rounds to ``text`` at the precision ``text`` is printed with (digits after the
    point, or significant digits in e-notation; a leading ``+`` printed as the sign)."""
    if "e" in text:
        mantissa, exponent = text.split("e")
        digits = len(mantissa.split(".")[1]) if "." in mantissa else 0
        return f"{value:.{digits}e}" == f"{float(text):.{digits}e}"
    digits = len(text.split(".")[1]) if "." in text else 0
    return f"{value:{'+' if text.startswith('+') else ''}.{digits}f}" == text


def lattice_offsets(grid, reach):
    """Every offset of a 2D periodic grid's points as a pair's ``((a, b), s, |s|)`` with
    ``|s| < reach`` (nearest images; ``(a, b)`` the roll that brings the point at ``r − s`` to
    ``r``): what the direct pair sums of the SPH tests run over."""
    N, dx = grid.shape[0], grid.spacing[0]
    wrapped = (np.arange(N) + N // 2) % N - N // 2
    offsets = []
    for a in range(N):
        for b in range(N):
            s = np.array([wrapped[a] * dx, wrapped[b] * dx])
            r = float(np.hypot(*s))
            if r < reach:
                offsets.append(((a, b), s, r))
    return offsets


def load_example(name):
    """``examples/NAME.py`` as a module."""
    import importlib.util
    from pathlib import Path

    path = Path(__file__).resolve().parent.parent / "examples" / f"{name}.py"
    spec = importlib.util.spec_from_file_location(name, path)
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module
