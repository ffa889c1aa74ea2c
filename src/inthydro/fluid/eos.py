"""Equations of state in separable form ``P(ρ, T) = Σ_m g_m(ρ) h_m(T)``
(docs/theory/laws.md#integral-laws).

The separable form turns the pressure kernel of Eq. 13, ``P(r; r') = P(ρ(r), T(r'))``, into pair
terms of the integral laws.  Every equation of state gives its :class:`PressureTerm` s, the
internal energy density ``u(ρ, T)`` and its inverse ``T(ρ, u)``, the squared adiabatic sound speed
(for time-step limits and for the states it admits) and :meth:`~EquationOfState.violation`, the
first point of a state outside the domain where the equation of state holds.

Besides the gases (:class:`IdealGas`, :class:`VanDerWaals`) the barotropic laws of particle codes,
``P = P(ρ)``: :class:`Tait` and :class:`LinearEOS` (weakly compressible SPH), and
:class:`Isothermal`, any equation of state held at a fixed temperature — what a model without an
energy equation evolves (docs/theory/laws.md#integral-laws).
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
    reduce to ``I[g]`` and ``I·(g v)``.  The flags state exact identities a right-hand side may
    use to share transforms: ``g_per_density = c`` when ``g = c ρ + g_offset`` (``I[g] = c I[ρ]``
    shares ``ρ``'s transform and ``I·(g v) = c I·j + g_offset I·v`` shares ``j``'s and ``v``'s),
    ``h_is_temperature`` when ``h = T``.  ``g_offset`` is the constant part of ``g``, included in
    ``g(ρ)``: it has no gradient (``I[const] = 0``) but moves energy, ``g_offset I·v``; a
    right-hand side may transform ``g − g_offset`` instead of ``g``."""
    g: Callable
    h: Callable | None = None
    g_per_density: float | None = None
    h_is_temperature: bool = False
    g_offset: float = 0.0


def _temperature(T):
    return T


class EquationOfState:
    """Interface: ``pressure_terms``, ``internal_energy``, ``temperature``,
    ``sound_speed_squared``; ``pressure``, ``sound_speed`` and ``violation`` follow."""

    gas_constant: float
    gamma: float
    #: the terms of ``P = Σ g_m(ρ) h_m(T)``
    pressure_terms: tuple[PressureTerm, ...] = ()
    #: ``P`` depends on ``ρ`` alone: ``(∂P/∂T)_ρ = 0``, every term ``h ≡ 1``
    barotropic: bool = False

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

    def dP_drho(self, rho, T):
        """``(∂P/∂ρ)_T``, the squared isothermal sound speed; a central difference here, exact
        closed forms in the subclasses."""
        h = 1e-6 * rho
        return (self.pressure(rho + h, T) - self.pressure(rho - h, T)) / (2 * h)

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

    def dP_drho(self, rho, T):
        return self.gas_constant * T + 0 * rho

    def temperature(self, rho, u):
        return u / (rho * self.cv)

    def sound_speed_squared(self, rho, T):
        return self.gamma * self.gas_constant * T


