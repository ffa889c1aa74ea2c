"""Exact linear modes of the integral laws about a uniform state (docs/theory.md §6).

Linearized about ``(ρ0, v = 0, T0)``, Eqs. 10–12 are the linearized Navier–Stokes–Fourier
equations with ``k`` replaced by ``k_eff = k f̂(k)`` in every gradient (the viscous and heat terms
apply the interpolant twice, so ``k² → k_eff²``).  For an ideal gas and a plane wave along k,
``(δρ, δv_∥, δT) ∝ e^{λt}`` with ``λ`` an eigenvalue of :func:`longitudinal_matrix`; each
transverse velocity decays at ``-η0 k_eff² / ρ0``.
"""
from __future__ import annotations

import numpy as np
from scipy.linalg import expm


def longitudinal_matrix(k_eff, rho0, T0, gas_constant, gamma, viscosity=0.0, bulk_viscosity=0.0,
                        conductivity=0.0):
    """``M`` with ``d/dt (δρ, δv, δT) = M (δρ, δv, δT)`` for one Fourier mode (complex)."""
    R = gas_constant
    cv = R / (gamma - 1.0)
    nu_l = (4.0 / 3.0 * viscosity + bulk_viscosity) / rho0
    chi = conductivity / (rho0 * cv)
    ik = 1j * k_eff
    return np.array([
        [0.0, -ik * rho0, 0.0],
        [-ik * R * T0 / rho0, -nu_l * k_eff**2, -ik * R],
        [0.0, -ik * R * T0 / cv, -chi * k_eff**2],
    ], dtype=complex)


def transverse_rate(k_eff, rho0, viscosity):
    """``λ = -η0 k_eff² / ρ0`` of a shear mode."""
    return -viscosity * k_eff**2 / rho0


def evolve(k_eff, t, amplitudes, **params):
    """``exp(M t) (δρ, δv, δT)`` for the longitudinal mode."""
    return expm(longitudinal_matrix(k_eff, **params) * t) @ np.asarray(amplitudes, dtype=complex)
