"""The integral model's fused kernels (numba, :mod:`inthydro.models.fused`): the spectral
products of :meth:`~.model.IntegralModel._differentiate` and the tendency of
:meth:`~.model.IntegralModel._assemble` (Eqs. 10–12) in one pass each, for constant η, ζ, κ and
pressure terms ``(c ρ + offset) h``, ``h = T`` or 1, with or without random fluxes.

Their arguments are named bundles, not positions: :class:`Slots` (where the inverse batch's
products go), :class:`RandomSlots` (the random fluxes' fields and products) beside the shared
:class:`~inthydro.models.fused.Fields`, :class:`~inthydro.models.fused.Pressure` and
:class:`~inthydro.models.fused.Transport`; a kernel reads each by name.
"""
from __future__ import annotations

from collections import namedtuple

import numpy as np

from ..fused import AVAILABLE, BLOCK, Kernel

#: where the products of one evaluation go in the inverse batch: the row offsets of I[ρ], the
#: strain rate E (by independent components), I_a[j_b], I[e], I[T], the viscous force, I·I[T]
#: (< 0: not formed)
Slots = namedtuple("Slots", "Irho Ev Dj Ie G V divG")
#: the random fluxes' rows: Σ and Q in the forward batch, I·Σ and I·Q in the inverse (< 0: none;
#: ``divSig`` the viscous force's own rows, ``Slots.V``: I·Σ added to that force's spectrum)
RandomSlots = namedtuple("RandomSlots", "Sig Q divSig divQ")

