"""Counter-based unit normals: number n of a sample is a function of the sample's key and of n
alone, so any block of the whole grid's sample is drawn by itself — on any number of threads or
ranks, the same numbers (docs/theory/fluctuations.md#random-stream).

The bits are those of **Philox4x32-10** (Salmon, Moraes, Dror & Shaw, *Parallel random numbers:
as easy as 1, 2, 3*, SC'11, the counter-based generator of Random123): a bijection of a 128-bit
counter keyed by 64 bits, ten rounds of two 32×32→64-bit products, checked against Random123's
known-answer vectors.  The normals are the **ziggurat** of Marsaglia & Tsang (J. Stat. Softw. 5(8),
2000) in the 256-layer, 52-bit form of numpy's ``standard_normal``: given the same 64-bit numbers
it gives numpy's normals (to its tables' last bits) taking the same numbers.

A sample is identified by ``ids = (k0, k1, word)``, three 32-bit words (the key and the
counter's fourth word), drawn from the run's Generator per sample (:mod:`.stream`).  Its number
``n`` (the position in the C-order flattening of the whole grid's ``(components, *grid.shape)``
array) takes

- its first 64 bits from half ``n & 1`` of ``Philox(counter = (m_lo, m_hi, 0, word))`` with
  ``m = n >> 1`` (one Philox call per two numbers; half 0 is ``x0 << 32 | x1``, half 1 ``x2 << 32 |
  x3``), the ziggurat's first draw;
- its further 64-bit numbers ``t = 0, 1, …`` (the ziggurat's rejections,
  one more draw each mostly) from half ``t & 1`` of ``Philox(counter = (n_lo, n_hi, 1 + (t >> 1),
  word))`` — counters no first draw uses (their third word is not 0).

:func:`normals` is the numpy implementation (the reference, and the path without numba);
:data:`philox_rows` the fused kernel, the same numbers to the bit.
"""
from __future__ import annotations

import math

import numpy as np

from ..models import fused as _fused

#: Philox4x32's multipliers and Weyl key increments (Salmon et al. 2011, Table 2)
M0, M1 = np.uint64(0xD2511F53), np.uint64(0xCD9E8D57)
W0, W1 = np.uint64(0x9E3779B9), np.uint64(0xBB67AE85)
ROUNDS = 10
MASK = np.uint64(0xFFFFFFFF)
_32 = np.uint64(32)
#: the ziggurat's layers, the base strip's right edge r and the layers' common area v
#: (Marsaglia & Tsang 2000, for 256 layers; v from r: ``r f(r) + ∫_r^∞ f``, ``f = e^{-x²/2}``)
LAYERS = 256
R = 3.6541528853610088
V = R * math.exp(-0.5 * R * R) + math.sqrt(math.pi / 2) * math.erfc(R / math.sqrt(2))
#: a 52-bit mantissa's scale; 2⁻⁵³ turns the top 53 bits of a 64-bit number into [0, 1)
_M52 = 2.0 ** 52
_U53 = 1.0 / 2.0 ** 53


def ziggurat_tables():
    """``(ki, wi, fi)``: per layer the integer acceptance bound, the width per unit of the
    52-bit draw and ``f`` at the layer's edge (Marsaglia & Tsang's ``zigset``, 256 layers, 52
    bits: layer 0 the base strip with the tail, layer 255 the one whose edge is r)."""
    ki = np.zeros(LAYERS, np.uint64)
    wi, fi = np.zeros(LAYERS), np.zeros(LAYERS)
    dn = tn = R
    q = V / math.exp(-0.5 * dn * dn)
    ki[0] = np.uint64(int((dn / q) * _M52))
    wi[0], wi[-1] = q / _M52, dn / _M52
    fi[0], fi[-1] = 1.0, math.exp(-0.5 * dn * dn)
    for i in range(LAYERS - 2, 0, -1):
        dn = math.sqrt(-2.0 * math.log(V / dn + math.exp(-0.5 * dn * dn)))
        ki[i + 1] = np.uint64(int((dn / tn) * _M52))
        tn = dn
        fi[i] = math.exp(-0.5 * dn * dn)
        wi[i] = dn / _M52
    return ki, wi, fi


KI, WI, FI = ziggurat_tables()
#: the sign of a draw's bit 8 (1: negative), a product rather than a branch on a random bit
SIGN = np.array([1.0, -1.0])


