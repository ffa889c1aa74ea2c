"""The integral conservation laws, Eqs. 10–12, in the pair-identity form of EQUATIONS.md §2.

Every term ``∫ dr' W ê_a [X(r') Y(r) + X(r) Y(r')]`` is evaluated as ``-(Y I_a[X] + X I_a[Y])``
with the interpolant ``I`` of Eq. 1; on the grid each such pair sums to zero exactly (``I`` is
antisymmetric), so total mass, momentum and energy are conserved to round-off for any r0, any
kernel and any smooth η(T), ζ(T), κ(T).

Transforms are shared: each field is transformed once per evaluation, every derivative is a
product with ``i m_a`` in spectral space, derivatives of derivatives (``I_a[σ_ab]``, ``I_a[G_a]``)
are formed there without going back to the grid, and proportional fields share one transform
(``g = Rρ`` uses ``ρ̂``, ``g v = R j`` uses ``ĵ``, ``η, ζ, κ ∝ (T/T_ref)^s`` share one).  All
forward transforms are one batched call and all inverse ones another.
"""
from __future__ import annotations

import numpy as np

from .base import FluidModel
from .layout import Slots, double_dot, dot, slabs, vector_dot_tensor


class IntegralModel(FluidModel):
    """Right-hand side ``d/dt (ρ, j, e)`` of Eqs. 10–12 for a state of shape ``(d+2, *grid.shape)``.

    Parameters
    ----------
    interpolant : :class:`~inthydro.Interpolant` (its ``dealias`` flag also makes the model
        project each tendency on the 2/3-rule modes)
    eos : a separable equation of state (:mod:`inthydro.fluid.eos`)
    transport : :class:`~inthydro.fluid.Transport`

    FFT count per evaluation (single-field transforms), d dimensions, ideal gas, constant η, ζ, κ
    all nonzero: forward ``2d + 3`` (ρ, v, j, e, T), inverse ``2d² + 4d + 2``
    (I[ρ], I[v], I[j], I[e], I[T], the viscous force, I·I[T], I·j) — 7 + 18 in 2D, 9 + 32 in
    3D.  Additions: T-dependent transport ``+1 + d`` forward (the factor s, s v), ``+d + d²``
    inverse (I[s], I[s v]); each equation-of-state term whose ``g`` is not ∝ ρ ``+1 + d`` forward
    and ``+d + 1`` inverse (I[g], I·(g v)), one whose ``h`` is neither T nor 1 ``+1`` forward and
    ``+d`` inverse; zero viscosity drops the force (``-d`` inverse), zero conductivity ``-1``;
    dealiasing ``+(d+2)`` each way.  :meth:`fft_count` returns the numbers for this instance.

    The batches live in the transforms' workspaces, shared by every model on the same transforms
    and batch size: evaluations may follow one another but must not run concurrently.
    """

    def __init__(self, interpolant, eos, transport):
        self.interp = interpolant
        self.grid = interpolant.grid
        self.eos = eos
        self.transport = transport
        self.dealias = interpolant.dealias
        self.max_wavenumber = interpolant.max_wavenumber
        d = self.ndim
        tr = transport
        self._viscous, self._heat = tr.viscous, tr.conducting
        self._variable = not tr.constant and (self._viscous or self._heat)
        structure = eos.structure
        if structure is None:  # claims nothing: every g general; h ≡ 1 where terms() says None
            probe = eos.terms(np.ones(1), np.ones(1))
            structure = tuple((None, "1" if h is None else None) for _, h in probe)
        self._structure = structure

        fwd, inv = Slots(), Slots()
        for name, n in (("rho", ()), ("v", (d,)), ("j", (d,)), ("e", ()), ("T", ())):
            fwd.add(name, *n)
        for name, n in (("Irho", (d,)), ("Dv", (d, d)), ("Dj", (d, d)), ("Ie", (d,)), ("G", (d,))):
            inv.add(name, *n)
        if self._viscous:
            inv.add("V", d)
        if self._heat:
            inv.add("divG")
        if self._variable:
            fwd.add("s")
            inv.add("Is", d)
            if self._viscous:
                fwd.add("sv", d)
                inv.add("Dsv", d, d)
        for m, (c, h) in enumerate(structure):
            if c is None:
                fwd.add(f"g{m}")
                fwd.add(f"gv{m}", d)
                inv.add(f"Ig{m}", d)
                inv.add(f"divgv{m}")
            elif "divj" not in inv:
                inv.add("divj")
            if h is None:
                fwd.add(f"h{m}")
                inv.add(f"Ih{m}", d)
        self._fwd, self._inv = fwd, inv
        # the transforms' own buffers: no copies in or out (valid within one evaluation)
        self._fwd_in, self._fwd_out = interpolant.workspace("forward", (fwd.size,))
        self._inv_in, self._inv_out = interpolant.workspace("inverse", (inv.size,))
        M = interpolant.multiplier
        #: ``Σ_a (i m_a)² = -|m|²``, the interpolant applied twice (``I·I``)
        self._laplacian = np.sum(M * M, axis=0).real
        self._slabs = slabs(self.grid.shape)
        self._spectral_slabs = slabs(self.grid.spectral_shape)

    def __repr__(self):
        return f"IntegralModel({self.interp!r}, {self.eos!r}, {self.transport!r})"

    def gradient(self, a):
        """The model's gradient of a scalar field: the interpolant ``I[a]`` (Eq. 1)."""
        return self.interp.grad(a)

    def fft_count(self):
        """``{"forward": n, "inverse": m}`` transforms per :meth:`rhs` call (see the class doc)."""
        extra = self.ndim + 2 if self.dealias else 0
        return {"forward": self._fwd.size + extra, "inverse": self._inv.size + extra}

    def rhs(self, y):
        """Eqs. 10–12 (pressure kernel Eq. 13, viscous stress Eq. 16, heat current Eq. 18) at
        state ``y``; returns a new array of the same shape.

        Three passes, each over slabs of the first axis small enough for the cache: fields into
        the forward batch, derivatives into the inverse batch, pointwise pairs into the result."""
        I = self.interp
        for sl in self._slabs:
            self._fill(y, sl)
        I.forward(self._fwd_in, out=self._fwd_out)
        for sl in self._spectral_slabs:
            self._differentiate(sl)
        I.inverse(self._inv_in, out=self._inv_out)
        out = np.empty_like(y)
        for sl in self._slabs:
            self._assemble(out[:, sl], sl)
        if self.dealias:
            I.inverse(I.forward(out) * self.grid.dealias_mask, out=out)
        return out

    def _fill(self, y, sl):
        """Slab ``sl`` of the fields to transform: ρ, v, j, e, T, and as needed s, s v, g, g v, h."""
        d, fwd, fin = self.ndim, self._fwd, self._fwd_in
        f = lambda name: fwd.view(fin, name, sl)  # noqa: E731
        rho, j, e, v, T = f("rho"), f("j"), f("e"), f("v"), f("T")
        np.copyto(rho, y[0, sl])
        np.copyto(j, y[1:d + 1, sl])
        np.copyto(e, y[d + 1, sl])
        np.divide(j, rho, out=v)
        np.multiply(j[0], v[0], out=T)                             # ρ|v|², then u, then T
        for a in range(1, d):
            T += j[a] * v[a]
        np.multiply(T, -0.5, out=T)
        T += e
        T[...] = self.eos.temperature(rho, T)
        if self._variable:
            s = f("s")
            s[...] = self.transport.factor(T)
            if "sv" in fwd:
                np.multiply(s, v, out=f("sv"))
        for m, ((c, h_kind), (g, h)) in enumerate(zip(self._structure, self.eos.terms(rho, T))):
            if c is None:
                np.copyto(f(f"g{m}"), g)
                np.multiply(g, v, out=f(f"gv{m}"))
            if h_kind is None:
                np.copyto(f(f"h{m}"), h)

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

        grad_into("Irho", hat("rho"))
        vhat = hat("v")
        np.multiply(M[:, None], vhat[None], out=slot("Dv"))          # Dv[a, b] = I_a[v_b]
        np.multiply(M[:, None], hat("j")[None], out=slot("Dj"))
        grad_into("Ie", hat("e"))
        grad_into("G", hat("T"))
        if self._viscous:
            # Σ_a I_a[σ_ab] = I·I[v_b] + (1/3) I_b[θ]; with ζ I_b[θ]: V_b = η0 I·I v_b + (η0/3 + ζ0) I_b θ
            div_into("V", vhat)                                          # θ̂ in V[0], for now
            theta_hat = slot("V")[0] * (tr.viscosity / 3.0 + tr.bulk_viscosity)
            V = slot("V")
            np.multiply(theta_hat, M, out=V)
            V += (tr.viscosity * self._laplacian[sl]) * vhat
        if self._heat:
            np.multiply(self._laplacian[sl], hat("T"), out=slot("divG"))
        if self._variable:
            grad_into("Is", hat("s"))
            if "Dsv" in inv:
                np.multiply(M[:, None], hat("sv")[None], out=slot("Dsv"))
        if "divj" in inv:
            div_into("divj", hat("j"))
        for m, (c, h_kind) in enumerate(self._structure):
            if c is None:
                grad_into(f"Ig{m}", hat(f"g{m}"))
                div_into(f"divgv{m}", hat(f"gv{m}"))
            if h_kind is None:
                grad_into(f"Ih{m}", hat(f"h{m}"))

    def _assemble(self, out, sl):
        """Slab ``sl`` of the tendency: the pairs ``-(Y I[X] + X I[Y])`` of Eqs. 10–12."""
        d, tr = self.ndim, self.transport
        f = lambda name: self._fwd.view(self._fwd_in, name, sl)  # noqa: E731
        got = lambda name: self._inv.view(self._inv_out, name, sl)  # noqa: E731
        rho, v, j, e, T = f("rho"), f("v"), f("j"), f("e"), f("T")
        s = f("s") if self._variable else None
        Dv = got("Dv")
        theta = np.trace(Dv)                                           # θ = I_n[v_n]
        mom, de = out[1:d + 1], out[d + 1]
        # Eq. 10 and the convective pairs of Eqs. 11, 12
        np.multiply(rho, theta, out=out[0])
        out[0] += dot(v, got("Irho"))
        np.negative(out[0], out=out[0])
        np.multiply(j, -theta, out=mom)
        mom -= vector_dot_tensor(v, got("Dj"))
        np.multiply(e, -theta, out=de)
        de -= dot(v, got("Ie"))
        # pressure pairs (Eq. 13): −(g I[h] + h I[g]) and −((g v)·I[h] + h I·(g v))
        G = got("G")
        for m, (c, h_kind) in enumerate(self._structure):
            g = c * rho if c is not None else f(f"g{m}")
            Ig = c * got("Irho") if c is not None else got(f"Ig{m}")
            divgv = c * got("divj") if c is not None else got(f"divgv{m}")
            if h_kind == "1":
                mom -= Ig
                de -= divgv
                continue
            h, Ih = (T, G) if h_kind == "T" else (f(f"h{m}"), got(f"Ih{m}"))
            mom -= g * Ih + h * Ig
            de -= g * dot(v, Ih) + h * divgv
        # viscous pairs (Eq. 16): η I_a[σ_ab] + σ_ab I_a[η] + ζ I_b[θ] + θ I_b[ζ], and the work
        if self._viscous:
            eta0, zeta0 = tr.viscosity, tr.bulk_viscosity
            sigma = Dv + np.swapaxes(Dv, 0, 1)
            for a in range(d):
                sigma[a, a] -= (2.0 / 3.0) * theta
            V = got("V")
            Dsv = got("Dsv") if s is not None else Dv                  # I_a[s v_b], s ≡ 1 if constant
            if s is not None:
                V = s * V
                Is = got("Is")
                mom += eta0 * vector_dot_tensor(Is, sigma) + zeta0 * theta * Is
            mom += V
            de += dot(v, V) + eta0 * double_dot(sigma, Dsv) \
                + zeta0 * theta * np.trace(Dsv)
        # heat pair (Eq. 18): κ I_a[G_a] + G_a I_a[κ]
        if self._heat:
            kappa0 = tr.conductivity
            if s is None:
                de += kappa0 * got("divG")
            else:
                de += kappa0 * (s * got("divG") + dot(G, got("Is")))
