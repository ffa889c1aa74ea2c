"""A model of the time of one distributed RK4 step: FFT flops, transposes, latency, pointwise work
(docs/performance.md, Scaling, which derives it; ``benchmarks/scaling.py`` measures its parameters here and
checks it against the measured steps on 1 and 2 ranks).

Per step, 4 evaluations of the model's tendency, each a few *batches* of single-field real
transforms (the integral model: one forward and one inverse batch; the reference: two of each).
On ``P`` ranks, for a grid of ``N`` points (``N = N_x N_y N_z``):

* FFT: ``2.5 N log2 N`` flops per real transform of one field, shared by the ranks, at
  ``fft_rate`` flop/s per rank.
* Transposes: the half spectrum (``≈ N/2`` complex numbers, ``8 N`` bytes) is re-cut once per
  transform in a slab decomposition (an all-to-all among all ``P`` ranks), twice in a pencil one
  (``p × q = P``: all-to-alls among ``q`` ranks, then among ``p``).  In an all-to-all among
  ``s`` ranks each rank keeps ``1/s`` of its ``8 N / P`` bytes and sends the rest, one message
  to each of the other ``s - 1`` ranks: ``α (s - 1) + (8 N / P)(s - 1)/s / β`` per exchange.
  A batch of ``n`` fields is exchanged in chunks (:func:`chunk`): one all-to-all per chunk.
* Pointwise work: ``pointwise`` seconds per point per step on one rank, ``∝ N/P``.

Where each decomposition stops: :func:`fits`.  Nothing here measures: every function is pure, of stated parameters.
"""
from __future__ import annotations

import math
from dataclasses import dataclass

from .fft import MIN_MESSAGE_BYTES, chunk_fields


@dataclass(frozen=True)
class Machine:
    """What a step's time depends on: ``fft_rate`` flop/s per rank (the FFTs of one field),
    ``alpha`` seconds per message, ``beta`` bytes/s per rank into the network."""
    name: str
    fft_rate: float
    alpha: float
    beta: float


#: The cluster of the predictions (an assumption, not a measurement): nodes of 128 cores (two
#: 64-core CPUs), one rank per core, one InfiniBand HDR NIC per node (200 Gb/s = 25 GB/s)
#: shared by its 128 ranks in an all-to-all (195 MB/s each, a full-bisection fat tree),
#: 1.5 µs per MPI message, and 1.5 Gflop/s of FFTW per core.
HDR_CLUSTER = Machine("128-core nodes, InfiniBand HDR", fft_rate=1.5e9, alpha=1.5e-6,
                      beta=25e9 / 128)


def process_grid(ranks, decomposition):
    """The ranks of each all-to-all's communicator: ``(P,)`` for a slab, ``(q, p)`` for a
    pencil with ``p × q = P``, ``p ≥ q`` as close as the factors allow (MPI_Dims_create's)."""
    if decomposition == "slab":
        return (ranks,)
    if decomposition != "pencil":
        raise ValueError(f"decomposition={decomposition!r}: must be slab or pencil")
    q = max(d for d in range(1, math.isqrt(ranks) + 1) if ranks % d == 0)
    return (q, ranks // q)


def fits(shape, ranks, decomposition):
    """Whether ``ranks`` ranks can hold ``shape`` in the decomposition: a slab needs a plane
    of x in physical space and of y in spectral space per rank (``P ≤ N_x, N_y``); a pencil's
    ``p × q`` grid cuts two of x, y and the half spectrum's ``N_z//2 + 1`` planes at a time."""
    if decomposition == "slab":
        return ranks <= min(shape[0], shape[1])
    return max(process_grid(ranks, decomposition)) <= min(shape[0], shape[1], shape[2] // 2 + 1)


def chunk(n, message):
    """Fields per all-to-all of a batch of ``n`` whose single-field message is ``message``
    bytes: enough for :data:`MIN_MESSAGE_BYTES`, at least 1, at most ``n`` (as the distributed
    transforms chunk, :func:`inthydro.fft.chunk_fields`)."""
    return chunk_fields(n, message)


def step_time(shape, ranks, decomposition, batches, pointwise, machine):
    """The seconds of one RK4 step and its parts.

    ``batches``: the fields of each batched transform of one evaluation of the tendency (e.g.
    ``(13, 32)`` for the integral model's forward and inverse batches); ``pointwise``: seconds
    per grid point per step on one rank.  Returns ``{"fft", "bandwidth", "latency",
    "pointwise", "total"}`` in seconds and ``"exchanges"``, the all-to-alls per step."""
    points = math.prod(shape)
    per_rank = 8.0 * points / ranks                 # bytes of a field's half spectrum, one rank
    transforms = 4 * sum(batches)
    fft = transforms * 2.5 * points * math.log2(points) / ranks / machine.fft_rate
    bandwidth = latency = 0.0
    exchanges = 0
    for size in (s for s in process_grid(ranks, decomposition) if s > 1):
        for n in batches:
            chunks = 4 * -(-n // chunk(n, per_rank / size))
            exchanges += chunks
            latency += chunks * machine.alpha * (size - 1)
            bandwidth += 4 * n * per_rank * (size - 1) / size / machine.beta
    work = pointwise * points / ranks
    return {"fft": fft, "bandwidth": bandwidth, "latency": latency, "pointwise": work,
            "total": fft + bandwidth + latency + work, "exchanges": exchanges}


def prediction_table(models, sizes, ranks, machine):
    """Lines of predicted seconds per RK4 step: for each model (``name → (batches,
    pointwise)``) and cubic grid of ``sizes``, one line per decomposition, one column per rank
    count of ``ranks``; ``-`` where the decomposition cannot cut the grid."""
    head = f"{'model':13s} {'grid':>6s} {'decomp':6s}" + "".join(f"{p:>9d}" for p in ranks)
    lines = [head]
    for name, (batches, pointwise) in models.items():
        for n in sizes:
            shape = (n, n, n)
            for dec in ("slab", "pencil"):
                cells = []
                for p in ranks:
                    if not fits(shape, p, dec):
                        cells.append(f"{'-':>9s}")
                        continue
                    t = step_time(shape, p, dec, batches, pointwise, machine)["total"]
                    cells.append(f"{t:9.3g}")
                lines.append(f"{name:13s} {f'{n}³':>6s} {dec:6s}" + "".join(cells))
    return lines


__all__ = ["Machine", "HDR_CLUSTER", "MIN_MESSAGE_BYTES", "process_grid", "fits",
           "chunk", "step_time", "prediction_table"]
