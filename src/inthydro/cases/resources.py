"""What a case needs before it runs — frames, memory, disk — estimated from the case alone, so that
a run that cannot fit is refused (one line naming the key, exit status 2) before any array is
allocated or any file written."""
from __future__ import annotations

import math
import os
import shutil

#: the most frames a run may write (the frame times are one list)
MAX_FRAMES = 1_000_000
#: the most time steps a run may take (a thousand days at a tenth of a millisecond a step)
MAX_STEPS = 1e12


def frame_count(t_end, every):
    """Frames of a run to ``t_end`` written every ``every``: ``0, every, 2 every, …`` and
    ``t_end`` (the count :func:`~inthydro.simulation.output_times` makes, without making it)."""
    n = math.floor(t_end / every * (1.0 + 1e-12))
    return n + 1 + (t_end - n * every > 1e-9 * every)


def frames_key(case):
    """``"output.every=…"`` or ``"output.times=…"``: the key that sets a case's frames, for messages."""
    oc = case["output"]
    if "times" not in oc:
        return f"output.every={oc['every']!r}"
    times = oc["times"]
    return f"output.times={times!r}" if len(times) <= 4 else f"output.times=[{len(times)} times]"


def check_frames(case):
    """Refuse more than :data:`MAX_FRAMES` frames (``output.every`` far below ``time.t_end``, or
    as many ``output.times``)."""
    t_end, oc = case["time"]["t_end"], case["output"]
    count = len(oc["times"]) + 2 if "times" in oc else frame_count(t_end, oc["every"])
    if count > MAX_FRAMES:
        raise ValueError(f"{frames_key(case)}: {count:.3g} frames to time.t_end={t_end!r}; "
                         f"at most {MAX_FRAMES:,}")
    return count


def bytes_per_point(ndim, batch_fields, state_fields=None):
    """Peak memory of a run per grid point: each field of the model's transform batches is a
    real array and its half spectrum (16 bytes a point), the Runge–Kutta stages (RK4 keeps
    three between steps, alive while the diagnostics and the output's fields are formed),
    their temporaries, the lattice kernel, the diagnostics and the output's fields about
    seventeen states of ``state_fields`` fields (``d + 2``, ``d + 1`` when isothermal), and
    the multipliers ``d`` complex half spectra.  The measured peaks of resident memory
    (tests/test_resources.py) lie below it."""
    state_fields = ndim + 2 if state_fields is None else state_fields
    return 16 * batch_fields + 136 * state_fields + 16 * ndim


def available_memory():
    """Bytes of memory available to a new allocation here (``MemAvailable``), or None when the
    system does not say."""
    try:
        with open("/proc/meminfo") as fh:
            for line in fh:
                if line.startswith("MemAvailable:"):
                    return int(line.split()[1]) * 1024
    except OSError:
        pass
    try:
        return os.sysconf("SC_AVPHYS_PAGES") * os.sysconf("SC_PAGE_SIZE")
    except (ValueError, OSError, AttributeError):
        return None


def size(n):
    """``n`` bytes for a person: ``3.4 GB``."""
    for unit in ("B", "kB", "MB", "GB", "TB", "PB"):
        if n < 1000 or unit == "PB":
            return f"{n:.3g} {unit}"
        n /= 1000


#: resident memory of the fused kernels (:mod:`inthydro.models.fused`): numba itself, its
#: compiled code and LLVM, once per process whatever the grid (measured: numba's import 64 MB,
#: which a run pays at its first step; then 56 MB for the reference's kernels, 45-71 MB for
#: classic_rk4's ``fused.axpy`` alone, which every RK4 run loads; the first run after an
#: install, which compiles them, peaks about 80 MB higher still)
FUSED_BYTES = 128 << 20


def check_memory(case, batch_fields, state_fields=None, layout=None):
    """Refuse a grid whose run would need more memory than is available; return the estimated
    peak of this process, bytes (with :data:`FUSED_BYTES`, a process's, when numba is installed:
    the model may run fused kernels, on one process's grid or on a rank's block).

    On a distributed ``layout`` (:mod:`inthydro.parallel`) each rank needs
    :func:`bytes_per_point` for the points of its block (the largest block of any rank), each
    batch field ``16`` bytes a point more per transpose (the arrays a transform's all-to-all
    sends and receives), and rank 0 a gathered frame and one field more (the writer gathers
    field by field); the ranks on one node share its memory, so their sum is what must fit."""
    from ..models.fused import AVAILABLE
    shape = case["grid"]["shape"]
    fused = FUSED_BYTES if AVAILABLE else 0
    if layout is None or not layout.distributed:
        need = math.prod(shape) * bytes_per_point(len(shape), batch_fields, state_fields)
        need += fused
        have = available_memory()
        if have is not None and need > have:
            raise ValueError(f"grid.shape={shape!r}: the run needs about {size(need)} of memory, "
                             f"{size(have)} available")
        return need
    from ..fft import transposes_of
    points = layout.max(math.prod(layout.local_shape))
    per_point = bytes_per_point(len(shape), batch_fields, state_fields)
    per_rank = points * (per_point + 16 * transposes_of(layout) * batch_fields) + fused
    root = frame_bytes(case) + 8 * math.prod(shape)
    ranks = layout.node_ranks()
    need = ranks * per_rank + root
    have = layout.min(available_memory() or math.inf)
    if need > have:
        raise ValueError(f"grid.shape={shape!r}: the run needs about {size(per_rank)} of memory "
                         f"per rank ({size(need)} for the {ranks} ranks on a node), "
                         f"{size(have)} available")
    return per_rank + (root if layout.is_root else 0)


def frame_bytes(case):
    """Bytes of one output frame before compression: ``d + 4`` float64 fields (ρ, v, T, p, e;
    ``d + 3`` without e when isothermal)."""
    shape = case["grid"]["shape"]
    fields = len(shape) + (4 if case["model"].get("energy", True) else 3)
    return 8 * fields * math.prod(shape)


def check_disk(case, path, frames):
    """Refuse ``frames`` more frames when their uncompressed size exceeds the free space of the
    disk ``path`` is on (compression saves little on float64 fields that are not uniform)."""
    need = frames * frame_bytes(case)
    folder = os.path.dirname(os.path.abspath(os.fspath(path)))
    free = shutil.disk_usage(folder).free
    if need > free:
        raise ValueError(f"{frames_key(case)}: {frames:,} frames of "
                         f"{size(frame_bytes(case))} need up to {size(need)} (uncompressed); "
                         f"{folder!r} has {size(free)} free")
    return need


def check_steps(case, dt):
    """Refuse a run whose first step ``dt`` (fixed, or the CFL limit of the initial state) would
    take more than :data:`MAX_STEPS` steps to ``time.t_end``: a run that would never end."""
    tc = case["time"]
    steps = tc["t_end"] / dt if dt > 0 else math.inf
    if steps > MAX_STEPS:
        key = "dt" if "dt" in tc else "cfl"
        raise ValueError(f"time.{key}={tc[key]!r}: a first step of {dt:.3g} needs {steps:.3g} "
                         f"steps to time.t_end={tc['t_end']!r}; at most {MAX_STEPS:.0e}")
    return steps
