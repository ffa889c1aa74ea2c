"""Equations of state in separable form ``P(ρ, T) = Σ_m g_m(ρ) h_m(T)`` (docs/theory.md §3).

The separable form turns the pressure kernel of Eq. 13, ``P(r; r') = P(ρ(r), T(r'))``, into pair
terms of the integral laws.  Every equation of state gives its :class:`PressureTerm` s, the
internal energy density ``u(ρ, T)`` and its inverse ``T(ρ, u)``, the squared adiabatic sound speed
(for time-step limits and for the states it admits) and :meth:`~EquationOfState.violation`, the
first point of a state outside the domain where the equation of state holds.
"""
from __future__ import annotations

from dataclasses import dataclass
from typing import Callable

import numpy as np

from .._checks import finite_number


@dataclass(frozen=True)
class PressureTerm:
    """One term ``g(ρ) h(T)`` of a separable pressure.

    ``h = None`` is a term without temperature factor (``h ≡ 1``): since ``I[1] = 0`` its pairs
    reduce to ``I[g]`` and ``I·(g v)``.  The two flags state exact identities a right-hand side may
    use to share transforms: ``g_per_density = c`` when ``g = c ρ`` (``g`` then shares ``ρ``'s
    transform and ``g v = c j`` shares ``j``'s), ``h_is_temperature`` when ``h = T``."""
    g: Callable
    h: Callable | None = None
    g_per_density: float | None = None
    h_is_temperature: bool = False


def _temperature(T):
    return T


class EquationOfState:
    """Interface: ``pressure_terms``, ``internal_energy``, ``temperature``,
    ``sound_speed_squared``; ``pressure``, ``sound_speed`` and ``violation`` follow."""

    gas_constant: float
    gamma: float
    #: the terms of ``P = Σ g_m(ρ) h_m(T)``
    pressure_terms: tuple[PressureTerm, ...] = ()

    @property
    def cv(self) -> float:
        """Heat capacity per unit mass at constant volume, ``R / (γ - 1)``."""
        return self.gas_constant / (self.gamma - 1.0)

    def pressure(self, rho, T):
        return sum(t.g(rho) if t.h is None else t.g(rho) * t.h(T) for t in self.pressure_terms)

    def dP_dT(self, rho, T):
        """``(∂P/∂T)_ρ``; here a central difference, exact closed forms in the subclasses."""
        h = 1e-5 * T
        return (self.pressure(rho, T + h) - self.pressure(rho, T - h)) / (2 * h)

    def sound_speed_squared(self, rho, T):  # pragma: no cover - interface
        raise NotImplementedError

    def sound_speed(self, rho, T):
        """The adiabatic sound speed ``c``; NaN where ``c² < 0`` (:meth:`violation` says where)."""
        with np.errstate(invalid="ignore"):
            return np.sqrt(self.sound_speed_squared(rho, T))

    def violation(self, rho, T):
        """None when the equation of state admits every point of ``(ρ, T)`` (ρ > 0 and T > 0 are
        the caller's to check); else ``(what, index)`` of the first point it does not: a squared
        sound speed that is not a positive number (deep inside a van der Waals spinodal)."""
        c2 = self.sound_speed_squared(rho, T)
        bad = ~(c2 > 0)
        if bad.any():
            index = tuple(np.argwhere(np.broadcast_to(bad, np.shape(rho)))[0])
            value = np.broadcast_to(c2, np.shape(rho))[index]
            return f"c^2 = {value:.6g} (no real sound speed)", index
        return None

    def unstable(self, rho, T):
        """None, or ``(what, index)`` of the first point where the fluid is mechanically unstable,
        ``(∂P/∂ρ)_T < 0`` (a spinodal) though it may still have a real sound speed."""
        return None


