"""Every model, by name: the registry of :mod:`.registry` once each model's package has
registered its spec (imported here).  A new model is one new package under ``models/`` and
one import line here (docs/architecture.md, *Adding a model*)."""
from __future__ import annotations

from . import integral, navier_stokes, sph  # noqa: F401  (each registers its spec)
from .registry import MODELS, ModelContext, model_names, model_sections, model_spec  # noqa: F401
