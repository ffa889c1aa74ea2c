"""The paper's integral conservation laws, Eqs. 10–12 (:mod:`.model`), and their registration
as ``model.equations = "integral"`` (:mod:`.spec`)."""
from .model import BatchLayout, IntegralModel  # noqa: F401
from . import spec  # noqa: F401  (registers the model)
