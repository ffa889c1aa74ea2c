"""Particle initial conditions from a case: positions on a lattice (optionally jittered), and
every field sampled exactly from the case's initial state (:mod:`.sampling`), so that a particle
run starts from the state the grid run starts from (docs/theory/particles.md#particle-codes).

Particles sit at the cell centres of a lattice of spacing ``Δp``, ``x = (i + ½) Δp`` (as PySPH's
examples place them), ``L/Δp`` of them per axis; each carries the volume ``ΔV = Δp^d`` and the mass
``m = ρ ΔV`` of its sampled density.  ``perturbed`` displaces each coordinate by a uniform random
amount in ``[-J/2, J/2) Δp`` (``J`` the jitter) with a fixed seed, and samples the fields at the
displaced positions.
"""
from __future__ import annotations

import math
import os

import numpy as np
import xarray as xr

from .sampling import sample

LAYOUTS = ("lattice", "perturbed")


def grid_dataset(grid, fields, time=0.0):
    """One frame of grid fields (``{name: array in (x, y, z) order}``) laid out as a run's file:
    a Dataset on ``(time, z, y, x)`` with the cell coordinates."""
    axes = grid.axes
    order = tuple(range(grid.ndim - 1, -1, -1))
    data = {name: (("time",) + axes[::-1], np.transpose(np.asarray(v), order)[None])
            for name, v in fields.items()}
    return xr.Dataset(data, coords={"time": [float(time)], **dict(zip(axes, grid.coords))})


def lattice_counts(grid, spacing):
    """Particles per axis of a lattice of ``spacing``, which must divide every box length (to
    1e-9), so that the lattice is periodic like the grid."""
    if not (isinstance(spacing, (int, float)) and math.isfinite(spacing) and spacing > 0):
        raise ValueError(f"spacing={spacing!r}: must be a number > 0")
    counts = []
    for ax, L in zip(grid.axes, grid.length):
        n = L / spacing
        if abs(n - round(n)) > 1e-9 * n or round(n) < 1:
            raise ValueError(f"spacing={spacing!r}: must divide the box length {ax}: {L:.9g} "
                             f"(L/spacing = {n:.9g})")
        counts.append(int(round(n)))
    return counts


#: bytes per particle and column while the particles are made (positions, samples, the Dataset
#: and the writer's copy)
BYTES_MADE = 32


def columns_per_particle(d):
    """Columns per particle in ``d`` dimensions: id, positions, velocities, rho, p, T, m, h."""
    return 2 * d + 6


def check_size(grid, spacing, path=None):
    """Refuse a lattice whose particles do not fit in the memory available, or whose file would
    not fit on the disk of ``path`` — before any particle is made."""
    from ..cases.resources import available_memory, size
    count = math.prod(lattice_counts(grid, spacing))
    need = count * columns_per_particle(grid.ndim) * BYTES_MADE
    have = available_memory()
    if have is not None and need > have:
        raise ValueError(f"spacing={spacing!r}: {count:.3g} particles need about {size(need)} "
                         f"of memory, {size(have)} available")
    if path is not None:
        import shutil
        folder = os.path.dirname(os.path.abspath(os.fspath(path)))
        disk, free = count * columns_per_particle(grid.ndim) * 8, shutil.disk_usage(folder).free
        if disk > free:
            raise ValueError(f"spacing={spacing!r}: {count:.3g} particles make a file of about "
                             f"{size(disk)}; {folder!r} has {size(free)} free")
    return count


def lattice(grid, spacing):
    """Cell-centred lattice positions of spacing ``spacing``, ``(npoints, d)``
    (:func:`lattice_counts` of them per axis)."""
    counts = lattice_counts(grid, spacing)
    axes = [(np.arange(n) + 0.5) * (L / n) for n, L in zip(counts, grid.length)]
    mesh = np.meshgrid(*axes, indexing="ij")
    return np.stack([m.ravel() for m in mesh], axis=1)


def particle_state(run, spacing, layout="lattice", jitter=0.0, seed=0, smoothing_length=None):
    """The particles of ``run`` (a :class:`~inthydro.cases.build.Run`) at ``t = 0``, as a particle
    Dataset: ``id``, positions, velocities, ``rho``, ``p``, ``T``, ``m`` and, when given, ``h``."""
    if layout not in LAYOUTS:
        raise ValueError(f"layout={layout!r}: must be one of {', '.join(LAYOUTS)}")
    if not (0.0 <= jitter < 1.0):
        raise ValueError(f"jitter={jitter!r}: must be >= 0 and < 1 (a fraction of the spacing)")
    if layout == "lattice" and jitter:
        raise ValueError(f"jitter={jitter!r}: needs layout='perturbed'")
    if layout == "perturbed" and not jitter:
        raise ValueError("layout='perturbed': needs a jitter > 0 (a fraction of the spacing)")
    if isinstance(seed, bool) or not isinstance(seed, (int, np.integer)) or seed < 0:
        raise ValueError(f"seed={seed!r}: must be an integer >= 0")
    grid = run.grid
    check_size(grid, spacing)
    pos = lattice(grid, spacing)
    if layout == "perturbed":
        pos = pos + np.random.default_rng(seed).uniform(-0.5, 0.5, pos.shape) * (jitter * spacing)
    fields = run.model.fields(run.state)
    names = ["rho"] + [f"v{ax}" for ax in grid.axes] + ["p", "T"]
    # the SPH limit (docs/theory/particles.md#sph-limits): the particles' mass is σ ΔV, not ρ_SPH ΔV
    mass_density = "sigma" if "sigma" in fields else "rho"
    values = sample(grid_dataset(grid, {n: fields[n] for n in {*names, mass_density}}), pos)
    volume = spacing ** grid.ndim
    out = xr.Dataset({"id": ("particle", np.arange(pos.shape[0]))})
    for a, ax in enumerate(grid.axes):
        out[ax] = ("particle", pos[:, a])
    for name in names:
        out[name] = values[name]
    out["m"] = ("particle", values[mass_density].values * volume)
    if smoothing_length is not None:
        out["h"] = ("particle", np.full(pos.shape[0], float(smoothing_length)))
    out.attrs.update(time=0.0, ndim=grid.ndim, spacing=float(spacing), layout=layout,
                     jitter=float(jitter), seed=int(seed), volume=volume,
                     box_lo=[0.0] * grid.ndim, box_hi=list(grid.length))
    return out
