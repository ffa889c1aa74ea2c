"""Named slots in one batch of fields, so that a right-hand side transforms everything it needs
in one forward and one inverse call of the backend, into buffers allocated once."""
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

    def __contains__(self, name):
        return name in self._blocks

    def names(self):
        return list(self._blocks)

    def allocate(self, field_shape, dtype):
        return np.empty((self.size,) + tuple(field_shape), dtype=dtype)

    def view(self, buf, name):
        """The block ``name`` of ``buf``, shaped ``(*lead, *field_shape)``: a view, no copy."""
        sl, lead = self._blocks[name]
        return buf[sl].reshape(lead + buf.shape[1:])
