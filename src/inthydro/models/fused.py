"""Fused pointwise kernels of the models' hot path (numba, ``parallel=True``), for the common
configurations: constant η, ζ, κ and pressure terms ``g = c ρ + g_offset`` with ``h = T`` or
``h ≡ 1`` (the ideal gas, Tait, the linear law, each isothermal), with or without random
fluxes.

Each kernel is one pass over the grid (or the half spectrum) that does what the numpy path of
:class:`~.integral.IntegralModel` and :class:`~.navier_stokes.NavierStokesModel` does in several,
point by point in the same order of operations, so the two agree to round-off; the numpy path
stays the reference (``fused=False``) and the one for every other configuration.  Fields are
passed flattened, ``(components, points)``: the kernels do not depend on the dimension.

Why numba and not numexpr (benchmarks/step.py, 2 cores): numexpr evaluates one output per
expression, re-reading the inputs for each, while the tendency of the integral model is ``d + 2``
outputs sharing θ, σ and the pressure factors, and the spectral products are ``2d² + 4d + 1``
outputs of 9 inputs; one numba pass writes them all.  On a single 10-input expression at 128³
numexpr and numba ran level (44 ms and 41 ms, numpy 69 ms), so the gain is in the fusion.

Threads: numba reads ``NUMBA_NUM_THREADS`` once, at import; when it is unset and
``INTHYDRO_THREADS`` is set, this module sets it to that before importing numba, and every call
runs on at most the threads of the model's transforms.  The ``workqueue`` threading layer is
used unless ``NUMBA_THREADING_LAYER`` says otherwise: its idle threads sleep, and do not take
the cores FFTW needs (see :func:`inthydro.fft._import_pyfftw`).
"""
from __future__ import annotations

import os

from ..fft import env_threads

if env_threads():
    os.environ.setdefault("NUMBA_NUM_THREADS", str(env_threads()))
os.environ.setdefault("NUMBA_THREADING_LAYER", "workqueue")

try:
    import numba
    from numba import njit, prange
except ImportError:  # pragma: no cover - numba is optional: the numpy path runs
    numba = None

import numpy as np

AVAILABLE = numba is not None
#: points per block of a kernel (its scratch: a few blocks of float64, in L1)
BLOCK = 512


def threads(n):
    """Run the next kernels on at most ``n`` threads (numba's own limit at import caps it)."""
    if AVAILABLE:
        numba.set_num_threads(max(1, min(int(n), numba.config.NUMBA_NUM_THREADS)))


def flat(a, lead=1):
    """``a`` as ``(components, points)``: a view, never a copy (a kernel writing into a copy
    would write nowhere)."""
    if not a.flags.c_contiguous:
        raise ValueError(f"array of shape {a.shape} and strides {a.strides}: not C-contiguous")
    return a.reshape(a.shape[:lead] + (-1,))


def padded(real, spectrum):
    """``(buffer, pad)``: a batch of real fields ``real`` as ``(components, points)`` for a
    kernel — itself (``pad = 0``) when C-contiguous, else the in-place inverse's padded layout
    (:meth:`inthydro.fft.Transforms.workspace`: ``real`` the first ``n`` entries of each row of
    the real view of ``spectrum``, ``pad`` entries more a row)."""
    if real.flags.c_contiguous:
        return flat(real), 0
    buf = spectrum.view(np.float64)
    n = real.shape[-1]
    if (buf.shape[:-1] != real.shape[:-1] or real.strides != buf.strides
            or real.__array_interface__["data"][0] != buf.__array_interface__["data"][0]):
        raise ValueError(f"array of shape {real.shape} and strides {real.strides}: neither "
                         "C-contiguous nor the padded real view of its spectra")
    return flat(buf), buf.shape[-1] - n


