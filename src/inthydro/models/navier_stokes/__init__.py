"""The spectral Navier–Stokes–Fourier reference, Eqs. 7–9 (:mod:`.model`), and its registration
as ``model.equations = "navier-stokes"`` (:mod:`.spec`)."""
from .model import NavierStokesModel  # noqa: F401
from . import spec  # noqa: F401  (registers the model)
