"""Equations of state in separable form and transport laws (Eqs. 13, 16, 18;
docs/theory/laws.md#integral-laws)."""
from .eos import (Barotropic, EquationOfState, IdealGas, Isothermal, LinearEOS,  # noqa: F401
                  PressureTerm, Tait, VanDerWaals)
from .transport import PowerLaw, Transport  # noqa: F401
