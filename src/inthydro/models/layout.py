"""Named slots in one batch of fields, so that a right-hand side transforms everything it needs
in one forward and one inverse call of the backend, in buffers allocated once (the transforms'
:meth:`~inthydro.fft.Transforms.workspace`)."""
from __future__ import annotations

import math

import numpy as np


class Slots:
    """An ordered set of named blocks ``name -> shape`` (leading component axes) in one array
    of shape ``(total, *field_shape)``."""

    def __init__(self):
        self._blocks = {}
        self.size = 0

    def add(self, name, *lead):
        n = math.prod(lead)
        self._blocks[name] = (slice(self.size, self.size + n), lead)
        self.size += n

    def start(self, name):
        """The first field of block ``name`` in the batch, -1 when there is none."""
        return self._blocks[name][0].start if name in self._blocks else -1

    def __contains__(self, name):
        return name in self._blocks

    def view(self, buf, name, slab=slice(None)):
        """The block ``name`` of ``buf``, shaped ``(*lead, *field_shape)``, restricted to ``slab``
        of the first field axis: a view, no copy."""
        sl, lead = self._blocks[name]
        block = buf[sl, slab]
        return block.reshape(lead + block.shape[1:])


def slabs(shape, points=32768):
    """Slices of the first axis of ``shape`` that cut it into slabs of about ``points`` points
    (256 KiB of float64): pointwise work slab by slab stays in the cache."""
    n = shape[0]
    count = max(1, min(n, math.ceil(math.prod(shape) / points)))
    edges = [round(k * n / count) for k in range(count + 1)]
    return [slice(a, b) for a, b in zip(edges[:-1], edges[1:])]


def dot(a, b):
    """``Σ_i a_i b_i`` over the leading axis (a loop of in-place products: faster than einsum
    on the slab-sized arrays the models use)."""
    out = a[0] * b[0]
    for i in range(1, len(a)):
        out += a[i] * b[i]
    return out


def vector_dot_tensor(v, t):
    """``out_b = Σ_a v_a t_ab`` for a vector ``v`` and a tensor ``t`` of shape (d, d, …)."""
    return np.stack([dot(v, t[:, b]) for b in range(t.shape[1])])


def tensor_dot_vector(t, v):
    """``out_a = Σ_b t_ab v_b``."""
    return np.stack([dot(t[a], v) for a in range(t.shape[0])])


def double_dot(s, t):
    """``Σ_ab s_ab t_ab``."""
    return dot(s.reshape((-1,) + s.shape[2:]), t.reshape((-1,) + t.shape[2:]))


def symmetric_pairs(d):
    """The independent components ``(a, b)``, ``a <= b``, of a symmetric d×d tensor, and
    ``index[a, b] = index[b, a]``: where each sits in that list (a random stress is drawn and
    transformed by its independent components)."""
    pairs = [(a, b) for a in range(d) for b in range(a, d)]
    index = {}
    for n, (a, b) in enumerate(pairs):
        index[a, b] = index[b, a] = n
    return pairs, index


def symmetric_index(d):
    """:func:`symmetric_pairs`' ``index`` as a ``(d, d)`` integer array (what the fused kernels
    take)."""
    index = symmetric_pairs(d)[1]
    return np.array([[index[a, b] for b in range(d)] for a in range(d)])
