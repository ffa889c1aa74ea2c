"""The continuum limits of SPH schemes at fixed h (:mod:`.model`), and their registration as
``model.equations = "sph"`` with the scheme's options in ``[sph]`` (:mod:`.spec`)."""
from .model import (DENSITY, PRESSURE, VISCOSITY, SPHModel, SPHStateLayout,  # noqa: F401
                    mode_matrix, monaghan_regularization, monaghan_viscosity, transverse_rate)
from .pairs import LAMINAR_ETA, MONAGHAN_EPSILON, MonaghanPairs, PairSums, PairTerm  # noqa: F401
from . import spec  # noqa: F401  (registers the model)
