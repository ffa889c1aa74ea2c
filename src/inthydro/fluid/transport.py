"""Transport coefficients η, ζ, κ of the viscous-stress (Eq. 16) and heat-current (Eq. 18)
kernels: constants or power laws ``c (T / T_ref)^s``."""
from __future__ import annotations

from .._checks import finite_number


class Transport:
    """``η = η0 (T/T_ref)^s``, ``ζ = ζ0 (T/T_ref)^s``, ``κ = κ0 (T/T_ref)^s``; ``s = 0`` is
    constant (then :attr:`constant` is true and callers may skip their gradients)."""

    def __init__(self, viscosity=0.0, bulk_viscosity=0.0, conductivity=0.0,
                 temperature_exponent=0.0, reference_temperature=1.0):
        self.viscosity = finite_number("viscosity", viscosity, at_least=0)
        self.bulk_viscosity = finite_number("bulk_viscosity", bulk_viscosity, at_least=0)
        self.conductivity = finite_number("conductivity", conductivity, at_least=0)
        self.temperature_exponent = finite_number("temperature_exponent", temperature_exponent)
        self.reference_temperature = finite_number("reference_temperature", reference_temperature,
                                                   above=0)

    def __repr__(self):
        return (f"Transport(viscosity={self.viscosity}, bulk_viscosity={self.bulk_viscosity}, "
                f"conductivity={self.conductivity}, temperature_exponent={self.temperature_exponent}, "
                f"reference_temperature={self.reference_temperature})")

    @property
    def viscous(self) -> bool:
        """η0 or ζ0 nonzero: the stress terms of Eqs. 11-12 are there."""
        return self.viscosity != 0.0 or self.bulk_viscosity != 0.0

    @property
    def conducting(self) -> bool:
        """κ0 nonzero: the heat current of Eq. 12 is there."""
        return self.conductivity != 0.0

    @property
    def constant(self) -> bool:
        return self.temperature_exponent == 0.0

    def factor(self, T):
        """The common factor ``(T/T_ref)^s`` of all three laws; None when constant."""
        if self.constant:
            return None
        return (T / self.reference_temperature) ** self.temperature_exponent

    def _law(self, c, T):
        if self.constant:
            return c
        return c * self.factor(T)

    def eta(self, T):
        return self._law(self.viscosity, T)

    def zeta(self, T):
        return self._law(self.bulk_viscosity, T)

    def kappa(self, T):
        return self._law(self.conductivity, T)