if AVAILABLE:
    from ..fused import prange

    from ..fused import (chunk_blocks, chunk_count, force_and_work, i_dot, row_block,
                         row_blocks, scratch_size, strain, times_im)

    @Kernel
    def integral_spectral(d, m, lap, hat, out, fields, slots, transport, rand, index, scale):
        """The products of :meth:`IntegralModel._differentiate` with ``I_a = i m_a`` (the
        forward batch's slots ``fields`` and the inverse's ``slots``, :class:`Fields` and
        :class:`Slots`; η, ζ of ``transport``; the random fluxes' ``rand``): I[ρ],
        ``E_ab = (I_a[v_b] + I_b[v_a])/2`` at ``o_Ev`` (by independent components, a <= b),
        I_a[j_b], I[e], I[T], the viscous force ``η I·I v_b + (η/3 + ζ) I_b θ``,
        ``I·I[T]``, and the random fluxes' ``I·Σ`` (Σ by its independent components,
        ``index[a, b]``) and ``I·Q`` (an offset < 0: not formed), each times ``scale`` (the
        inverse's 1/N)."""
        i_rho, i_v, i_j, i_e, i_T = fields.rho, fields.v, fields.j, fields.e, fields.T
        o_Irho, o_Ev, o_Dj, o_Ie = slots.Irho, slots.Ev, slots.Dj, slots.Ie
        o_G, o_V, o_divG = slots.G, slots.V, slots.divG
        eta, zeta = transport.eta, transport.zeta
        i_Sig, i_Q, o_divSig, o_divQ = rand.Sig, rand.Q, rand.divSig, rand.divQ
        c_theta = eta / 3.0 + zeta
        axes = np.arange(d)                  # the rows a of a vector's components (i_dot)
        n = hat.shape[1]
        blocks = (n + BLOCK - 1) // BLOCK
        chunks = chunk_count(blocks)
        for chunk in prange(chunks):      # scratch allocated once a chunk of blocks
            theta = np.empty(scratch_size(chunk), dtype=np.complex128)
            for block in range(*chunk_blocks(chunk, blocks, chunks)):
                p0, p1 = block * BLOCK, min(n, (block + 1) * BLOCK)
                nb = p1 - p0
                theta[:] = 0.0
                for a in range(d):
                    times_im(out[o_Irho + a, p0:p1], m[a, p0:p1], hat[i_rho, p0:p1], scale)
                    for b in range(d):
                        times_im(out[o_Dj + a * d + b, p0:p1], m[a, p0:p1],
                                  hat[i_j + b, p0:p1], scale)
                    if o_Ie >= 0:
                        times_im(out[o_Ie + a, p0:p1], m[a, p0:p1], hat[i_e, p0:p1], scale)
                    if o_G >= 0:
                        times_im(out[o_G + a, p0:p1], m[a, p0:p1], hat[i_T, p0:p1], scale)
                    m0 = m[a, p0:p1]
                    hat0 = hat[i_v + a, p0:p1]
                    for pt in range(nb):
                        theta[pt] += complex(0.0, m0[pt]) * hat0[pt]
                strain(out, o_Ev, m, hat, i_v, d, p0, p1, scale)
                if o_V >= 0:
                    for b in range(d):
                        out0 = out[o_V + b, p0:p1]
                        m0 = m[b, p0:p1]
                        lap0 = lap[p0:p1]
                        hat0 = hat[i_v + b, p0:p1]
                        for pt in range(nb):
                            out0[pt] = (((theta[pt] * c_theta) * complex(0.0, m0[pt])
                                         + (eta * lap0[pt]) * hat0[pt]) * scale)
                if o_divG >= 0:
                    out0 = out[o_divG, p0:p1]
                    lap0 = lap[p0:p1]
                    hat0 = hat[i_T, p0:p1]
                    for pt in range(nb):
                        out0[pt] = (lap0[pt] * hat0[pt]) * scale
                if o_divSig >= 0 and o_divSig == o_V:    # I·Σ into the viscous force
                    for b in range(d):                  # (θ's scratch is free by now)
                        i_dot(theta, m, hat, i_Sig, index[:, b], p0, p1)
                        out0 = out[o_V + b, p0:p1]
                        for pt in range(nb):
                            out0[pt] += theta[pt] * scale
                elif o_divSig >= 0:                  # I·Σ (docs/theory/fluctuations.md#fluctuations)
                    for b in range(d):
                        out0 = out[o_divSig + b, p0:p1]
                        i_dot(out0, m, hat, i_Sig, index[:, b], p0, p1)
                        for pt in range(nb):
                            out0[pt] *= scale
                if o_divQ >= 0:                      # I·Q
                    out0 = out[o_divQ, p0:p1]
                    i_dot(out0, m, hat, i_Q, axes, p0, p1)
                    for pt in range(nb):
                        out0[pt] *= scale

    @Kernel
    def integral_assemble(d, fwd, inv, out, row, pad, fields, slots, pressure, transport, index,
                          rand):
        """The tendency of :meth:`IntegralModel._assemble` (Eqs. 10–12, 10–11 when ``i_e < 0``)
        into ``out``: constant transport (``transport``), pressure terms ``(c ρ + offset) h``,
        ``h = T`` or 1 (``pressure``, :class:`~inthydro.models.fused.Pressure`),
        and the random fluxes' ``I·Σ``, its work ``v·(I·Σ) + Σ:I[v]`` and ``I·Q`` (an offset
        < 0: none).  ``inv`` holds the strain rate ``E_ab`` at ``o_Ev + index[a, b]``; it may
        be padded (:func:`padded`): rows of ``row`` points, ``pad`` more each."""
        i_rho, i_v, i_j, i_e, i_T = fields.rho, fields.v, fields.j, fields.e, fields.T
        o_Irho, o_Ev, o_Dj, o_Ie = slots.Irho, slots.Ev, slots.Dj, slots.Ie
        o_G, o_V, o_divG = slots.G, slots.V, slots.divG
        c, offset, h_is_T = pressure.c, pressure.offset, pressure.h_is_T
        eta, zeta, kappa = transport.eta, transport.zeta, transport.kappa
        i_Sig, o_divSig, o_divQ = rand.Sig, rand.divSig, rand.divQ
        energy = i_e >= 0
        n = fwd.shape[1]
        # blocks: rows cut in pieces of at most BLOCK points (consecutive in a padded batch)
        per_row, blocks = row_blocks(n, row)
        chunks = chunk_count(blocks)
        for chunk in prange(chunks):      # scratch allocated once a chunk of blocks
            theta = np.empty(scratch_size(chunk))
            divj = np.empty(scratch_size(chunk))
            work = np.empty(scratch_size(chunk))
            for block in range(*chunk_blocks(chunk, blocks, chunks)):
                p0, p1, s = row_block(block, row, per_row, pad)   # inv[., p + s]: point p
                nb = p1 - p0
                theta[:] = 0.0
                divj[:] = 0.0
                work[:] = 0.0
                for a in range(d):
                    inv0 = inv[o_Ev + index[a, a], p0 + s:p1 + s]
                    for pt in range(nb):
                        theta[pt] += inv0[pt]
                    inv0 = inv[o_Dj + a * d + a, p0 + s:p1 + s]
                    for pt in range(nb):
                        divj[pt] += inv0[pt]
                # Eq. 10 and the convective pairs of Eqs. 11, 12
                out0 = out[0, p0:p1]
                fwd0 = fwd[i_rho, p0:p1]
                for pt in range(nb):
                    out0[pt] = fwd0[pt] * theta[pt]
                for a in range(d):
                    out0 = out[0, p0:p1]
                    fwd0 = fwd[i_v + a, p0:p1]
                    inv0 = inv[o_Irho + a, p0 + s:p1 + s]
                    for pt in range(nb):
                        out0[pt] += fwd0[pt] * inv0[pt]
                out0 = out[0, p0:p1]
                for pt in range(nb):
                    out0[pt] = -out0[pt]
                for b in range(d):
                    out0 = out[1 + b, p0:p1]
                    fwd0 = fwd[i_j + b, p0:p1]
                    for pt in range(nb):
                        out0[pt] = fwd0[pt] * -theta[pt]
                    for a in range(d):
                        out0 = out[1 + b, p0:p1]
                        fwd0 = fwd[i_v + a, p0:p1]
                        inv0 = inv[o_Dj + a * d + b, p0 + s:p1 + s]
                        for pt in range(nb):
                            out0[pt] -= fwd0[pt] * inv0[pt]
                if energy:
                    out0 = out[d + 1, p0:p1]
                    fwd0 = fwd[i_e, p0:p1]
                    for pt in range(nb):
                        out0[pt] = fwd0[pt] * -theta[pt]
                    for a in range(d):
                        out0 = out[d + 1, p0:p1]
                        fwd0 = fwd[i_v + a, p0:p1]
                        inv0 = inv[o_Ie + a, p0 + s:p1 + s]
                        for pt in range(nb):
                            out0[pt] -= fwd0[pt] * inv0[pt]
                # pressure pairs (Eq. 13), g = c ρ + offset: I[g] = c I[ρ],
                # I·(g v) = c I·j + offset θ
                for t in range(c.shape[0]):
                    if not h_is_T[t]:
                        for b in range(d):
                            out0 = out[1 + b, p0:p1]
                            inv0 = inv[o_Irho + b, p0 + s:p1 + s]
                            for pt in range(nb):
                                out0[pt] -= c[t] * inv0[pt]
                        if energy:
                            out0 = out[d + 1, p0:p1]
                            for pt in range(nb):
                                out0[pt] -= c[t] * divj[pt] + offset[t] * theta[pt]
                        continue
                    for b in range(d):
                        fwd0 = fwd[i_rho, p0:p1]
                        out0 = out[1 + b, p0:p1]
                        inv0 = inv[o_G + b, p0 + s:p1 + s]
                        fwd1 = fwd[i_T, p0:p1]
                        inv1 = inv[o_Irho + b, p0 + s:p1 + s]
                        for pt in range(nb):
                            g = c[t] * fwd0[pt] + offset[t]
                            out0[pt] -= g * inv0[pt] + fwd1[pt] * (c[t] * inv1[pt])
                    if energy:
                        work[:] = 0.0
                        for b in range(d):
                            fwd0 = fwd[i_v + b, p0:p1]
                            inv0 = inv[o_G + b, p0 + s:p1 + s]
                            for pt in range(nb):
                                work[pt] += fwd0[pt] * inv0[pt]
                        fwd0 = fwd[i_rho, p0:p1]
                        out0 = out[d + 1, p0:p1]
                        fwd1 = fwd[i_T, p0:p1]
                        for pt in range(nb):
                            g = c[t] * fwd0[pt] + offset[t]
                            divgv = c[t] * divj[pt] + offset[t] * theta[pt]
                            out0[pt] -= g * work[pt] + fwd1[pt] * divgv
                # viscous pairs (Eq. 16) with constant η, ζ: the force, and its work
                # v·force + η σ:I[v] + ζ θ²
                if o_V >= 0:
                    force_and_work(out, inv, fwd, o_V, i_v, d, p0, p1, s, work, energy)
                    if energy:
                        out0 = out[d + 1, p0:p1]
                        for pt in range(nb):
                            out0[pt] += work[pt]
                        if eta != 0.0:         # σ:I[v] = σ:E, σ = 2E − (2/3) θ 1
                            work[:] = 0.0
                            for a in range(d):
                                for b in range(d):
                                    inv0 = inv[o_Ev + index[a, b], p0 + s:p1 + s]
                                    if a == b:     # no branch inside a loop over points
                                        for pt in range(nb):
                                            sigma = 2.0 * inv0[pt] - (2.0 / 3.0) * theta[pt]
                                            work[pt] += sigma * inv0[pt]
                                    else:
                                        for pt in range(nb):
                                            work[pt] += (2.0 * inv0[pt]) * inv0[pt]
                            out0 = out[d + 1, p0:p1]
                            for pt in range(nb):
                                out0[pt] += eta * work[pt]
                        if zeta != 0.0:
                            out0 = out[d + 1, p0:p1]
                            for pt in range(nb):
                                out0[pt] += zeta * theta[pt] * theta[pt]
                # heat pair (Eq. 18) with constant κ: κ I·I[T]
                if o_divG >= 0:
                    out0 = out[d + 1, p0:p1]
                    inv0 = inv[o_divG, p0 + s:p1 + s]
                    for pt in range(nb):
                        out0[pt] += kappa * inv0[pt]
                # random fluxes (docs/theory/fluctuations.md#fluctuations): I·Σ, and the work
                # v·(I·Σ) + Σ:I[v] plus I·Q
                # (I·Σ folded into the viscous force, o_divSig = o_V: its force and work came
                # with that force's; Σ:I[v] is left)
                if o_divSig >= 0:
                    folded = o_divSig == o_V
                    if not folded:
                        force_and_work(out, inv, fwd, o_divSig, i_v, d, p0, p1, s, work,
                                       energy)
                    if energy:
                        divj[:] = 0.0                # free by now: Σ:I[v] = Σ:E
                        for a in range(d):
                            for b in range(d):
                                fwd0 = fwd[i_Sig + index[a, b], p0:p1]
                                inv0 = inv[o_Ev + index[a, b], p0 + s:p1 + s]
                                for pt in range(nb):
                                    divj[pt] += fwd0[pt] * inv0[pt]
                        out0 = out[d + 1, p0:p1]
                        if folded:
                            for pt in range(nb):
                                out0[pt] += divj[pt]
                        else:
                            for pt in range(nb):
                                out0[pt] += work[pt] + divj[pt]
                if o_divQ >= 0:
                    out0 = out[d + 1, p0:p1]
                    inv0 = inv[o_divQ, p0 + s:p1 + s]
                    for pt in range(nb):
                        out0[pt] += inv0[pt]
