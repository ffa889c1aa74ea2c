"""Eq. 6 in nonlinear flow: on 2D Taylor-Green (viscous, conducting, Mach 0.3) the integral
solution approaches the navier-stokes reference as c2 r0², for the exponential and gaussian
kernels."""
import numpy as np
import pytest

import inthydro
from inthydro.cases import build, resolve

R0 = [0.2, 0.1, 0.05, 0.025]


def _taylor_green(equations, name="gaussian", r0=0.1, n=32, t_end=1.0, dt=0.01):
    """Both models with the same grid, stepper and fixed dt: they differ only in the operator."""
    case = resolve({"grid": {"shape": [n, n]}, "kernel": {"name": name, "r0": r0},
                    "model": {"equations": equations},
                    "fluid": {"viscosity": 0.02, "conductivity": 0.03},
                    "initial": {"type": "taylor_green", "amplitude": 0.387, "pressure": 1.0},
                    "time": {"t_end": t_end, "dt": dt}})
    run = build(case)
    return run.simulation.advance(run.state, 0.0, t_end)[0]


@pytest.fixture(scope="module")
def reference():
    return _taylor_green("navier-stokes")


def _errors(reference, name):
    scale = np.sqrt(np.mean(reference[1:3] ** 2))
    return np.array([np.sqrt(np.mean((_taylor_green("integral", name, r0) - reference) ** 2))
                     for r0 in R0]) / scale


@pytest.fixture(scope="module")
def errors(reference):
    return {name: _errors(reference, name) for name in ("exponential", "gaussian")}


@pytest.mark.parametrize("name", ["exponential", "gaussian"])
def test_integral_solution_approaches_navier_stokes_as_r0_squared(errors, name):
    """Orders over each halving of r0 (measured: exponential 1.89, 1.97, 1.99; gaussian 2.008,
    2.001, 2.000) tend to 2; the exponential's O(r0⁴) term is larger (f̂ = (1+k²r0²)^-3/2)."""
    order = np.log2(errors[name][:-1] / errors[name][1:])
    assert abs(order[-1] - 2.0) < 0.03, order
    assert np.all(np.abs(order - 2.0) < 0.15), order
    assert np.all(np.diff(np.abs(order - 2.0)) <= 1e-3), order  # closing in on 2


def test_error_constant_is_c2(errors):
    """The leading error is c2 r0² times a kernel-independent response to ∇³ (Eq. 6), so at
    small r0 error / (c2 r0²) is the same for both kernels (c2 = 1/2 and 1/4 in 2D)."""
    scaled = {name: errors[name][-1] / inthydro.kernel(name, 1.0).c2(2)
              for name in ("exponential", "gaussian")}
    assert scaled["exponential"] == pytest.approx(scaled["gaussian"], rel=0.01)