class VanDerWaals(IdealGas):
    """``P = ρRT/(1 - bρ) - aρ²`` (g₁ = Rρ/(1-bρ), h₁ = T; g₂ = -aρ², h₂ ≡ 1),
    ``u = ρ c_v T - aρ²``, constant ``c_v = R/(γ-1)`` (docs/theory/laws.md#integral-laws).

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

    def dP_drho(self, rho, T):
        return self.gas_constant * T / (1.0 - self.b * rho) ** 2 - 2.0 * self.a * rho

    def temperature(self, rho, u):
        return (u + self.a * rho * rho) / (rho * self.cv)

    def sound_speed_squared(self, rho, T):
        R, x = self.gas_constant, 1.0 - self.b * rho
        return R * T / x**2 * (1.0 + R / self.cv) - 2.0 * self.a * rho

    def unstable(self, rho, T):
        slope = self.dP_drho(rho, T)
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


class Barotropic(EquationOfState):
    """Base of the equations of state with ``P = P(ρ)`` alone (``(∂P/∂T)_ρ = 0``, every term
    ``h ≡ 1``), given a constant heat capacity ``c_v`` for the energy equation.

    The thermodynamically consistent internal energy density (docs/theory/laws.md#integral-laws) is
    ``u = ρ c_v T + ρ ε(ρ)`` with ``ε(ρ) = ∫_{ρ0}^{ρ} P(ρ')/ρ'² dρ'`` (:meth:`specific_energy`),
    so that ``(∂(u/ρ)/∂(1/ρ))_T = T (∂P/∂T)_ρ − P = −P``.  Since P does not depend on T,
    ``c_p = c_v`` and the adiabatic and isothermal sound speeds are the same, ``c² = dP/dρ``."""

    barotropic = True

    def __init__(self, heat_capacity=1.0):
        self.heat_capacity = finite_number("heat_capacity", heat_capacity, above=0)

    @property
    def cv(self) -> float:
        """``c_v``, given (a barotropic fluid has no gas constant)."""
        return self.heat_capacity

    def specific_energy(self, rho):  # pragma: no cover - interface
        """``ε(ρ) = ∫_{ρ0}^{ρ} P/ρ'² dρ'``, the compression part of ``u/ρ``."""
        raise NotImplementedError

    def internal_energy(self, rho, T):
        return rho * (self.cv * T + self.specific_energy(rho))

    def temperature(self, rho, u):
        return (u / rho - self.specific_energy(rho)) / self.cv

    def dP_dT(self, rho, T):
        return 0.0 * rho + 0.0 * T

    def sound_speed_squared(self, rho, T):
        return self.dP_drho(rho, T)


class Tait(Barotropic):
    """The Tait (Cole) equation of state of weakly compressible SPH, ``P = B [(ρ/ρ0)^γ − 1] + p_b``
    with ``B = ρ0 c0²/γ`` (docs/theory/laws.md#integral-laws): ``c0`` the sound speed at the rest
    density ``ρ0``, ``γ`` the Tait exponent (7 for water), ``p_b`` the background pressure.  One
    term, ``g = B (ρ/ρ0)^γ + (p_b − B)``, ``h ≡ 1``; for ``γ = 1`` it is ``c0² ρ + (p_b − ρ0 c0²)``
    (:class:`LinearEOS`) and shares ρ's transform.

    ``c² = dP/dρ = c0² (ρ/ρ0)^{γ−1}``, positive for every ρ > 0: :meth:`violation` has nothing
    to add to the caller's ρ > 0.  The pressure may be negative (below ρ0 when ``p_b`` is small);
    that is admitted, as particle codes admit it — they add ``p_b`` to keep it positive and
    their particles from clumping under tension.

    ``ε(ρ) = B/(ρ0 (γ−1)) [(ρ/ρ0)^{γ−1} − 1] + (B − p_b)(1/ρ − 1/ρ0)``
    (``γ = 1``: ``(B/ρ0) ln(ρ/ρ0) + …``), zero at ρ0."""

    def __init__(self, rest_density=1.0, sound_speed=1.0, exponent=7.0, background_pressure=0.0,
                 heat_capacity=1.0):
        super().__init__(heat_capacity)
        self.rest_density = rho0 = finite_number("rest_density", rest_density, above=0)
        self.sound_speed0 = c0 = finite_number("sound_speed", sound_speed, above=0)
        self.exponent = gamma = finite_number("tait_exponent", exponent, above=0)
        self.background_pressure = pb = finite_number("background_pressure", background_pressure)
        self.B = B = rho0 * c0 * c0 / gamma
        offset = pb - B
        if gamma == 1.0:
            c2 = c0 * c0
            term = PressureTerm(g=lambda rho: c2 * rho + offset, g_per_density=c2, g_offset=offset)
        else:
            term = PressureTerm(g=lambda rho: B * (rho / rho0) ** gamma + offset, g_offset=offset)
        self.pressure_terms = (term,)

    def __repr__(self):
        return (f"Tait(rest_density={self.rest_density}, sound_speed={self.sound_speed0}, "
                f"exponent={self.exponent}, background_pressure={self.background_pressure}, "
                f"heat_capacity={self.heat_capacity})")

    def dP_drho(self, rho, T):
        c2 = self.sound_speed0 ** 2
        if self.exponent == 1.0:
            return c2 + 0.0 * rho + 0.0 * T
        return c2 * (rho / self.rest_density) ** (self.exponent - 1.0) + 0.0 * T

    def specific_energy(self, rho):
        rho0, gamma, B = self.rest_density, self.exponent, self.B
        tension = (B - self.background_pressure) * (1.0 / rho - 1.0 / rho0)
        if gamma == 1.0:
            return B / rho0 * np.log(rho / rho0) + tension
        return B / (rho0 * (gamma - 1.0)) * ((rho / rho0) ** (gamma - 1.0) - 1.0) + tension

    def violation(self, rho, T):
        """None: ``c² > 0`` for every ρ > 0, which the caller checks (a negative P is admitted)."""
        return None


class LinearEOS(Tait):
    """``P = c0² (ρ − ρ0) + p_b``: the Tait law with ``γ = 1`` (``B = ρ0 c0²``), constant
    ``c² = c0²``; ``g = c0² ρ + (p_b − ρ0 c0²)`` is ∝ ρ plus a constant, so that the integral
    laws take ``I[g] = c0² I[ρ]`` and ``I·(g v) = c0² I·j + (p_b − ρ0 c0²) I·v`` from transforms
    they already have."""

    def __init__(self, rest_density=1.0, sound_speed=1.0, background_pressure=0.0,
                 heat_capacity=1.0):
        super().__init__(rest_density, sound_speed, 1.0, background_pressure, heat_capacity)

    def __repr__(self):
        return (f"LinearEOS(rest_density={self.rest_density}, sound_speed={self.sound_speed0}, "
                f"background_pressure={self.background_pressure}, "
                f"heat_capacity={self.heat_capacity})")


class Isothermal(EquationOfState):
    """An equation of state held at the fixed temperature ``T0``: ``P(ρ) = eos.P(ρ, T0)``, what a
    model without an energy equation evolves (``[model] energy = false``,
    docs/theory/laws.md#integral-laws).

    Its sound speed is the isothermal one, ``c_T² = (∂P/∂ρ)_T`` at T0 (``R T0`` for the ideal
    gas, ``c²`` for a barotropic law).  The terms of ``eos`` fold into one barotropic term
    ``g(ρ) = Σ_m g_m(ρ) h_m(T0)``, ∝ ρ plus a constant when every ``g_m`` is (the ideal gas,
    :class:`LinearEOS`), so that it costs no transform of its own.  A state is admitted where
    ``eos`` admits it at T0 and ``c_T² > 0`` (a van der Waals fluid outside its spinodal)."""

    barotropic = True

    def __init__(self, eos, temperature):
        self.eos = eos
        self.temperature0 = T0 = finite_number("temperature", temperature, above=0)
        terms = eos.pressure_terms
        hs = [1.0 if t.h is None else float(t.h(T0)) for t in terms]
        offset = sum(t.g_offset * h for t, h in zip(terms, hs))
        if all(t.g_per_density is not None for t in terms):
            c = sum(t.g_per_density * h for t, h in zip(terms, hs))
            term = PressureTerm(g=lambda rho: c * rho + offset, g_per_density=c, g_offset=offset)
        else:
            term = PressureTerm(g=lambda rho: eos.pressure(rho, T0), g_offset=offset)
        self.pressure_terms = (term,)

    def __repr__(self):
        return f"Isothermal({self.eos!r}, temperature={self.temperature0})"

    @property
    def cv(self) -> float:
        return self.eos.cv

    def internal_energy(self, rho, T):
        return self.eos.internal_energy(rho, self.temperature0 + 0.0 * rho)

    def temperature(self, rho, u):
        return np.full(np.shape(rho), self.temperature0)

    def dP_dT(self, rho, T):
        return 0.0 * rho + 0.0 * T

    def dP_drho(self, rho, T):
        return self.eos.dP_drho(rho, self.temperature0) + 0.0 * T

    def sound_speed_squared(self, rho, T):
        return self.dP_drho(rho, T)

    def violation(self, rho, T):
        bad = self.eos.violation(rho, np.full(np.shape(rho), self.temperature0))
        return bad if bad is not None else super().violation(rho, T)