def philox4x32(counter, key):
    """Philox4x32-10 of ``counter`` (four arrays or numbers < 2³², broadcast) keyed by ``key``
    (two words): the four 32-bit output words, as uint64 arrays."""
    c0, c1, c2, c3 = (np.asarray(c, dtype=np.uint64) for c in counter)
    k0, k1 = np.uint64(key[0]), np.uint64(key[1])
    for i in range(ROUNDS):
        if i:
            k0, k1 = (k0 + W0) & MASK, (k1 + W1) & MASK
        p0, p1 = M0 * c0, M1 * c2
        c0, c1, c2, c3 = (p1 >> _32) ^ c1 ^ k0, p1 & MASK, (p0 >> _32) ^ c3 ^ k1, p0 & MASK
    return c0, c1, c2, c3


def _halves(words, half):
    x0, x1, x2, x3 = words
    return np.where(half == 0, (x0 << _32) | x1, (x2 << _32) | x3)


def first_draws(ids, n):
    """The first 64-bit number of each number ``n`` (int array) of the sample ``ids``."""
    n = np.asarray(n, dtype=np.uint64)
    m = n >> np.uint64(1)
    return _halves(philox4x32((m & MASK, m >> _32, 0, ids[2]), ids[:2]), n & np.uint64(1))


def extra_draw(ids, n, t):
    """The further 64-bit number ``t`` of number ``n`` of the sample ``ids``."""
    n, t = np.uint64(n), np.uint64(t)
    words = philox4x32((n & MASK, n >> _32, np.uint64(1) + (t >> np.uint64(1)), ids[2]), ids[:2])
    return int(_halves(words, t & np.uint64(1)))


def ziggurat(first, more):
    """One standard normal by numpy's ziggurat from the 64-bit number ``first`` and, when the
    draw is rejected, the numbers ``more()`` gives (a callable, called once per number)."""
    r = int(first)
    while True:
        idx = r & 0xFF
        r >>= 8
        rabs = (r >> 1) & 0x000FFFFFFFFFFFFF
        x = float(rabs) * WI[idx] * SIGN[r & 1]
        if rabs < int(KI[idx]):
            return x
        if idx == 0:                               # the tail beyond r (Marsaglia 1964)
            while True:
                xx = -math.log1p(-(more() >> 11) * _U53) / R
                yy = -math.log1p(-(more() >> 11) * _U53)
                if yy + yy > xx * xx:
                    return -(R + xx) if (rabs >> 8) & 1 else R + xx
        elif (FI[idx - 1] - FI[idx]) * ((more() >> 11) * _U53) + FI[idx] \
                < math.exp(-0.5 * x * x):          # the wedge
            return x
        r = more()


def normals(ids, n):
    """The numbers ``n`` (int array) of the sample ``ids``, by numpy: the fast path at once,
    each rejected draw by :func:`ziggurat` (the module doc's definition)."""
    n = np.asarray(n, dtype=np.int64)
    r = first_draws(ids, n)
    idx = (r & np.uint64(0xFF)).astype(np.intp)
    rabs = (r >> np.uint64(9)) & np.uint64(0x000FFFFFFFFFFFFF)
    out = rabs.astype(np.float64) * WI[idx] * SIGN[((r >> np.uint64(8)) & np.uint64(1)).astype(np.intp)]
    for j in np.flatnonzero(rabs >= KI[idx]):
        more = iter(range(1 << 62))
        out.flat[j] = ziggurat(r.flat[j], lambda j=j, more=more: extra_draw(ids, n.flat[j], next(more)))
    return out


def row_starts(shape, block, components):
    """The position in the whole sample (``(components, *shape)``, C order) of the first
    number of each row of a block (``block``: one slice per axis of ``shape``) of the sample,
    rows along the last axis, in the block's C order (int64)."""
    full = (components,) + tuple(shape)
    strides = np.cumprod((1,) + full[:0:-1])[::-1]
    ranges = [np.arange(components)] + [np.arange(s.start, s.stop) for s in block[:-1]] \
        + [np.array([block[-1].start])]
    starts = sum(np.reshape(r * k, (-1,) + (1,) * (len(full) - 1 - a))
                 for a, (r, k) in enumerate(zip(ranges, strides)))
    return np.ascontiguousarray(np.broadcast_to(starts, [len(r) for r in ranges]).reshape(-1),
                                dtype=np.int64)


AVAILABLE = _fused.AVAILABLE
threads = _fused.threads

