import numpy as np
import pytest

from inthydro.fluid import IdealGas, Transport, VanDerWaals
from inthydro.models import linear


def test_separable_terms_rebuild_the_pressure():
    rho = np.linspace(0.2, 2.0, 7)
    T = np.linspace(0.5, 3.0, 7)
    vdw = VanDerWaals(gas_constant=1.3, gamma=1.4, a=0.7, b=0.2)
    assert np.allclose(vdw.pressure(rho, T), rho * 1.3 * T / (1 - 0.2 * rho) - 0.7 * rho**2, rtol=1e-15)
    ideal = IdealGas(1.3, 1.4)
    assert np.allclose(ideal.pressure(rho, T), rho * 1.3 * T, rtol=1e-15)
    for eos in (ideal, vdw):
        u = eos.internal_energy(rho, T)
        np.testing.assert_allclose(eos.temperature(rho, u), T, rtol=1e-14)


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


def test_transport_power_law():
    tr = Transport(viscosity=0.1, conductivity=0.2, temperature_exponent=0.7, reference_temperature=2.0)
    assert tr.eta(np.array(4.0)) == pytest.approx(0.1 * 2**0.7)
    assert not tr.constant and Transport(0.1).constant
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
    assert linear.transverse_rate(k, rho0, eta) == -eta * k**2 / rho0
