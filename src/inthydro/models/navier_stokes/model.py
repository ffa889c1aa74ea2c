"""The reference: compressible Navier–Stokes–Fourier equations, Eqs. 7–9, in flux form, solved
pseudo-spectrally (docs/theory/laws.md#reference).

    ∂ρ/∂t = −∇·j,   ∂j/∂t = −∇·(j v + P 1 − Π),   ∂e/∂t = −∇·[(e + P) v − Π·v − κ∇T]

with ``Π_ab = η (∂_a v_b + ∂_b v_a − ⅔ δ_ab ∇·v) + ζ δ_ab ∇·v`` (Eq. 17) and ``J = −κ∇T`` (Eq. 19).
An isothermal model (``isothermal = T0``) drops the energy equation: ``(ρ, j)`` with
``P = P(ρ, T0)`` and η, ζ at T0.  This is the limit ``r0 → 0`` that the integral laws approach as ``O(r0²)`` (Eq. 6).  It is a
separate code path: it shares the grid and the FFT transforms with the integral model and nothing
else — its derivatives are the exact spectral ``i k`` (0 at the Nyquist entry of an even axis),
built here from the grid's wavenumbers, not by the interpolant.

Fluxes are formed on the grid and differentiated in spectral space, so the discrete totals of
ρ, j and e are conserved exactly (the ``k = 0`` mode of a divergence is zero).  Π is formed from
the strain rate ``E_ab = (∂_a v_b + ∂_b v_a)/2`` alone, and a constant κ's ``∇·(κ∇T)`` is
``−κ k² T̂`` in spectral space (its ``k = 0`` mode is zero as well): neither needs the whole of
∇v or ∇T on the grid.
"""
from __future__ import annotations

import math

import numpy as np

from ...fft import make_transforms
from ...fluid.eos import IdealGas
from .. import fused as _fused
from . import fused as _kernels
from ..base import FluidModel
from ..layout import Slots, dot, slabs, symmetric_index, symmetric_pairs, tensor_dot_vector
from ..state import StateLayout


