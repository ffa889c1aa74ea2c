"""The runs of a study: each resolved case marched to ``t_end`` in a process pool (one FFT thread
per worker) — under ``mpirun``, split between the ranks, each rank's share one after another —
each result cached under its case and the package version so that a resumed study re-uses what
is finished, and so that the ranks' results meet in the cache."""
from __future__ import annotations

import hashlib
import multiprocessing
import os
import time
from pathlib import Path

import numpy as np

from .._version import __version__
from .._checks import cache_dir
from ..cases import build, dumps
from ..models.catalog import model_spec
from ..fft import available_cores
from ..parallel import World


def run_final_state(case):
    """March a resolved case to ``t_end`` on this process alone: ``(final state, seconds)``."""
    t0 = time.perf_counter()
    run = build(case, serial=True)
    y, _ = run.simulation.advance(run.state, run.times[0], run.times[-1])
    return y, time.perf_counter() - t0


def _worker_init():
    os.environ["INTHYDRO_THREADS"] = "1"


def user_cache():
    """Where runs of a study without an output file are kept:
    ``$XDG_CACHE_HOME/inthydro/studies`` (default ``~/.cache/inthydro/studies``)."""
    return cache_dir() / "studies"


class RunCache:
    """Finished runs, one ``.npz`` per case in ``folder``, named by the hash of the resolved case
    and the package version (a new version may compute differently, so it never re-uses an
    older one's runs)."""

    def __init__(self, folder):
        self.folder = Path(folder)

    def _path(self, case):
        key = hashlib.sha1((__version__ + "\n" + dumps(case)).encode()).hexdigest()[:16]
        return self.folder / f"{key}.npz"

    def entries(self):
        """The cached runs' files (none when the folder does not exist)."""
        return sorted(self.folder.glob("*.npz")) if self.folder.is_dir() else []

    def get(self, case):
        path = self._path(case)
        if path.exists():
            with np.load(path) as data:
                return data["state"], float(data["seconds"])
        return None

    def put(self, case, state, seconds):
        self.folder.mkdir(parents=True, exist_ok=True)
        path = self._path(case)
        tmp = path.with_suffix(".tmp.npz")
        np.savez(tmp, state=state, seconds=seconds, case=dumps(case))
        os.replace(tmp, path)   # never a half-written entry

    def clear(self):
        """Remove the cached runs (and the folder, when nothing else is in it)."""
        for path in self.entries():
            path.unlink()
        if self.folder.is_dir() and not any(self.folder.iterdir()):
            self.folder.rmdir()


def run_all(cases, cache, workers=None, log=None, world=None):
    """Final states ``(state, seconds)`` of every case (a list of resolved cases), taken from
    ``cache`` (a :class:`RunCache`) where it has them, the others run and added to it.

    ``world`` (a :class:`~inthydro.parallel.World` of several ranks): the runs to do are split
    between the ranks (:meth:`~inthydro.parallel.World.share`), each rank running its share
    on ``workers`` and putting it in the cache (a folder every rank sees); once every rank is
    done, each takes the others' from the cache.  A failure stops the study on every rank, no
    rank waiting for one that stopped: a rank that failed raises its own error, the others
    the lowest failing rank's."""
    world = world or World()
    world.barrier()                 # the cache as it was before any rank adds to it
    results, todo = {}, []
    for i, case in enumerate(cases):
        hit = cache.get(case)
        if hit is None:
            todo.append(i)
        else:
            results[i] = hit
    world.barrier()                 # every rank's list made before any rank's first run ends
    if log is not None:
        shared = f" ({len(world.share(todo))} on each of {world.size} ranks, about)" \
            if world.size > 1 else ""
        log(f"{len(cases)} runs: {len(cases) - len(todo)} from {cache.folder}, {len(todo)} to do"
            f"{shared}")
    mine = world.share(todo)
    failed = None
    try:
        for done, (i, result) in enumerate(_finished(cases, mine, workers or available_cores()),
                                           1):
            results[i] = result
            cache.put(cases[i], *result)
            if log is not None:
                log(f"run {done}/{len(mine)} done in {result[1]:.1f} s: {describe(cases[i])}")
    except Exception as exc:        # noqa: BLE001 - raised on every rank below
        failed = exc
    errors = world.allgather(None if failed is None else f"{type(failed).__name__}: {failed}")
    if failed is not None:
        raise failed
    for rank, error in enumerate(errors):
        if error is not None:
            raise ValueError(f"rank {rank} of the study failed: {error}")
    for i in todo:
        if i not in results:
            results[i] = cache.get(cases[i])
    return [results[i] for i in range(len(cases))]


def _run_indexed(item):
    index, case = item
    return index, run_final_state(case)


def _finished(cases, todo, workers):
    """``(index, (state, seconds))`` of each case in ``todo`` as it finishes: in a process pool
    when there are workers and runs enough, else one after another here.  Leaving early (an
    error, Ctrl-C, SIGTERM) terminates the workers at once; what finished has been yielded."""
    if workers > 1 and len(todo) > 1:
        # spawned, not forked: a fork would inherit FFTW's thread pool without its threads
        context = multiprocessing.get_context("spawn")
        with context.Pool(min(workers, len(todo)), initializer=_worker_init) as pool:
            yield from pool.imap_unordered(_run_indexed, [(i, cases[i]) for i in todo])
    else:
        for i in todo:
            yield i, run_final_state(cases[i])


def describe(case):
    """One line naming a run of a study."""
    k, m = case["kernel"], case["model"]
    if not model_spec(m["equations"]).uses_kernel:
        return f"{m['equations']}, n={case['grid']['shape']}"
    return f"{k['name']}, {k['quadrature']}, r0={k['r0']:g}, n={case['grid']['shape']}"
