"""Equations of state (separable terms, sound speed, admitted states) and transport laws."""
import math
from pathlib import Path

import numpy as np
import pytest

import inthydro
from inthydro.fluid import IdealGas, Isothermal, LinearEOS, PowerLaw, Tait, Transport, VanDerWaals
from inthydro.models import linear
from inthydro.models.navier_stokes import NavierStokesModel

CASE_FILE = Path(__file__).resolve().parent.parent / "cases" / "taylor_green_2d.toml"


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


TAIT = Tait(rest_density=1.2, sound_speed=3.0, exponent=7.0, background_pressure=0.4,
            heat_capacity=2.5)
LINEAR = LinearEOS(rest_density=0.9, sound_speed=10.0, background_pressure=0.3, heat_capacity=1.7)


@pytest.mark.parametrize("eos", [IdealGas(1.0, 5 / 3), VanDerWaals(1.0, 1.4, a=0.5, b=0.3), TAIT,
                                 LINEAR], ids=["ideal", "vdw", "tait", "linear"])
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


def test_a_case_builds_each_coefficient_with_its_registered_law():
    """``transport_from_case``: each coefficient's law from the registry with its own parameters
    (``<coefficient>_<key>``, else the shared key), the law named (``<coefficient>_law``) or
    ``power``; a case's [fluid] keys are the registry's (schema) and an unknown law is refused."""
    from inthydro.cases import load
    from inthydro.fluid.transport import LAWS, transport_from_case

    assert LAWS["power"] is PowerLaw
    sets = ["fluid.viscosity=0.1", "fluid.conductivity=0.2", "fluid.temperature_exponent=0.7",
            "fluid.conductivity_density_exponent=-0.5", "fluid.reference_density=2.0",
            "fluid.viscosity_law='power'"]
    case = load(CASE_FILE, sets)[0]
    tr = transport_from_case(case["fluid"])
    assert tr.eta(8.0, 6.0) == PowerLaw(0.1, 0.0, 0.7, 2.0)(8.0, 6.0)
    assert tr.kappa(8.0, 6.0) == PowerLaw(0.2, -0.5, 0.7, 2.0)(8.0, 6.0)
    assert tr.zeta_law.constant and tr.zeta(3.0, 1.0) == 0.0
    with pytest.raises(ValueError, match=r"^fluid.conductivity_law='arrhenius': must be one of power, sutherland$"):
        load(CASE_FILE, ["fluid.conductivity_law='arrhenius'"])


def test_sutherland_gives_the_tabulated_viscosity_of_air():
    """Sutherland's law with air's constants (η 1.716e-5 Pa s at 273.15 K, S = 110.4 K; White,
    *Viscous Fluid Flow*, Table 1-2) against air's measured viscosity at 1 atm (Incropera &
    DeWitt, *Fundamentals of Heat and Mass Transfer*, Table A.4: 159.6, 184.6, 230.1 ×1e-7 Pa s
    at 250, 300, 400 K): within 0.3 % at 250 and 300 K and 0.7 % at 400 K (the law's own accuracy,
    about 2 % over 200–1000 K, White); laws of one S and T_ref share a shape; held at a
    temperature it is the constant it takes there."""
    from inthydro.fluid.transport import Sutherland

    air = Sutherland(1.716e-5, 110.4, 273.15)
    assert air(1.0, 250.0) == pytest.approx(1.596e-5, rel=3e-3)
    assert air(1.0, 300.0) == pytest.approx(1.846e-5, rel=3e-3)
    assert air(1.0, 400.0) == pytest.approx(2.301e-5, rel=7e-3)
    assert air(1.0, 400.0) < 2.301e-5 * (1 - 5e-3)          # the law's departure, not round-off
    assert air(0.3, 273.15) == pytest.approx(1.716e-5, rel=1e-15)
    T = np.array([200.0, 300.0, 500.0])
    np.testing.assert_allclose(air(None, T), 1.716e-5 * (T / 273.15) ** 1.5 * 383.55 / (T + 110.4),
                               rtol=1e-15)
    assert Sutherland(0.02, 110.4, 273.15).shape_key == air.shape_key != Sutherland(1.0, 100.0, 273.15).shape_key
    assert not air.constant and Sutherland(0.0, 110.4).constant
    held = air.at_temperature(300.0)
    assert held.constant and held(2.0, 1.0) == air(2.0, 300.0)
    tr = Transport(air, 0.0, Sutherland(0.026, 110.4, 273.15))
    assert tr.eta(1.0, 350.0) == air(1.0, 350.0) and not tr.constant


