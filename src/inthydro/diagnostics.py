"""Scalar diagnostics of a state, written as time series beside the frames.

``mass, momentum_x…, energy``
    the box integrals ``∫ρ, ∫j, ∫e`` — conserved to round-off by both models (an isothermal
    model has no ``energy``);
``kinetic_energy``
    ``½ ∫ ρ|v|²``;
``enstrophy``
    ``½ ∫ |ω|²`` with ``ω = ∇×v`` formed with the model's own gradient (the interpolant for the
    integral model); 0 in 1D;
``max_mach``, ``min_rho``, ``min_T``
    ``max |v|/c`` (adiabatic sound speed; isothermal when the model is), ``min ρ``, ``min T``
    over the grid.
"""
from __future__ import annotations

import numpy as np

#: name -> (long_name, unit kind), for the writer's metadata
DIAGNOSTICS = {
    "mass": ("box integral of the mass density", "mass"),
    "energy": ("box integral of the total energy density", "energy"),
    "kinetic_energy": ("box integral of the kinetic energy density, 1/2 rho |v|^2", "energy"),
    "enstrophy": ("1/2 box integral of |curl v|^2", "enstrophy"),
    "max_mach": ("maximum Mach number |v|/c", "1"),
    "min_rho": ("minimum mass density", "density"),
    "min_T": ("minimum temperature", "temperature"),
}


def names(axes, energy=True):
    """The diagnostics' names for a grid with ``axes``, in writing order (without ``energy``
    for an isothermal model)."""
    return (["mass"] + [f"momentum_{ax}" for ax in axes] + (["energy"] if energy else [])
            + ["kinetic_energy", "enstrophy", "max_mach", "min_rho", "min_T"])


def vorticity(model, v):
    """``∇×v`` with the model's gradient: shape ``()``-field in 2D, ``(3, …)`` in 3D, None in 1D."""
    d = model.ndim
    if d == 1:
        return None
    D = np.stack([model.gradient(v[b]) for b in range(d)], axis=1)   # D[a, b] = ∂_a v_b
    if d == 2:
        return D[0, 1] - D[1, 0]
    return np.stack([D[1, 2] - D[2, 1], D[2, 0] - D[0, 2], D[0, 1] - D[1, 0]])


def diagnostics(model, y):
    """``{name: value}`` for state ``y`` (see the module doc)."""
    layout = model.grid.layout
    rho, v, T = model.primitives(y)
    dV = model.grid.cell_volume
    speed2 = np.sum(v * v, axis=0)
    out = dict(zip(names(model.grid.axes, model.energy), map(float, model.totals(y))))
    w = vorticity(model, v)
    # over every rank's block on a distributed grid: one sum and one max reduction
    sums = layout.sum(np.array([np.sum(rho * speed2), 0.0 if w is None else np.sum(w * w)]))
    out["kinetic_energy"] = float(0.5 * sums[0] * dV)
    out["enstrophy"] = float(0.5 * sums[1] * dV)
    top = layout.max(np.array([np.max(np.sqrt(speed2) / model.eos.sound_speed(rho, T)),
                               -np.min(rho), -np.min(T)]))
    out["max_mach"] = float(top[0])
    out["min_rho"] = float(-top[1])
    out["min_T"] = float(-top[2])
    return out
