"""Explicit Runge–Kutta steppers, kept apart from the physics.

Each stepper is a small function of ``(rhs, dt)`` returning ``step(y) -> y_next`` for an
autonomous right-hand side ``rhs(y)`` (JAX-CFD's shape); ``y`` is any array (or object supporting
``+`` and scalar ``*``).  The physics supplies ``rhs``; the stepper never looks inside it.
"""
from __future__ import annotations

import inspect
import math

import numpy as np

from .models.fused import axpy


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
    writes = _takes_out(rhs)
    buffers = {}

    def evaluate(x, k):
        if writes:
            return rhs(x, out=k)
        np.copyto(k, rhs(x))
        return k

    def step(y, out=None):
        if not isinstance(y, np.ndarray):
            k1 = rhs(y)
            k2 = rhs(y + half * k1)
            k3 = rhs(y + half * k2)
            k4 = rhs(y + dt * k3)
            return y + (dt / 6.0) * (k1 + 2.0 * (k2 + k3) + k4)
        key = (y.shape, y.dtype)
        if key not in buffers:
            buffers.clear()
            buffers[key] = tuple(np.empty(y.shape, y.dtype) for _ in range(3))
        x, total, k = buffers[key]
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


def _takes_out(rhs):
    """Whether ``rhs`` accepts an ``out=`` keyword to write its result into."""
    try:
        return "out" in inspect.signature(rhs).parameters
    except (TypeError, ValueError):
        return False


def ssp_rk3(rhs, dt):
    """Third-order strong-stability-preserving Runge–Kutta, Shu & Osher (J. Comput. Phys. 77,
    439, 1988), Eq. 2.18; Gottlieb, Shu & Tadmor (SIAM Rev. 43, 89, 2001): three evaluations."""

    def step(y):
        y1 = y + dt * rhs(y)
        y2 = 0.75 * y + 0.25 * (y1 + dt * rhs(y1))
        return (1.0 / 3.0) * y + (2.0 / 3.0) * (y2 + dt * rhs(y2))

    return step


class StochasticEquation:
    """``dy = drift(y) dt + noise(y, z) √dt`` with unit white noise ``z``: what a stochastic
    stepper integrates.  ``drift`` is a right-hand side (a model's ``rhs``), ``fluxes`` a
    :class:`~inthydro.fluctuations.noise.RandomFluxes` (``sample(rng)``, ``tendency(y, z)``:
    the noise's tendency per unit ``1/√Δt``), ``rng`` the numpy Generator the noise is drawn
    from, step after step (its state is what a restart saves)."""

    def __init__(self, drift, fluxes, rng):
        self.drift = drift
        self.fluxes = fluxes
        self.rng = rng

    def sample(self, out=None):
        """A unit noise sample of the fluxes, drawn from :attr:`rng` (into ``out`` when
        given)."""
        if out is None:
            return self.fluxes.sample(self.rng)
        return self.fluxes.sample(self.rng, out=out)

    def noise(self, y, z):
        return self.fluxes.tendency(y, z)

    def increment(self, y, z, dt, weights=None, out=None):
        """``Δt f(y) + √Δt g(y) z``: in one evaluation of the model's rhs when the fluxes can
        fold themselves into it (``fluxes.increment``, for ``drift`` the model's own rhs), else
        the two apart.  With ``weights``, ``z`` is a sequence of samples and the noise their
        combination ``Σ_i w_i z_i``; written into ``out`` (not ``y``) when given."""
        fused = getattr(self.fluxes, "increment", None)
        if fused is not None and self.drift == self.fluxes.model.rhs:
            return fused(y, z, dt, weights=weights, out=out)
        if weights is not None:
            z = weighted_noise(z, weights)
        result = dt * self.drift(y) + math.sqrt(dt) * self.noise(y, z)
        if out is None:
            return result
        np.copyto(out, result)
        return out


def weighted_noise(samples, weights):
    """``Σ_i w_i z_i``, the noise of a stochastic stage from the step's samples (a weight of 1
    on the first takes it as it is)."""
    noise = samples[0] if weights[0] == 1.0 else weights[0] * samples[0]
    for w, sample in zip(weights[1:], samples[1:]):
        noise = noise + w * sample
    return noise


def stochastic_stages(stages):
    """The stepper ``(equation, dt) -> step`` of a stochastic Runge–Kutta tableau in Shu–Osher
    form: from ``y_0 = y``, stage i is ``y_i = a_i y + c_i (y_{i−1} + Δt f(y_{i−1}) + √Δt
    g(y_{i−1}) (w_i · z))`` for ``stages[i] = (a_i, c_i, w_i)``, with ``z = (z_A[, z_B])`` the
    step's independent unit noise samples (as many as ``w_i`` has entries), and each stage's
    increment one evaluation (:meth:`StochasticEquation.increment`, which takes the samples and
    ``w_i`` and forms the noise itself).

    ``step(y, out=None)`` keeps its noise samples, two stage buffers and one scratch array
    from one call to the next and writes each increment into its buffer: no allocation per
    step but the new state it returns (or none: ``step(y, out=buffer)``, ``buffer`` not
    ``y``)."""
    samples = len(stages[0][2])

    def factory(equation, dt):
        buffers = {}
        fills = _takes_out(equation.sample)      # fluxes that draw into a kept buffer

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


