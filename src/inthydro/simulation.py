"""Marching a model in time: a stepper, a step size (fixed or from a CFL number), landing exactly
on requested times, and a check of every new state.

The physics stays in the model (``rhs``, ``rates``, ``bad_state``); the steppers stay in
:mod:`inthydro.integrators`, whose registry says what each needs; this module only joins them.
"""
from __future__ import annotations

import math

from .integrators.base import next_step
from .integrators.registry import names, scheme


class RunFailure(RuntimeError):
    """The state left the physical domain (ρ ≤ 0, T ≤ 0 or a non-finite value).

    ``time``, ``step`` and ``state`` are those of the last good state, from which the run can be
    inspected or written out."""

    def __init__(self, message, time, step, state):
        super().__init__(message)
        self.time = time
        self.step = step
        self.state = state


class Simulation:
    """Advance ``model`` with ``integrator`` and either a fixed ``dt`` or
    ``dt = cfl / max(model.rates(y))`` recomputed every step.

    Every integrator steps one :class:`~inthydro.integrators.equation.Equation`, with the parts
    its scheme needs (:meth:`~inthydro.integrators.base.Scheme.equation`).  A deterministic
    integrator (``rk4``, ``ssp-rk3``, ``ssp-rk43``) takes no ``noise``; a stochastic one
    (``euler-maruyama``, ``rk3-stochastic``, ``ornstein-uhlenbeck``) needs it: the run's
    equation with its random fluxes, whose drift is ``model.rhs``.  Each refuses
    the other kind of run: a deterministic scheme would drop the noise, and a stochastic one
    without noise is a deterministic scheme under another name (Euler–Maruyama's forward Euler
    is unstable for sound).

    An exponential integrator (``etdrk4``, ``if-rk4``) steps the model's equation with its
    linear part about the mean state split off (:class:`~inthydro.exponential.MeanStateSplit`)
    and exact, so its ``cfl`` step comes from the rates of the rest alone
    (:meth:`~inthydro.exponential.MeanStateSplit.rates`: advection less the mean flow, departures
    of c, ν, χ from the mean state's), rounded down to the ladder
    :func:`~inthydro.exponential.ladder` so that a run's steps repeat.

    What to step (:attr:`equation`), how to limit the step and how many made steps to keep, the
    integrator's registered :class:`~inthydro.integrators.base.Scheme` says (:attr:`scheme`)."""

    def __init__(self, model, integrator="rk4", dt=None, cfl=None, noise=None):
        self.scheme = found = scheme(integrator)
        if (dt is None) == (cfl is None):
            raise ValueError(f"dt={dt!r}, cfl={cfl!r}: give exactly one of dt and cfl")
        if found.stochastic and noise is None:
            raise ValueError(f"integrator={integrator!r}: a stochastic integrator needs "
                             "fluctuations (fluctuations.enabled = true)")
        if noise is not None and not found.stochastic:
            raise ValueError(f"integrator={integrator!r}: a deterministic integrator cannot "
                             "integrate fluctuations; use one of "
                             f"{', '.join(names('stochastic'))}")
        self.noise = noise
        self.equation = found.equation(model, noise)
        self.model = model
        self.integrator = integrator
        self.dt = dt
        self.cfl = cfl
        self._steps = {}

    def dt_limit(self, y):
        """The step size allowed at state ``y``."""
        if self.dt is not None:
            return self.dt
        return self.scheme.cfl_step(self.equation, self.model, y, self.cfl)

    def _stepper(self, h):
        # a scheme with costly steps (kept_steps: the exponential ones) keeps the latest used
        kept = self.scheme.kept_steps
        step = self._steps.get(h)
        if step is None and kept is not None:
            # a landing step within round-off of a made one reuses its coefficients (making them
            # costs more than a step); the difference, below 1e-12 h, is round-off of the step
            for made in self._steps:
                if abs(made - h) <= 1e-12 * made:
                    h, step = made, self._steps[made]
                    break
        if step is not None:
            if kept is not None:       # the latest used last: the least recently used goes first
                self._steps[h] = self._steps.pop(h)
            return step
        if kept is not None:
            while len(self._steps) >= kept:
                self._steps.pop(next(iter(self._steps)))
        elif len(self._steps) > 8:  # adaptive steps rarely repeat: keep only a few
            self._steps.clear()
        step = self._steps[h] = self.scheme.make(self.equation, h)
        return step

    def advance(self, y, t, target, step=0, on_step=None):
        """March ``y`` from time ``t`` to exactly ``target``; return ``(y, step)``.

        ``step`` counts steps across calls; ``on_step(y, t, step, h)`` is called after each.
        A model with a once-a-step operation (``model.remap_interval``) is stepped to each
        multiple of that interval exactly and remapped there (:func:`next_remap`).
        Raises :class:`RunFailure` with the last good state when a step yields a bad one."""
        every = getattr(self.model, "remap_interval", None)
        while t < target:
            limit = self.dt_limit(y)
            if math.isinf(limit):  # nothing moves: no flow, no sound, no diffusion
                limit = target - t
            if not (math.isfinite(limit) and limit > 0):
                raise RunFailure(f"t={t:.9g}, step {step}: time step {limit!r} is not a positive "
                                 "number", t, step, y)
            remap_at = None if every is None else next_remap(t, every)
            end = target if remap_at is None else min(target, remap_at)
            h, lands = next_step(t, end, limit)
            y_new = self._stepper(h)(y)
            if lands and end == remap_at:
                y_new = self.model.remap(y_new)
            bad = self.model.bad_state(y_new)
            t_new = end if lands else t + h
            if bad is not None:
                what, index = bad
                raise RunFailure(f"t={t_new:.9g}, step {step + 1}: non-physical state, {what} at "
                                 f"{self.model.grid.describe_point(index)}; last good state at "
                                 f"t={t:.9g}, step {step}", t, step, y)
            y, t, step = y_new, t_new, step + 1
            if on_step is not None:
                on_step(y, t, step, h)
        return y, step


def next_remap(t, every):
    """The first multiple ``n * every`` after ``t`` (n ≥ 1; a ``t`` within 1e-12 of a step of a
    multiple is on it): where a model's once-a-step operation is applied next."""
    n = math.floor(t / every * (1.0 + 1e-12) + 1e-12) + 1
    return n * every


def listed_times(t_end, times):
    """The frames of ``[output] times``: ``0``, each listed time up to ``t_end``, and ``t_end``,
    each once — exactly those numbers, since a run lands exactly on its output times.  Times
    after ``t_end`` are a later run's (a restart to a later ``t_end`` writes them)."""
    return [0.0] + [float(t) for t in times if 0 < t < t_end] + [t_end]


def output_times(t_end, every):
    """``0, every, 2 every, …`` (each ``k * every``, no accumulated round-off) and ``t_end``."""
    n = int(math.floor(t_end / every * (1.0 + 1e-12)))
    times = [k * every for k in range(n + 1)]
    if t_end - times[-1] > 1e-9 * every:
        times.append(t_end)
    else:
        times[-1] = t_end
    return times