def test_a_case_chooses_sutherland_per_coefficient_and_is_refused_without_its_S():
    from inthydro.cases import load
    from inthydro.fluid.transport import Sutherland, transport_from_case

    sets = ["fluid.viscosity=0.1", "fluid.conductivity=0.2", "fluid.viscosity_law='sutherland'",
            "fluid.sutherland_temperature=0.4", "fluid.reference_temperature=1.5",
            "fluid.temperature_exponent=0.7"]
    tr = transport_from_case(load(CASE_FILE, sets)[0]["fluid"])
    assert isinstance(tr.eta_law, Sutherland) and isinstance(tr.kappa_law, PowerLaw)
    assert tr.eta(3.0, 2.0) == Sutherland(0.1, 0.4, 1.5)(3.0, 2.0)
    assert tr.kappa(3.0, 2.0) == PowerLaw(0.2, 0.0, 0.7, 1.0, 1.5)(3.0, 2.0)
    from inthydro.cases import build
    run = build(load(CASE_FILE, sets + ["grid.shape=[16, 16]"])[0])      # a case runs with it
    assert run.model.transport.eta_law.shape_key == Sutherland(0.1, 0.4, 1.5).shape_key
    y, _ = run.simulation.advance(run.state, 0.0, 0.01)
    assert np.isfinite(y).all() and run.model.bad_state(y) is None
    own = transport_from_case(load(CASE_FILE, sets + ["fluid.conductivity_law='sutherland'",
                                                      "fluid.conductivity_sutherland_temperature=0.9"])[0]["fluid"])
    assert own.kappa(3.0, 2.0) == Sutherland(0.2, 0.9, 1.5)(3.0, 2.0)
    assert own.eta(3.0, 2.0) == tr.eta(3.0, 2.0)
    with pytest.raises(ValueError, match=r"^fluid.viscosity_sutherland_temperature: missing "
                                         r"\(viscosity_law = 'sutherland' needs it"):
        transport_from_case(load(CASE_FILE, ["fluid.viscosity_law='sutherland'"])[0]["fluid"])
    with pytest.raises(ValueError, match=r"^fluid.conductivity_sutherland_temperature=0.9: read "
                                         r"only by conductivity_law = 'sutherland', not 'power'$"):
        transport_from_case(load(CASE_FILE, ["fluid.conductivity_sutherland_temperature=0.9"])[0]["fluid"])
    with pytest.raises(ValueError, match=r"^fluid.viscosity_temperature_exponent=0.5: read only by "
                                         r"viscosity_law = 'power', not 'sutherland'$"):
        transport_from_case(load(CASE_FILE, sets + ["fluid.viscosity_temperature_exponent=0.5"])[0]["fluid"])
    with pytest.raises(ValueError, match=r"^fluid.sutherland_temperature=-1.0: must be > 0$"):
        load(CASE_FILE, ["fluid.sutherland_temperature=-1"])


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


