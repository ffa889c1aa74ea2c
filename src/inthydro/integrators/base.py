"""The registry of the integrators and what every stepper shares: the CFL step and the landing
on output times.

A scheme registers itself where it is defined, as Dedalus' ``@add_scheme`` does::

    @add_scheme("rk4", kind="deterministic", tableau=RK4)
    def classic_rk4(rhs, dt): ...

and :class:`Scheme` records, beside the factory ``(equation, dt) -> step``, the scheme's kind,
its tableau where it has one, the equation interface it steps and how a
:class:`~inthydro.simulation.Simulation` makes that equation from a model, limits its step
and keeps its made steps — so that the simulation asks the scheme instead of branching on
kinds.  The equation interfaces (JAX-CFD's shapes):

``rhs``
    an autonomous right-hand side ``rhs(y[, out=])`` (a model's ``rhs``): deterministic schemes;
``stochastic``
    a :class:`~inthydro.integrators.stochastic.StochasticEquation` (drift, noise, random stream):
    stochastic schemes, which need fluctuations;
``split``
    a :class:`~inthydro.exponential.SplitEquation` (the linear part about the mean state and
    the rest): exponential schemes.

This module imports nothing of the package (docs/architecture.md): every integrator stands on
it, wherever it is defined.
"""
from __future__ import annotations

import inspect
import math
from dataclasses import dataclass
from typing import Any, Callable

#: the kinds of scheme and the equation interface each steps (module doc)
KINDS = {"deterministic": "rhs", "stochastic": "stochastic", "exponential": "split"}


def _model_rhs(model, noise):
    return model.rhs


def _the_noise(model, noise):
    return noise


def _model_cfl(equation, model, y, cfl):
    return cfl_timestep(model.rates(y), cfl)


@dataclass(frozen=True)
class Scheme:
    """One registered integrator.

    name : its ``time.integrator`` name
    make : the factory ``(equation, dt) -> step``, ``step(y) -> y_next``
    kind : ``deterministic``, ``stochastic`` or ``exponential`` (:data:`KINDS`)
    equation : the interface ``make`` needs (``rhs``, ``stochastic``, ``split``)
    tableau : its coefficients as data, where it has them (None otherwise)
    build : ``(model, noise) -> equation``: the equation a simulation steps
    cfl_step : ``(equation, model, y, cfl) -> dt``: the step a CFL number allows at ``y``
    kept_steps : None, or how many made steps a simulation keeps (the latest used), reusing
        one within round-off of a new size: for schemes whose steps are costly to make
    """

    name: str
    make: Callable
    kind: str
    equation: str
    tableau: Any = None
    build: Callable = _model_rhs
    cfl_step: Callable = _model_cfl
    kept_steps: int | None = None

    @property
    def stochastic(self):
        """Whether the scheme integrates fluctuations (and needs them)."""
        return self.kind == "stochastic"

    def __call__(self, equation, dt):
        return self.make(equation, dt)


#: every registered scheme by name, in the order of registration
SCHEMES: dict[str, Scheme] = {}


def add_scheme(name, kind, tableau=None, build=None, cfl_step=None, kept_steps=None):
    """A decorator that registers the factory it decorates as the scheme ``name`` of ``kind``
    (:class:`Scheme`) and returns the factory unchanged.  ``build`` defaults to the model's
    ``rhs`` for a deterministic scheme and to the simulation's noise for a stochastic one;
    ``cfl_step`` to :func:`cfl_timestep` of the model's rates."""
    if kind not in KINDS:
        raise ValueError(f"kind={kind!r}: must be one of {', '.join(KINDS)}")
    if build is None:
        if kind == "exponential":
            raise ValueError(f"scheme {name!r}: an exponential scheme must say how its split "
                             "equation is built (build=)")
        build = _the_noise if kind == "stochastic" else _model_rhs

    def register(make):
        if name in SCHEMES and SCHEMES[name].make is not make:
            raise ValueError(f"scheme {name!r} is registered twice")
        SCHEMES[name] = Scheme(name, make, kind, KINDS[kind], tableau, build,
                               cfl_step or _model_cfl, kept_steps)
        return make

    return register


def takes_out(function):
    """Whether ``function`` accepts an ``out=`` keyword to write its result into."""
    try:
        return "out" in inspect.signature(function).parameters
    except (TypeError, ValueError):
        return False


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