def terms_of(eos):
    """``(c, offset, h_is_T)`` arrays of the pressure terms ``g = c ρ + offset``, ``h ∈ {T, 1}``,
    or None when a term is of another form (the numpy path then runs)."""
    terms = eos.pressure_terms
    if not all(t.g_per_density is not None and (t.h is None or t.h_is_temperature)
               for t in terms):
        return None
    return (np.array([t.g_per_density for t in terms], dtype=float),
            np.array([t.g_offset for t in terms], dtype=float),
            np.array([t.h is not None for t in terms], dtype=np.bool_))


def pressure_terms(model, fused, also=True, needs=""):
    """The pressure terms (:func:`terms_of`) the fused kernels take for ``model``, or None where
    the numpy path runs: numba installed, constant η, ζ, κ, pressure terms ``(c ρ + offset) h``
    with ``h = T`` or 1, one process's fields (the kernels index the whole grid: Nyquist planes,
    slabs), and ``also`` (a model's own condition, ``needs`` saying what it is).  ``fused``:
    None takes the kernels where they apply, False never, True requires them (else a one-line
    ValueError)."""
    terms = terms_of(model.eos) if AVAILABLE else None
    applies = (terms is not None and model.transport.constant
               and not model.grid.layout.distributed and also)
    if fused and not applies:
        why = "numba is not installed" if not AVAILABLE else (
            "it needs one process's fields, constant transport and pressure terms "
            f"(c rho + offset) h, h = T or 1{needs}")
        raise ValueError(f"fused={fused!r}: no fused kernel for {model!r}: {why}")
    return terms if applies and fused is not False else None