if AVAILABLE:
    from ..models.fused import njit, prange

    @njit(cache=True, inline="always")
    def _philox(c0, c1, c2, c3, k0, k1):
        for _ in range(ROUNDS):
            p0 = M0 * c0
            p1 = M1 * c2
            c0, c1, c2, c3 = (p1 >> _32) ^ c1 ^ k0, p1 & MASK, (p0 >> _32) ^ c3 ^ k1, p0 & MASK
            k0 = (k0 + W0) & MASK
            k1 = (k1 + W1) & MASK
        return c0, c1, c2, c3

    @njit(cache=True)
    def _extra(n, t, ids):
        m = np.uint64(n)
        x0, x1, x2, x3 = _philox(m & MASK, m >> _32, np.uint64(1) + (np.uint64(t) >> np.uint64(1)),
                                 ids[2], ids[0], ids[1])
        return (x2 << _32) | x3 if t & 1 else (x0 << _32) | x1

    @njit(cache=True)
    def _rejected(r, n, ids, ki, wi, fi):
        """:func:`ziggurat` of a draw the fast path rejected, number ``n``'s further draws."""
        t = 0
        while True:
            idx = r & np.uint64(0xFF)
            r >>= np.uint64(8)
            rabs = (r >> np.uint64(1)) & np.uint64(0x000FFFFFFFFFFFFF)
            x = np.int64(rabs) * wi[idx] * SIGN[np.int64(r & np.uint64(1))]
            if rabs < ki[idx]:
                return x
            if idx == 0:
                while True:
                    xx = -math.log1p(-np.int64(_extra(n, t, ids) >> np.uint64(11)) * _U53) / R
                    yy = -math.log1p(-np.int64(_extra(n, t + 1, ids) >> np.uint64(11)) * _U53)
                    t += 2
                    if yy + yy > xx * xx:
                        return -(R + xx) if (rabs >> np.uint64(8)) & np.uint64(1) else R + xx
            else:
                u = np.int64(_extra(n, t, ids) >> np.uint64(11)) * _U53
                t += 1
                if (fi[idx - 1] - fi[idx]) * u + fi[idx] < math.exp(-0.5 * x * x):
                    return x
            r = _extra(n, t, ids)
            t += 1

    @njit(cache=True)
    def _fill_rows(out, starts, ids, ki, wi, fi, r0, r1):
        """Rows ``r0 … r1 − 1`` of :func:`philox_rows` (a function of its own, compiled as one:
        numba optimizes the body of a ``prange`` loop less well, 6.0 against 4.4 ns a number
        on one thread here)."""
        row = out.shape[1]
        k0, k1, word = ids[0], ids[1], ids[2]
        draws = np.empty(row + 2, np.uint64)
        for r in range(r0, r1):
            g0 = starts[r]
            m0 = g0 >> 1
            for q in range(((g0 + row - 1) >> 1) - m0 + 1):
                m = np.uint64(m0 + q)
                x0, x1, x2, x3 = _philox(m & MASK, m >> _32, np.uint64(0), word, k0, k1)
                draws[2 * q] = (x0 << _32) | x1
                draws[2 * q + 1] = (x2 << _32) | x3
            first = g0 - 2 * m0
            line = out[r]
            for j in range(row):
                d = draws[first + j]
                idx = np.int64(d & np.uint64(0xFF))
                rabs = (d >> np.uint64(9)) & np.uint64(0x000FFFFFFFFFFFFF)
                if rabs < ki[idx]:
                    line[j] = np.int64(rabs) * wi[idx] * SIGN[np.int64((d >> np.uint64(8))
                                                                       & np.uint64(1))]
                else:
                    line[j] = _rejected(d, g0 + j, ids, ki, wi, fi)

    @_fused.Kernel
    def philox_rows(out, starts, ids, ki, wi, fi):
        """``out`` ``(rows, row)``: each row the numbers ``starts[r] …`` of the sample ``ids``
        (uint64 ``(k0, k1, word)``), by the module doc's definition: a row's Philox pairs
        first (a loop without branches), then the ziggurat's fast path over them; the rows in
        :data:`~inthydro.models.fused.CHUNKS` chunks at most, one per task."""
        rows = out.shape[0]
        chunks = min(rows, _fused.CHUNKS)
        for chunk in prange(chunks):
            _fill_rows(out, starts, ids, ki, wi, fi, chunk * rows // chunks,
                       (chunk + 1) * rows // chunks)
