"""Stochastic Runge–Kutta steppers of ``dy = f(y) dt + g(y) dW`` (an
:class:`~inthydro.integrators.equation.Equation` with its noise), built from the tableaus of
:data:`inthydro.tableaus.STOCHASTIC_STAGES` (:func:`stochastic_stages`).
"""
from __future__ import annotations

import numpy as np

from ..tableaus import STOCHASTIC_STAGES
from .base import add_scheme
from .equation import takes_out


def stochastic_stages(stages):
    """The stepper ``(equation, dt) -> step`` of a stochastic Runge–Kutta tableau in Shu–Osher
    form: from ``y_0 = y``, stage i is ``y_i = a_i y + c_i (y_{i−1} + Δt f(y_{i−1}) + √Δt
    g(y_{i−1}) (w_i · z))`` for ``stages[i] = (a_i, c_i, w_i)``, with ``z = (z_A[, z_B])`` the
    step's independent unit noise samples (as many as ``w_i`` has entries), and each stage's
    increment one evaluation (:meth:`~inthydro.integrators.equation.Equation.increment`, which takes the samples and
    ``w_i`` and forms the noise itself).

    ``step(y, out=None)`` keeps its noise samples, two stage buffers and one scratch array
    from one call to the next and writes each increment into its buffer: no allocation per
    step but the new state it returns (or none: ``step(y, out=buffer)``, ``buffer`` not
    ``y``)."""
    samples = len(stages[0][2])

    def factory(equation, dt):
        buffers = {}
        fills = takes_out(equation.sample)      # fluxes that draw into a kept buffer

        def step(y, out=None):
            y = np.asarray(y)
            key = (y.shape, y.dtype)
            if key not in buffers:
                buffers.clear()
                buffers[key] = {"stages": tuple(np.empty(y.shape, y.dtype) for _ in range(2)),
                                "scratch": np.empty(y.shape, y.dtype), "z": [None] * samples}
            held = buffers[key]
            z = held["z"]
            for i in range(samples):
                z[i] = equation.sample(out=z[i]) if fills and z[i] is not None else equation.sample()
            if out is None:
                out = np.empty(y.shape, y.dtype)
            previous = y
            for i, (a, c, weights) in enumerate(stages):
                stage = out if i == len(stages) - 1 else held["stages"][i % 2]
                equation.increment(previous, z, dt, weights=weights, out=stage)
                stage += previous
                if a != 0.0:                                # a y + c stage
                    scratch = np.multiply(y, a, out=held["scratch"])
                    stage *= c
                    stage += scratch
                elif c != 1.0:
                    stage *= c
                previous = stage
            return previous

        return step

    return factory


@add_scheme("euler-maruyama", kind="stochastic", tableau=STOCHASTIC_STAGES["euler-maruyama"])
def euler_maruyama(equation, dt):
    """Euler–Maruyama (Maruyama 1955; Kloeden & Platen, *Numerical Solution of SDEs*, 1992,
    §9.1): ``y + Δt f(y) + √Δt g(y) z``, one noise sample and one evaluation per step.  Weakly
    first order; its deterministic part is forward Euler, unstable for undamped sound at any
    Δt (amplification ``√(1 + (ω Δt)²)``): the baseline, not for long runs without enough
    dissipation at every k.  The one-stage tableau of :data:`STOCHASTIC_STAGES`."""
    return stochastic_stages(STOCHASTIC_STAGES["euler-maruyama"])(equation, dt)


@add_scheme("rk3-stochastic", kind="stochastic", tableau=STOCHASTIC_STAGES["rk3-stochastic"])
def rk3_stochastic(equation, dt):
    """The stochastic third-order Runge–Kutta scheme of Donev, Vanden-Eijnden, Garcia & Bell,
    *On the accuracy of finite-volume schemes for fluctuating hydrodynamics*, Commun. Appl.
    Math. Comput. Sci. 5, 149 (2010), Sec. 3.2: the stages of SSP-RK3 (:func:`~inthydro.integrators.explicit.ssp_rk3`), each
    with the noise ``W_i = W_A + β_i W_B`` of two independent samples per step,
    ``β = ((2√2+√3)/5, (−4√2+3√3)/5, (√2−2√3)/10)``.  The stage weights ``(1/6, 1/6, 2/3)``
    give ``W_A`` weight 1 and ``W_B`` weight 0 (the increment has the variance of one sample)
    while the second sample cancels the leading error of the static structure factor for
    the linearized equations; the deterministic part is SSP-RK3, stable as that one is.
    The three-stage tableau of :data:`STOCHASTIC_STAGES`."""
    return stochastic_stages(STOCHASTIC_STAGES["rk3-stochastic"])(equation, dt)
