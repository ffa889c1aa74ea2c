"""Transport coefficients η, ζ, κ of the viscous-stress (Eq. 16) and heat-current (Eq. 18)
kernels, each with its own law in ρ and T (docs/theory/laws.md#integral-laws)::

    c(ρ, T) = c_ref (ρ/ρ_ref)^a (T/T_ref)^b

A law is split into its value ``c_ref`` and its *shape* ``(ρ/ρ_ref)^a (T/T_ref)^b``: laws with
the same shape are proportional, so a right-hand side transforms that shape once for all of them.
"""
from __future__ import annotations

from .._checks import finite_number


class PowerLaw:
    """``c_ref (ρ/ρ_ref)^a (T/T_ref)^b``; ``a = b = 0`` is the constant ``c_ref``."""

    def __init__(self, value=0.0, density_exponent=0.0, temperature_exponent=0.0,
                 reference_density=1.0, reference_temperature=1.0, name="value"):
        self.value = finite_number(name, value, at_least=0)
        self.density_exponent = finite_number("density_exponent", density_exponent)
        self.temperature_exponent = finite_number("temperature_exponent", temperature_exponent)
        self.reference_density = finite_number("reference_density", reference_density, above=0)
        self.reference_temperature = finite_number("reference_temperature", reference_temperature,
                                                   above=0)

    def __repr__(self):
        return (f"PowerLaw({self.value}, density_exponent={self.density_exponent}, "
                f"temperature_exponent={self.temperature_exponent}, "
                f"reference_density={self.reference_density}, "
                f"reference_temperature={self.reference_temperature})")

    @property
    def constant(self) -> bool:
        """No dependence on the state (or identically zero): no gradient to take."""
        return self.value == 0.0 or self.density_exponent == self.temperature_exponent == 0.0

    @property
    def shape_key(self):
        """Equal for proportional laws; None for a constant one."""
        if self.constant:
            return None
        return (self.density_exponent, self.temperature_exponent, self.reference_density,
                self.reference_temperature)

    def shape(self, rho, T):
        """``(ρ/ρ_ref)^a (T/T_ref)^b`` (1.0 for a constant law)."""
        if self.constant:
            return 1.0
        out = 1.0
        if self.density_exponent:
            out = (rho / self.reference_density) ** self.density_exponent
        if self.temperature_exponent:
            out = out * (T / self.reference_temperature) ** self.temperature_exponent
        return out

    def __call__(self, rho, T):
        return self.value * self.shape(rho, T)

    def at_temperature(self, T):
        """The law held at the fixed temperature ``T``: ``(T/T_ref)^b`` folded into the value,
        the density dependence kept (constant when ``a = 0``)."""
        factor = (T / self.reference_temperature) ** self.temperature_exponent
        return PowerLaw(self.value * factor, self.density_exponent, 0.0, self.reference_density,
                        self.reference_temperature)


class Transport:
    """η (``viscosity``), ζ (``bulk_viscosity``) and κ (``conductivity``).

    Each may be a number or a :class:`PowerLaw`; a number takes the shared exponents and
    references given here (``Transport(0.02, conductivity=0.03, temperature_exponent=0.7)`` is
    η, κ ∝ T^0.7)."""

    def __init__(self, viscosity=0.0, bulk_viscosity=0.0, conductivity=0.0,
                 temperature_exponent=0.0, reference_temperature=1.0, density_exponent=0.0,
                 reference_density=1.0):
        shared = dict(density_exponent=density_exponent, temperature_exponent=temperature_exponent,
                      reference_density=reference_density,
                      reference_temperature=reference_temperature)

        def law(name, value):
            return value if isinstance(value, PowerLaw) else PowerLaw(value, name=name, **shared)

        self.eta_law = law("viscosity", viscosity)
        self.zeta_law = law("bulk_viscosity", bulk_viscosity)
        self.kappa_law = law("conductivity", conductivity)

    def __repr__(self):
        return (f"Transport(viscosity={self.eta_law!r}, bulk_viscosity={self.zeta_law!r}, "
                f"conductivity={self.kappa_law!r})")

    @property
    def viscosity(self) -> float:
        """η at the reference state."""
        return self.eta_law.value

    @property
    def bulk_viscosity(self) -> float:
        return self.zeta_law.value

    @property
    def conductivity(self) -> float:
        return self.kappa_law.value

    @property
    def viscous(self) -> bool:
        """η or ζ nonzero: the stress terms of Eqs. 11-12 are there."""
        return self.viscosity != 0.0 or self.bulk_viscosity != 0.0

    @property
    def conducting(self) -> bool:
        """κ nonzero: the heat current of Eq. 12 is there."""
        return self.conductivity != 0.0

    @property
    def constant(self) -> bool:
        """η, ζ, κ all independent of the state."""
        return all(law.constant for law in (self.eta_law, self.zeta_law, self.kappa_law))

    def isothermal(self, T):
        """η and ζ held at the fixed temperature ``T`` (:meth:`PowerLaw.at_temperature`) and no
        κ: the transport of a model without an energy equation, which has no heat current."""
        return Transport(self.eta_law.at_temperature(T), self.zeta_law.at_temperature(T), 0.0)

    def eta(self, rho, T):
        return self.eta_law(rho, T)

    def zeta(self, rho, T):
        return self.zeta_law(rho, T)

    def kappa(self, rho, T):
        return self.kappa_law(rho, T)
