"""The integral conservation laws, Eqs. 10–12, in the pair-identity form of
docs/theory/laws.md#integral-laws.

Every term ``∫ dr' W ê_a [X(r') Y(r) + X(r) Y(r')]`` is evaluated as ``-(Y I_a[X] + X I_a[Y])``
with the interpolant ``I`` of Eq. 1; on the grid each such pair sums to zero exactly (``I`` is
antisymmetric), so total mass, momentum and energy are conserved to round-off for any r0, any
kernel and any smooth η(ρ, T), ζ(ρ, T), κ(ρ, T) (docs/theory/laws.md#exact-conservation).

Transforms are shared: each field is transformed once per evaluation, every derivative is a
product with ``i m_a`` in spectral space, derivatives of derivatives (``I_a[σ_ab]``, ``I_a[G_a]``)
are formed there without going back to the grid, and proportional fields share one transform
(``g = Rρ`` uses ``ρ̂``, ``g v = R j`` uses ``ĵ``, transport laws of the same shape share one).
All forward transforms are one batched call and all inverse ones another.
"""
from __future__ import annotations

import math

import numpy as np

from .. import fused as _fused
from . import fused as _kernels
from ...fluid.eos import IdealGas
from ..base import FluidModel
from ..layout import (Slots, double_dot, dot, slabs, symmetric_index, symmetric_pairs,
                     vector_dot_tensor)
from ..state import StateLayout


