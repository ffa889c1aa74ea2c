"""The random stream of a fluctuating run: a numpy Generator on the PCG64 bit generator, seeded
by ``fluctuations.seed``, its state written as JSON text with every output frame
(:mod:`inthydro.io.netcdf`) and restored by a restart, which then draws the same numbers as the
uninterrupted run (docs/theory/fluctuations.md#random-stream).

The unit normals of a run (the random fluxes' noise, the equilibrium start, the exact update's
noise) are drawn for it by one of :data:`NORMALS`, ``fluctuations.generator``:

- ``"philox"`` (:class:`PhiloxNormals`, the default): counter-based — number n of a sample (its
  position in the whole grid's array, C order) is a function of n and of the sample's key,
  which the run's Generator draws per sample (:mod:`.philox`); the fused kernel draws a
  process's block of the whole grid's sample, on its threads, so that a run gives the same
  numbers on any number of threads and ranks.
- ``"pcg64"`` (:class:`ChunkedPCG64`): the streams of runs before the counter-based ones, kept
  so that they are reproduced bit for bit: the random fluxes' normals in fixed chunks of
  :data:`CHUNK` numbers, each from a PCG64 stream of its own seeded by 128 bits the run's
  Generator draws, in order, for every chunk of the whole grid's sample; the equilibrium
  start's and the exact update's from the run's Generator itself.  On several ranks a process
  draws the chunks its block meets (or the whole sample) and keeps its block: the same
  numbers, more work.

Either way a restart restores the run's Generator and so draws the same keys, and the same
numbers.
"""
from __future__ import annotations

import json
import math
import os
from concurrent.futures import ThreadPoolExecutor

import numpy as np

from . import philox
from .names import GENERATORS

BIT_GENERATOR = "PCG64"
#: numbers per chunk of a sample of unit normals, each chunk its own PCG64 stream (a fixed
#: size, part of the stream's definition: changing it changes every seeded run)
CHUNK = 1 << 15


def generator(seed):
    """The Generator of a run with ``fluctuations.seed = seed``."""
    return np.random.Generator(np.random.PCG64(seed))


def state_text(rng):
    """The state of ``rng``'s bit generator as JSON text (128-bit integers written exactly)."""
    return json.dumps(rng.bit_generator.state, sort_keys=True)


def restore(rng, text):
    """Set ``rng`` to the state :func:`state_text` wrote; a state of another bit generator or
    one that is not JSON is refused."""
    try:
        state = json.loads(text)
    except (TypeError, ValueError):
        raise ValueError(f"random_state={text!r:.60}: not the JSON state of a random stream") from None
    if not isinstance(state, dict) or state.get("bit_generator") != BIT_GENERATOR:
        raise ValueError(f"random_state={text!r:.60}: not the state of a {BIT_GENERATOR} stream")
    rng.bit_generator.state = state
    return rng


def _out(out, shape):
    """``out`` checked to be a C-contiguous float64 array of ``shape``, or a new one."""
    if out is None:
        return np.empty(shape)
    if out.shape != tuple(shape) or out.dtype != np.float64 or not out.flags.c_contiguous:
        raise ValueError(f"out of shape {out.shape} and dtype {out.dtype}: must be a "
                         f"C-contiguous float64 array of shape {tuple(shape)}")
    return out


def _chunk(key):
    """The stream of one chunk of :class:`ChunkedPCG64`'s samples: ``Generator(PCG64(
    SeedSequence(key)))``, ``key`` the chunk's pair of 64-bit words."""
    return np.random.Generator(np.random.PCG64(np.random.SeedSequence(key)))


class Normals:
    """Unit normals of the grid of ``layout`` (its whole shape; this process's block,
    ``layout.local_slice``), drawn on up to ``threads`` threads: :meth:`draw` a sample of
    ``(components, *grid.shape)`` numbers for the random fluxes, :meth:`plain` one for the
    equilibrium start and the exact update (the same but for :class:`ChunkedPCG64`), each
    returning this process's block ``(components, *layout.local_shape)``."""

    name = None

    def __init__(self, layout, threads=1):
        self.layout = layout
        self.threads = max(1, int(threads))

    def __repr__(self):
        return f"{type(self).__name__}({self.layout!r}, threads={self.threads})"

    def shape(self, components):
        return (int(components),) + tuple(self.layout.local_shape)

    def plain(self, rng, components, out=None):
        return self.draw(rng, components, out)


