"""The integrators: deterministic, stochastic and exponential schemes, each registered where it
is defined (:func:`~inthydro.integrators.base.add_scheme`) with its kind, its tableau and the
parts of the one equation it steps.

    :mod:`.equation`    the one :class:`Equation` every scheme steps: drift, and the noise or
                        the linear part where a scheme needs them; imports only the tableaus
    :mod:`.base`        the registry's record (:class:`Scheme`, :func:`add_scheme`), the CFL
                        step, the landing on output times
    :mod:`.explicit`    classic RK4, SSP-RK3, SSP-RK(4,3)          (``(equation, dt) -> step``)
    :mod:`.stochastic`  Euler–Maruyama, the stochastic RK3 of Donev et al.
    :mod:`inthydro.exponential`         ETDRK4, integrating-factor RK4 (the linear part split off)
    :mod:`inthydro.fluctuations.exact`  the exact Ornstein–Uhlenbeck update
    :mod:`.registry`    every scheme, looked up by name: :func:`~.registry.scheme`,
                        :func:`~.registry.names`

The tableaus themselves are data in :mod:`inthydro.tableaus`.  This ``__init__`` imports only
the schemes below the linearization (:mod:`.explicit`, :mod:`.stochastic`), so that the
modules it stands on can import :mod:`.base` without a circle; the full registry is
:mod:`.registry`, which imports every scheme's module.
"""
from .base import KINDS, Scheme, add_scheme, cfl_timestep, next_step
from .equation import Equation
from .explicit import classic_rk4, ssp_rk3
from .stochastic import euler_maruyama, rk3_stochastic, stochastic_stages

__all__ = ["KINDS", "Scheme", "add_scheme", "cfl_timestep", "next_step", "Equation",
           "classic_rk4", "ssp_rk3", "euler_maruyama", "rk3_stochastic", "stochastic_stages"]