class BatchLayout:
    """The fields an :class:`IntegralModel` transforms per evaluation, without allocating them:
    ``forward`` and ``inverse`` (:class:`~inthydro.models.layout.Slots`), the distinct shapes of
    the state-dependent transport coefficients (``shapes``; ``shape_of[name]`` is the index of
    ``eta``'s, ``zeta``'s or ``kappa``'s shape, None when constant), and ``split``: η and ζ both
    present with different shapes, so that their viscous forces are formed apart.

    ``random = True`` adds the random fluxes of a fluctuating evaluation
    (docs/theory/fluctuations.md#fluctuations): the random stress's independent components and the
    heat current forward, their divergences ``I·Σ`` and ``I·Q`` inverse — ``d(d+1)/2 + d`` and
    ``d + 1`` fields (no heat current: ``d(d+1)/2`` and ``d``); the work ``Σ:I[v]`` reuses ``I[v]``.

    ``energy = False`` is the isothermal model (``eos`` and ``transport`` already held at T0,
    :meth:`~.state.StateLayout.fluid`): no e, no T, no heat, no ``I·(g v)``.  With the energy
    equation T is transformed only when something takes its gradient (the heat current, a term
    ``h = T``); else it is a grid field of its own (``T_apart``)."""

    def __init__(self, d, eos, transport, energy=True, random=False):
        tr = transport
        self.d = d
        self.energy = energy
        self.state_size = d + 2 if energy else d + 1
        # the distinct shapes of the state-dependent coefficients, and which one each uses
        in_use = {"eta": tr.eta_law, "zeta": tr.zeta_law, "kappa": tr.kappa_law}
        if not energy:
            in_use.pop("kappa")
        self.shapes, self.shape_of = [], {"kappa": None}
        for name, law in in_use.items():
            if law.constant:
                self.shape_of[name] = None
                continue
            keys = [s.shape_key for s in self.shapes]
            if law.shape_key not in keys:
                self.shapes.append(law)
                keys.append(law.shape_key)
            self.shape_of[name] = keys.index(law.shape_key)
        eta_s, zeta_s = self.shape_of["eta"], self.shape_of["zeta"]
        self.split = bool(tr.viscosity and tr.bulk_viscosity and eta_s != zeta_s)
        self.heat = energy and tr.conducting
        transform_T = energy and (self.heat or any(t.h_is_temperature for t in eos.pressure_terms))
        #: T is needed on the grid but not transformed: a field apart from the batches
        self.T_apart = energy and not transform_T

        fwd, inv = Slots(), Slots()
        for name, n in (("rho", ()), ("v", (d,)), ("j", (d,))):
            fwd.add(name, *n)
        # I[v] and I[s v] only by their symmetric parts E (σ and the viscous work need no
        # more), by independent components (:func:`~.layout.symmetric_pairs`); I[j] whole
        pairs = d * (d + 1) // 2
        for name, n in (("Irho", (d,)), ("Ev", (pairs,)), ("Dj", (d, d))):
            inv.add(name, *n)
        if energy:
            fwd.add("e")
            inv.add("Ie", d)
        if transform_T:
            fwd.add("T")
            inv.add("G", d)
        if tr.viscous:
            inv.add("V", d)
            if self.split:
                inv.add("Vzeta", d)
        if self.heat:
            inv.add("divG")
        for i in range(len(self.shapes)):
            fwd.add(f"s{i}")
            inv.add(f"Is{i}", d)
        # s v enters only the viscous work of the energy equation
        if energy and eta_s is not None:
            fwd.add(f"sv{eta_s}", d)
            inv.add(f"Esv{eta_s}", pairs)
        if energy and zeta_s is not None and zeta_s != eta_s:
            fwd.add(f"sv{zeta_s}", d)
            inv.add(f"divsv{zeta_s}")
        for m, term in enumerate(eos.pressure_terms):
            if term.g_per_density is None:
                fwd.add(f"g{m}")
                inv.add(f"Ig{m}", d)
                if energy:
                    fwd.add(f"gv{m}", d)
                    inv.add(f"divgv{m}")
            # a g ∝ ρ takes I·(g v) = c I·j from the trace of I[j], already transformed
            if term.h is not None and not term.h_is_temperature:
                fwd.add(f"h{m}")
                inv.add(f"Ih{m}", d)
        self.random = bool(random)
        #: I·Σ of the random stress goes into the viscous force's spectrum, one inverse
        #: transform for both, where that force is not scaled point by point (constant η, ζ)
        self.fold_stress = (self.random and tr.viscous and not self.split
                            and eta_s is None and zeta_s is None)
        if self.random:
            if tr.viscous:
                fwd.add("Sig", d * (d + 1) // 2)
                if not self.fold_stress:
                    inv.add("divSig", d)
            if self.heat:
                fwd.add("Q", d)
                inv.add("divQ")
        self.forward, self.inverse = fwd, inv

    def fields(self, dealias=False):
        """Fields in the transforms' batches (each a real array and its half spectrum), and T
        when it is kept apart."""
        return (self.forward.size + self.inverse.size + (2 * self.state_size if dealias else 0)
                + self.T_apart)


class IntegralModel(FluidModel):
    """Right-hand side ``d/dt (ρ, j, e)`` of Eqs. 10–12 for a state of shape ``(d+2, *grid.shape)``,
    or ``d/dt (ρ, j)`` of Eqs. 10–11 (shape ``(d+1, …)``) when isothermal.

    Parameters
    ----------
    interpolant : :class:`~inthydro.Interpolant` (its ``dealias`` flag also makes the model
        project each tendency on the 2/3-rule modes)
    eos : a separable equation of state (:mod:`inthydro.fluid.eos`)
    transport : :class:`~inthydro.fluid.Transport`
    isothermal : None (the energy equation), or the fixed temperature T0 of a model without
        one: ``P(ρ, T0)`` (:class:`~inthydro.fluid.eos.Isothermal`), η and ζ at T0, no heat
        current (:class:`~.state.StateLayout`)

    Every tendency is projected on the modes the model evolves (:meth:`project`): the Nyquist modes
    of an even axis, which no derivative sees, are removed in physical space without a transform
    (docs/theory/laws.md#nyquist); a dealiased model masks the tendency's spectrum instead.

    FFT count per evaluation (single-field transforms), d dimensions, ideal gas, constant η, ζ, κ
    all nonzero: forward ``2d + 3`` (ρ, v, j, e, T), inverse ``d² + d(d+1)/2 + 4d + 1``
    (I[ρ], the symmetric part ``E_ab = (I_a[v_b] + I_b[v_a])/2`` of I[v], I[j], I[e], I[T],
    the viscous force, I·I[T]) — 7 + 16 in 2D, 9 + 28 in 3D; ``I·j`` is the trace of I[j],
    not transformed apart.  Additions: each distinct shape ``(ρ/ρ_ref)^a (T/T_ref)^b`` of a state-dependent
    coefficient ``+1`` forward (the shape s) and ``+d`` inverse (I[s]); a state-dependent η
    ``+d`` forward (s v) and ``+d(d+1)/2`` inverse (the symmetric part of I[s v]); a state-dependent ζ of another shape than
    η's ``+d`` forward and ``+1`` inverse (I·(s v)); η and ζ of different shapes ``+d`` inverse
    (a second viscous force).  Each equation-of-state term whose ``g`` is not ∝ ρ (plus a
    constant) ``+1 + d`` forward and ``+d + 1`` inverse (I[g], I·(g v)); one whose ``h`` is neither T nor 1 ``+1`` forward and ``+d``
    inverse; zero viscosity drops the force (``-d`` inverse), zero conductivity ``-1``;
    dealiasing ``+(d+2)`` each way.  A barotropic equation of state (:class:`~inthydro.fluid.Tait`,
    :class:`~inthydro.fluid.LinearEOS`: ``g = c0² ρ + const``, no extra transform) without
    conductivity has no use for I[T]: ``-1`` forward, ``-d`` inverse (and ``-1`` for I·I[T]).

    Isothermal (no e, no T, no heat, no I·(g v)): forward ``2d + 1`` (ρ, v, j), inverse
    ``d² + d(d+1)/2 + 2d`` (I[ρ], E, I[j], the viscous force) — 5 + 11 in 2D, 7 + 21 in 3D —
    for the ideal gas and the linear law (``g = c ρ + const``); a ``g`` not ∝ ρ (the folded van der
    Waals terms or Tait's, one term) ``+1`` forward and ``+d`` inverse; each distinct shape of
    a density-dependent η or ζ ``+1`` forward and ``+d`` inverse (its temperature factor is a
    constant at T0, and s v enters only the energy equation), η and ζ of different shapes
    ``+d`` inverse; dealiasing ``+(d+1)`` each way.  An evaluation with random fluxes
(``rhs(y, random=…)``, docs/theory/fluctuations.md#fluctuations) adds ``d(d+1)/2`` forward (Σ)
when viscous — and ``d`` inverse (I·Σ) where η or ζ depends on the state; with constant ones
I·Σ goes into the viscous force's spectrum, inverse-transformed with it — and ``d`` forward (Q)
and 1 inverse (I·Q) with a heat current: 7 + 16 becomes 12 + 17 in 2D.  :meth:`fft_count`
returns the numbers for this instance.

    The batches live in the transforms' workspaces, shared by every model on the same transforms
    and batch size: evaluations may follow one another but must not run concurrently.
    """

    def __init__(self, interpolant, eos, transport, isothermal=None, fused=None):
        self.interp = interpolant
        self.grid = interpolant.grid
        self.transforms = interpolant.transforms
        self._state = StateLayout(self.grid.ndim, isothermal)
        eos, transport = self._state.fluid(eos, transport)
        self.eos = eos
        self.transport = transport
        self.dealias = interpolant.dealias
        self.max_wavenumber = interpolant.max_wavenumber
        layout = BatchLayout(self.ndim, eos, transport, self._state.energy)
        self._viscous, self._heat = transport.viscous, layout.heat
        self._terms = eos.pressure_terms
        #: a term with g ∝ ρ (plus a constant): its I·(g v) takes I·j
        self._proportional = any(t.g_per_density is not None for t in self._terms)
        self._shapes, self._shape_of, self._split = layout.shapes, layout.shape_of, layout.split
        self._batches = {False: self._batches_of(layout)}
        self._use(False)
        #: T on the grid when it is needed but not transformed
        self._T = np.empty(self.grid.local_shape) if layout.T_apart else None
        M = interpolant.multiplier
        # : the effective wavevector ``m(k)`` of the model's derivative, ``I_a → i m_a(k)`` :
        # (``k f̂(k)`` for the continuum quadrature; docs/theory/laws.md#linear-modes):
        # ``(d, *spectral_shape)``
        self.wavevectors = M.imag
        #: ``Σ_a (i m_a)² = -|m|²``, the interpolant applied twice (``I·I``)
        self._laplacian = np.sum(M * M, axis=0).real
        self._slabs = slabs(self.grid.local_shape)
        self._spectral_slabs = slabs(self.grid.local_spectral_shape)
        self._kernel = self._fused_kernel(fused)

    def _fused_kernel(self, fused):
        """The arguments of the fused kernels (:mod:`.fused`) for this configuration, or None
        (the numpy path).  ``fused``: None uses them where they apply (numba installed,
        constant η, ζ, κ, every pressure term ``(c ρ + g_offset) h`` with ``h = T`` or 1);
        False never; True requires them."""
        terms = _fused.pressure_terms(self, fused)
        if terms is None:
            return None
        tr = self.transport
        threads, points = self.transforms.threads, math.prod(self.grid.local_shape)
        kernel = {
            "parallel": _fused.parallel(threads, points),
            "spectral": _kernels.integral_spectral.on(threads, points),
            "assemble": _kernels.integral_assemble.on(threads, points),
            "fill": _fused.fill.on(threads, points),
            "m": np.ascontiguousarray(self.wavevectors).reshape(self.ndim, -1),
            "lap": np.ascontiguousarray(self._laplacian).reshape(-1),
            "terms": terms,
            "transport": _fused.Transport(tr.viscosity, tr.bulk_viscosity, tr.conductivity),
            # the Nyquist modes in one pass over the whole grid; a distributed grid's
            # checkerboard means are summed over the ranks (Grid.remove_nyquist)
            "nyquist": None if self.grid.layout.distributed else
            _fused.NyquistRemover(self.grid, self.state.size, threads),
            # the inverse's 1/N, folded into the products (no scaling pass of its own)
            "scale": 1.0 / self.grid.size,
            "index": symmetric_index(self.ndim),
            # the batch's ρ, v, j, e, T in one pass (:func:`.fused.fill`, whose T is the ideal
            # gas'), or None: the numpy fill
            "cv": None,
        }
        if self._T is None and not self.energy:
            kernel["cv"] = 0.0
        elif self._T is None and type(self.eos) is IdealGas:
            kernel["cv"] = self.eos.cv
        return {False: self._kernel_batches(kernel, False)}

    def _kernel_batches(self, kernel, random):
        """``kernel`` with the slots of the deterministic or the fluctuating batches (the
        random fluxes' last in both: the other slots are where they are without them)."""
        fwd, inv, _, _, inv_in, inv_out = self._batches[random]
        return dict(kernel, fields=_fused.Fields(*map(fwd.start, ("rho", "v", "j", "e", "T"))),
                    slots=_kernels.Slots(*map(inv.start, ("Irho", "Ev", "Dj", "Ie", "G", "V",
                                                          "divG"))),
                    random=_kernels.RandomSlots(fwd.start("Sig"), fwd.start("Q"),
                                                inv.start("V" if "divSig" not in inv
                                                          and "Sig" in fwd else "divSig"),
                                                inv.start("divQ")),
                    padded=_fused.padded(inv_out, inv_in))

    def __repr__(self):
        return f"IntegralModel({self.interp!r}, {self.eos!r}, {self.transport!r})"

    def _batches_of(self, layout):
        """A layout's slots and the transforms' own buffers for them: no copies in or out
        (valid within one evaluation)."""
        fwd, inv = layout.forward, layout.inverse
        return (fwd, inv, *self.interp.workspace("forward", (fwd.size,)),
                *self.interp.workspace("inverse", (inv.size,)))

    def _use(self, random):
        """Evaluate with the batches of a deterministic (``random = False``) or a fluctuating
        evaluation, the latter laid out on first use."""
        if random not in self._batches:
            self._batches[random] = self._batches_of(
                BatchLayout(self.ndim, self.eos, self.transport, self.energy, random=True))
        (self._fwd, self._inv, self._fwd_in, self._fwd_out, self._inv_in,
         self._inv_out) = self._batches[random]

    def gradient(self, a):
        """The model's gradient of a scalar field: the interpolant ``I[a]`` (Eq. 1)."""
        return self.interp.grad(a)

    def fft_count(self, random=False):
        """``{"forward": n, "inverse": m}`` transforms per :meth:`rhs` call (see the class doc),
        with random fluxes when ``random``."""
        extra = self.state.size if self.dealias else 0
        if random not in self._batches:
            self._use(random)
        fwd, inv = self._batches[random][:2]
        return {"forward": fwd.size + extra, "inverse": inv.size + extra}

    def rhs(self, y, random=None, out=None):
        """Eqs. 10–12 (pressure kernel Eq. 13, viscous stress Eq. 16, heat current Eq. 18) at
        state ``y``, projected on the model's modes; returns a new array of the same shape, or
        writes into ``out`` (of that shape, not ``y``) and returns it.

        ``random = (Σ, Q)``, a random stress (symmetric, ``(d, d, *shape)``, or its independent
        components, ``(d(d+1)/2, *shape)`` in :func:`~.layout.symmetric_pairs` order) and heat
        current (``(d, *shape)`` or None), adds their tendency in the same evaluation: the same
        as ``rhs(y) + random_flux_tendency(v, Σ, Q)`` for the state's v, with ``d(d+1)/2 + d``
        more forward and ``d + 1`` more inverse transforms in the same batches.  Σ and Q that
        are already in the forward batch (:meth:`random_batch`) are not copied.

        Three passes, each over slabs of the first axis small enough for the cache: fields into
        the forward batch, derivatives into the inverse batch, pointwise pairs into the result;
        with the fused kernels (:attr:`fused`) the last two are one pass each, and the Nyquist
        modes go in one read and one write pass."""
        I = self.interp
        self._use(random is not None)
        self._random = random
        kernel = None
        if self._kernel is not None:
            if random is not None and True not in self._kernel:
                self._kernel[True] = self._kernel_batches(self._kernel[False], True)
            kernel = self._kernel[random is not None]
        if kernel is not None and out is not None and not out.flags.c_contiguous:
            return np.copyto(out, self.rhs(y, random)) or out     # the kernels write C order
        if kernel is not None and kernel["parallel"]:
            _fused.threads(self.transforms.threads)
        fill = kernel is not None and kernel["cv"] is not None
        if fill:
            y = np.ascontiguousarray(y, dtype=np.float64)
            kernel["fill"](self.ndim, _fused.flat(y), _fused.flat(self._fwd_in), kernel["fields"],
                           kernel["cv"])
        for sl in self._slabs:
            self._fill(y, sl, state=not fill)
        I.forward(self._fwd_in, out=self._fwd_out)
        if kernel is not None:
            self._differentiate_fused(kernel)
        else:
            for sl in self._spectral_slabs:
                self._differentiate(sl)
        # the fused products carry the 1/N of the inverse already
        I.inverse(self._inv_in, out=self._inv_out, normalized=kernel is None)
        if out is None:
            out = np.empty(y.shape)
        if kernel is not None:
            self._assemble_fused(kernel, out)
        else:
            for sl in self._slabs:
                self._assemble(out[:, sl], sl)
        if self.dealias:
            return I.inverse(I.forward(out) * self.grid.dealias_mask, out=out)
        if kernel is not None and kernel["nyquist"] is not None:
            return kernel["nyquist"](out)
        return self.grid.remove_nyquist(out)

    def random_batch(self):
        """``(Σ, Q)``: where the random stress's independent components (``(d(d+1)/2, *shape)``,
        None when η = ζ = 0) and the heat current (``(d, *shape)``, None without one) of a
        fluctuating evaluation sit in its forward batch — views of the transforms' workspace,
        valid until the next evaluation of a model on it.  A caller that writes the random
        fluxes there and passes these to :meth:`rhs` saves their copy."""
        self._use(True)
        fwd, fin = self._fwd, self._fwd_in
        self._use(False)
        return (fwd.view(fin, "Sig") if "Sig" in fwd else None,
                fwd.view(fin, "Q") if "Q" in fwd else None)

    def _differentiate_fused(self, k):
        """:meth:`_differentiate` in one pass (:func:`.fused.integral_spectral`)."""
        k["spectral"](self.ndim, k["m"], k["lap"], _fused.flat(self._fwd_out),
                      _fused.flat(self._inv_in), k["fields"], k["slots"], k["transport"],
                      k["random"], k["index"], k["scale"])

    def _assemble_fused(self, k, out):
        """:meth:`_assemble` in one pass (:func:`.fused.integral_assemble`)."""
        inv, pad = k["padded"]
        k["assemble"](self.ndim, _fused.flat(self._fwd_in), inv, _fused.flat(out),
                      self.grid.local_shape[-1], pad, k["fields"], k["slots"], k["terms"],
                      k["transport"], k["index"], k["random"])

    def random_flux_tendency(self, v, stress, heat=None):
        """The tendency of a random stress ``Σ`` (symmetric, ``(d, d, *shape)``) and heat current
        ``Q`` (``(d, *shape)`` or None) at velocity ``v``, through the interpolant like the
        dissipative fluxes they balance (docs/theory/fluctuations.md#fluctuations): momentum
        ``Σ_a I_a[Σ_ab]``, energy the pair ``v_b I_a[Σ_ab] + Σ_ab I_a[v_b]`` (the work of Σ,
        docs/theory/laws.md#integral-laws) plus ``I·Q``.  Each pair sums to zero on the grid, so the
        totals of ρ, j, e do not change; no ρ term.  Projected on the model's modes, like
        :meth:`rhs`."""
        I, d = self.interp, self.ndim
        pairs, index = symmetric_pairs(d)
        fields = [stress[a, b] for a, b in pairs]
        if self.energy:
            fields += list(v) + ([] if heat is None else list(heat))
        hat = I.forward(np.stack(fields))
        M = I.multiplier
        back = [dot(M, np.stack([hat[index[a, b]] for a in range(d)])) for b in range(d)]
        if self.energy:
            n = len(pairs)
            vhat = hat[n:n + d]
            back += [M[a] * vhat[b] for a in range(d) for b in range(d)]     # I_a[v_b]
            if heat is not None:
                back.append(dot(M, hat[n + d:n + 2 * d]))
        got = I.inverse(np.stack(back))
        out = np.zeros((self.state.size,) + self.grid.local_shape)
        out[1:d + 1] = got[:d]
        if self.energy:
            Dv = got[d:d + d * d].reshape((d, d) + self.grid.local_shape)
            out[d + 1] = dot(v, got[:d]) + double_dot(stress, Dv)
            if heat is not None:
                out[d + 1] += got[d + d * d]
        return self.project(out)

    def _temperature(self, sl):
        """Slab ``sl`` of T: in the forward batch, apart, or the scalar T0 when isothermal."""
        if not self.energy:
            return self.state.temperature
        if self._T is not None:
            return self._T[sl]
        return self._fwd.view(self._fwd_in, "T", sl)

    def _fill(self, y, sl, state=True):
        """Slab ``sl`` of the fields to transform: ρ, v, j, e, T (not when ``state`` is False:
        the fused :func:`.fused.fill` wrote them), and as needed the transport shapes s and
        s v, the pressure factors g (less its constant), g v, h, and the random fluxes."""
        d, fwd, fin = self.ndim, self._fwd, self._fwd_in
        f = lambda name: fwd.view(fin, name, sl)  # noqa: E731
        rho, j, v = f("rho"), f("j"), f("v")
        T = self._temperature(sl)
        if state:
            np.copyto(rho, y[0, sl])
            np.copyto(j, y[1:d + 1, sl])
            if self.energy:
                np.copyto(f("e"), y[d + 1, sl])
                self.state.velocity_and_temperature(self.eos, y[:, sl], v=v, T=T)
            else:
                np.divide(j, rho, out=v)
        for i, law in enumerate(self._shapes):
            s = f(f"s{i}")
            s[...] = law.shape(rho, T)
            if f"sv{i}" in fwd:
                np.multiply(s, v, out=f(f"sv{i}"))
        for m, term in enumerate(self._terms):
            if term.g_per_density is None:
                g = f(f"g{m}")
                g[...] = term.g(rho)
                if term.g_offset:
                    g -= term.g_offset
                if f"gv{m}" in fwd:
                    np.multiply(g, v, out=f(f"gv{m}"))
            if f"h{m}" in fwd:
                f(f"h{m}")[...] = term.h(T)
        if "Sig" in fwd:
            sig, stress = f("Sig"), self._random[0]
            if stress.ndim == self.grid.ndim + 1:                 # independent components
                if not _same_memory(stress[:, sl], sig):
                    np.copyto(sig, stress[:, sl])
            else:
                for n, (a, b) in enumerate(symmetric_pairs(d)[0]):
                    np.copyto(sig[n], stress[a, b, sl])
        if "Q" in fwd:
            heat = self._random[1][:, sl]
            if not _same_memory(heat, f("Q")):
                np.copyto(f("Q"), heat)

    def _differentiate(self, sl):
        """Slab ``sl`` of the half spectrum: every derivative as a product with ``i m_a``."""
        d, tr, inv, fwd = self.ndim, self.transport, self._inv, self._fwd
        M = self.interp.multiplier[:, sl]
        hat = lambda name: fwd.view(self._fwd_out, name, sl)  # noqa: E731
        slot = lambda name: inv.view(self._inv_in, name, sl)  # noqa: E731

        def grad_into(name, ahat):
            np.multiply(M, ahat, out=slot(name))

        def div_into(name, vhat):
            out = slot(name)
            np.multiply(M[0], vhat[0], out=out)
            for a in range(1, d):
                out += M[a] * vhat[a]
            return out

        def strain_into(name, vhat):                  # (I_a[v_b] + I_b[v_a])/2, a <= b
            out = slot(name)
            for n, (a, b) in enumerate(symmetric_pairs(d)[0]):
                np.multiply(0.5, M[a] * vhat[b] + M[b] * vhat[a], out=out[n])

        grad_into("Irho", hat("rho"))
        vhat = hat("v")
        strain_into("Ev", vhat)
        np.multiply(M[:, None], hat("j")[None], out=slot("Dj"))
        if "Ie" in inv:
            grad_into("Ie", hat("e"))
        if "G" in inv:
            grad_into("G", hat("T"))
        if self._viscous:
            # Σ_a I_a[σ_ab] = I·I[v_b] + (1/3) I_b[θ]: with ζ I_b[θ], the viscous force (before
            # the shapes' pointwise factors) is η_ref I·I v_b + (η_ref/3 + ζ_ref) I_b θ
            V = slot("V")
            theta_hat = dot(M, vhat)                                     # θ̂
            eta0, zeta0 = tr.viscosity, tr.bulk_viscosity
            if self._split:
                np.multiply(theta_hat * zeta0, M, out=slot("Vzeta"))
                zeta0 = 0.0
            np.multiply(theta_hat * (eta0 / 3.0 + zeta0), M, out=V)
            V += (eta0 * self._laplacian[sl]) * vhat
        if self._heat:
            np.multiply(self._laplacian[sl], hat("T"), out=slot("divG"))
        for i in range(len(self._shapes)):
            grad_into(f"Is{i}", hat(f"s{i}"))
            if f"Esv{i}" in inv:
                strain_into(f"Esv{i}", hat(f"sv{i}"))
            if f"divsv{i}" in inv:
                div_into(f"divsv{i}", hat(f"sv{i}"))
        for m in range(len(self._terms)):
            if f"g{m}" in fwd:
                grad_into(f"Ig{m}", hat(f"g{m}"))
            if f"gv{m}" in fwd:
                div_into(f"divgv{m}", hat(f"gv{m}"))
            if f"h{m}" in fwd:
                grad_into(f"Ih{m}", hat(f"h{m}"))
        if "Sig" in fwd:                                          # I·Σ and I·Q (docs/theory/fluctuations.md#fluctuations)
            sig, index = hat("Sig"), symmetric_pairs(d)[1]
            if "divSig" in inv:
                force = slot("divSig")
                for b in range(d):
                    np.multiply(M[0], sig[index[0, b]], out=force[b])
                    for a in range(1, d):
                        force[b] += M[a] * sig[index[a, b]]
            else:                    # into the viscous force: one inverse transform for both
                V = slot("V")
                for b in range(d):
                    divergence = M[0] * sig[index[0, b]]
                    for a in range(1, d):
                        divergence += M[a] * sig[index[a, b]]
                    V[b] += divergence
        if "Q" in fwd:
            div_into("divQ", hat("Q"))

    def _assemble(self, out, sl):
        """Slab ``sl`` of the tendency: the pairs ``-(Y I[X] + X I[Y])`` of Eqs. 10–12 (10–11
        when isothermal)."""
        d, tr, energy = self.ndim, self.transport, self.energy
        f = lambda name: self._fwd.view(self._fwd_in, name, sl)  # noqa: E731
        got = lambda name: self._inv.view(self._inv_out, name, sl)  # noqa: E731
        rho, v, j = f("rho"), f("v"), f("j")
        full = symmetric_index(d)
        E = got("Ev")[full]                           # E[a, b] = (I_a[v_b] + I_b[v_a])/2
        theta = np.trace(E)                                            # θ = I_n[v_n]
        divj = np.trace(got("Dj")) if energy and self._proportional else None  # I·j = I_n[j_n]
        mom = out[1:d + 1]
        # Eq. 10 and the convective pairs of Eqs. 11, 12
        np.multiply(rho, theta, out=out[0])
        out[0] += dot(v, got("Irho"))
        np.negative(out[0], out=out[0])
        np.multiply(j, -theta, out=mom)
        mom -= vector_dot_tensor(v, got("Dj"))
        if energy:
            de = out[d + 1]
            np.multiply(f("e"), -theta, out=de)
            de -= dot(v, got("Ie"))
        # pressure pairs (Eq. 13): −(g I[h] + h I[g]) and −((g v)·I[h] + h I·(g v)), with
        # g = g_var + g_offset: I[g] = I[g_var], I·(g v) = I·(g_var v) + g_offset θ
        for m, term in enumerate(self._terms):
            c, offset = term.g_per_density, term.g_offset
            Ig = c * got("Irho") if c is not None else got(f"Ig{m}")
            if energy:
                divgv = c * divj if c is not None else got(f"divgv{m}")
                if offset:
                    divgv = divgv + offset * theta
            if term.h is None:                                          # h ≡ 1: I[h] = 0
                mom -= Ig
                if energy:
                    de -= divgv
                continue
            g = (c * rho if c is not None else f(f"g{m}")) + offset
            T = self._temperature(sl)
            h, Ih = (T, got("G")) if term.h_is_temperature else (f(f"h{m}"), got(f"Ih{m}"))
            mom -= g * Ih + h * Ig
            if energy:
                de -= g * dot(v, Ih) + h * divgv
        shape = lambda name: self._shape_of[name]  # noqa: E731
        s = lambda i: 1.0 if i is None else f(f"s{i}")  # noqa: E731
        # viscous pairs (Eq. 16): η I_a[σ_ab] + σ_ab I_a[η] + ζ I_b[θ] + θ I_b[ζ], and the work
        # (η v_b) I_a[σ_ab] + σ_ab I_a[η v_b] + (ζ v_b) I_b[θ] + θ I_b[ζ v_b] of Eq. 12
        if self._viscous:
            eta0, zeta0 = tr.viscosity, tr.bulk_viscosity
            sigma = 2.0 * E
            for a in range(d):
                sigma[a, a] -= (2.0 / 3.0) * theta
            force = got("V") * s(shape("eta") if eta0 else shape("zeta"))
            if self._split:
                force += got("Vzeta") * s(shape("zeta"))
            if shape("eta") is not None:                                # σ_ab I_a[η]
                mom += eta0 * vector_dot_tensor(got(f"Is{shape('eta')}"), sigma)
            if shape("zeta") is not None:                               # θ I_b[ζ]
                mom += zeta0 * theta * got(f"Is{shape('zeta')}")
            mom += force
        if self._viscous and energy:
            de += dot(v, force)
            if eta0:                       # σ_ab I_a[η v_b], σ symmetric: σ:E of η v
                i = shape("eta")
                de += eta0 * double_dot(sigma, E if i is None else got(f"Esv{i}")[full])
            if zeta0:                                                   # θ I_b[ζ v_b]
                i = shape("zeta")
                if i is None:
                    div_zeta_v = theta
                elif i == shape("eta"):
                    div_zeta_v = np.trace(got(f"Esv{i}")[full])
                else:
                    div_zeta_v = got(f"divsv{i}")
                de += zeta0 * theta * div_zeta_v
        # heat pair (Eq. 18): κ I_a[G_a] + G_a I_a[κ]
        if self._heat:
            kappa0, i = tr.conductivity, shape("kappa")
            if i is None:
                de += kappa0 * got("divG")
            else:
                de += kappa0 * (f(f"s{i}") * got("divG") + dot(got("G"), got(f"Is{i}")))
        # random fluxes (docs/theory/fluctuations.md#fluctuations): I·Σ, and the work v·(I·Σ) +
        # Σ:I[v] plus I·Q; I·Σ folded into the viscous force has come with it, and its work
        if "Sig" in self._fwd:
            stress = f("Sig")[symmetric_index(d)] if energy else None   # Σ_ab = Sig[index[a, b]]
            if "divSig" in self._inv:
                force = got("divSig")
                mom += force
                if energy:
                    de += dot(v, force) + double_dot(stress, E)       # Σ:I[v] = Σ:E
            elif energy:
                de += double_dot(stress, E)
        if "divQ" in self._inv:
            de += got("divQ")


def _same_memory(a, b):
    """Whether ``a`` and ``b`` are the same array in memory (the same start, shape and
    strides): random fluxes already in the forward batch."""
    return (a.shape == b.shape and a.strides == b.strides
            and a.__array_interface__["data"][0] == b.__array_interface__["data"][0])
