"""The one equation every integrator steps (JAX-CFD's ``ImplicitExplicitODE`` is the model):

    dy = f(y) dt + g(y) √dt z,     f = L y + N(y) where a linear part is split off,

with ``f`` the drift (a model's ``rhs``), the noise ``g(y) z`` of random fluxes drawn from a
random stream (absent in a deterministic run) and ``L`` the linear part about the mean state
(present where an exponential scheme asked for it).  A scheme asks for the parts it needs
(:attr:`~inthydro.integrators.base.Scheme.needs`); a deterministic scheme steps ``f`` alone and
calls the equation as it would call a right-hand side, so a plain function ``rhs(y)`` is also
an equation of the simplest kind for the explicit steppers.

Foundation layer (docs/architecture.md): imports only the tableaus' rule of combination; the
parts themselves (random fluxes, the mean-state linearization) are
handed in by the layers above.
"""
from __future__ import annotations

import inspect
import math

import numpy as np

from ..tableaus import weighted_noise


def takes_out(function):
    """Whether ``function`` accepts an ``out=`` keyword to write its result into."""
    try:
        return "out" in inspect.signature(function).parameters
    except (TypeError, ValueError):
        return False


class Equation:
    """``dy = drift(y) dt + noise(y, z) √dt`` (module doc).

    drift : the right-hand side ``f(y[, out=])`` (a model's ``rhs``)
    fluxes : None (deterministic), or random fluxes (``sample(rng[, out=])``, ``tendency(y, z)``:
        the noise's tendency per unit ``1/√Δt``, ``increment`` where they fold themselves into
        the model's rhs: :class:`~inthydro.fluctuations.noise.RandomFluxes`, ``PairFluxes``)
    rng : the numpy Generator the noise is drawn from, step after step (its state is what a
        restart saves)
    linear : None, or the linear part about the mean state (``linearization(y)``,
        ``rates(y)`` of the rest, ``model``, ``transforms``, ``buffers``:
        :class:`~inthydro.exponential.MeanStateSplit`) that an exponential scheme steps exactly
    """

    def __init__(self, drift, fluxes=None, rng=None, linear=None):
        self.drift = drift
        self.fluxes = fluxes
        self.rng = rng
        self.linear = linear
        self._writes = takes_out(drift)

    def __repr__(self):
        parts = [p for p in ("fluxes", "linear") if getattr(self, p) is not None]
        return f"Equation(drift={self.drift!r}{''.join(f', {p}=…' for p in parts)})"

    def __call__(self, y, out=None):
        """``f(y)``, written into ``out`` when given."""
        if out is None:
            return self.drift(y)
        if self._writes:
            return self.drift(y, out=out)
        np.copyto(out, self.drift(y))
        return out

    def with_linear(self, linear):
        """This equation with the linear part ``linear`` split off (the same drift, fluxes and
        random stream)."""
        return type(self)(self.drift, self.fluxes, self.rng, linear)

    def sample(self, out=None):
        """A unit noise sample of the fluxes, drawn from :attr:`rng` (into ``out`` when
        given)."""
        if out is None:
            return self.fluxes.sample(self.rng)
        return self.fluxes.sample(self.rng, out=out)

    def noise(self, y, z):
        """``g(y) z``: the noise's tendency per unit ``1/√Δt``."""
        return self.fluxes.tendency(y, z)

    def increment(self, y, z, dt, weights=None, out=None):
        """``Δt f(y) + √Δt g(y) z``: in one evaluation of the model's rhs when the fluxes can
        fold themselves into it (``fluxes.increment``, for ``drift`` the model's own rhs), else
        the two apart.  With ``weights``, ``z`` is a sequence of samples and the noise their
        combination ``Σ_i w_i z_i``; written into ``out`` (not ``y``) when given."""
        # None where the fluxes cannot fold themselves in, or where a subclass gives its own
        # sample and noise and has no fluxes
        fused = None if self.fluxes is None else self.fluxes.increment
        if fused is not None and self.drift == self.fluxes.model.rhs:
            return fused(y, z, dt, weights=weights, out=out)
        if weights is not None:
            z = weighted_noise(z, weights)
        result = dt * self.drift(y) + math.sqrt(dt) * self.noise(y, z)
        if out is None:
            return result
        np.copyto(out, result)
        return out
