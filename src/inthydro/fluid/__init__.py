"""Equations of state in separable form and transport laws (Eqs. 13, 16, 18; docs/theory.md §3)."""
from .eos import EquationOfState, IdealGas, PressureTerm, VanDerWaals  # noqa: F401
from .transport import PowerLaw, Transport  # noqa: F401
