"""Transport coefficients η, ζ, κ of the viscous-stress (Eq. 16) and heat-current (Eq. 18)
kernels: constants or power laws ``c (T / T_ref)^s``."""
from __future__ import annotations

import math


class Transport:
    """``η = η0 (T/T_ref)^s``, ``ζ = ζ0 (T/T_ref)^s``, ``κ = κ0 (T/T_ref)^s``; ``s = 0`` is
    constant (then :attr:`constant` is true and callers may skip their gradients)."""

    def __init__(self, viscosity=0.0, bulk_viscosity=0.0, conductivity=0.0,
                 temperature_exponent=0.0, reference_temperature=1.0):
        for name, value in (("viscosity", viscosity), ("bulk_viscosity", bulk_viscosity),
                            ("conductivity", conductivity)):
            if isinstance(value, bool) or not isinstance(value, (int, float)) \
                    or not math.isfinite(value) or value < 0:
                raise ValueError(f"{name}={value!r}: must be a finite number >= 0")
        if not (isinstance(temperature_exponent, (int, float)) and math.isfinite(temperature_exponent)):
            raise ValueError(f"temperature_exponent={temperature_exponent!r}: must be a finite number")
        if not (isinstance(reference_temperature, (int, float))
                and math.isfinite(reference_temperature) and reference_temperature > 0):
            raise ValueError(f"reference_temperature={reference_temperature!r}: must be a finite number > 0")
        self.viscosity = float(viscosity)
        self.bulk_viscosity = float(bulk_viscosity)
        self.conductivity = float(conductivity)
        self.temperature_exponent = float(temperature_exponent)
        self.reference_temperature = float(reference_temperature)

    def __repr__(self):
        return (f"Transport(viscosity={self.viscosity}, bulk_viscosity={self.bulk_viscosity}, "
                f"conductivity={self.conductivity}, temperature_exponent={self.temperature_exponent}, "
                f"reference_temperature={self.reference_temperature})")

    @property
    def constant(self) -> bool:
        return self.temperature_exponent == 0.0

    def _law(self, c, T):
        if self.constant:
            return c
        return c * (T / self.reference_temperature) ** self.temperature_exponent

    def eta(self, T):
        return self._law(self.viscosity, T)

    def zeta(self, T):
        return self._law(self.bulk_viscosity, T)

    def kappa(self, T):
        return self._law(self.conductivity, T)