if AVAILABLE:
    _jit = njit(parallel=True, cache=True, fastmath=False, nogil=True)

    @njit(cache=True, inline="always")
    def _row_block(block, row, per_row, pad):
        """Block ``block`` of a batch of rows of ``row`` points, each cut in ``per_row`` pieces
        of at most BLOCK points (consecutive in a padded batch): its points ``p0 … p1 − 1`` and
        the offset ``s`` of point p in a batch padded by ``pad`` a row (``[., p + s]``)."""
        r, part = block // per_row, block % per_row
        p0 = r * row + part * BLOCK
        return p0, min(p0 + BLOCK, (r + 1) * row), r * pad

    @njit(cache=True, inline="always")
    def _force_and_work(out, inv, fwd, o, i_v, d, p0, p1, s, work, energy):
        """Add the force ``inv[o … o + d − 1]`` to the momentum tendencies ``out[1 … d]`` of
        points ``p0 … p1 − 1`` and, with ``energy``, put its work ``v·force`` in ``work``."""
        for b in range(d):
            for p in range(p0, p1):
                out[1 + b, p] += inv[o + b, p + s]
        if energy:
            work[:] = 0.0
            for b in range(d):
                for p in range(p0, p1):
                    work[p - p0] += fwd[i_v + b, p] * inv[o + b, p + s]

    # Every kernel runs over blocks of BLOCK points, one field at a time within a block: a
    # point-by-point loop over 40 fields spaced by a power of two in memory maps them all
    # to the same cache sets (45 such streams ran 5-10x slower per byte than 10 here).

    @_jit
    def integral_spectral(d, m, lap, hat, out, i_rho, i_v, i_j, i_e, i_T,
                          o_Irho, o_Dv, o_Dj, o_Ie, o_G, o_V, o_divG, eta, zeta,
                          index, i_Sig, i_Q, o_divSig, o_divQ, scale):
        """The products of :meth:`IntegralModel._differentiate` with ``I_a = i m_a``: I[ρ],
        I_a[v_b], I_a[j_b], I[e], I[T], the viscous force ``η I·I v_b + (η/3 + ζ) I_b θ``,
        ``I·I[T]``, and the random fluxes' ``I·Σ`` (Σ by its independent components,
        ``index[a, b]``) and ``I·Q`` (an offset < 0: not formed), each times ``scale`` (the
        inverse's 1/N)."""
        c_theta = eta / 3.0 + zeta
        n = hat.shape[1]
        for block in prange((n + BLOCK - 1) // BLOCK):
            p0, p1 = block * BLOCK, min(n, (block + 1) * BLOCK)
            theta = np.zeros(p1 - p0, dtype=np.complex128)
            for a in range(d):
                for p in range(p0, p1):
                    out[o_Irho + a, p] = (complex(0.0, m[a, p]) * hat[i_rho, p]) * scale
                for b in range(d):
                    for p in range(p0, p1):
                        out[o_Dv + a * d + b, p] = (complex(0.0, m[a, p]) * hat[i_v + b, p]) * scale
                    for p in range(p0, p1):
                        out[o_Dj + a * d + b, p] = (complex(0.0, m[a, p]) * hat[i_j + b, p]) * scale
                if o_Ie >= 0:
                    for p in range(p0, p1):
                        out[o_Ie + a, p] = (complex(0.0, m[a, p]) * hat[i_e, p]) * scale
                if o_G >= 0:
                    for p in range(p0, p1):
                        out[o_G + a, p] = (complex(0.0, m[a, p]) * hat[i_T, p]) * scale
                for p in range(p0, p1):
                    theta[p - p0] += complex(0.0, m[a, p]) * hat[i_v + a, p]
            if o_V >= 0:
                for b in range(d):
                    for p in range(p0, p1):
                        out[o_V + b, p] = (((theta[p - p0] * c_theta) * complex(0.0, m[b, p])
                                            + (eta * lap[p]) * hat[i_v + b, p]) * scale)
            if o_divG >= 0:
                for p in range(p0, p1):
                    out[o_divG, p] = (lap[p] * hat[i_T, p]) * scale
            if o_divSig >= 0:                    # I·Σ (docs/theory.md §13)
                for b in range(d):
                    for p in range(p0, p1):
                        out[o_divSig + b, p] = complex(0.0, m[0, p]) * hat[i_Sig + index[0, b], p]
                    for a in range(1, d):
                        for p in range(p0, p1):
                            out[o_divSig + b, p] += (complex(0.0, m[a, p])
                                                     * hat[i_Sig + index[a, b], p])
                    for p in range(p0, p1):
                        out[o_divSig + b, p] *= scale
            if o_divQ >= 0:                      # I·Q
                for p in range(p0, p1):
                    out[o_divQ, p] = complex(0.0, m[0, p]) * hat[i_Q, p]
                for a in range(1, d):
                    for p in range(p0, p1):
                        out[o_divQ, p] += complex(0.0, m[a, p]) * hat[i_Q + a, p]
                for p in range(p0, p1):
                    out[o_divQ, p] *= scale

    @_jit
    def integral_assemble(d, fwd, inv, out, row, pad, i_rho, i_v, i_j, i_e, i_T,
                          o_Irho, o_Dv, o_Dj, o_Ie, o_G, o_V, o_divG,
                          c, offset, h_is_T, eta, zeta, kappa, index, i_Sig, o_divSig, o_divQ):
        """The tendency of :meth:`IntegralModel._assemble` (Eqs. 10–12, 10–11 when ``i_e < 0``)
        into ``out``: constant transport, pressure terms ``(c ρ + offset) h``, ``h = T`` or 1,
        and the random fluxes' ``I·Σ``, its work ``v·(I·Σ) + Σ:I[v]`` and ``I·Q`` (an offset
        < 0: none).  ``inv`` may be padded (:func:`padded`): rows of ``row`` points, ``pad``
        more each."""
        energy = i_e >= 0
        n = fwd.shape[1]
        # blocks: rows cut in pieces of at most BLOCK points (consecutive in a padded batch)
        per_row = (row + BLOCK - 1) // BLOCK
        for block in prange((n // row) * per_row):
            p0, p1, s = _row_block(block, row, per_row, pad)   # inv[., p + s]: point p
            nb = p1 - p0
            theta = np.zeros(nb)
            divj = np.zeros(nb)
            work = np.zeros(nb)
            for a in range(d):
                for p in range(p0, p1):
                    theta[p - p0] += inv[o_Dv + a * d + a, p + s]
                for p in range(p0, p1):
                    divj[p - p0] += inv[o_Dj + a * d + a, p + s]
            # Eq. 10 and the convective pairs of Eqs. 11, 12
            for p in range(p0, p1):
                out[0, p] = fwd[i_rho, p] * theta[p - p0]
            for a in range(d):
                for p in range(p0, p1):
                    out[0, p] += fwd[i_v + a, p] * inv[o_Irho + a, p + s]
            for p in range(p0, p1):
                out[0, p] = -out[0, p]
            for b in range(d):
                for p in range(p0, p1):
                    out[1 + b, p] = fwd[i_j + b, p] * -theta[p - p0]
                for a in range(d):
                    for p in range(p0, p1):
                        out[1 + b, p] -= fwd[i_v + a, p] * inv[o_Dj + a * d + b, p + s]
            if energy:
                for p in range(p0, p1):
                    out[d + 1, p] = fwd[i_e, p] * -theta[p - p0]
                for a in range(d):
                    for p in range(p0, p1):
                        out[d + 1, p] -= fwd[i_v + a, p] * inv[o_Ie + a, p + s]
            # pressure pairs (Eq. 13), g = c ρ + offset: I[g] = c I[ρ], I·(g v) = c I·j + offset θ
            for t in range(c.shape[0]):
                if not h_is_T[t]:
                    for b in range(d):
                        for p in range(p0, p1):
                            out[1 + b, p] -= c[t] * inv[o_Irho + b, p + s]
                    if energy:
                        for p in range(p0, p1):
                            out[d + 1, p] -= c[t] * divj[p - p0] + offset[t] * theta[p - p0]
                    continue
                for b in range(d):
                    for p in range(p0, p1):
                        g = c[t] * fwd[i_rho, p] + offset[t]
                        out[1 + b, p] -= (g * inv[o_G + b, p + s]
                                          + fwd[i_T, p] * (c[t] * inv[o_Irho + b, p + s]))
                if energy:
                    work[:] = 0.0
                    for b in range(d):
                        for p in range(p0, p1):
                            work[p - p0] += fwd[i_v + b, p] * inv[o_G + b, p + s]
                    for p in range(p0, p1):
                        g = c[t] * fwd[i_rho, p] + offset[t]
                        divgv = c[t] * divj[p - p0] + offset[t] * theta[p - p0]
                        out[d + 1, p] -= g * work[p - p0] + fwd[i_T, p] * divgv
            # viscous pairs (Eq. 16) with constant η, ζ: the force, and its work
            # v·force + η σ:I[v] + ζ θ²
            if o_V >= 0:
                _force_and_work(out, inv, fwd, o_V, i_v, d, p0, p1, s, work, energy)
                if energy:
                    for p in range(p0, p1):
                        out[d + 1, p] += work[p - p0]
                    if eta != 0.0:
                        work[:] = 0.0
                        for a in range(d):
                            for b in range(d):
                                for p in range(p0, p1):
                                    sigma = inv[o_Dv + a * d + b, p + s] + inv[o_Dv + b * d + a, p + s]
                                    if a == b:
                                        sigma -= (2.0 / 3.0) * theta[p - p0]
                                    work[p - p0] += sigma * inv[o_Dv + a * d + b, p + s]
                        for p in range(p0, p1):
                            out[d + 1, p] += eta * work[p - p0]
                    if zeta != 0.0:
                        for p in range(p0, p1):
                            out[d + 1, p] += zeta * theta[p - p0] * theta[p - p0]
            # heat pair (Eq. 18) with constant κ: κ I·I[T]
            if o_divG >= 0:
                for p in range(p0, p1):
                    out[d + 1, p] += kappa * inv[o_divG, p + s]
            # random fluxes (docs/theory.md §13): I·Σ, and the work v·(I·Σ) + Σ:I[v] plus I·Q
            if o_divSig >= 0:
                _force_and_work(out, inv, fwd, o_divSig, i_v, d, p0, p1, s, work, energy)
                if energy:
                    divj[:] = 0.0                # free by now: Σ:I[v]
                    for a in range(d):
                        for b in range(d):
                            for p in range(p0, p1):
                                divj[p - p0] += (fwd[i_Sig + index[a, b], p]
                                                 * inv[o_Dv + a * d + b, p + s])
                    for p in range(p0, p1):
                        out[d + 1, p] += work[p - p0] + divj[p - p0]
            if o_divQ >= 0:
                for p in range(p0, p1):
                    out[d + 1, p] += inv[o_divQ, p + s]

    @_jit
    def ns_spectral(d, k, first, deriv, mass, i_j, i_v, i_T, o_Dv, o_DT, scale):
        """:meth:`NavierStokesModel._differentiate`: ``-i k·ĵ`` (Eq. 7), ``i k_a v̂_b``,
        ``i k T̂`` (an offset < 0: not formed), the last two times ``scale`` (the inverse's
        1/N)."""
        n = first.shape[1]
        for block in prange((n + BLOCK - 1) // BLOCK):
            p0, p1 = block * BLOCK, min(n, (block + 1) * BLOCK)
            for p in range(p0, p1):
                mass[p] = complex(0.0, k[0, p]) * first[i_j, p]
            for a in range(1, d):
                for p in range(p0, p1):
                    mass[p] += complex(0.0, k[a, p]) * first[i_j + a, p]
            for p in range(p0, p1):
                mass[p] = -mass[p]
            for a in range(d):
                if o_Dv >= 0:
                    for b in range(d):
                        for p in range(p0, p1):
                            deriv[o_Dv + a * d + b, p] = (complex(0.0, k[a, p])
                                                          * first[i_v + b, p]) * scale
                if o_DT >= 0:
                    for p in range(p0, p1):
                        deriv[o_DT + a, p] = (complex(0.0, k[a, p]) * first[i_T, p]) * scale

    @_jit
    def ns_flux(d, y, deriv, fluxes, row, pad, o_Dv, o_DT, o_E, cv, T0, c, offset, h_is_T,
                eta, zeta, kappa, stress, sindex, heat):
        """:meth:`NavierStokesModel._flux` for the ideal gas (``T = u / (ρ c_v)``) or an
        isothermal fluid at ``T0`` (``cv <= 0``): the symmetric ``j v + P 1 − Π`` and
        ``(e + P) v − Π·v − κ∇T`` with constant η, ζ, κ, into ``fluxes`` (which may be the
        batch ``deriv`` is in: each block reads what it needs before it writes).  ``deriv``
        may be padded (:func:`padded`): rows of ``row`` points, ``pad`` more each.  Random
        fluxes (docs/theory.md §13): ``stress`` joins Π, its component ``Σ_ab`` in row
        ``sindex[a, b]`` (``(d², points)`` with ``sindex[a, b] = a d + b``, or the independent
        components with :func:`~.layout.symmetric_index`), ``heat`` ``(d, points)`` the heat
        current (an array of no points: none)."""
        energy = o_E >= 0
        viscous = o_Dv >= 0
        random, random_heat = stress.shape[1] > 0, heat.shape[1] > 0
        n = y.shape[1]
        # blocks: rows cut in pieces of at most BLOCK points (consecutive in a padded batch)
        per_row = (row + BLOCK - 1) // BLOCK
        for block in prange((n // row) * per_row):
            p0, p1, s = _row_block(block, row, per_row, pad)   # deriv[., p + s]: point p
            nb = p1 - p0
            v = np.empty((d, nb))
            T = np.empty(nb)
            P = np.zeros(nb)
            theta = np.zeros(nb)
            Pi = np.empty((d, d, nb))
            DT = np.empty((d, nb))
            jv = np.zeros(nb)
            for a in range(d):
                for p in range(p0, p1):
                    v[a, p - p0] = y[1 + a, p] / y[0, p]
            for a in range(d):
                for p in range(p0, p1):
                    jv[p - p0] += y[1 + a, p] * v[a, p - p0]
            for p in range(p0, p1):
                T[p - p0] = (y[d + 1, p] - 0.5 * jv[p - p0]) / (y[0, p] * cv) if cv > 0.0 else T0
            for t in range(c.shape[0]):
                for p in range(p0, p1):
                    g = c[t] * y[0, p] + offset[t]
                    P[p - p0] += g * T[p - p0] if h_is_T[t] else g
            if viscous:
                for a in range(d):
                    for p in range(p0, p1):
                        theta[p - p0] += deriv[o_Dv + a * d + a, p + s]
                for a in range(d):
                    for b in range(d):
                        for p in range(p0, p1):
                            Pi[a, b, p - p0] = eta * (deriv[o_Dv + a * d + b, p + s]
                                                      + deriv[o_Dv + b * d + a, p + s])
                    for p in range(p0, p1):
                        Pi[a, a, p - p0] += (zeta - (2.0 / 3.0) * eta) * theta[p - p0]
            if o_DT >= 0:
                for a in range(d):
                    for p in range(p0, p1):
                        DT[a, p - p0] = deriv[o_DT + a, p + s]
            # the fluxes may overwrite deriv's batch from here on
            q = 0
            for a in range(d):
                for b in range(a, d):
                    for p in range(p0, p1):
                        f = y[1 + a, p] * v[b, p - p0]
                        if a == b:
                            f += P[p - p0]
                        if viscous:
                            f -= Pi[a, b, p - p0]
                        if random:
                            f -= stress[sindex[a, b], p]
                        fluxes[q, p] = f
                    q += 1
            if energy:
                for a in range(d):
                    for p in range(p0, p1):
                        fe = (y[d + 1, p] + P[p - p0]) * v[a, p - p0]
                        if viscous:
                            piv = Pi[a, 0, p - p0] * v[0, p - p0]
                            for b in range(1, d):
                                piv += Pi[a, b, p - p0] * v[b, p - p0]
                            fe -= piv
                        if o_DT >= 0:
                            fe -= kappa * DT[a, p - p0]
                        if random:
                            sv = stress[sindex[a, 0], p] * v[0, p - p0]
                            for b in range(1, d):
                                sv += stress[sindex[a, b], p] * v[b, p - p0]
                            fe -= sv
                        if random_heat:
                            fe -= heat[a, p]
                        fluxes[o_E + a, p] = fe

    @_jit
    def ns_divergence(d, k, xhat, index, mass, tend, o_E, scale):
        """:meth:`NavierStokesModel._divergence`: ``-i k_a F̂_ab`` and ``-i k·F̂_e``, with the
        mass tendency, each times ``scale`` (the inverse's 1/N)."""
        n = xhat.shape[1]
        for block in prange((n + BLOCK - 1) // BLOCK):
            p0, p1 = block * BLOCK, min(n, (block + 1) * BLOCK)
            for p in range(p0, p1):
                tend[0, p] = mass[p] * scale
            for b in range(d):
                for p in range(p0, p1):
                    tend[1 + b, p] = complex(0.0, k[0, p]) * xhat[index[0, b], p]
                for a in range(1, d):
                    for p in range(p0, p1):
                        tend[1 + b, p] += complex(0.0, k[a, p]) * xhat[index[a, b], p]
                for p in range(p0, p1):
                    tend[1 + b, p] = -tend[1 + b, p] * scale
            if o_E >= 0:
                for p in range(p0, p1):
                    tend[d + 1, p] = complex(0.0, k[0, p]) * xhat[o_E, p]
                for a in range(1, d):
                    for p in range(p0, p1):
                        tend[d + 1, p] += complex(0.0, k[a, p]) * xhat[o_E + a, p]
                for p in range(p0, p1):
                    tend[d + 1, p] = -tend[d + 1, p] * scale

    @_jit
    def _planes(a, sx, sy, sz, Ax, Ay, Az):
        """The alternating means of ``a`` (components, nx, ny, nz) along each axis:
        ``Ax[c, j, k] = mean_i s_i a[c, i, j, k]`` and likewise ``Ay``, ``Az``."""
        nc, nx, ny, nz = a.shape
        for q in prange(nc * ny):
            c, j = q // ny, q % ny
            for k in range(nz):
                Ax[c, j, k] = 0.0
            for i in range(nx):
                for k in range(nz):
                    Ax[c, j, k] += sx[i] * a[c, i, j, k]
            for k in range(nz):
                Ax[c, j, k] /= nx
        for q in prange(nc * nx):
            c, i = q // nx, q % nx
            for k in range(nz):
                Ay[c, i, k] = 0.0
            for j in range(ny):
                t = 0.0
                for k in range(nz):
                    Ay[c, i, k] += sy[j] * a[c, i, j, k]
                    t += sz[k] * a[c, i, j, k]
                Az[c, i, j] = t / nz
            for k in range(nz):
                Ay[c, i, k] /= ny

    @_jit
    def _subtract(a, sx, sy, sz, ex, ey, ez, Ax, Ay, Az):
        """``a`` less its Nyquist modes: ``(1 − N_x)(1 − N_y)(1 − N_z) a`` expanded, the ``N``
        of odd axes (``e* = 0``) left out; every product from the planes: ``N_x a = s_i Ax``,
        ``N_x N_y a = s_i s_j Bxy[k]`` with ``Bxy = mean_j s_j Ax``, and so on."""
        nc, nx, ny, nz = a.shape
        Bxy = np.zeros((nc, nz))
        Bxz = np.zeros((nc, ny))
        Byz = np.zeros((nc, nx))
        C = np.zeros(nc)
        for c in range(nc):
            for j in range(ny):
                for k in range(nz):
                    Bxy[c, k] += sy[j] * Ax[c, j, k] / ny
                    Bxz[c, j] += sz[k] * Ax[c, j, k] / nz
            for i in range(nx):
                for k in range(nz):
                    Byz[c, i] += sz[k] * Ay[c, i, k] / nz
            for k in range(nz):
                C[c] += sz[k] * Bxy[c, k] / nz
        for q in prange(nc * nx):
            c, i = q // nx, q % nx
            for j in range(ny):
                for k in range(nz):
                    one = ex * sx[i] * Ax[c, j, k] + ey * sy[j] * Ay[c, i, k] + ez * sz[k] * Az[c, i, j]
                    two = (ex * ey * sx[i] * sy[j] * Bxy[c, k] + ex * ez * sx[i] * sz[k] * Bxz[c, j]
                           + ey * ez * sy[j] * sz[k] * Byz[c, i])
                    three = ex * ey * ez * sx[i] * sy[j] * sz[k] * C[c]
                    a[c, i, j, k] -= one - two + three


class NyquistRemover:
    """:meth:`Grid.remove_nyquist` of a ``(components, *grid.shape)`` array in one read pass and
    one write pass (numba; numpy's version takes two passes and a transposed copy per axis):
    with the projections ``N_a`` on the Nyquist mode of each even axis, which commute,
    ``(1 − N_x)(1 − N_y)(1 − N_z) = 1 − ΣN_a + ΣN_aN_b − N_xN_yN_z``, every product formed
    from the three planes of alternating means (docs/theory.md §5).  A 2D (1D) grid is a 3D
    one with a first axis (two axes) of length 1: odd, no Nyquist mode."""

    def __init__(self, grid, components):
        shape = (1,) * (3 - grid.ndim) + tuple(grid.shape)
        self.shape3 = shape
        self.signs = [(-1.0) ** np.arange(n) for n in shape]
        self.even = [1.0 if n % 2 == 0 and n > 1 else 0.0 for n in shape]
        nx, ny, nz = shape
        self.Ax = np.empty((components, ny, nz))
        self.Ay = np.empty((components, nx, nz))
        self.Az = np.empty((components, nx, ny))

    def __call__(self, a):
        """Remove the Nyquist modes of ``a`` in place; returns ``a``."""
        if not any(self.even):
            return a
        a3 = a.reshape((a.shape[0],) + self.shape3)
        sx, sy, sz = self.signs
        _planes(a3, sx, sy, sz, self.Ax, self.Ay, self.Az)
        _subtract(a3, sx, sy, sz, *self.even, self.Ax, self.Ay, self.Az)
        return a
