"""The Landau–Lifshitz random fluxes of fluctuating hydrodynamics (paper Sec. II D, Eqs. 20–25, with
the one-point covariances of docs/theory/fluctuations.md#fluctuations) as cell noise on the grid.

A random stress ``Σ`` (symmetric) and a random heat current ``Q``, white in space and time,

    ⟨Σ_ab Σ_gn⟩ = 2 k_B T [η (δ_ag δ_bn + δ_an δ_bg − ⅔ δ_ab δ_gn) + ζ δ_ab δ_gn] / (ΔV Δt),
    ⟨Q_a Q_b⟩  = 2 k_B T² κ δ_ab / (ΔV Δt),

with T, η(ρ, T), ζ(ρ, T), κ(ρ, T) at the current state, cell by cell (the paper, below Eq. 44).
This module draws the unit noise and forms ``Σ`` and ``Q`` *per unit* ``1/√Δt`` (the stepper,
which knows Δt, applies that factor: :mod:`inthydro.integrators`); the model turns them into
tendencies with its own derivative (``random_flux_tendency``): the integral model through its
interpolant, so that the noise carries ``i k f̂(k)`` like its dissipative terms and balances
them at every k; the reference through the spectral ``i k``.

The stress is built from ``d(d+1)/2`` unit normals per cell: the symmetric ``S`` with
``S_aa = √2 z_aa``, ``S_ab = S_ba = z_ab`` (``⟨S_ab S_gn⟩ = δ_ag δ_bn + δ_an δ_bg``), its
traceless part ``S̃`` and its trace ``tr S``, independent of ``S̃`` with variance ``2d``:

    Σ = √(2 k_B T η/ΔV) S̃ + √(2 k_B T ζ'/ΔV) (tr S/√(2d)) 1,   ζ' = ζ + η (2/d − ⅔),

which has the covariance above in any d (``ζ' = ζ`` in 3D, ``ζ + η/3`` in 2D, ``ζ + 4η/3`` in
1D, where S̃ = 0).  The heat current takes d more normals per cell (none when isothermal or
κ = 0).

The unit noise is drawn on the transforms' threads by the run's generator of unit normals
(:mod:`.stream`: by default counter-based, the same numbers for any count of threads or
ranks).  Where the models' fused kernels apply (constant η, ζ, κ; the ideal gas or isothermal),
:meth:`RandomFluxes.packed` forms the fluxes in one pass (:mod:`.kernels`); the numpy path
(:meth:`RandomFluxes.fluxes`) is the reference.
"""
from __future__ import annotations

import math
from typing import NamedTuple

import numpy as np

from .._checks import finite_number
from ..models import fused as _fused
from ..models.layout import symmetric_pairs
from ..tableaus import weighted_noise
from . import kernels
from .stream import DEFAULT, unit_normals


class UnitNoiseLayout(NamedTuple):
    """What the unit noise of a model holds: ``pairs`` (the stress's independent components),
    whether it is ``viscous`` and conducts ``heat``, ``stress_size`` and ``components`` —
    ``d(d+1)/2`` unit normals for the stress (when viscous) and ``d`` for Q (when conducting),
    per cell in :class:`RandomFluxes` and per pair of cells in
    :class:`~inthydro.fluctuations.pairs.PairFluxes`."""
    pairs: list
    viscous: bool
    heat: bool
    stress_size: int
    components: int


def unit_noise_layout(model):
    """The :class:`UnitNoiseLayout` of ``model``'s random fluxes."""
    d, tr = model.ndim, model.transport
    pairs, _ = symmetric_pairs(d)
    heat = model.energy and tr.conducting
    stress_size = len(pairs) if tr.viscous else 0
    return UnitNoiseLayout(pairs, tr.viscous, heat, stress_size, stress_size + (d if heat else 0))


