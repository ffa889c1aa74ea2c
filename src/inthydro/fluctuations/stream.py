"""The random stream of a fluctuating run: a numpy Generator on the PCG64 bit generator, seeded
by ``fluctuations.seed``, its state written as JSON text with every output frame
(:mod:`inthydro.io.netcdf`) and restored by a restart, which then draws the same numbers as the
uninterrupted run (docs/theory/fluctuations.md#fluctuations).

The unit noise of the random fluxes (:class:`UnitNormals`) is not drawn from that Generator
itself but in fixed chunks of :data:`CHUNK` numbers, each from a PCG64 stream of its own seeded
by 128 bits the run's Generator draws, in order, for every chunk of the sample: the chunks
are filled on several threads at once, and the numbers depend on the seed and on the shape of
the sample only — not on the number of threads.  A restart restores the run's Generator and so
draws the same seeds, and the same numbers.
"""
from __future__ import annotations

import json
import math
import os
from concurrent.futures import ThreadPoolExecutor

import numpy as np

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


class UnitNormals:
    """Samples of independent standard normals drawn on up to ``threads`` threads, the same
    numbers for any thread count (module doc): a sample of n numbers is ``ceil(n / CHUNK)``
    chunks, chunk i filled from ``Generator(PCG64(SeedSequence(k_i)))`` with ``k_i`` the i-th
    pair of 64-bit words the run's Generator draws (``rng.integers(0, 2**64, (chunks, 2))``);
    numpy's ``standard_normal(out=…)`` releases the GIL, so the chunks are drawn in parallel.
    The thread pool is this object's own, started on first use (and again in a forked
    process, where its threads do not exist)."""

    def __init__(self, threads=1):
        self.threads = max(1, int(threads))
        self._pool, self._pool_pid = None, None

    def __repr__(self):
        return f"UnitNormals(threads={self.threads})"

    def __getstate__(self):
        return {"threads": self.threads, "_pool": None, "_pool_pid": None}   # nor its pool

    def draw(self, rng, shape, out=None):
        """A sample of ``shape`` (C order), into ``out`` (float64, C-contiguous) when given."""
        if out is None:
            out = np.empty(shape)
        elif out.shape != tuple(shape) or out.dtype != np.float64 or not out.flags.c_contiguous:
            raise ValueError(f"out of shape {out.shape} and dtype {out.dtype}: must be a "
                             f"C-contiguous float64 array of shape {tuple(shape)}")
        flat = out.reshape(-1)
        chunks = math.ceil(flat.size / CHUNK)
        keys = rng.integers(0, 1 << 64, size=(chunks, 2), dtype=np.uint64).tolist()

        def fill(block):
            for i in block:
                part = flat[i * CHUNK:(i + 1) * CHUNK]
                stream = np.random.PCG64(np.random.SeedSequence(keys[i]))
                np.random.Generator(stream).standard_normal(out=part)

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