def test_barotropic_terms_rebuild_the_pressure():
    """Tait ``B[(ρ/ρ0)^γ − 1] + p_b`` with ``B = ρ0 c0²/γ``, linear ``c0²(ρ − ρ0) + p_b``, and any
    law held at T0: their terms rebuild P, the flags are identities (``g = c ρ + g_offset``,
    the constant part of g), T(ρ, u) inverts u."""
    rho = np.linspace(0.5, 1.6, 9)
    T = np.linspace(0.5, 3.0, 9)
    B = 1.2 * 9.0 / 7.0
    np.testing.assert_allclose(TAIT.pressure(rho, T), B * ((rho / 1.2) ** 7 - 1) + 0.4,
                               rtol=1e-14, atol=1e-14)
    np.testing.assert_allclose(LINEAR.pressure(rho, T), 100.0 * (rho - 0.9) + 0.3, rtol=1e-14,
                               atol=1e-12)
    vdw = VanDerWaals(1.3, 1.4, a=0.7, b=0.2)
    for eos, want in [(Isothermal(IdealGas(1.3, 1.4), 0.8), 1.3 * 0.8 * rho),
                      (Isothermal(vdw, 0.8), vdw.pressure(rho, 0.8)),
                      (Isothermal(VanDerWaals(1.3, 1.4, a=0.7), 0.8), rho * 1.3 * 0.8 - 0.7 * rho**2),
                      (Isothermal(LINEAR, 0.8), LINEAR.pressure(rho, 0.8))]:
        np.testing.assert_allclose(eos.pressure(rho, T), want, rtol=1e-14, atol=1e-12)
        assert eos.barotropic and len(eos.pressure_terms) == 1     # folded into one term
    assert Isothermal(IdealGas(1.3), 0.8).pressure_terms[0].g_per_density == 1.3 * 0.8
    assert Isothermal(vdw, 0.8).pressure_terms[0].g_per_density is None
    for eos in (TAIT, LINEAR, Isothermal(LINEAR, 0.8), Isothermal(IdealGas(), 2.0)):
        assert eos.barotropic and np.all(eos.dP_dT(rho, T) == 0)
        for term in eos.pressure_terms:
            assert term.h is None
            np.testing.assert_array_equal(term.g(0 * rho), term.g_offset + 0 * rho)
            if term.g_per_density is not None:
                np.testing.assert_allclose(term.g(rho), term.g_per_density * rho + term.g_offset,
                                           rtol=1e-15, atol=1e-13)
    assert LINEAR.pressure_terms[0].g_per_density == 100.0
    assert LINEAR.pressure_terms[0].g_offset == pytest.approx(0.3 - 0.9 * 100.0, rel=1e-15)
    for eos in (TAIT, LINEAR):
        np.testing.assert_allclose(eos.temperature(rho, eos.internal_energy(rho, T)), T,
                                   rtol=1e-12, atol=0)
        assert eos.specific_energy(eos.rest_density) == 0.0
    assert Tait(1.2, 3.0, 1.0, 0.4).pressure(rho, T) == pytest.approx(
        LinearEOS(1.2, 3.0, 0.4).pressure(rho, T), rel=1e-14)
    with pytest.raises(ValueError, match="^sound_speed=-1"):
        Tait(sound_speed=-1)
    with pytest.raises(ValueError, match="^tait_exponent=0"):
        Tait(exponent=0)


@pytest.mark.parametrize("eos", [IdealGas(1.3, 1.4), VanDerWaals(1.0, 1.4, a=0.5, b=0.3), TAIT,
                                 LINEAR, Tait(1.0, 2.0, 1.0, 0.0)],
                         ids=["ideal", "vdw", "tait", "linear", "tait gamma=1"])
def test_internal_energy_satisfies_the_first_law(eos):
    """``(∂(u/ρ)/∂(1/ρ))_T = T (∂P/∂T)_ρ − P`` (from dF = −S dT − P dV): for a barotropic law
    ``u = ρ c_v T + ρ ε(ρ)`` with ``ε = ∫ P/ρ² dρ`` gives ``−P``; a central difference in the
    specific volume, at several states."""
    for rho, T in [(0.8, 1.5), (1.1, 0.7), (1.4, 2.0)]:
        V, h = 1.0 / rho, 1e-5 / rho
        e = lambda V: eos.internal_energy(1.0 / V, T) * V          # noqa: E731
        slope = (e(V + h) - e(V - h)) / (2 * h)
        want = T * eos.dP_dT(rho, T) - eos.pressure(rho, T)
        assert slope == pytest.approx(want, rel=1e-8, abs=1e-8 * abs(eos.pressure(rho, T)))


@pytest.mark.parametrize("eos", [IdealGas(1.3, 1.4), VanDerWaals(1.0, 1.4, a=0.5, b=0.3), TAIT,
                                 LINEAR], ids=["ideal", "vdw", "tait", "linear"])
