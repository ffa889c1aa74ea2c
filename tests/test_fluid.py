"""Equations of state (separable terms, sound speed, admitted states) and transport laws."""
import math

import numpy as np
import pytest

import inthydro
from inthydro.fluid import IdealGas, PowerLaw, Transport, VanDerWaals
from inthydro.models import linear
from inthydro.models.navier_stokes import NavierStokesModel


def test_separable_terms_rebuild_the_pressure():
    rho = np.linspace(0.2, 2.0, 7)
    T = np.linspace(0.5, 3.0, 7)
    vdw = VanDerWaals(gas_constant=1.3, gamma=1.4, a=0.7, b=0.2)
    np.testing.assert_allclose(vdw.pressure(rho, T), rho * 1.3 * T / (1 - 0.2 * rho) - 0.7 * rho**2,
                               rtol=1e-14, atol=0)
    ideal = IdealGas(1.3, 1.4)
    np.testing.assert_allclose(ideal.pressure(rho, T), rho * 1.3 * T, rtol=1e-15, atol=0)
    for eos in (ideal, vdw, VanDerWaals(1.3, 1.4, a=0.7), VanDerWaals(1.3, 1.4, b=0.2)):
        u = eos.internal_energy(rho, T)
        np.testing.assert_allclose(eos.temperature(rho, u), T, rtol=1e-14, atol=0)
        for term in eos.pressure_terms:   # the flags the right-hand sides rely on are identities
            if term.g_per_density is not None:
                np.testing.assert_array_equal(term.g(rho), term.g_per_density * rho)
            if term.h_is_temperature:
                np.testing.assert_array_equal(term.h(T), T)
    # b = 0: the first term is Rρ and says so; a = 0: no second term
    assert VanDerWaals(1.3, 1.4, a=0.7).pressure_terms[0].g_per_density == 1.3
    assert len(VanDerWaals(1.3, 1.4, b=0.2).pressure_terms) == 1


@pytest.mark.parametrize("eos", [IdealGas(1.0, 5 / 3), VanDerWaals(1.0, 1.4, a=0.5, b=0.3)])
def test_sound_speed_is_the_isentropic_derivative(eos):
    """c² = (∂P/∂ρ)_s, by following an adiabat numerically: d(u/ρ) = (P/ρ²) dρ."""
    from scipy.integrate import solve_ivp
    rho0, T0 = 0.8, 1.5

    def dT(rho, T):  # specific energy e(ρ, T) = u/ρ; de = P/ρ² dρ along an adiabat
        h = 1e-7
        e = lambda r, t: eos.internal_energy(r, t) / r
        de_dT = (e(rho, T + h) - e(rho, T - h)) / (2 * h)
        de_drho = (e(rho + h, T) - e(rho - h, T)) / (2 * h)
        return (eos.pressure(rho, T) / rho**2 - de_drho) / de_dT

    def P_on_adiabat(rho):
        sol = solve_ivp(dT, (rho0, rho), [T0], rtol=1e-12, atol=1e-14)
        return eos.pressure(rho, sol.y[0, -1])

    h = 1e-4
    c2 = (P_on_adiabat(rho0 + h) - P_on_adiabat(rho0 - h)) / (2 * h)
    assert eos.sound_speed(rho0, T0) ** 2 == pytest.approx(c2, rel=1e-6)


def test_states_without_a_real_sound_speed_are_named():
    """Inside the van der Waals spinodal c² = RT/(1-bρ)² (1 + R/c_v) − 2aρ < 0: the state is
    refused, not given a NaN sound speed; so is a density at the excluded volume 1/b."""
    vdw = VanDerWaals(1.0, 1.4, a=3.0, b=0.2)
    rho = np.array([[1.0, 1.0], [1.0, 1.0]])
    T = np.array([[3.0, 3.0], [0.5, 3.0]])
    c2 = 0.5 / 0.8**2 * (1 + 1 / 2.5) - 6.0
    assert c2 < 0 and vdw.sound_speed_squared(1.0, 0.5) == pytest.approx(c2, rel=1e-15)
    what, index = vdw.violation(rho, T)
    assert index == (1, 0) and what == f"c^2 = {c2:.6g} (no real sound speed)"
    assert np.isnan(vdw.sound_speed(1.0, 0.5))
    assert vdw.violation(rho, np.full((2, 2), 3.0)) is None
    what, index = vdw.violation(np.array([1.0, 5.0]), np.array([3.0, 3.0]))
    assert index == (1,) and "excluded volume 1/b = 5" in what
    assert IdealGas().violation(rho, T) is None
    # the rest of the spinodal: (∂P/∂ρ)_T = RT/(1-bρ)² − 2aρ < 0 with c² > 0 (T = 3: -1.3125)
    assert vdw.sound_speed_squared(1.0, 3.0) > 0
    what, index = vdw.unstable(np.array([1.0, 1.0]), np.array([4.0, 3.0]))
    assert index == (1,) and what.startswith("(dP/drho)_T = -1.3125 < 0: inside the spinodal")
    assert vdw.unstable(1.0, 4.0) is None and IdealGas().unstable(rho, T) is None