class RandomFluxes:
    """The random stress and heat current of ``model`` (an integral or navier-stokes model)
    for Boltzmann's constant ``boltzmann`` in the case's units.

    :meth:`sample` draws the unit noise ``z`` of one evaluation (shape ``(components,
    *grid.shape)``), :meth:`tendency` the model's tendency of ``(Σ, Q)`` built from it at a
    state, per unit ``1/√Δt``.  ``fused``: None forms the fluxes with the fused kernel
    (:mod:`.kernels`) where it applies, False never, True requires it (else a one-line
    ValueError); :attr:`fused` says which runs.  ``generator``: the unit normals' (a name of
    :data:`~.stream.NORMALS`), :attr:`normals`."""

    def __init__(self, model, boltzmann, fused=None, generator=DEFAULT):
        self.model = model
        self.boltzmann = finite_number("boltzmann", boltzmann, above=0)
        (self._pairs, self._viscous, self._heat, self._stress_size,
         self.components) = unit_noise_layout(model)
        self.normals = unit_normals(generator, model.grid.layout,
                                    getattr(model.transforms, "threads", 1))
        if fused and not kernels.applies(model):
            raise kernels.refuse(model)
        self.fused = fused is not False and kernels.applies(model)
        self._diagonal = kernels.diagonal_flags(model.ndim)
        self._buffers = None

    def __repr__(self):
        return f"RandomFluxes({self.model!r}, boltzmann={self.boltzmann!r})"

    def sample(self, rng, out=None):
        """Unit white noise for one evaluation, this process's block ``(components,
        *grid.local_shape)``, drawn with the numpy Generator ``rng`` by :attr:`normals`, into
        ``out`` when given."""
        return self.normals.draw(rng, self.components, out=out)

    def fluxes(self, y, z, scale=1.0):
        """``(v, Σ, Q)`` at state ``y`` for unit noise ``z``, per unit ``1/√Δt`` (times
        ``scale``): Σ of shape ``(d, d, *grid.shape)`` (zero when η = ζ = 0), Q ``(d, *grid.shape)``
        or None.

        With ``S_aa = √2 z_aa``, ``S_ab = z_ab`` and ``t = tr S``: ``Σ_ab = A z_ab`` off the
        diagonal and ``Σ_aa = √2 A z_aa + (B/√(2d) − A/d) t`` on it, ``A = √(2 k_B T η/ΔV)``,
        ``B = √(2 k_B T ζ'/ΔV)`` (module doc), without forming S."""
        model, d = self.model, self.model.ndim
        rho, v, T = model.primitives(y)
        tr, kB, dV = model.transport, self.boltzmann, model.grid.cell_volume
        stress = np.zeros((d, d) + rho.shape)
        if self._viscous:
            eta = tr.eta(rho, T)
            zeta = tr.zeta(rho, T) + eta * (2.0 / d - 2.0 / 3.0)
            kT = (2.0 * kB * scale * scale / dV) * T
            shear = np.sqrt(kT * eta)
            trace = math.sqrt(2.0) * sum(z[n] for n, (a, b) in enumerate(self._pairs) if a == b)
            mixed = (np.sqrt(kT * zeta) / math.sqrt(2.0 * d) - shear / d) * trace
            for n, (a, b) in enumerate(self._pairs):
                if a == b:
                    np.multiply(math.sqrt(2.0) * shear, z[n], out=stress[a, a])
                    stress[a, a] += mixed
                else:
                    np.multiply(shear, z[n], out=stress[a, b])
                    stress[b, a] = stress[a, b]
        heat = None
        if self._heat:
            kappa = tr.kappa(rho, T)
            heat = (np.sqrt((2.0 * kB * scale * scale / dV) * kappa) * T) * z[self._stress_size:]
        return v, stress, heat

    def packed(self, y, z, scale=1.0, weights=None, out=None):
        """``(Σ, Q)`` of :meth:`fluxes`, Σ by its independent components (``(d(d+1)/2,
        *grid.shape)`` in :func:`~inthydro.models.layout.symmetric_pairs` order, None when
        η = ζ = 0) and Q ``(d, *grid.shape)`` or None, for unit noise ``z`` — or, with
        ``weights``, for the noise ``Σ_i w_i z_i`` of the samples ``z = (z_A, z_B, …)`` —
        into the arrays ``out = (Σ, Q)`` when given.  One pass of the fused kernel
        (:mod:`.kernels`) where :attr:`fused`, else the numpy reference."""
        samples = [z] if weights is None else list(z)
        weights = (1.0,) if weights is None else tuple(float(w) for w in weights)
        stress, heat = self._empty() if out is None else out
        if not self.components:
            return stress, heat
        if self.fused and len(samples) <= 2:
            return self._packed_fused(y, samples, weights, scale, stress, heat)
        _, full, q = self.fluxes(y, weighted_noise(samples, weights), scale)
        if stress is not None:
            for n, (a, b) in enumerate(self._pairs):
                np.copyto(stress[n], full[a, b])
        if heat is not None:
            np.copyto(heat, q)
        return stress, heat

    def _empty(self):
        """New arrays for :meth:`packed`'s ``(Σ, Q)`` (None where there is none)."""
        shape, d = self.model.grid.local_shape, self.model.ndim
        return (np.empty((len(self._pairs),) + shape) if self._viscous else None,
                np.empty((d,) + shape) if self._heat else None)

    def _packed_fused(self, y, samples, weights, scale, stress, heat):
        """:meth:`packed` in one pass (:func:`.kernels.random_fluxes`)."""
        model, d = self.model, self.model.ndim
        tr, kB, dV = model.transport, self.boltzmann, model.grid.cell_volume
        per_T = 2.0 * kB * scale * scale / dV
        eta, zeta = tr.viscosity, tr.bulk_viscosity
        none = np.empty((1, 0))
        cv = model.eos.cv if model.energy else 0.0
        T0 = 0.0 if model.energy else model.state.temperature
        flat = lambda a: none if a is None else _fused.flat(a)  # noqa: E731
        zA = _fused.flat(np.ascontiguousarray(samples[0], dtype=np.float64))
        zB = _fused.flat(np.ascontiguousarray(samples[1], dtype=np.float64)) \
            if len(samples) > 1 else none
        threads, points = model.transforms.threads, math.prod(model.grid.local_shape)
        if _fused.parallel(threads, points):
            _fused.threads(threads)
        kernels.random_fluxes.on(threads, points)(
            d, _fused.flat(np.ascontiguousarray(y, dtype=np.float64)), cv, T0, zA, zB,
            weights[0], weights[1] if len(weights) > 1 else 0.0, self._diagonal,
            self._stress_size, per_T, eta, zeta + eta * (2.0 / d - 2.0 / 3.0),
            math.sqrt(per_T * tr.conductivity) if self._heat else 0.0, flat(stress), flat(heat))
        return stress, heat

    def increment(self, y, z, dt, weights=None, out=None):
        """``Δt f(y) + √Δt g(y) z`` in one evaluation of the model's rhs, the random fluxes
        folded into its own (``model.rhs(y, random=(Σ, Q))``): the same as the drift and
        :meth:`tendency` apart, to round-off, with fewer transforms (none more for the
        reference; ``d(d+1)/2 + d`` forward and 1 inverse for the integral model with constant
        coefficients, whose I·Σ joins the viscous force's transform, ``d + 1`` with
        state-dependent ones).
        ``z`` and ``weights`` as in :meth:`packed` (the stage's ``w_A z_A + w_B z_B``); written
        into ``out`` (shape of ``y``, not ``y``) when given.  The fluxes go straight into the
        model's forward batch where it offers one (``model.random_batch()``), else into
        buffers this object keeps."""
        target = self.model.random_batch()
        if target is None:
            if self._buffers is None:
                self._buffers = self._empty()
            target = self._buffers
        stress, heat = self.packed(y, z, 1.0 / math.sqrt(dt), weights, out=target)
        out = self.model.rhs(y, random=(stress, heat), out=out)
        out *= dt
        return out

    def tendency(self, y, z):
        """``d y/dt`` of the random fluxes at state ``y`` for unit noise ``z``, per unit
        ``1/√Δt``: momentum ``∇·Σ``, energy ``∇·(Σ·v) + ∇·Q`` in the model's own conserving
        form (``random_flux_tendency``), nothing for mass."""
        if not self.components:
            return np.zeros_like(y)
        v, stress, heat = self.fluxes(y, z)
        return self.model.random_flux_tendency(v, stress, heat)