class PhiloxNormals(Normals):
    """``"philox"``: the counter-based normals of :mod:`.philox`, each sample keyed by two
    64-bit words of the run's Generator (``rng.integers(0, 2**64, 2)``: the key, and the
    counter's fourth word from the low half of the second), this process's block drawn by
    :data:`~.philox.philox_rows` (numba) or :func:`~.philox.normals` (numpy, without it)."""

    name = "philox"

    def __init__(self, layout, threads=1):
        super().__init__(layout, threads)
        self._rows = {}         # by components: the rows' first positions, and the kernel

    def __getstate__(self):
        return {**self.__dict__, "_rows": {}}        # not the compiled kernels

    def draw(self, rng, components, out=None):
        """A sample (module doc) into ``out`` when given."""
        out = _out(out, self.shape(components))
        a, b = (int(w) for w in rng.integers(0, 1 << 64, size=2, dtype=np.uint64))
        ids = np.array([a & 0xFFFFFFFF, a >> 32, b & 0xFFFFFFFF], dtype=np.uint64)
        if out.size == 0:
            return out
        if components not in self._rows:
            starts = philox.row_starts(self.layout.shape, self.layout.local_slice, components)
            kernel = philox.philox_rows.on(self.threads, out.size) if philox.AVAILABLE else None
            self._rows[components] = starts, kernel
        starts, kernel = self._rows[components]
        rows = out.reshape(starts.size, -1)
        if kernel is None:
            rows[...] = philox.normals(ids, starts[:, None] + np.arange(rows.shape[1]))
            return out
        if kernel.parallel:
            philox.threads(self.threads)
        kernel(rows, starts, ids, philox.KI, philox.WI, philox.FI)
        return out


class ChunkedPCG64(Normals):
    """``"pcg64"``: the streams of runs before :class:`PhiloxNormals` (module doc).
    :meth:`draw`: a sample of n numbers is ``ceil(n / CHUNK)`` chunks, chunk i filled from
    ``Generator(PCG64(SeedSequence(k_i)))`` with ``k_i`` the i-th pair of 64-bit words the
    run's Generator draws (``rng.integers(0, 2**64, (chunks, 2))``); numpy's
    ``standard_normal(out=…)`` releases the GIL, so the chunks are drawn in parallel, on this
    object's own thread pool, started on first use (and again in a forked process, where its
    threads do not exist).  :meth:`plain`: ``rng.standard_normal`` of the whole grid's shape.
    On several ranks each keeps its block of the whole sample."""

    name = "pcg64"

    def __init__(self, layout, threads=1):
        super().__init__(layout, threads)
        self._pool, self._pool_pid, self._index = None, None, {}

    def __getstate__(self):
        return {**self.__dict__, "_pool": None, "_pool_pid": None}   # nor its pool

    def plain(self, rng, components, out=None):
        """``rng.standard_normal((components, *grid.shape))``, this process's block of it."""
        out = _out(out, self.shape(components))
        if not self.layout.distributed:
            return rng.standard_normal(out=out)
        out[...] = self.layout.local(rng.standard_normal((components,) + self.layout.shape))
        return out

    def draw(self, rng, components, out=None):
        """A sample of chunked streams (the class doc), into ``out`` when given."""
        out = _out(out, self.shape(components))
        size = components * math.prod(self.layout.shape)
        chunks = math.ceil(size / CHUNK)
        keys = rng.integers(0, 1 << 64, size=(chunks, 2), dtype=np.uint64).tolist()
        if self.layout.distributed:
            return self._block(keys, components, out)
        flat = out.reshape(-1)

        def fill(block):
            for i in block:
                part = flat[i * CHUNK:(i + 1) * CHUNK]
                _chunk(keys[i]).standard_normal(out=part)

        workers = min(self.threads, chunks)
        if workers <= 1:
            fill(range(chunks))
            return out
        if self._pool is None or self._pool_pid != os.getpid():   # a forked child: anew
            self._pool_pid = os.getpid()
            self._pool = ThreadPoolExecutor(max_workers=self.threads,
                                            thread_name_prefix="inthydro-normals")
        blocks = [range(chunks * w // workers, chunks * (w + 1) // workers)
                  for w in range(workers)]
        for _ in self._pool.map(fill, blocks):
            pass
        return out

    def _block(self, keys, components, out):
        """This process's block of the sample of chunk keys ``keys``: each chunk its block
        meets drawn whole, its numbers in the block kept."""
        index = self._index.get(components)
        if index is None:             # the block's positions in the whole sample, ascending
            starts = philox.row_starts(self.layout.shape, self.layout.local_slice, components)
            index = (starts[:, None] + np.arange(out.shape[-1])).reshape(-1)
            self._index[components] = index
        flat = out.reshape(-1)
        chunk_of = index // CHUNK
        bounds = np.flatnonzero(np.diff(chunk_of)) + 1
        for lo, hi in zip(np.r_[0, bounds], np.r_[bounds, index.size]):
            i = int(chunk_of[lo])
            whole = _chunk(keys[i]).standard_normal(int(index[hi - 1]) - i * CHUNK + 1)
            flat[lo:hi] = whole[index[lo:hi] - i * CHUNK]
        return out


#: the unit normals of ``fluctuations.generator``, by name (the names of
#: :data:`~.names.GENERATORS`, which the case schema offers without importing this module)
NORMALS = {cls.name: cls for cls in (PhiloxNormals, ChunkedPCG64)}
#: the generator of a case that names none
DEFAULT = GENERATORS[0]


def unit_normals(name, layout, threads=1):
    """The :class:`Normals` ``name`` of :data:`NORMALS` for ``layout`` on ``threads`` threads."""
    try:
        cls = NORMALS[name]
    except KeyError:
        raise ValueError(f"generator={name!r}: must be one of {', '.join(NORMALS)}") from None
    return cls(layout, threads)