def test_isothermal_sound_speed_is_dP_drho_at_fixed_temperature(eos):
    """``c_T² = (∂P/∂ρ)_T``: the closed forms against a central difference, and an isothermal
    law's sound speed is it at T0 (for the barotropic laws the same as the adiabatic c)."""
    rho, T0, h = np.array([0.7, 1.0, 1.3]), 1.7, 1e-5
    numeric = (eos.pressure(rho + h, T0) - eos.pressure(rho - h, T0)) / (2 * h)
    np.testing.assert_allclose(eos.dP_drho(rho, T0), numeric, rtol=1e-8)
    iso = Isothermal(eos, T0)
    np.testing.assert_allclose(iso.sound_speed(rho, 5.0) ** 2, numeric, rtol=1e-8)
    if eos.barotropic:
        np.testing.assert_allclose(eos.sound_speed_squared(rho, T0), numeric, rtol=1e-8)
    assert TAIT.sound_speed(1.2, 1.0) == pytest.approx(3.0, rel=1e-15)
    np.testing.assert_allclose(TAIT.sound_speed_squared(rho, T0), 9.0 * (rho / 1.2) ** 6,
                               rtol=1e-14)


def test_barotropic_and_isothermal_admitted_states():
    """Tait admits every ρ > 0, a negative pressure included; a van der Waals fluid held at T0
    is refused where ``c_T² = (∂P/∂ρ)_T ≤ 0`` — the whole spinodal, not only its deep part."""
    rho = np.array([0.5, 1.0, 1.2])
    assert TAIT.pressure(0.5, 1.0) < 0 and TAIT.violation(rho, 1.0 + 0 * rho) is None
    vdw = VanDerWaals(1.0, 1.4, a=3.0, b=0.2)
    assert vdw.sound_speed_squared(1.0, 3.0) > 0 > vdw.dP_drho(1.0, 3.0)   # -1.3125
    what, index = Isothermal(vdw, 3.0).violation(np.array([0.1, 1.0]), np.ones(2))
    assert index == (1,) and what == "c^2 = -1.3125 (no real sound speed)"
    what, index = Isothermal(vdw, 3.0).violation(np.array([0.1, 5.0]), np.ones(2))
    assert index == (1,) and "excluded volume" in what


def test_isothermal_and_barotropic_linear_modes():
    """The 2×2 isothermal block has ``λ = −Γk² ± i k √(c_T² − Γ²k²)``, ``Γ = ν_l/2``; with the
    energy equation a barotropic law decouples δT (``λ = −κk²/(ρ0 c_v)``) and keeps the same
    sound; for the ideal gas eos_longitudinal_matrix is longitudinal_matrix."""
    k, rho0, c2, eta, zeta = 2.3, 1.2, 9.0, 0.05, 0.02
    gam = (4 / 3 * eta + zeta) / (2 * rho0)
    lam = np.linalg.eigvals(linear.isothermal_matrix(k, rho0, c2, eta, zeta))
    root = k * np.sqrt(c2 - gam**2 * k**2)
    np.testing.assert_allclose(np.sort_complex(lam), [-gam * k**2 - 1j * root, -gam * k**2 + 1j * root],
                               rtol=1e-13)
    M = linear.eos_longitudinal_matrix(k, TAIT, rho0, 0.9, eta, zeta, 0.07)
    lam3 = np.sort_complex(np.linalg.eigvals(M))
    heat = lam3[np.abs(lam3.imag) < 1e-12]
    assert heat.real == pytest.approx([-0.07 * k**2 / (rho0 * TAIT.cv)], rel=1e-13)
    np.testing.assert_allclose(np.sort_complex(lam3[np.abs(lam3.imag) >= 1e-12]),
                               np.sort_complex(lam), rtol=1e-13)
    ideal = linear.eos_longitudinal_matrix(k, IdealGas(1.3, 1.4), rho0, 0.9, eta, zeta, 0.07)
    np.testing.assert_allclose(ideal, linear.longitudinal_matrix(k, rho0, 0.9, 1.3, 1.4, eta, zeta,
                                                                 0.07), rtol=1e-15)
