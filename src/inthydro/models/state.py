"""The layout of a model's state: the one place that knows which conserved densities it holds.

With the energy equation (the default) the state is ``y = (ρ, j, e)``, shape ``(d+2, *grid.shape)``:
the mass density, the momentum density ``j = ρv`` (d components) and the total energy density
``e = ρ|v|²/2 + u(ρ, T)`` — the conserved densities of Eqs. 7–12
(docs/theory/interpolant.md#notation).  An *isothermal* model (``[model] energy = false``) has no
energy equation: ``y = (ρ, j)``, shape ``(d+1, *grid.shape)``, T held at ``T0`` everywhere, the
pressure ``P(ρ, T0)`` (:class:`~inthydro.fluid.eos.Isothermal`), η and ζ at T0 and no heat current
(:meth:`~inthydro.fluid.Transport.isothermal`).
"""
from __future__ import annotations

import numpy as np

from .._checks import finite_number
from ..fluid.eos import Isothermal
from .layout import dot


class StateLayout:
    """The components of a state with ``ndim`` momentum components, with an energy equation
    (``temperature=None``) or isothermal at ``temperature``."""

    def __init__(self, ndim, temperature=None):
        self.ndim = ndim
        self.energy = temperature is None
        self.temperature = None if self.energy else finite_number("temperature", temperature,
                                                                  above=0)
        #: the number of conserved fields, ``d + 2`` or ``d + 1``
        self.size = ndim + 2 if self.energy else ndim + 1
        #: the index of e in the state (None when isothermal)
        self.energy_index = ndim + 1 if self.energy else None

    def __repr__(self):
        return f"StateLayout({self.ndim}, temperature={self.temperature})"

    def names(self, axes):
        """The components' names: ``rho, jx…`` and ``e`` when there is an energy equation."""
        return ["rho"] + [f"j{ax}" for ax in axes] + (["e"] if self.energy else [])

    def fluid(self, eos, transport):
        """The equation of state and transport the model evolves: as given with the energy
        equation, else held at the fixed temperature."""
        if self.energy:
            return eos, transport
        if not isinstance(eos, Isothermal):
            eos = Isothermal(eos, self.temperature)
        return eos, transport.isothermal(self.temperature)

    def energy_of(self, y):
        """The total energy density of ``y``, None when isothermal."""
        return y[self.ndim + 1] if self.energy else None

    def velocity_and_temperature(self, eos, y, v=None, T=None):
        """``v = j/ρ`` and T of state ``y`` — ``T(ρ, u)`` with ``u = e − ½ j·v``, or T0 — written
        into ``v`` and ``T`` when given: the one inverse of :meth:`conserved`."""
        d = self.ndim
        rho, j = y[0], y[1:d + 1]
        v = np.divide(j, rho, out=v)
        if self.energy:
            temperature = eos.temperature(rho, y[d + 1] - 0.5 * dot(j, v))
        else:
            temperature = self.temperature
        if T is None:
            return v, temperature if self.energy else np.full(rho.shape, temperature)
        T[...] = temperature
        return v, T

    def conserved(self, eos, rho, v, T):
        """``(ρ, j[, e])`` stacked, from primitives (T is not used when isothermal)."""
        parts = [rho[None], rho * v]
        if self.energy:
            parts.append((0.5 * rho * np.sum(v * v, axis=0) + eos.internal_energy(rho, T))[None])
        return np.concatenate(parts)