#: the weights of the second noise sample in the three stages (Donev et al. 2010, Sec. 3.2)
RK3_BETAS = ((2.0 * math.sqrt(2.0) + math.sqrt(3.0)) / 5.0,
             (-4.0 * math.sqrt(2.0) + 3.0 * math.sqrt(3.0)) / 5.0,
             (math.sqrt(2.0) - 2.0 * math.sqrt(3.0)) / 10.0)

#: The stochastic steppers as tableaus (:func:`stochastic_stages`): ``(a_i, c_i, w_i)`` per stage.
#: :mod:`inthydro.fluctuations.modes` propagates the same data to predict their Δt bias.
STOCHASTIC_STAGES = {
    "euler-maruyama": ((0.0, 1.0, (1.0,)),),
    "rk3-stochastic": ((0.0, 1.0, (1.0, RK3_BETAS[0])),
                       (0.75, 0.25, (1.0, RK3_BETAS[1])),
                       (1.0 / 3.0, 2.0 / 3.0, (1.0, RK3_BETAS[2]))),
}


def euler_maruyama(equation, dt):
    """Euler–Maruyama (Maruyama 1955; Kloeden & Platen, *Numerical Solution of SDEs*, 1992,
    §9.1): ``y + Δt f(y) + √Δt g(y) z``, one noise sample and one evaluation per step.  Weakly
    first order; its deterministic part is forward Euler, unstable for undamped sound at any
    Δt (amplification ``√(1 + (ω Δt)²)``): the baseline, not for long runs without enough
    dissipation at every k.  The one-stage tableau of :data:`STOCHASTIC_STAGES`."""
    return stochastic_stages(STOCHASTIC_STAGES["euler-maruyama"])(equation, dt)


def rk3_stochastic(equation, dt):
    """The stochastic third-order Runge–Kutta scheme of Donev, Vanden-Eijnden, Garcia & Bell,
    *On the accuracy of finite-volume schemes for fluctuating hydrodynamics*, Commun. Appl.
    Math. Comput. Sci. 5, 149 (2010), Sec. 3.2: the stages of SSP-RK3 (:func:`ssp_rk3`), each
    with the noise ``W_i = W_A + β_i W_B`` of two independent samples per step,
    ``β = ((2√2+√3)/5, (−4√2+3√3)/5, (√2−2√3)/10)``.  The stage weights ``(1/6, 1/6, 2/3)``
    give ``W_A`` weight 1 and ``W_B`` weight 0 (the increment has the variance of one sample)
    while the second sample cancels the leading error of the static structure factor for
    the linearized equations; the deterministic part is SSP-RK3, stable as that one is.
    The three-stage tableau of :data:`STOCHASTIC_STAGES`."""
    return stochastic_stages(STOCHASTIC_STAGES["rk3-stochastic"])(equation, dt)


def ornstein_uhlenbeck(equation, dt):
    """The exact per-mode exponential update of the fluctuating equations linearized about a
    uniform state at rest (Gillespie, Phys. Rev. E 54, 2084, 1996): static and dynamic
    statistics exact for any Δt; the physics of it lives in
    :func:`inthydro.fluctuations.exact.ornstein_uhlenbeck`, which this names in the registry."""
    from .fluctuations.exact import ornstein_uhlenbeck as exact

    return exact(equation, dt)


def etdrk4(equation, dt):
    """ETDRK4 (Cox & Matthews 2002) for a :class:`~inthydro.exponential.SplitEquation`: the
    linear part about the mean state exact (:func:`inthydro.exponential.etdrk4`)."""
    from .exponential import etdrk4 as stepper

    return stepper(equation, dt)


def integrating_factor_rk4(equation, dt):
    """Lawson's integrating-factor RK4 (1967) for a :class:`~inthydro.exponential.SplitEquation`
    (:func:`inthydro.exponential.integrating_factor_rk4`)."""
    from .exponential import integrating_factor_rk4 as stepper

    return stepper(equation, dt)


STEPPERS = {"rk4": classic_rk4, "ssp-rk3": ssp_rk3}
#: steppers of a :class:`~inthydro.exponential.SplitEquation` (the linear part about the mean
#: state exact, docs/theory.md §15): ``(equation, dt) -> step``
EXPONENTIAL_STEPPERS = {"etdrk4": etdrk4, "if-rk4": integrating_factor_rk4}
#: steppers of a :class:`StochasticEquation` (a fluctuating run): ``(equation, dt) -> step``
STOCHASTIC_STEPPERS = {"euler-maruyama": euler_maruyama, "rk3-stochastic": rk3_stochastic,
                       "ornstein-uhlenbeck": ornstein_uhlenbeck}
INTEGRATORS = (*STEPPERS, *EXPONENTIAL_STEPPERS, *STOCHASTIC_STEPPERS)


def stepper_named(name):
    """The stepper factory called ``name``: ``rk4`` or ``ssp-rk3``, ``(rhs, dt) -> step``;
    ``etdrk4`` or ``if-rk4``, ``(equation, dt) -> step`` for a split equation
    (:data:`EXPONENTIAL_STEPPERS`); ``euler-maruyama`` or ``rk3-stochastic``,
    ``(equation, dt) -> step`` (:data:`STOCHASTIC_STEPPERS`)."""
    if name in STEPPERS:
        return STEPPERS[name]
    if name in EXPONENTIAL_STEPPERS:
        return EXPONENTIAL_STEPPERS[name]
    if name in STOCHASTIC_STEPPERS:
        return STOCHASTIC_STEPPERS[name]
    raise ValueError(f"integrator={name!r}: must be one of {', '.join(INTEGRATORS)}")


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
