"""Every integrator, by name: the registry of :mod:`.base` once each module that defines a
scheme has registered it (imported here, each below this module in the layers:
docs/architecture.md).  A new scheme is one decorated factory in its module; a new module of
schemes is one import line here."""
from __future__ import annotations

from .. import exponential  # noqa: F401  (etdrk4, if-rk4)
from . import explicit, stochastic  # noqa: F401  (rk4, ssp-rk3; euler-maruyama, rk3-stochastic)
from ..fluctuations import exact  # noqa: F401  (ornstein-uhlenbeck)
from .base import SCHEMES

#: the order in which the names are listed (in errors, in the case reference): the kinds in this
#: order, each in the order of registration
ORDER = ("deterministic", "exponential", "stochastic")


def names(kind=None):
    """The names of the registered schemes (of ``kind``, when given)."""
    kinds = ORDER if kind is None else (kind,)
    return tuple(n for k in kinds for n, s in SCHEMES.items() if s.kind == k)


def scheme(name):
    """The :class:`~inthydro.integrators.base.Scheme` called ``name``; a ``ValueError`` naming
    every choice otherwise."""
    if name not in SCHEMES:
        raise ValueError(f"integrator={name!r}: must be one of {', '.join(names())}")
    return SCHEMES[name]
