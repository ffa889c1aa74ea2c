"""Exact linear modes of the integral laws about a uniform state (docs/theory.md §6).

Linearized about ``(ρ0, v = 0, T0)``, Eqs. 10–12 are the linearized Navier–Stokes–Fourier
equations with ``k`` replaced by ``k_eff = k f̂(k)`` in every gradient (the viscous and heat terms
apply the interpolant twice, so ``k² → k_eff²``).  For a plane wave along k,
``(δρ, δv_∥, δT) ∝ e^{λt}`` with ``λ`` an eigenvalue of :func:`longitudinal_matrix` (ideal gas)
or :func:`eos_longitudinal_matrix` (any equation of state: the barotropic ones decouple δT);
an isothermal model's ``(δρ, δv_∥)`` follow :func:`isothermal_matrix`; each transverse velocity
decays at ``-η0 k_eff² / ρ0``.
"""
from __future__ import annotations

import numpy as np
from scipy.linalg import expm


def _matrix(k_eff, rho0, T0, dP_drho, dP_dT, cv, viscosity, bulk_viscosity, conductivity):
    nu_l = (4.0 / 3.0 * viscosity + bulk_viscosity) / rho0
    chi = conductivity / (rho0 * cv)
    ik = 1j * k_eff
    return np.array([
        [0.0, -ik * rho0, 0.0],
        [-ik * dP_drho / rho0, -nu_l * k_eff**2, -ik * dP_dT / rho0],
        [0.0, -ik * T0 * dP_dT / (rho0 * cv), -chi * k_eff**2],
    ], dtype=complex)


def longitudinal_matrix(k_eff, rho0, T0, gas_constant, gamma, viscosity=0.0, bulk_viscosity=0.0,
                        conductivity=0.0):
    """``M`` with ``d/dt (δρ, δv, δT) = M (δρ, δv, δT)`` for one Fourier mode of an ideal gas
    (complex)."""
    R = gas_constant
    return _matrix(k_eff, rho0, T0, R * T0, R * rho0, R / (gamma - 1.0), viscosity,
                   bulk_viscosity, conductivity)


def eos_longitudinal_matrix(k_eff, eos, rho0, T0, viscosity=0.0, bulk_viscosity=0.0,
                            conductivity=0.0):
    """``M`` for any equation of state with constant ``c_v``:

    ``ρ0 ∂t δv = −i k [(∂P/∂ρ)_T δρ + (∂P/∂T)_ρ δT] − (4η/3 + ζ) k² δv``,
    ``ρ0 c_v ∂t δT = −i k T0 (∂P/∂T)_ρ ρ0 δv − κ k² δT`` (the first law,
    ``ρ c_v DT/Dt = −T (∂P/∂T)_ρ ∇·v + …``).  For a barotropic law ``(∂P/∂T)_ρ = 0``: δT
    decouples and decays at ``−κ k²/(ρ0 c_v)``, and sound runs at ``c² = dP/dρ``."""
    return _matrix(k_eff, rho0, T0, float(eos.dP_drho(rho0, T0)), float(eos.dP_dT(rho0, T0)),
                   eos.cv, viscosity, bulk_viscosity, conductivity)


def isothermal_matrix(k_eff, rho0, c2, viscosity=0.0, bulk_viscosity=0.0):
    """``M`` with ``d/dt (δρ, δv) = M (δρ, δv)`` for an isothermal model (no energy equation),
    ``c2 = (∂P/∂ρ)_T`` at T0: ``[[0, −i k ρ0], [−i k c2/ρ0, −(4η/3 + ζ) k²/ρ0]]``,
    ``λ = −Γ k² ± i k √(c2 − Γ² k²)`` with ``Γ = (4η/3 + ζ)/(2ρ0)``."""
    nu_l = (4.0 / 3.0 * viscosity + bulk_viscosity) / rho0
    ik = 1j * k_eff
    return np.array([[0.0, -ik * rho0], [-ik * c2 / rho0, -nu_l * k_eff**2]], dtype=complex)


def transverse_rate(k_eff, rho0, viscosity):
    """``λ = -η0 k_eff² / ρ0`` of a shear mode."""
    return -viscosity * k_eff**2 / rho0


def evolve(k_eff, t, amplitudes, **params):
    """``exp(M t) (δρ, δv, δT)`` for the longitudinal mode of an ideal gas."""
    return evolve_with(longitudinal_matrix(k_eff, **params), t, amplitudes)


def evolve_with(matrix, t, amplitudes):
    """``exp(M t) a`` for any of the matrices above."""
    return expm(matrix * t) @ np.asarray(amplitudes, dtype=complex)
