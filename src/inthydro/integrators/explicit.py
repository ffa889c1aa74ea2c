"""Explicit Runge–Kutta steppers of a deterministic right-hand side, kept apart from the physics.

Each stepper is a small function of ``(equation, dt)`` returning ``step(y) -> y_next`` (JAX-CFD's
shape); it calls the equation as an autonomous right-hand side ``rhs(y)`` — an
:class:`~inthydro.integrators.equation.Equation`'s drift, or any function of ``y`` — and ``y`` is
any array (or object supporting ``+`` and scalar ``*``).  The physics supplies ``rhs``; the
stepper never looks inside it.
"""
from __future__ import annotations

import numpy as np

from ..models.fused import axpy
from ..tableaus import RK4, SSP_RK3, SSP_RK43
from .base import add_scheme
from .equation import takes_out


def _evaluator(rhs):
    """``evaluate(x, k)``: ``rhs(x)`` written into ``k`` and returned — by ``out=`` where the
    rhs takes it, else copied."""
    if takes_out(rhs):
        return lambda x, k: rhs(x, out=k)

    def evaluate(x, k):
        np.copyto(k, rhs(x))
        return k

    return evaluate


class _Buffers:
    """``count`` state-sized arrays a stepper keeps from one call to the next (:meth:`of`),
    made anew for a state of another shape or dtype."""

    def __init__(self, count):
        self.count, self.key, self.arrays = count, None, ()

    def of(self, y):
        key = (y.shape, y.dtype)
        if key != self.key:
            self.key = key
            self.arrays = tuple(np.empty(y.shape, y.dtype) for _ in range(self.count))
        return self.arrays


@add_scheme("rk4", kind="deterministic", tableau=RK4)
def classic_rk4(rhs, dt):
    """The classical fourth-order Runge–Kutta method (Kutta 1901; Hairer, Nørsett & Wanner,
    *Solving ODEs I*, Table 1.2): four evaluations of ``rhs`` per step.

    For an ndarray ``y`` the step keeps three state-sized buffers (the stage, the sum
    ``k1 + 2 k2 + 2 k3 + k4`` and the stage's ``k``) from one call to the next, and an ``rhs``
    that takes ``out=`` writes each ``k`` into its buffer: no allocation per step but the new
    state it returns (or none: ``step(y, out=buffer)``, ``buffer`` not ``y``); each ``y + c k``
    is one pass (:func:`~inthydro.models.fused.axpy`).  Any other ``y``
    (an object with ``+`` and scalar ``*``) steps as the formula reads."""
    half = 0.5 * dt
    evaluate, buffers = _evaluator(rhs), _Buffers(3)

    def step(y, out=None):
        if not isinstance(y, np.ndarray):
            k1 = rhs(y)
            k2 = rhs(y + half * k1)
            k3 = rhs(y + half * k2)
            k4 = rhs(y + dt * k3)
            return y + (dt / 6.0) * (k1 + 2.0 * (k2 + k3) + k4)
        x, total, k = buffers.of(y)
        evaluate(y, total)                                      # k1
        axpy(x, y, half, total)
        for c in (half, dt):                                    # k2 and k3
            evaluate(x, k)
            axpy(x, y, c, k)
            axpy(total, total, 2.0, k)
        total += evaluate(x, k)                                 # k4
        if out is None:
            out = np.empty(y.shape, y.dtype)
        return axpy(out, y, dt / 6.0, total)

    return step


@add_scheme("ssp-rk3", kind="deterministic", tableau=SSP_RK3)
def ssp_rk3(rhs, dt):
    """Third-order strong-stability-preserving Runge–Kutta, Shu & Osher (J. Comput. Phys. 77,
    439, 1988), Eq. 2.18; Gottlieb, Shu & Tadmor (SIAM Rev. 43, 89, 2001): three evaluations,
    ``y1 = y + Δt f(y)``, ``y2 = ¾ y + ¼ (y1 + Δt f(y1))``, ``⅓ y + ⅔ (y2 + Δt f(y2))``.

    For an ndarray ``y`` the step keeps two state-sized buffers (the stage and its ``k``) as
    :func:`classic_rk4` does, the same operations in the same order as the formula (the same
    numbers to the bit); any other ``y`` steps as the formula reads."""
    evaluate, buffers = _evaluator(rhs), _Buffers(2)

    def step(y, out=None):
        if not isinstance(y, np.ndarray):
            y1 = y + dt * rhs(y)
            y2 = 0.75 * y + 0.25 * (y1 + dt * rhs(y1))
            return (1.0 / 3.0) * y + (2.0 / 3.0) * (y2 + dt * rhs(y2))
        x, k = buffers.of(y)
        axpy(x, y, dt, evaluate(y, k))                          # y1
        for a, b, stage_out in ((0.75, 0.25, x), (1.0 / 3.0, 2.0 / 3.0, None)):
            axpy(k, x, dt, evaluate(x, k))                      # y_i + Δt f(y_i)
            k *= b
            if stage_out is None:
                stage_out = out if out is not None else np.empty(y.shape, y.dtype)
            np.multiply(y, a, out=stage_out)
            stage_out += k
        return stage_out

    return step


def explicit_rk(tableau):
    """The factory ``(rhs, dt) -> step`` (``rhs`` the equation, called as a right-hand side) of
    the explicit Runge–Kutta method of the Butcher tableau ``(A, b, c)`` (``A`` strictly lower
    triangular; Butcher 1964, Hairer, Nørsett & Wanner, *Solving ODEs I*, Sec. II.1):
    ``k_i = rhs(y + Δt Σ_j a_ij k_j)``, ``y + Δt Σ_i b_i k_i``, the sums in the tableau's order
    and its zeros skipped.  A new method is its tableau and one registration."""
    A, b, _ = tableau
    if any(a != 0.0 for i, row in enumerate(A) for a in row[i:]):
        raise ValueError("tableau: an explicit method's A must be strictly lower triangular")

    def make(rhs, dt):
        def step(y):
            ks = []
            for row in A:
                x = y
                for a, k in zip(row, ks):
                    if a != 0.0:
                        x = x + (dt * a) * k
                ks.append(rhs(x))
            out = y
            for w, k in zip(b, ks):
                if w != 0.0:
                    out = out + (dt * w) * k
            return out

        return step

    return make


ssp_rk43 = add_scheme("ssp-rk43", kind="deterministic", tableau=SSP_RK43)(explicit_rk(SSP_RK43))
ssp_rk43.__doc__ = ("SSP-RK(4,3) of Spiteri & Ruuth (SIAM J. Numer. Anal. 40, 469, 2002): four "
                    "evaluations, third order, SSP coefficient 2 — :func:`explicit_rk` of its "
                    "tableau (:data:`inthydro.tableaus.SSP_RK43`).")
