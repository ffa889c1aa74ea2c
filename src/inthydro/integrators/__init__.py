"""The integrators: deterministic, stochastic and exponential schemes, each registered where it
is defined (:func:`~inthydro.integrators.base.add_scheme`) with its kind, its tableau and the
equation interface it steps.

    :mod:`.base`        the registry's record (:class:`Scheme`, :func:`add_scheme`), the CFL
                        step, the landing on output times; imports nothing of the package
    :mod:`.explicit`    classic RK4, SSP-RK3                       (``(rhs, dt) -> step``)
    :mod:`.stochastic`  Euler–Maruyama, the stochastic RK3 of Donev et al. and the
                        :class:`StochasticEquation` they step     (``(equation, dt) -> step``)
    :mod:`inthydro.exponential`         ETDRK4, integrating-factor RK4 (a split equation)
    :mod:`inthydro.fluctuations.exact`  the exact Ornstein–Uhlenbeck update
    :mod:`.registry`    every scheme, looked up by name: :func:`~.registry.scheme`,
                        :func:`~.registry.names`

The tableaus themselves are data in :mod:`inthydro.tableaus`.  This ``__init__`` imports only
the schemes below the linearization (:mod:`.explicit`, :mod:`.stochastic`), so that the
modules it stands on can import :mod:`.base` without a circle; the full registry is
:mod:`.registry`, which imports every scheme's module.
"""
from .base import KINDS, Scheme, add_scheme, cfl_timestep, next_step
from .explicit import classic_rk4, ssp_rk3
from .stochastic import StochasticEquation, euler_maruyama, rk3_stochastic, stochastic_stages

__all__ = ["KINDS", "Scheme", "add_scheme", "cfl_timestep", "next_step", "classic_rk4",
           "ssp_rk3", "StochasticEquation", "euler_maruyama", "rk3_stochastic",
           "stochastic_stages"]
