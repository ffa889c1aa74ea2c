"""Explicit Runge–Kutta steppers, kept apart from the physics.

Each stepper is a small function of ``(rhs, dt)`` returning ``step(y) -> y_next`` for an
autonomous right-hand side ``rhs(y)`` (JAX-CFD's shape); ``y`` is any array (or object supporting
``+`` and scalar ``*``).  The physics supplies ``rhs``; the stepper never looks inside it.
"""
from __future__ import annotations

import math


def classic_rk4(rhs, dt):
    """The classical fourth-order Runge–Kutta method (Kutta 1901; Hairer, Nørsett & Wanner,
    *Solving ODEs I*, Table 1.2): four evaluations of ``rhs`` per step."""
    half = 0.5 * dt

    def step(y):
        k1 = rhs(y)
        k2 = rhs(y + half * k1)
        k3 = rhs(y + half * k2)
        k4 = rhs(y + dt * k3)
        return y + (dt / 6.0) * (k1 + 2.0 * (k2 + k3) + k4)

    return step


def ssp_rk3(rhs, dt):
    """Third-order strong-stability-preserving Runge–Kutta, Shu & Osher (J. Comput. Phys. 77,
    439, 1988), Eq. 2.18; Gottlieb, Shu & Tadmor (SIAM Rev. 43, 89, 2001): three evaluations."""

    def step(y):
        y1 = y + dt * rhs(y)
        y2 = 0.75 * y + 0.25 * (y1 + dt * rhs(y1))
        return (1.0 / 3.0) * y + (2.0 / 3.0) * (y2 + dt * rhs(y2))

    return step


STEPPERS = {"rk4": classic_rk4, "ssp-rk3": ssp_rk3}


def stepper_named(name):
    """The stepper factory called ``name`` (``rk4`` or ``ssp-rk3``): ``(rhs, dt) -> step``."""
    if name not in STEPPERS:
        raise ValueError(f"integrator={name!r}: must be one of {', '.join(STEPPERS)}")
    return STEPPERS[name]


def cfl_timestep(rates, cfl):
    """``dt = cfl / max(rates)`` for the stiffest of the rates a model reports
    (:meth:`~inthydro.models.base.FluidModel.rates`: acoustic ``(|v| + c) k``, viscous ``ν k²``,
    thermal ``χ k²``, with the model's effective ``k``).  RK4 is stable along the imaginary axis
    to ``|λ dt| = 2√2`` and along the negative real axis to 2.79, SSP-RK3 to √3 and 2.51, so any
    ``cfl <= 1`` is inside both regions for each limit alone and for their sum at 45°."""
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
