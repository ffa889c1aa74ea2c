"""The reference's fused kernels (numba, :mod:`inthydro.models.fused`): the spectral products of
:meth:`~.model.NavierStokesModel._differentiate`, the fluxes of :meth:`~.model.NavierStokesModel._flux`
and their divergence (Eqs. 7–9) in one pass each, for constant η, ζ, κ and the ideal gas or an
isothermal fluid whose pressure terms are ``c ρ + offset``.

Their arguments are named bundles: :class:`First` (where ĵ, v̂, T̂ sit in the first batch),
:class:`Gas` beside the shared :class:`~inthydro.models.fused.Pressure` and
:class:`~inthydro.models.fused.Transport`.
"""
from __future__ import annotations

from collections import namedtuple

import numpy as np

from ..fused import AVAILABLE, BLOCK, Kernel

#: the rows of ĵ, v̂ and T̂ in the first batch (< 0: not there)
First = namedtuple("First", "j v T")
#: the temperature of the state: the ideal gas' ``c_v`` (``<= 0``: isothermal at ``T0``)
Gas = namedtuple("Gas", "cv T0")

if AVAILABLE:
    from ..fused import prange

    from ..fused import (chunk_blocks, chunk_count, i_dot, ideal_gas_T, row_block, row_blocks,
                         scratch_size, strain)

    @Kernel
    def ns_spectral(d, k, first, deriv, mass, slots, o_E, kappa, scale):
        """:meth:`NavierStokesModel._differentiate` for a constant κ (``slots``: ĵ, v̂, T̂ in
        ``first``, :class:`First`): ``mass[0] = -i k·ĵ``
        (Eq. 7), ``mass[1] = −κ k² T̂`` (where ``mass`` has that row), and the strain rate
        ``E_ab = (i k_a v̂_b + i k_b v̂_a)/2`` by its independent components times ``scale``
        (the inverse's 1/N; ``o_E < 0``: not formed)."""
        i_j, i_v, i_T = slots.j, slots.v, slots.T
        heat = mass.shape[0] > 1
        axes = np.arange(d)                  # the rows a of a vector's components (i_dot)
        n = first.shape[1]
        blocks = (n + BLOCK - 1) // BLOCK
        chunks = chunk_count(blocks)
        for chunk in prange(chunks):      # scratch allocated once a chunk of blocks
            for block in range(*chunk_blocks(chunk, blocks, chunks)):
                p0, p1 = block * BLOCK, min(n, (block + 1) * BLOCK)
                nb = p1 - p0
                mass0 = mass[0, p0:p1]
                i_dot(mass0, k, first, i_j, axes, p0, p1)
                for pt in range(nb):
                    mass0[pt] = -mass0[pt]
                if heat:                                   # κ∇²T of Eq. 9
                    heat0 = mass[1, p0:p1]
                    first0 = first[i_T, p0:p1]
                    for pt in range(nb):
                        heat0[pt] = 0.0
                    for a in range(d):
                        k0 = k[a, p0:p1]
                        for pt in range(nb):
                            heat0[pt] -= (k0[pt] * k0[pt]) * first0[pt]
                    for pt in range(nb):
                        heat0[pt] *= kappa
                if o_E >= 0:
                    strain(deriv, o_E, k, first, i_v, d, p0, p1, scale)

    @Kernel
    def ns_flux(d, y, deriv, fluxes, row, pad, o_S, index, o_E, gas, pressure, transport, stress,
                sindex, heat):
        """:meth:`NavierStokesModel._flux` for the ideal gas (``T = u / (ρ c_v)``) or an isothermal
        fluid at ``T0`` (``cv <= 0``; ``gas``: :class:`Gas`; ``pressure`` its terms,
        :class:`~inthydro.models.fused.Pressure`; η, ζ of ``transport``): the symmetric ``j v + P 1 − Π`` and ``(e + P) v − Π·v`` with
        constant η, ζ (a constant κ's heat term is spectral), into ``fluxes`` (which may be the
        batch ``deriv`` is in: each block reads what it needs before it writes).  Π from the strain
        rate in ``deriv`` at ``o_S`` (< 0: inviscid), ``E_ab`` in row ``o_S + index[a, b]``.
        ``deriv`` may be padded (:func:`padded`): rows of ``row`` points, ``pad`` more each.  Random
        fluxes (docs/theory/fluctuations.md#fluctuations): ``stress`` joins Π, its component
        ``Σ_ab`` in row ``sindex[a, b]`` (``(d², points)`` with ``sindex[a, b] = a d + b``, or the
        independent components with :func:`~.layout.symmetric_index`), ``heat`` ``(d, points)`` the
        heat current (an array of no points: none)."""
        cv, T0 = gas.cv, gas.T0
        c, offset, h_is_T = pressure.c, pressure.offset, pressure.h_is_T
        eta, zeta = transport.eta, transport.zeta
        energy = o_E >= 0
        viscous = o_S >= 0
        random, random_heat = stress.shape[1] > 0, heat.shape[1] > 0
        n = y.shape[1]
        # blocks: rows cut in pieces of at most BLOCK points (consecutive in a padded batch)
        per_row, blocks = row_blocks(n, row)
        chunks = chunk_count(blocks)
        for chunk in prange(chunks):      # scratch allocated once a chunk of blocks
            v = np.empty((d, scratch_size(chunk)))
            T = np.empty(scratch_size(chunk))
            P = np.empty(scratch_size(chunk))
            theta = np.empty(scratch_size(chunk))
            Pi = np.empty((d, d, scratch_size(chunk)))
            jv = np.empty(scratch_size(chunk))
            for block in range(*chunk_blocks(chunk, blocks, chunks)):
                p0, p1, s = row_block(block, row, per_row, pad)   # deriv[., p + s]: point p
                nb = p1 - p0
                P[:] = 0.0
                theta[:] = 0.0
                jv[:] = 0.0
                for a in range(d):
                    v0 = v[a]
                    y0 = y[1 + a, p0:p1]
                    y1 = y[0, p0:p1]
                    for pt in range(nb):
                        v0[pt] = y0[pt] / y1[pt]
                for a in range(d):
                    y0 = y[1 + a, p0:p1]
                    v0 = v[a]
                    for pt in range(nb):
                        jv[pt] += y0[pt] * v0[pt]
                ideal_gas_T(T, y, jv, d, p0, p1, cv, T0)
                # no branch inside a loop over points: LLVM vectorizes only branch-free ones
                for t in range(c.shape[0]):
                    y0 = y[0, p0:p1]
                    ct, ot = c[t], offset[t]
                    if h_is_T[t]:
                        for pt in range(nb):
                            P[pt] += (ct * y0[pt] + ot) * T[pt]
                    else:
                        for pt in range(nb):
                            P[pt] += ct * y0[pt] + ot
                if viscous:
                    for a in range(d):
                        deriv0 = deriv[o_S + index[a, a], p0 + s:p1 + s]
                        for pt in range(nb):
                            theta[pt] += deriv0[pt]
                    for a in range(d):
                        for b in range(d):
                            Pi0 = Pi[a, b]
                            deriv0 = deriv[o_S + index[a, b], p0 + s:p1 + s]
                            for pt in range(nb):
                                Pi0[pt] = (2.0 * eta) * deriv0[pt]
                        Pi0 = Pi[a, a]
                        for pt in range(nb):
                            Pi0[pt] += (zeta - (2.0 / 3.0) * eta) * theta[pt]
                # the fluxes may overwrite deriv's batch from here on
                q = 0
                for a in range(d):
                    for b in range(a, d):
                        y0 = y[1 + a, p0:p1]
                        v0 = v[b]
                        fluxes0 = fluxes[q, p0:p1]
                        for pt in range(nb):
                            fluxes0[pt] = y0[pt] * v0[pt]
                        if a == b:
                            for pt in range(nb):
                                fluxes0[pt] += P[pt]
                        if viscous:
                            Pi0 = Pi[a, b]
                            for pt in range(nb):
                                fluxes0[pt] -= Pi0[pt]
                        if random:
                            stress0 = stress[sindex[a, b], p0:p1]
                            for pt in range(nb):
                                fluxes0[pt] -= stress0[pt]
                        q += 1
                if energy:
                    w = jv                                   # free since T: Π·v and Σ·v
                    for a in range(d):
                        y0 = y[d + 1, p0:p1]
                        v0 = v[a]
                        fluxes0 = fluxes[o_E + a, p0:p1]
                        for pt in range(nb):
                            fluxes0[pt] = (y0[pt] + P[pt]) * v0[pt]
                        if viscous:
                            Pi0, v1 = Pi[a, 0], v[0]
                            for pt in range(nb):
                                w[pt] = Pi0[pt] * v1[pt]
                            for b in range(1, d):
                                Pi0, v1 = Pi[a, b], v[b]
                                for pt in range(nb):
                                    w[pt] += Pi0[pt] * v1[pt]
                            for pt in range(nb):
                                fluxes0[pt] -= w[pt]
                        if random:
                            stress0, v1 = stress[sindex[a, 0], p0:p1], v[0]
                            for pt in range(nb):
                                w[pt] = stress0[pt] * v1[pt]
                            for b in range(1, d):
                                stress0, v1 = stress[sindex[a, b], p0:p1], v[b]
                                for pt in range(nb):
                                    w[pt] += stress0[pt] * v1[pt]
                            for pt in range(nb):
                                fluxes0[pt] -= w[pt]
                        if random_heat:
                            heat0 = heat[a, p0:p1]
                            for pt in range(nb):
                                fluxes0[pt] -= heat0[pt]

    @Kernel
    def ns_divergence(d, k, xhat, index, mass, tend, o_E, scale):
        """:meth:`NavierStokesModel._divergence`: ``-i k_a F̂_ab`` and ``-i k·F̂_e``, with the
        mass tendency ``mass[0]`` and the spectral heat term ``mass[1]`` (where ``mass`` has
        that row), each times ``scale`` (the inverse's 1/N)."""
        heat = mass.shape[0] > 1
        axes = np.arange(d)                  # the rows a of a vector's components (i_dot)
        n = xhat.shape[1]
        blocks = (n + BLOCK - 1) // BLOCK
        chunks = chunk_count(blocks)
        for chunk in prange(chunks):      # scratch allocated once a chunk of blocks
            for block in range(*chunk_blocks(chunk, blocks, chunks)):
                p0, p1 = block * BLOCK, min(n, (block + 1) * BLOCK)
                nb = p1 - p0
                tend0 = tend[0, p0:p1]
                mass0 = mass[0, p0:p1]
                for pt in range(nb):
                    tend0[pt] = mass0[pt] * scale
                for b in range(d):
                    tend0 = tend[1 + b, p0:p1]
                    i_dot(tend0, k, xhat, 0, index[:, b], p0, p1)
                    for pt in range(nb):
                        tend0[pt] = -tend0[pt] * scale
                if o_E >= 0:
                    tend0 = tend[d + 1, p0:p1]
                    i_dot(tend0, k, xhat, o_E, axes, p0, p1)
                    if heat:
                        mass0 = mass[1, p0:p1]
                        for pt in range(nb):
                            tend0[pt] = (mass0[pt] - tend0[pt]) * scale
                    else:
                        for pt in range(nb):
                            tend0[pt] = -tend0[pt] * scale
