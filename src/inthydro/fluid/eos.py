"""Equations of state ``P(ρ, T) = Σ_m g_m(ρ) h_m(T)`` (the separable form that turns the pressure
kernel of Eq. 13, ``P(r; r') = P(ρ(r), T(r'))``, into pair terms; EQUATIONS.md §2).

Every model gives its terms ``(g_m, h_m)``, the internal energy density ``u(ρ, T)`` and its
inverse ``T(ρ, u)``, and the adiabatic sound speed for time-step limits.  ``h_m = None`` stands
for ``h_m ≡ 1``, whose interpolated gradient vanishes (``I[1] = 0``), so callers may skip it.
"""
from __future__ import annotations

import numpy as np

from .._checks import finite_number


class EquationOfState:
    """Interface: ``terms``, ``pressure``, ``internal_energy``, ``temperature``, ``sound_speed``."""

    gas_constant: float
    gamma: float

    #: What the right-hand sides may reuse, one entry per term of :meth:`terms`:
    #: ``(c, h)`` where ``c`` is a number when ``g_m = c ρ`` (else None) and ``h`` is ``"T"`` when
    #: ``h_m = T``, ``"1"`` when ``h_m ≡ 1``, None otherwise.  The default, None, claims nothing.
    structure: tuple | None = None

    @property
    def cv(self) -> float:
        """Heat capacity per unit mass at constant volume, ``R / (γ - 1)``."""
        return self.gas_constant / (self.gamma - 1.0)

    def terms(self, rho, T):  # pragma: no cover - interface
        """``[(g_m(ρ), h_m(T) or None), ...]`` with ``P = Σ g_m h_m``."""
        raise NotImplementedError

    def pressure(self, rho, T):
        return sum(g if h is None else g * h for g, h in self.terms(rho, T))

    def dP_dT(self, rho, T):
        """``(∂P/∂T)_ρ``; here a central difference, exact closed forms in the subclasses."""
        h = 1e-5 * T
        return (self.pressure(rho, T + h) - self.pressure(rho, T - h)) / (2 * h)


class IdealGas(EquationOfState):
    """``P = ρ R T`` (g = Rρ, h = T), ``u = ρ c_v T``, ``c² = γ R T``."""

    def __init__(self, gas_constant=1.0, gamma=5.0 / 3.0):
        self.gas_constant = finite_number("gas_constant", gas_constant, above=0)
        self.gamma = finite_number("gamma", gamma, above=1)

    def __repr__(self):
        return f"IdealGas(gas_constant={self.gas_constant}, gamma={self.gamma})"

    @property
    def structure(self):
        return ((self.gas_constant, "T"),)

    def terms(self, rho, T):
        return [(self.gas_constant * rho, T)]

    def internal_energy(self, rho, T):
        return rho * self.cv * T

    def dP_dT(self, rho, T):
        return self.gas_constant * rho + 0 * T

    def temperature(self, rho, u):
        return u / (rho * self.cv)

    def sound_speed(self, rho, T):
        return np.sqrt(self.gamma * self.gas_constant * T)


class VanDerWaals(IdealGas):
    """``P = ρRT/(1 - bρ) - aρ²`` (g₁ = Rρ/(1-bρ), h₁ = T; g₂ = -aρ², h₂ = 1),
    ``u = ρ c_v T - aρ²`` (EQUATIONS.md §2), constant ``c_v = R/(γ-1)``.

    Adiabatic sound speed: ``c² = (∂P/∂ρ)_T + (T/ρ²c_v)(∂P/∂T)_ρ²``
    ``= RT/(1-bρ)² - 2aρ + R²T/(c_v (1-bρ)²)``.
    """

    def __init__(self, gas_constant=1.0, gamma=5.0 / 3.0, a=0.0, b=0.0):
        super().__init__(gas_constant, gamma)
        self.a = finite_number("a", a, at_least=0)
        self.b = finite_number("b", b, at_least=0)

    def __repr__(self):
        return (f"VanDerWaals(gas_constant={self.gas_constant}, gamma={self.gamma}, "
                f"a={self.a}, b={self.b})")

    @property
    def structure(self):
        return ((None, "T"), (None, "1"))

    def terms(self, rho, T):
        return [(self.gas_constant * rho / (1.0 - self.b * rho), T), (-self.a * rho * rho, None)]

    def internal_energy(self, rho, T):
        return rho * self.cv * T - self.a * rho * rho

    def dP_dT(self, rho, T):
        return self.gas_constant * rho / (1.0 - self.b * rho) + 0 * T

    def temperature(self, rho, u):
        return (u + self.a * rho * rho) / (rho * self.cv)

    def sound_speed(self, rho, T):
        R, x = self.gas_constant, 1.0 - self.b * rho
        return np.sqrt(R * T / x**2 * (1.0 + R / self.cv) - 2.0 * self.a * rho)