class NavierStokesModel(FluidModel):
    """Right-hand side of Eqs. 7–9 for the conserved state ``(ρ, j, e)`` (Eqs. 7–8 for
    ``(ρ, j)`` when isothermal).

    Parameters
    ----------
    grid : :class:`~inthydro.Grid`
    eos, transport : as for the integral model (any ``eos.pressure``; η, ζ, κ may depend on ρ and T)
    transforms : shared :class:`~inthydro.fft.Transforms` (else made for ``backend``)
    dealias : apply the 2/3 rule (:attr:`Grid.dealias_mask`) to every derivative, which also
        projects each tendency on the kept modes.
    isothermal : None, or the fixed temperature T0 of a model without an energy equation
        (as for the integral model, :class:`~.state.StateLayout`)
    multiplier : the derivative's ``i m(k)`` (``(d, *spectral_shape)``, real ``m`` odd in k);
        None, the grid's spectral ``i k``.  The interpolant's (``Interpolant.multiplier``) makes
        these fluxes' divergences interpolated, ``∂_t q = −I·F(q)``: the flux-form control of
        analysis/finite_amplitude.py, not a model of its own

    Every tendency is on the modes the model evolves (:meth:`project`): its spectrum has no
    Nyquist entry of an even axis (docs/theory/laws.md#nyquist).

    FFT count per evaluation, d dimensions, viscous and conducting: forward ``2d + 1`` (j, v, T)
    plus ``d(d+1)/2 + d`` (the symmetric momentum flux, the energy flux), inverse ``d(d+1)/2``
    (the strain rate ``E_ab = (∂_a v_b + ∂_b v_a)/2``: Π needs no more of ∇v) plus ``d + 2``
    (the tendency) — 10 + 7 in 2D, 16 + 11 in 3D.  A constant κ takes the heat term
    ``κ∇²T = −κ k² T̂`` in spectral space; a κ(ρ, T) transforms ∇T back (``+d`` inverse) and
    puts ``−κ∇T`` in the energy flux.  Zero viscosity drops v̂ and E (``-d`` forward,
    ``-d(d+1)/2`` inverse); zero conductivity drops T̂.  Isothermal: no energy flux, no T̂:
    forward ``2d + d(d+1)/2`` (j, v, the momentum flux), inverse ``d(d+1)/2 + d + 1`` — 7 + 6
    in 2D, 12 + 10 in 3D.
    """

    def __init__(self, grid, eos, transport, transforms=None, backend=None, dealias=False,
                 isothermal=None, fused=None, multiplier=None):
        if transforms is None:
            transforms = make_transforms(grid.shape, backend, layout=grid.layout)
        self.grid = grid
        self._state = StateLayout(grid.ndim, isothermal)
        eos, transport = self._state.fluid(eos, transport)
        self.eos = eos
        self.transport = transport
        self.transforms = transforms
        self.dealias = bool(dealias)
        ik = grid.gradient_multiplier(self.dealias) if multiplier is None else multiplier
        self._ik = ik
        #: the wavevector ``k`` of the spectral derivative, 0 at the Nyquist entry of an even
        #: axis (and outside the 2/3 band when dealiased): ``(d, *spectral_shape)``
        self.wavevectors = ik.imag
        self.max_wavenumber = float(np.sqrt(grid.layout.max(
            float(np.max(np.sum(np.abs(ik) ** 2, axis=0))))))
        d = grid.ndim
        self._viscous = transport.viscous
        self._heat = self._state.energy and transport.conducting
        #: the heat term in spectral space, ``−κ k² T̂`` (a constant κ), kept beside the mass
        #: tendency; else ``−κ∇T`` joins the energy flux
        self._spectral_heat = self._heat and transport.kappa_law.constant
        self._pairs = [(a, b) for a in range(d) for b in range(a, d)]   # symmetric flux entries
        first, fluxes, deriv = self.batches(d, transport, self._state.energy)
        self._first, self._fluxes, self._deriv = first, fluxes, deriv
        # the transforms' own buffers; "first" and "fluxes" may be the same batch shape, so the
        # spectra of the first are used up before the fluxes are transformed
        self._bufs = {"first": transforms.workspace("forward", (first.size,)),
                      "fluxes": transforms.workspace("forward", (fluxes.size,)),
                      "deriv": transforms.workspace("inverse", (max(deriv.size, 1),))[::-1],
                      "tendency": transforms.workspace("inverse", (self._state.size,))}
        self._index = {}
        for n, (a, b) in enumerate(self._pairs):
            self._index[a, b] = self._index[b, a] = n
        self._slabs = slabs(grid.local_shape)
        self._spectral_slabs = slabs(grid.local_spectral_shape)
        #: −i k·ĵ (Eq. 7) and, with a constant κ, −κ k² T̂ (Eq. 9), kept apart until the
        #: tendency is assembled: the batch of E (and ∇T) may share the tendency's workspace
        #: (2D, isothermal and viscous: d(d+1)/2 = d + 1 fields)
        self._mass = np.empty((1 + self._spectral_heat,) + grid.local_spectral_shape,
                              dtype=complex)
        self._kernel = self._fused_kernel(fused)
        #: ``κ Σ_a (i k_a)² = −κ k²``, the numpy path's heat multiplier, made on its first use
        #: (the fused kernels form it point by point)
        self._heat_multiplier = None

    def _fused_kernel(self, fused):
        """The arguments of the fused kernels (:mod:`.fused`), or None (the numpy path).
        ``fused``: None uses them where they apply (numba installed, constant η, ζ, κ, the
        ideal gas or an isothermal fluid whose pressure terms are ``c ρ + offset``); False
        never; True requires them."""
        terms = _fused.pressure_terms(
            self, fused, also=not self.energy or type(self.eos) is IdealGas,
            needs="; with the energy equation, the ideal gas")
        if terms is None:
            return None
        tr, first = self.transport, self._first
        index = symmetric_index(self.ndim)
        threads, points = self.transforms.threads, math.prod(self.grid.local_shape)
        return {"parallel": _fused.parallel(threads, points),
                "fill": _fused.fill.on(threads, points),
                "spectral": _kernels.ns_spectral.on(threads, points),
                "flux": _kernels.ns_flux.on(threads, points),
                "divergence": _kernels.ns_divergence.on(threads, points),
                "k": np.ascontiguousarray(self.wavevectors).reshape(self.ndim, -1),
                "first": _kernels.First(first.start("j"), first.start("v"), first.start("T")),
                # the batches the kernels read and write, as (components, points), once
                "flat": {"fin": _fused.flat(self._bufs["first"][0]),
                         "fout": _fused.flat(self._bufs["first"][1]),
                         "dout": _fused.flat(self._bufs["deriv"][1]),
                         "xin": _fused.flat(self._bufs["fluxes"][0]),
                         "xout": _fused.flat(self._bufs["fluxes"][1]),
                         "tendency": _fused.flat(self._bufs["tendency"][0]),
                         "mass": _fused.flat(self._mass)},
                "strain": self._deriv.start("E"),
                "energy": self._fluxes.start("energy"), "index": index,
                # the inverses' 1/N, folded into the products (no scaling pass of their own)
                "scale": 1.0 / self.grid.size,
                "padded": _fused.padded(self._bufs["deriv"][0], self._bufs["deriv"][1]),
                "gas": _kernels.Gas(self.eos.cv if self.energy else 0.0,
                                    0.0 if self.energy else self.state.temperature),
                "pressure": terms,
                "transport": _fused.Transport(tr.viscosity, tr.bulk_viscosity, tr.conductivity),
                "kappa": tr.conductivity,
                "none": (np.empty((1, 0)), np.empty((1, 0))),     # no random fluxes
                # :func:`.fused.fill`'s slots: j, and v, T where the batch has them
                "fill_slots": _fused.Fields(rho=-1, v=first.start("v"), j=first.start("j"), e=-1,
                                            T=first.start("T")),
                "cv": self.eos.cv if self.energy else 0.0,
                # the rows of a full (d², points) random stress (the kernel's sindex)
                "full": np.arange(self.ndim ** 2).reshape(self.ndim, self.ndim)}

    @staticmethod
    def batches(d, transport, energy=True):
        """The fields transformed per evaluation, without allocating them: ``(first, fluxes,
        derivatives)`` (:class:`~inthydro.models.layout.Slots`): j (and v, T as the transport
        needs them) forward, the fluxes forward, the strain rate ``E`` by its independent
        components (:func:`~.layout.symmetric_pairs`) and, for a κ(ρ, T), ∇T inverse;
        ``energy = False`` (the isothermal model): no T, no energy flux."""
        first, fluxes, deriv = Slots(), Slots(), Slots()
        first.add("j", d)
        if transport.viscous:
            first.add("v", d)
            deriv.add("E", d * (d + 1) // 2)
        if energy and transport.conducting:
            first.add("T")
            if not transport.kappa_law.constant:
                deriv.add("DT", d)
        fluxes.add("mom", d * (d + 1) // 2)
        if energy:
            fluxes.add("energy", d)
        return first, fluxes, deriv

    @classmethod
    def batch_fields(cls, d, transport, energy=True):
        """Fields in the transforms' workspaces (each a real array and its half spectrum):
        batches of the same size and direction share one."""
        first, fluxes, deriv = cls.batches(d, transport, energy)
        workspaces = {("forward", first.size), ("forward", fluxes.size),
                      ("inverse", max(deriv.size, 1)), ("inverse", d + 2 if energy else d + 1)}
        return sum(n for _, n in workspaces)

    def __repr__(self):
        return (f"NavierStokesModel({self.grid!r}, {self.eos!r}, {self.transport!r}, "
                f"dealias={self.dealias})")

    def gradient(self, a):
        """The model's gradient of a scalar field: the spectral ``∇a`` (masked when dealiased)."""
        return self.transforms.inverse(self._ik * self.transforms.forward(a))

    def fft_count(self):
        """``{"forward": n, "inverse": m}`` transforms per :meth:`rhs` call (see the class doc)."""
        return {"forward": self._first.size + self._fluxes.size,
                "inverse": self._deriv.size + self.state.size}

    def rhs(self, y, random=None, out=None):
        """Eqs. 7–9 at state ``y``; returns a new array of the same shape, or writes into
        ``out`` (of that shape, not ``y``) and returns it.

        ``random = (Σ, Q)``, a random stress (symmetric, ``(d, d, *shape)``, or its independent
        components, ``(d(d+1)/2, *shape)`` in :func:`~.layout.symmetric_pairs` order, or None) and
        heat current (``(d, *shape)`` or None), adds them to the viscous stress and the heat current
        in the fluxes (``∂_t j = … + ∇·Σ``, ``∂_t e = … + ∇·(Σ·v + Q)``,
        docs/theory/fluctuations.md#fluctuations): the same as
        ``rhs(y) + random_flux_tendency(v, Σ, Q)``, without a transform more.

        Pointwise work runs slab by slab along the first axis (cache-sized): fields, then their
        derivatives, then the fluxes, then the tendency's divergence; with the fused kernels
        (:attr:`fused`, with or without random fluxes) the last three are one pass each."""
        F = self.transforms
        kernel = self._kernel
        if kernel is not None:
            if kernel["parallel"]:
                _fused.threads(F.threads)
            y = np.ascontiguousarray(y, dtype=np.float64)
            stress, heat = kernel["none"]
            sindex = kernel["index"]
            if random is not None and random[0] is not None:     # they join the fluxes (docs/theory/fluctuations.md#fluctuations)
                stress = np.ascontiguousarray(random[0], dtype=np.float64)
                if stress.ndim == self.grid.ndim + 1:     # independent components
                    stress = _fused.flat(stress)
                else:
                    stress = stress.reshape(self.ndim * self.ndim, -1)
                    sindex = kernel["full"]
            if random is not None:
                if random[1] is not None and self.energy:
                    heat = _fused.flat(np.ascontiguousarray(random[1], dtype=np.float64))
        fin, fout = self._bufs["first"]
        if kernel is not None:          # j, v, T in one pass (:func:`.fused.fill`)
            flat, y_flat = kernel["flat"], _fused.flat(y)
            kernel["fill"](self.ndim, y_flat, flat["fin"], kernel["fill_slots"], kernel["cv"])
        else:
            for sl in self._slabs:
                self._fill(y, sl)
        F.forward(fin, out=fout)
        din, dout = self._bufs["deriv"]
        if kernel is not None:
            kernel["spectral"](self.ndim, kernel["k"], flat["fout"], flat["dout"], flat["mass"],
                               kernel["first"], kernel["strain"], kernel["kappa"],
                               kernel["scale"])
        else:
            for sl in self._spectral_slabs:
                self._differentiate(sl)
        if self._deriv.size:
            F.inverse(dout, out=din, normalized=kernel is None)
        xin, xout = self._bufs["fluxes"]
        if kernel is not None:
            deriv, pad = kernel["padded"]
            kernel["flux"](self.ndim, y_flat, deriv, flat["xin"],
                           self.grid.local_shape[-1], pad, kernel["strain"], kernel["index"],
                           kernel["energy"], kernel["gas"], kernel["pressure"],
                           kernel["transport"], stress, sindex, heat)
        else:
            if (random is not None and random[0] is not None
                    and random[0].ndim == self.grid.ndim + 1):
                random = (random[0][symmetric_index(self.ndim)], random[1])   # Σ_ab in full
            for sl in self._slabs:
                self._flux(y, sl, random)
        F.forward(xin, out=xout)
        tendency = self._bufs["tendency"][0]
        if kernel is not None:
            kernel["divergence"](self.ndim, kernel["k"], flat["xout"], kernel["index"],
                                 flat["mass"], flat["tendency"], kernel["energy"],
                                 kernel["scale"])
        else:
            for sl in self._spectral_slabs:
                self._divergence(sl)
        if not self.dealias:   # the dealiased ik already vanishes there
            self.grid.remove_nyquist_modes(tendency)
        return F.inverse(tendency, out=out, normalized=kernel is None)

    def random_flux_tendency(self, v, stress, heat=None):
        """The tendency of a random stress ``Σ`` (symmetric, ``(d, d, *shape)``) and heat current
        ``Q`` (``(d, *shape)`` or None) at velocity ``v``: the fluctuating Landau–Lifshitz terms
        ``∂_t j = ∇·Σ``, ``∂_t e = ∇·(Σ·v + Q)`` with spectral divergences
        (docs/theory/fluctuations.md#fluctuations), so the totals of j and e do not change; no ρ
        term.  On the model's modes."""
        F, d, ik = self.transforms, self.ndim, self._ik
        pairs, index = symmetric_pairs(d)
        fields = [stress[a, b] for a, b in pairs]
        if self.energy:
            flux = tensor_dot_vector(stress, v)
            if heat is not None:
                flux = flux + heat
            fields += list(flux)
        hat = F.forward(np.stack(fields))
        tend = np.zeros((self.state.size,) + self.grid.local_spectral_shape, dtype=complex)
        for b in range(d):
            tend[1 + b] = dot(ik, np.stack([hat[index[a, b]] for a in range(d)]))
        if self.energy:
            tend[d + 1] = dot(ik, hat[len(pairs):])
        if not self.dealias:
            self.grid.remove_nyquist_modes(tend)
        return F.inverse(tend)

    def _fill(self, y, sl):
        first, fin = self._first, self._bufs["first"][0]
        d = self.ndim
        np.copyto(first.view(fin, "j", sl), y[1:d + 1, sl])
        if self._heat:
            self.state.velocity_and_temperature(
                self.eos, y[:, sl], v=first.view(fin, "v", sl) if self._viscous else None,
                T=first.view(fin, "T", sl))
        elif self._viscous:
            np.divide(y[1:d + 1, sl], y[0, sl], out=first.view(fin, "v", sl))

    def _differentiate(self, sl):
        """Slab of the spectra: ``-i k·ĵ`` (Eq. 7), ``E_ab = (i k_a v̂_b + i k_b v̂_a)/2``, and
        ``−κ k² T̂`` (constant κ) or ``i k T̂``."""
        first, fout = self._first, self._bufs["first"][1]
        deriv, dout = self._deriv, self._bufs["deriv"][1]
        ik = self._ik[:, sl]
        np.negative(dot(ik, first.view(fout, "j", sl)), out=self._mass[0, sl])     # Eq. 7
        if self._viscous:
            vhat, E = first.view(fout, "v", sl), deriv.view(dout, "E", sl)
            for n, (a, b) in enumerate(self._pairs):
                np.multiply(0.5, ik[a] * vhat[b] + ik[b] * vhat[a], out=E[n])
        if self._spectral_heat:                                   # κ∇²T of Eq. 9
            if self._heat_multiplier is None:
                self._heat_multiplier = (self.transport.conductivity
                                         * np.sum(self._ik * self._ik, axis=0).real)
            np.multiply(self._heat_multiplier[sl], first.view(fout, "T", sl),
                        out=self._mass[1, sl])
        elif self._heat:
            np.multiply(ik, first.view(fout, "T", sl), out=deriv.view(dout, "DT", sl))

    def _flux(self, y, sl, random=None):
        """Slab of the fluxes ``j v + P 1 − Π`` and ``(e + P) v − Π·v − κ∇T`` (Eqs. 8, 9; the
        ``−κ∇T`` only for a κ(ρ, T), a constant κ's is spectral); given random fluxes
        ``(Σ, Q)``, ``Π + Σ`` in place of Π and ``−Q`` beside ``−κ∇T`` (``∂_t e`` gains ``∇·Q``)."""
        d, tr, has_energy = self.ndim, self.transport, self.energy
        rho, j = y[0, sl], y[1:d + 1, sl]
        # recovered again: in 2D the fluxes' batch is the first batch's workspace, overwritten here
        v, T = self.state.velocity_and_temperature(self.eos, y[:, sl])
        P = self.eos.pressure(rho, T)
        fluxes, xin = self._fluxes, self._bufs["fluxes"][0]
        deriv, din = self._deriv, self._bufs["deriv"][0]
        mom = fluxes.view(xin, "mom", sl)
        if has_energy:
            energy = fluxes.view(xin, "energy", sl)
            np.multiply(y[d + 1, sl] + P, v, out=energy)
        if self._viscous:
            E = deriv.view(din, "E", sl)[symmetric_index(d)]         # E[a, b], in full
            theta = np.trace(E)
            eta, zeta = tr.eta(rho, T), tr.zeta(rho, T)
            Pi = (2.0 * eta) * E
            for a in range(d):
                Pi[a, a] += (zeta - (2.0 / 3.0) * eta) * theta
            if has_energy:
                energy -= tensor_dot_vector(Pi, v)
        if self._heat and not self._spectral_heat:
            energy -= tr.kappa(rho, T) * deriv.view(din, "DT", sl)
        stress = None
        if random is not None:
            heat = random[1]
            if random[0] is not None:
                stress = random[0][(slice(None), slice(None), sl)]
            if has_energy:
                if stress is not None:
                    energy -= tensor_dot_vector(stress, v)
                if heat is not None:
                    energy -= heat[:, sl]
        for n, (a, b) in enumerate(self._pairs):
            np.multiply(j[a], v[b], out=mom[n])
            if a == b:
                mom[n] += P
            if self._viscous:
                mom[n] -= Pi[a, b]
            if stress is not None:
                mom[n] -= stress[a, b]

    def _divergence(self, sl):
        """Slab of the tendency's spectrum: ``-i k_a F̂_ab`` and ``-i k·F̂_e`` (plus ``−κ k² T̂``
        with a constant κ)."""
        d, ik = self.ndim, self._ik[:, sl]
        xout = self._bufs["fluxes"][1]
        mhat = self._fluxes.view(xout, "mom", sl)
        tend = self._bufs["tendency"][0][:, sl]
        tend[0] = self._mass[0, sl]
        for b in range(d):
            out = tend[1 + b]
            np.multiply(ik[0], mhat[self._index[0, b]], out=out)
            for a in range(1, d):
                out += ik[a] * mhat[self._index[a, b]]
            np.negative(out, out=out)
        if self.energy:
            np.negative(dot(ik, self._fluxes.view(xout, "energy", sl)), out=tend[d + 1])
            if self._spectral_heat:
                tend[d + 1] += self._mass[1, sl]
