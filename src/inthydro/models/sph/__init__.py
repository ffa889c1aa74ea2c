"""The continuum limits of SPH schemes at fixed h (:mod:`.model`), and their registration as
``model.equations = "sph"`` with the scheme's options in ``[sph]`` (:mod:`.spec`)."""
from .model import (DENSITY, MONAGHAN_EPSILON, PRESSURE, VISCOSITY, MonaghanPairs,  # noqa: F401
                    SPHModel, SPHStateLayout, mode_matrix, monaghan_regularization,
                    monaghan_viscosity, transverse_rate)
from . import spec  # noqa: F401  (registers the model)
