"""The registry of the integrators and what every stepper shares: the CFL step and the landing
on output times.

A scheme registers itself where it is defined, as Dedalus' ``@add_scheme`` does::

    @add_scheme("rk4", kind="deterministic", tableau=RK4)
    def classic_rk4(rhs, dt): ...

and :class:`Scheme` records, beside the factory ``(equation, dt) -> step``, the scheme's kind,
its tableau where it has one, the parts of the one equation it steps
(:class:`~inthydro.integrators.equation.Equation`, JAX-CFD's shape) and how a
:class:`~inthydro.simulation.Simulation` limits its step and keeps its made steps — so that the
simulation asks the scheme instead of branching on kinds.  The parts each kind needs
(:data:`KINDS`):

deterministic
    the drift alone: the equation is called as a right-hand side ``rhs(y[, out=])``;
stochastic
    the noise (random fluxes and their random stream): only a fluctuating run has them;
exponential
    the linear part about the mean state (``linear``: a factory ``model -> part``,
    :class:`~inthydro.exponential.MeanStateSplit`), stepped exactly.

This module imports only the equation (docs/architecture.md): every integrator stands on it,
wherever it is defined.
"""
from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any, Callable

from .equation import Equation

#: the kinds of scheme and the parts of the equation each needs beside the drift (module doc)
KINDS = {"deterministic": (), "stochastic": ("noise",), "exponential": ("linear",)}


def _model_cfl(equation, model, y, cfl):
    return cfl_timestep(model.rates(y), cfl)


@dataclass(frozen=True)
class Scheme:
    """One registered integrator.

    name : its ``time.integrator`` name
    make : the factory ``(equation, dt) -> step``, ``step(y) -> y_next``
    kind : ``deterministic``, ``stochastic`` or ``exponential`` (:data:`KINDS`)
    tableau : its coefficients as data, where it has them (None otherwise)
    linear : None, or ``model -> part``: the linear part the scheme splits off (exponential)
    cfl_step : ``(equation, model, y, cfl) -> dt``: the step a CFL number allows at ``y``
    kept_steps : None, or how many made steps a simulation keeps (the latest used), reusing
        one within round-off of a new size: for schemes whose steps are costly to make
    """

    name: str
    make: Callable
    kind: str
    tableau: Any = None
    linear: Callable | None = None
    cfl_step: Callable = _model_cfl
    kept_steps: int | None = None

    @property
    def needs(self):
        """The parts of the equation the scheme needs beside the drift (:data:`KINDS`)."""
        return KINDS[self.kind]

    @property
    def stochastic(self):
        """Whether the scheme integrates fluctuations (and needs them)."""
        return "noise" in self.needs

    def equation(self, model, noise=None):
        """The :class:`~inthydro.integrators.equation.Equation` this scheme steps for ``model``:
        ``noise`` (the run's equation with its random fluxes) or the model's drift alone, with
        the scheme's linear part split off where it has one."""
        equation = Equation(model.rhs) if noise is None else noise
        return equation if self.linear is None else equation.with_linear(self.linear(model))

    def __call__(self, equation, dt):
        return self.make(equation, dt)


#: every registered scheme by name, in the order of registration
SCHEMES: dict[str, Scheme] = {}


def add_scheme(name, kind, tableau=None, linear=None, cfl_step=None, kept_steps=None):
    """A decorator that registers the factory it decorates as the scheme ``name`` of ``kind``
    (:class:`Scheme`) and returns the factory unchanged.  An exponential scheme names the linear
    part it splits off (``linear``, ``model -> part``), the others none; ``cfl_step`` defaults
    to :func:`cfl_timestep` of the model's rates."""
    if kind not in KINDS:
        raise ValueError(f"kind={kind!r}: must be one of {', '.join(KINDS)}")
    if (linear is not None) != ("linear" in KINDS[kind]):
        raise ValueError(f"scheme {name!r}: an exponential scheme, and only one, names the "
                         "linear part it splits off (linear=)")

    def register(make):
        if name in SCHEMES and SCHEMES[name].make is not make:
            raise ValueError(f"scheme {name!r} is registered twice")
        SCHEMES[name] = Scheme(name, make, kind, tableau, linear, cfl_step or _model_cfl,
                               kept_steps)
        return make

    return register


def cfl_timestep(rates, cfl):
    """``dt = cfl / max(rates)`` for the stiffest of the rates a model reports
    (:meth:`~inthydro.models.base.FluidModel.rates`: acoustic ``(|v| + c) k``, viscous ``ν k²``,
    thermal ``χ k²``, with the model's effective ``k``).  RK4 is stable along the imaginary axis
    to ``|λ dt| = 2√2`` and along the negative real axis to 2.79, SSP-RK3 to √3 and 2.51,
    SSP-RK(4,3) to 2.156 and 5.149, so any ``cfl <= 1`` is inside each region for each limit
    alone and for their sum at 45°."""
    if any(math.isnan(rate) for rate in rates.values()):
        return math.nan          # a state without a sound speed has no stable step
    worst = max(rates.values())
    if not worst > 0:
        return math.inf
    return cfl / worst


def next_step(t, target, dt):
    """The step from ``t`` toward ``target`` with limit ``dt``: ``(h, lands)``.  A step that
    would come within a millionth of a step of ``target`` lands on it exactly; one that would
    leave less than a full step splits the rest in two, so no sliver step follows."""
    rest = target - t
    if rest <= dt * (1.0 + 1e-6):
        return rest, True
    if rest < 2.0 * dt:
        return 0.5 * rest, False
    return dt, False
