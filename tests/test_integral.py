"""The integral laws (Eqs. 10-12): exact discrete conservation and the exact linear modes."""
import math

import numpy as np
import pytest

import inthydro
from inthydro.fluid import IdealGas, Transport, VanDerWaals
from inthydro.models import linear
from inthydro.models.integral import IntegralModel
from inthydro.stepping import classic_rk4


@pytest.mark.parametrize("quadrature", ["continuum", "lattice"])
def test_conservation_to_round_off_over_1000_steps(quadrature):
    """Nonlinear 2D flow, van der Waals fluid, η and κ ∝ T^0.7: totals drift <= 1e-12."""
    grid = inthydro.Grid((16, 12), (2 * math.pi, 1.5 * math.pi))
    interp = inthydro.Interpolant(grid, inthydro.kernel("wendland-c4", 1.2), quadrature)
    model = IntegralModel(interp, VanDerWaals(1.0, 1.4, a=0.3, b=0.2),
                          Transport(viscosity=0.05, bulk_viscosity=0.02, conductivity=0.08,
                                    temperature_exponent=0.7, reference_temperature=1.0))
    X, Y = grid.mesh()
    rho = 1.0 + 0.2 * np.sin(X) * np.cos(4 * Y / 3)
    v = np.stack([0.3 + 0.2 * np.cos(Y * 4 / 3) + 0 * X, 0.1 + 0.25 * np.sin(X) + 0 * Y])
    T = 1.0 + 0.15 * np.cos(X + 4 * Y / 3)
    y = model.conserved(rho, v, T)
    totals0 = y.reshape(y.shape[0], -1).sum(axis=1)
    scale = np.abs(y).reshape(y.shape[0], -1).sum(axis=1)
    step = classic_rk4(model.rhs, 0.01)
    for _ in range(1000):
        y = step(y)
    drift = np.abs(y.reshape(y.shape[0], -1).sum(axis=1) - totals0) / scale
    assert np.all(drift <= 1e-12), drift
    assert np.abs(y - model.conserved(rho, v, T)).max() > 1e-3  # the flow did evolve


@pytest.mark.parametrize("name,r0", [("exponential", 0.3), ("gaussian", 0.5)])
def test_small_amplitude_run_follows_the_exact_linear_modes(name, r0):
    """Sound + heat (longitudinal) and shear modes of EQUATIONS.md §4 with k_eff = k f̂(k)."""
    L = 2 * math.pi
    grid = inthydro.Grid((16, 16), L)
    ker = inthydro.kernel(name, r0)
    params = dict(rho0=1.0, T0=1.0, gas_constant=1.0, gamma=5 / 3, viscosity=0.05,
                  bulk_viscosity=0.01, conductivity=0.07)
    model = IntegralModel(inthydro.Interpolant(grid, ker),
                          IdealGas(1.0, 5 / 3), Transport(0.05, 0.01, 0.07))
    X, Y = grid.mesh()
    kx = 2          # longitudinal mode along x; a shear mode v_y(x) with k = 3
    amp = 1e-6
    a_rho, a_v, a_T = amp * np.array([1.0, 0.3, -0.5])
    phase = kx * X + 0 * Y
    rho = 1.0 + a_rho * np.cos(phase)
    vx = a_v * np.cos(phase)
    vy = amp * np.cos(3 * X) + 0 * Y  # transverse: v_y varying along x
    T = 1.0 + a_T * np.cos(phase)
    y = model.conserved(rho, np.stack([vx, vy]), T)
    t_end, n = 1.0, 200
    step = classic_rk4(model.rhs, t_end / n)
    for _ in range(n):
        y = step(y)
    r, vv, TT = model.primitives(y)
    # project on cos and sin of the mode: complex amplitude with e^{ikx} convention
    def amplitude(field, kvec_phase):
        return 2 * np.mean(field * np.exp(-1j * kvec_phase))
    k = float(kx)
    pred = linear.evolve(k * ker.fhat(k, 2), t_end, [a_rho, a_v, a_T], **params)
    got = [amplitude(r - 1.0, phase), amplitude(vv[0], phase), amplitude(TT - 1.0, phase)]
    assert np.max(np.abs(np.array(got) - pred)) <= 1e-5 * amp
    k3 = 3.0
    shear = amp * math.exp(linear.transverse_rate(k3 * ker.fhat(k3, 2), 1.0, 0.05) * t_end)
    assert amplitude(vv[1], 3 * X + 0 * Y).real == pytest.approx(shear, rel=1e-5)
