"""Equations of state in separable form and transport laws (Eqs. 13, 16, 18)."""
from .eos import EquationOfState, IdealGas, VanDerWaals  # noqa: F401
from .transport import Transport  # noqa: F401