def test_transport_laws_in_density_and_temperature():
    law = PowerLaw(0.1, density_exponent=-0.5, temperature_exponent=0.7, reference_density=2.0,
                   reference_temperature=3.0)
    assert law(8.0, 6.0) == pytest.approx(0.1 * 4**-0.5 * 2**0.7, rel=1e-15)
    assert not law.constant and PowerLaw(0.1).constant and PowerLaw(0.0, 1.0, 1.0).constant
    assert PowerLaw(0.3, -0.5, 0.7, 2.0, 3.0).shape_key == law.shape_key   # proportional
    assert PowerLaw(0.1, -0.5, 0.7, 2.0, 3.1).shape_key != law.shape_key
    tr = Transport(viscosity=0.1, conductivity=0.2, temperature_exponent=0.7, reference_temperature=2.0)
    assert tr.eta(1.0, 4.0) == pytest.approx(0.1 * 2**0.7, rel=1e-15)
    assert tr.kappa(5.0, 4.0) == pytest.approx(0.2 * 2**0.7, rel=1e-15) and tr.zeta(1.0, 4.0) == 0
    own = Transport(viscosity=law, bulk_viscosity=PowerLaw(0.05, density_exponent=1.0),
                    conductivity=0.2)
    assert own.eta(8.0, 6.0) == law(8.0, 6.0) and own.zeta(3.0, 1.0) == pytest.approx(0.15)
    assert own.kappa(3.0, 7.0) == 0.2 and not own.constant and Transport(0.1).constant
    with pytest.raises(ValueError, match="^viscosity="):
        Transport(viscosity=-1.0)


def test_linear_modes_reduce_to_classical_acoustics():
    """Small k: λ = ±i c k − Γ k² (sound, Γ = [ν_l + (γ−1)χ]/2 with χ = κ/(ρ c_p)),
    heat mode λ = −κ k²/(ρ c_p) (Landau & Lifshitz, Fluid Mechanics §79)."""
    R, gamma, rho0, T0 = 1.0, 5 / 3, 1.2, 0.9
    eta, zeta, kap = 0.01, 0.004, 0.02
    k = 1e-2
    lam = np.linalg.eigvals(linear.longitudinal_matrix(k, rho0, T0, R, gamma, eta, zeta, kap))
    c = np.sqrt(gamma * R * T0)
    cp = gamma * R / (gamma - 1)
    nu_l = (4 / 3 * eta + zeta) / rho0
    chi_p = kap / (rho0 * cp)
    sound = lam[np.abs(lam.imag) > 0.5 * c * k]
    heat = lam[np.abs(lam.imag) <= 0.5 * c * k]
    assert np.sort(sound.imag) == pytest.approx([-c * k, c * k], rel=1e-6)
    assert sound.real == pytest.approx([-(nu_l + (gamma - 1) * chi_p) / 2 * k**2] * 2, rel=1e-3)
    assert heat.real == pytest.approx([-chi_p * k**2], rel=1e-3)


def test_transverse_rate_is_the_reference_models_shear_damping():
    """The rate of a small shear wave v_y = ε cos kx read off the navier-stokes right-hand
    side (a separate code path: spectral viscous fluxes) is transverse_rate(k, ρ0, η)."""
    grid = inthydro.Grid((16, 4), 2 * math.pi)
    rho0, eta, k, eps = 1.3, 0.07, 3, 1e-8
    model = NavierStokesModel(grid, IdealGas(), Transport(eta, 0.02, 0.05))
    X, Y = grid.mesh()
    v = np.stack([0 * X + 0 * Y, eps * np.cos(k * X) + 0 * Y])
    y = model.conserved(np.full(grid.shape, rho0), v, np.ones(grid.shape))
    djy = model.rhs(y)[2]
    rate = 2 * np.mean(djy * np.cos(k * X)) / (rho0 * eps)
    assert rate == pytest.approx(linear.transverse_rate(k, rho0, eta), rel=1e-7)
