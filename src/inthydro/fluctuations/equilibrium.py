"""A start in local thermodynamic equilibrium: the fluctuations of ρ, v and T drawn from their
equilibrium distribution (docs/theory/fluctuations.md#fluctuations), so that a fluctuating run need
not wait for its slowest modes to fill up from a uniform state.

Cell by cell, independently, about the local state ``(ρ, v, T)``:

    δρ ~ N(0, ρ k_B T / (c_T² ΔV)),   δv_a ~ N(0, k_B T / (ρ ΔV)),   δT ~ N(0, k_B T² / (ρ c_v ΔV)),

``c_T² = (∂P/∂ρ)_T`` — white in space, so every mode has the covariance ``C`` of
:class:`~inthydro.fluctuations.modes.LinearFluctuations` (``S_AB = ΔV⟨δÂ δB̂*⟩/N``), the
stationary one of the linearized fluctuating equations at every k.
"""
from __future__ import annotations

import numpy as np

from .stream import DEFAULT, unit_normals


def equilibrium_sample(model, y, boltzmann, rng, normals=None):
    """``y`` plus a sample of the local equilibrium fluctuations (module doc), drawn with the
    numpy Generator ``rng`` by ``normals`` (a :class:`~inthydro.fluctuations.stream.Normals`
    of the model's grid; by default the run's default generator), on the modes the model
    evolves (:meth:`~inthydro.models.base.FluidModel.project`).  The totals of ρ and j are
    those of ``y`` (the sample's means are removed); the total energy grows by the
    fluctuations' own, ``≈ (d/2 + 1/2) N k_B T`` for an ideal gas, as it must.  On a
    distributed grid ``y`` is this process's block, and so is the result."""
    grid, eos = model.grid, model.eos
    layout = grid.layout
    if normals is None:
        normals = unit_normals(DEFAULT, layout)
    rho, v, T = model.primitives(y)
    dV, d = grid.cell_volume, model.ndim
    cT2 = eos.dP_drho(rho, T)
    if not layout.all(np.all(cT2 > 0)):
        raise ValueError(f"fluctuations.start='equilibrium': (dP/drho)_T = "
                         f"{layout.min(float(np.min(cT2))):.6g} <= 0 somewhere: no equilibrium "
                         "density fluctuations there")
    z = normals.plain(rng, d + 2)
    drho = np.sqrt(rho * boltzmann * T / (cT2 * dV)) * z[0]
    dv = np.sqrt(boltzmann * T / (rho * dV)) * z[1:d + 1]
    dT = np.sqrt(boltzmann * T * T / (rho * eos.cv * dV)) * z[d + 1] if model.energy else 0.0
    drho -= layout.sum(float(drho.sum())) / grid.size
    out = model.conserved(rho + drho, v + dv, T + dT)
    axes = tuple(range(1, d + 1))
    change = layout.sum((out[1:d + 1] - y[1:d + 1]).sum(axis=axes, keepdims=True)) / grid.size
    out[1:d + 1] -= change
    return model.project(out)