class IdealGas(EquationOfState):
    """``P = ρ R T`` (g = Rρ, h = T), ``u = ρ c_v T``, ``c² = γ R T``."""

    def __init__(self, gas_constant=1.0, gamma=5.0 / 3.0):
        self.gas_constant = finite_number("gas_constant", gas_constant, above=0)
        self.gamma = finite_number("gamma", gamma, above=1)
        R = self.gas_constant
        self.pressure_terms = (PressureTerm(g=lambda rho: R * rho, h=_temperature,
                                            g_per_density=R, h_is_temperature=True),)

    def __repr__(self):
        return f"IdealGas(gas_constant={self.gas_constant}, gamma={self.gamma})"

    def internal_energy(self, rho, T):
        return rho * self.cv * T

    def dP_dT(self, rho, T):
        return self.gas_constant * rho + 0 * T

    def temperature(self, rho, u):
        return u / (rho * self.cv)

    def sound_speed_squared(self, rho, T):
        return self.gamma * self.gas_constant * T


class VanDerWaals(IdealGas):
    """``P = ρRT/(1 - bρ) - aρ²`` (g₁ = Rρ/(1-bρ), h₁ = T; g₂ = -aρ², h₂ ≡ 1),
    ``u = ρ c_v T - aρ²``, constant ``c_v = R/(γ-1)`` (docs/theory.md §3).

    Adiabatic sound speed: ``c² = (∂P/∂ρ)_T + (T/ρ²c_v)(∂P/∂T)_ρ²``
    ``= RT/(1-bρ)² (1 + R/c_v) - 2aρ``: negative deep inside the spinodal, which
    :meth:`violation` reports, as it reports a density at or beyond the excluded volume ``1/b``;
    the rest of the spinodal, ``(∂P/∂ρ)_T = RT/(1-bρ)² - 2aρ < 0``, is :meth:`unstable`.
    With ``b = 0`` the first term is ``Rρ`` (and shares ρ's transform); with ``a = 0`` the second
    vanishes and is dropped.
    """

    def __init__(self, gas_constant=1.0, gamma=5.0 / 3.0, a=0.0, b=0.0):
        super().__init__(gas_constant, gamma)
        self.a = a = finite_number("a", a, at_least=0)
        self.b = b = finite_number("b", b, at_least=0)
        R = self.gas_constant
        if b:
            terms = [PressureTerm(g=lambda rho: R * rho / (1.0 - b * rho), h=_temperature,
                                  h_is_temperature=True)]
        else:
            terms = list(self.pressure_terms)
        if a:
            terms.append(PressureTerm(g=lambda rho: -a * rho * rho))
        self.pressure_terms = tuple(terms)

    def __repr__(self):
        return (f"VanDerWaals(gas_constant={self.gas_constant}, gamma={self.gamma}, "
                f"a={self.a}, b={self.b})")

    def internal_energy(self, rho, T):
        return rho * self.cv * T - self.a * rho * rho

    def dP_dT(self, rho, T):
        return self.gas_constant * rho / (1.0 - self.b * rho) + 0 * T

    def temperature(self, rho, u):
        return (u + self.a * rho * rho) / (rho * self.cv)

    def sound_speed_squared(self, rho, T):
        R, x = self.gas_constant, 1.0 - self.b * rho
        return R * T / x**2 * (1.0 + R / self.cv) - 2.0 * self.a * rho

    def unstable(self, rho, T):
        slope = self.gas_constant * T / (1.0 - self.b * rho) ** 2 - 2.0 * self.a * rho
        bad = np.broadcast_to(slope < 0, np.shape(rho))
        if bad.any():
            index = tuple(np.argwhere(bad)[0])
            return (f"(dP/drho)_T = {np.broadcast_to(slope, bad.shape)[index]:.6g} < 0: inside the "
                    "spinodal, mechanically unstable"), index
        return None

    def violation(self, rho, T):
        packed = np.broadcast_to(self.b * rho >= 1.0, np.shape(rho))
        if packed.any():
            index = tuple(np.argwhere(packed)[0])
            return (f"rho = {np.broadcast_to(rho, packed.shape)[index]:.6g} at or beyond the "
                    f"excluded volume 1/b = {1 / self.b:.6g}"), index
        return super().violation(rho, T)
