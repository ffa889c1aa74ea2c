"""Real FFTs over the last ``ndim`` axes, behind a small registry of backends.

Backends register themselves with :func:`register_backend`; :func:`make_transforms` picks one by
argument, else by the environment variable ``INTHYDRO_FFT``, else the available backend of highest
priority (pyfftw, then scipy); on a distributed layout (:mod:`inthydro.parallel`, a run under
``mpirun``) the one backend that transforms distributed fields, ``mpi4py-fft``, registered when
mpi4py-fft is installed.  Physics never calls these directly: the :class:`~inthydro.Interpolant`
does.

The priorities follow measurement, timed interleaved (``benchmarks/interpolant.py``, and RK4
steps of both models with each backend in one loop): with its threads passive and no copies of
its results, pyfftw ran every model step here 1.4-2.1x faster than scipy (256², 64³, 1024²);
over seven runs of the benchmark its ``grad`` and ``div`` at 128³ were faster in every run, its
``grad`` at 1024² in all but one run that the benchmark flagged as disturbed, and its ``div``
at 1024² level with scipy's (from 5% slower to 11% faster).  A fixed order, not a per-machine
measurement, so that the default never depends on the load at the moment it was measured.

Every transform object counts the single-field transforms it performs (``counts['forward']``,
``counts['inverse']``; a batch of three fields counts three), so that tests can check the FFT
budget stated in docstrings.
"""
from __future__ import annotations

import importlib.util
import math
import os
import pickle
import sys
import tempfile
import threading
import warnings
from pathlib import Path

import numpy as np

ENV_BACKEND = "INTHYDRO_FFT"
ENV_EFFORT = "INTHYDRO_FFTW_EFFORT"
ENV_THREADS = "INTHYDRO_THREADS"
_REGISTRY: dict[str, tuple[int, type]] = {}


def register_backend(name: str, priority: int = 0):
    """Class decorator: make a :class:`Transforms` subclass selectable as ``name``."""
    def deco(cls):
        cls.name = name
        _REGISTRY[name] = (priority, cls)
        return cls
    return deco


def registered_backends() -> list[str]:
    """Every registered backend's name, sorted, whether or not it can run here (what a case may
    name: one that cannot run is refused when its transforms are made)."""
    return sorted(_REGISTRY)


def backends(distributed: bool = False) -> list[str]:
    """Names of the registered backends of one process's fields that can run here, best first;
    ``distributed``: those of a distributed layout's (``mpi4py-fft``) instead."""
    names = sorted(_REGISTRY, key=lambda n: -_REGISTRY[n][0])
    return [n for n in names
            if _REGISTRY[n][1].distributed == distributed and _REGISTRY[n][1].available()]


def default_backend() -> str:
    """The backend chosen when none is named: ``$INTHYDRO_FFT`` or the best available."""
    env = os.environ.get(ENV_BACKEND)
    if env:
        return env
    return backends()[0]


def make_transforms(shape, backend: str | None = None, threads: int | None = None,
                    layout=None) -> "Transforms":
    """Transforms for real fields of spatial ``shape`` with the named (or default) backend,
    on ``layout`` (:class:`~inthydro.parallel.Layout`; default serial).  A distributed layout
    takes ``mpi4py-fft`` (the default there; another name is refused)."""
    distributed = layout is not None and layout.distributed
    name = backend or (DISTRIBUTED if distributed else default_backend())
    if name not in _REGISTRY:
        source = "backend" if backend else ENV_BACKEND
        raise ValueError(f"{source}={name!r}: unknown FFT backend; known: {sorted(_REGISTRY)}")
    cls = _REGISTRY[name][1]
    if not cls.available():
        raise ValueError(f"backend={name!r}: not importable on this machine")
    if distributed and name != DISTRIBUTED:
        raise ValueError(f"backend={name!r}: transforms one process's fields; a run on "
                         f"{layout.size} ranks needs {DISTRIBUTED!r}")
    if name == DISTRIBUTED:
        return cls(shape, threads=threads, layout=layout)
    return cls(shape, threads=threads)


def fftw_effort() -> str:
    """FFTW's planning effort: ``$INTHYDRO_FFTW_EFFORT``, else ``FFTW_MEASURE``."""
    return os.environ.get(ENV_EFFORT, "FFTW_MEASURE")


def env_threads() -> int | None:
    """``$INTHYDRO_THREADS`` when set to a positive integer, else None."""
    value = os.environ.get(ENV_THREADS, "")
    return int(value) if value.isdigit() and int(value) > 0 else None


#: grid points of one process per thread of its transforms and kernels: a thread with fewer
#: waits more than it works.  Measured on this project's 2-core machine (one RK4 step of both
#: models, fused kernels, pyfftw; benchmarks/records/threads.txt): two threads took 1.50-1.67x
#: the time of one on 32², 0.93-1.22x on 64² and 128² (16384 points), and 0.58-0.88x from 192²
#: and 32³ (32768) up.
POINTS_PER_THREAD = 1 << 14


def threads_for(points) -> int:
    """The threads a run of ``points`` grid points (one process's block) gives its transforms
    and fused kernels: ``$INTHYDRO_THREADS`` when set, else one per :data:`POINTS_PER_THREAD`
    points, at least one and at most :func:`available_cores`."""
    if env_threads():
        return env_threads()
    return max(1, min(available_cores(), int(points) // POINTS_PER_THREAD))


def available_cores() -> int:
    """Cores this process may use: ``$INTHYDRO_THREADS`` when set (a parallel study gives each
    worker one), else the CPU affinity."""
    if env_threads():
        return env_threads()
    try:
        return len(os.sched_getaffinity(0))
    except AttributeError:  # pragma: no cover - not Linux
        return os.cpu_count() or 1


class Transforms:
    """Forward (real → half spectrum) and inverse transforms over the last ``len(shape)`` axes.

    Leading axes are a batch: ``forward`` of an array of shape ``(3, *shape)`` transforms three
    fields.  ``inverse`` never modifies its argument — except the scratch input of a
    :meth:`workspace`.  ``out=`` may be given to either.
    """

    name = "abstract"

    #: whether the fields are distributed blocks (the ``mpi4py-fft`` backend)
    distributed = False

    def __init__(self, shape, threads=None):
        self.shape = tuple(int(n) for n in shape)
        self.ndim = len(self.shape)
        self.spectral_shape = self.shape[:-1] + (self.shape[-1] // 2 + 1,)
        #: the shapes of this process's blocks (the global ones unless distributed)
        self.local_shape, self.local_spectral_shape = self.shape, self.spectral_shape
        self.axes = tuple(range(-self.ndim, 0))
        self.threads = threads or threads_for(math.prod(self.shape))
        self.counts = {"forward": 0, "inverse": 0}
        self._workspaces = {}

    @classmethod
    def available(cls) -> bool:
        return True

    def __repr__(self):
        return f"{type(self).__name__}(shape={self.shape}, threads={self.threads})"

    def _batch(self, arr, spatial):
        if arr.shape[arr.ndim - self.ndim:] != spatial:
            raise ValueError(f"array of shape {arr.shape} does not end in {spatial}")
        return math.prod(arr.shape[: arr.ndim - self.ndim])

    def forward(self, a, out=None):
        a = np.asarray(a, dtype=np.float64)
        self.counts["forward"] += self._batch(a, self.local_shape)
        return self._forward(a, out)

    def inverse(self, ahat, out=None, normalized=True):
        """The inverse transform; ``normalized = False`` leaves out its factor ``1/N`` (``N``
        the points of the grid): for a caller that has folded it into a product it forms
        anyway (the models' fused kernels), so that no pass of its own scales the batch."""
        ahat = np.asarray(ahat, dtype=np.complex128)
        self.counts["inverse"] += self._batch(ahat, self.local_spectral_shape)
        if normalized:
            return self._inverse(ahat, out)
        return self._inverse_unnormalized(ahat, out)

    def _inverse_unnormalized(self, ahat, out):
        """``N`` times :meth:`_inverse` (a backend that can skip its scaling overrides this)."""
        out = self._inverse(ahat, out)
        out *= math.prod(self.shape)
        return out

    def workspace(self, direction, lead=()):
        """``(src, dst)``: the arrays a transform of batch shape ``lead`` in ``direction``
        (``"forward"`` or ``"inverse"``) reads and writes.  Passing them as the argument and
        ``out`` skips copies (pyfftw transforms its plan's own aligned arrays).  They are shared
        by every caller of that batch shape and direction: ``dst`` is valid until the next such
        transform, and an inverse transform may overwrite ``src``.

        A backend may make an inverse workspace in place (pyfftw): ``dst`` is then the real
        view of ``src``'s memory, each row of the last axis padded to ``2 (n/2 + 1)`` entries
        (FFTW's layout of an in-place c2r), not C-contiguous."""
        key = (direction, tuple(lead))
        if key not in self._workspaces:
            self._workspaces[key] = self._make_workspace(direction, tuple(lead))
        return self._workspaces[key]

    def _make_workspace(self, direction, lead):
        real = np.empty(lead + self.local_shape)
        cplx = np.empty(lead + self.local_spectral_shape, dtype=np.complex128)
        return (real, cplx) if direction == "forward" else (cplx, real)

    def reset_counts(self):
        self.counts = {"forward": 0, "inverse": 0}

    @staticmethod
    def _deliver(result, out):
        if out is None:
            return result
        np.copyto(out, result)
        return out

    def _forward(self, a, out):  # pragma: no cover - abstract
        raise NotImplementedError

    def _inverse(self, ahat, out):  # pragma: no cover - abstract
        raise NotImplementedError


@register_backend("scipy", priority=10)
class ScipyTransforms(Transforms):
    """``scipy.fft.rfftn``/``irfftn``, ``workers`` the transforms' threads (:func:`threads_for`)."""

    def _forward(self, a, out):
        import scipy.fft
        return self._deliver(scipy.fft.rfftn(a, axes=self.axes, workers=self.threads), out)

    def _inverse(self, ahat, out):
        import scipy.fft
        return self._deliver(
            scipy.fft.irfftn(ahat, s=self.shape, axes=self.axes, workers=self.threads), out)

    def _inverse_unnormalized(self, ahat, out):
        import scipy.fft
        return self._deliver(scipy.fft.irfftn(ahat, s=self.shape, axes=self.axes,
                                              workers=self.threads, norm="forward"), out)


@register_backend("numpy", priority=0)
class NumpyTransforms(Transforms):
    """Plain ``numpy.fft`` (single-threaded); kept as the baseline of the benchmarks."""

    def _forward(self, a, out):
        return self._deliver(np.fft.rfftn(a, axes=self.axes), out)

    def _inverse(self, ahat, out):
        return self._deliver(np.fft.irfftn(ahat, s=self.shape, axes=self.axes), out)

    def _inverse_unnormalized(self, ahat, out):
        return self._deliver(np.fft.irfftn(ahat, s=self.shape, axes=self.axes, norm="forward"),
                             out)


def wisdom_path() -> Path:
    """Where FFTW wisdom is kept: in :func:`~inthydro._checks.cache_dir`."""
    from ._checks import cache_dir
    return cache_dir() / "fftw-wisdom.pickle"


_WISDOM_LOCK = threading.Lock()
_WISDOM_LOADED = False
#: ``(path, wisdom)``: what the wisdom file holds as far as this process knows (loaded or last
#: saved): a plan that FFTW made from it adds nothing, and the file is not written again (8 ms
#: a plan)
_WISDOM_KNOWN = None


def _load_wisdom(pyfftw):
    global _WISDOM_LOADED, _WISDOM_KNOWN
    with _WISDOM_LOCK:
        if _WISDOM_LOADED:
            return
        _WISDOM_LOADED = True
        try:
            with open(wisdom_path(), "rb") as fh:
                wisdom = pickle.load(fh)
            pyfftw.import_wisdom(wisdom)
            _WISDOM_KNOWN = (wisdom_path(), pyfftw.export_wisdom())
        except FileNotFoundError:
            pass
        except Exception as exc:  # a corrupt cache must not stop a run
            warnings.warn(f"ignoring unreadable FFTW wisdom {wisdom_path()}: {exc}")


def _save_wisdom(pyfftw):
    global _WISDOM_KNOWN
    path = wisdom_path()
    with _WISDOM_LOCK:
        wisdom = pyfftw.export_wisdom()
        if (path, wisdom) == _WISDOM_KNOWN:
            return
        try:
            path.parent.mkdir(parents=True, exist_ok=True)
            with tempfile.NamedTemporaryFile("wb", dir=path.parent, delete=False) as fh:
                pickle.dump(wisdom, fh)
            os.replace(fh.name, path)
            _WISDOM_KNOWN = (path, wisdom)
        except OSError as exc:
            warnings.warn(f"could not save FFTW wisdom to {path}: {exc}")


def _import_pyfftw():
    """``import pyfftw``, its OpenMP threads told to sleep, not spin, between transforms.

    The FFTW that pyfftw's wheels bundle runs its threads on libgomp, whose idle threads spin
    (``GOMP_SPINCOUNT`` 300000) after every parallel region unless ``OMP_WAIT_POLICY`` says
    otherwise.  A spinning thread takes the core that numpy's work between two transforms
    needs: on this project's 2-core machine a 1024² ``Interpolant.grad`` with threads=2 took
    60 ms spinning, 24 ms passive (threads=1: 24 ms either way).  libgomp reads the variable
    once, when pyfftw loads it; an ``OMP_WAIT_POLICY`` the user set is kept, and ours is removed
    again after the import, so nothing else in the process or its children sees it."""
    if "pyfftw" not in sys.modules:
        policy = "OMP_WAIT_POLICY" not in os.environ
        if policy:
            os.environ["OMP_WAIT_POLICY"] = "PASSIVE"
        # pyfftw's package imports its scipy.fftpack interface when scipy is there (0.13 s
        # of scipy.fft, unused here): it is told that scipy.fftpack is missing, and a later
        # ``import scipy.fftpack`` of anyone else's imports it as usual
        hidden = "scipy.fftpack" not in sys.modules
        if hidden:
            sys.modules["scipy.fftpack"] = None
        try:
            import pyfftw
        finally:
            if policy:
                del os.environ["OMP_WAIT_POLICY"]
            if hidden:
                del sys.modules["scipy.fftpack"]
    import pyfftw
    return pyfftw


class _ChunkedPlan:
    """FFTW plans over consecutive groups of one batch's fields, run in turn.

    The plans stay bound to their own arrays (``input_array``, ``output_array``: the workspace).
    :meth:`execute_into` writes one transform into another array and binds every plan back to
    its own arrays before it returns: a plan left bound to a caller's array would, on a later
    call through pyfftw's ``__call__``, copy another caller's input into it (commit 153f4e1).

    An in-place plan (the inverse: ``output_array`` a padded real view of ``input_array``)
    cannot write elsewhere; ``into`` builds, on the first :meth:`execute_into`, out-of-place
    plans from the same input whose own outputs are one group's array, shared."""

    def __init__(self, input_array, output_array, parts, per, into=None):
        self.input_array = input_array
        self.output_array = output_array
        self._parts = parts
        self._per = per
        self._into = into
        self._into_parts = None if into is not None else parts
        self._own = None if into is not None else [(p.input_array, p.output_array) for p in parts]

    def execute(self):
        for part in self._parts:
            part.execute()

    def execute_into(self, out) -> bool:
        """Transform ``input_array`` straight into ``out`` (of ``output_array``'s shape) and
        return True if every plan takes its part of ``out`` as it is (alignment, strides);
        else return False, having written nothing."""
        if out.shape != self.output_array.shape or not out.flags.c_contiguous:
            return False
        if self._into_parts is None:
            self._into_parts = self._into()
            self._own = [(p.input_array, p.output_array) for p in self._into_parts]
        parts = self._into_parts
        flat = out.reshape((-1,) + self._own[0][1].shape[1:])
        try:
            try:
                for k, part in zip(range(0, flat.shape[0], self._per), parts):
                    part.update_arrays(part.input_array, flat[k:k + self._per])
            except ValueError:  # misaligned: pyfftw refuses it before writing anything
                return False
            for part in parts:
                part.execute()
            return True
        finally:
            for part, (src, dst) in zip(parts, self._own):
                part.update_arrays(src, dst)


@register_backend("pyfftw", priority=20)
class PyfftwTransforms(Transforms):
    """FFTW through pyfftw: one plan per batch shape, built once (``FFTW_MEASURE`` unless
    ``$INTHYDRO_FFTW_EFFORT`` names another effort), aligned buffers, threads by the grid's
    size (:func:`threads_for`), wisdom loaded from and saved to :func:`wisdom_path`.  The
    input is copied into the plan's own array (the inverse scaled by 1/N in that same pass,
    unless ``normalized = False``); the result is written straight into a fresh aligned array,
    or into ``out`` where the plan can take it.  The inverse workspaces are in place
    (:meth:`Transforms.workspace`)."""

    def __init__(self, shape, threads=None):
        super().__init__(shape, threads)
        self._pyfftw = pyfftw = _import_pyfftw()
        self.effort = fftw_effort()
        self._plans = {}
        _load_wisdom(pyfftw)

    @classmethod
    def available(cls):
        try:
            _import_pyfftw()
        except ImportError:
            return False
        return True

    #: a batch is run as plans over consecutive groups of fields of at most this many bytes
    #: (real side): one FFTW plan over many 3D fields runs up to 1.7x slower per field than
    #: over a few, once the batch outgrows the cache (benchmarks/step.py)
    CHUNK_BYTES = 8 << 20

    def _plan(self, direction, lead):
        """The plans of a batch of shape ``lead``: the forward one out of place, the inverse
        one in place (its output the padded real view of its input: no real array of its own,
        half the batch's memory), with out-of-place plans from the same input made when a
        result is to go elsewhere (:class:`_ChunkedPlan`)."""
        key = (direction, lead)
        plan = self._plans.get(key)
        if plan is None:
            pyfftw = self._pyfftw
            n = math.prod(lead)
            cplx = pyfftw.empty_aligned((n,) + self.spectral_shape, dtype=np.complex128)
            if direction == "forward":
                real = pyfftw.empty_aligned((n,) + self.shape, dtype=np.float64)
            else:
                real = cplx.view(np.float64)[..., :self.shape[-1]]
            src, dst = (real, cplx) if direction == "forward" else (cplx, real)
            per = max(1, self.CHUNK_BYTES // (8 * math.prod(self.shape)))
            kind = "FFTW_FORWARD" if direction == "forward" else "FFTW_BACKWARD"
            starts = range(0, max(n, 1), per)

            def fftw(a, b):
                return pyfftw.FFTW(a, b, axes=self.axes, direction=kind, flags=(self.effort,),
                                   threads=self.threads)

            def into():
                """Out-of-place plans from ``src`` into one group's array (the caller's ``out``
                is bound at each call); planning may write its input: ``src`` is kept."""
                own = pyfftw.empty_aligned((min(per, max(n, 1)),) + self.shape, dtype=np.float64)
                parts = []
                for k in starts:
                    part = src[k:k + per]
                    kept = part.copy()
                    parts.append(fftw(part, own[:part.shape[0]]))
                    np.copyto(part, kept)
                _save_wisdom(pyfftw)
                return parts

            parts = [fftw(src[k:k + per], dst[k:k + per]) for k in starts]
            plan = self._plans[key] = _ChunkedPlan(
                src.reshape(lead + src.shape[1:]), dst.reshape(lead + dst.shape[1:]), parts, per,
                into=into if direction == "inverse" else None)
            _save_wisdom(pyfftw)
        return plan

    def _make_workspace(self, direction, lead):
        plan = self._plan(direction, lead)
        return plan.input_array, plan.output_array

    def _forward(self, a, out):
        plan = self._plan("forward", a.shape[: a.ndim - self.ndim])
        if a is not plan.input_array:
            np.copyto(plan.input_array, a)
        return self._execute(plan, out, np.complex128)

    def _inverse(self, ahat, out):
        plan = self._plan("inverse", ahat.shape[: ahat.ndim - self.ndim])
        # FFTW leaves the inverse unnormalized: scale on the way in, in the pass that copies the
        # input into the plan's own array (c2r destroys its input: never the caller's array)
        np.multiply(ahat, 1.0 / math.prod(self.shape), out=plan.input_array)
        return self._execute(plan, out, np.float64)

    def _inverse_unnormalized(self, ahat, out):
        plan = self._plan("inverse", ahat.shape[: ahat.ndim - self.ndim])
        if ahat is not plan.input_array:    # the workspace's own input: no pass at all
            np.copyto(plan.input_array, ahat)
        return self._execute(plan, out, np.float64)

    def _execute(self, plan, out, dtype):
        """Run ``plan`` on its input into ``out``: straight into it where the plans take it,
        else into their own output and copied."""
        if out is plan.output_array:
            plan.execute()
            return out
        if out is None:  # a fresh aligned array, the caller's from now on
            out = self._pyfftw.empty_aligned(plan.output_array.shape, dtype=dtype)
        if not plan.execute_into(out):  # an out the plans cannot take as it is
            plan.execute()
            np.copyto(out, plan.output_array)
        return out


DISTRIBUTED = "mpi4py-fft"


def _mpi4py_fft_installed():
    """Whether mpi4py-fft can be imported, found without importing it (importing it starts MPI)."""
    return importlib.util.find_spec("mpi4py_fft") is not None


#: the shortest message a batch's all-to-all sends, bytes: fields are chunked up to it
MIN_MESSAGE_BYTES = 64 << 10


def chunk_fields(n, message_bytes):
    """Fields per all-to-all of a batch of ``n`` whose single-field message is
    ``message_bytes``: enough for :data:`MIN_MESSAGE_BYTES`, at least 1, at most ``n``."""
    return max(1, min(n, -(-MIN_MESSAGE_BYTES // max(int(message_bytes), 1))))


def transposes_of(layout):
    """All-to-alls between ranks of one transform on ``layout``'s process grid: 1 for a slab,
    2 for a 3D pencil decomposition, 0 on one rank; a distributed 1D grid's allgather, 1."""
    if getattr(layout, "slab", False):     # slabs (a 1D line's allgather): one exchange
        return int(layout.distributed)
    pfft = getattr(layout, "pfft", None)
    return 0 if pfft is None else sum(t.comm.Get_size() > 1 for t in pfft.transfer)


class _SlabPlan:
    """The transform of ``n`` fields of a slab-decomposed grid in ``direction`` (physical blocks
    along axis 0, spectral blocks along the last axis, as mpi4py-fft's slab lays them), with the
    calls of a ``PFFT``'s ``forward``/``backward``: FFTW plans (pyfftw) of the axes a rank holds
    whole — the real transform of axes 1…d−1 of its rows — one ``Alltoallv`` that swaps the cut
    from axis 0 to the last axis (none on one rank), and the complex transform of axis 0 in
    place; the inverse the other way.  Every field of the batch goes in the one exchange.  The
    same global half spectrum as the serial backends, to round-off."""

    def __init__(self, layout, n, direction, threads, effort):
        pyfftw = _import_pyfftw()
        self.comm, self.size = layout.comm, layout.size
        self.forward = direction == "forward"
        d = layout.ndim
        spectral_last = layout.spectral_shape[-1]
        rows = tuple(layout.local_shape)                       # (R, N1[, N2])
        half = (n,) + rows[:-1] + (spectral_last,)              # after axes 1…d−1: (n, R, …, M)
        block = (n,) + tuple(layout.local_spectral_shape)      # (n, N0, …, C)
        real = pyfftw.empty_aligned((n,) + rows, dtype=np.float64)
        self.mid = pyfftw.empty_aligned(half, dtype=np.complex128)
        # on one rank the two are the same array: no exchange, no copy
        self.spec = self.mid if layout.size == 1 else pyfftw.empty_aligned(block,
                                                                            dtype=np.complex128)
        kind = "FFTW_FORWARD" if self.forward else "FFTW_BACKWARD"
        inner = tuple(range(2, d + 1))
        # the forward keeps its input (the model reads its forward batch again); the inverse's
        # intermediate is its own
        if self.forward:
            self.input_array, self.output_array = real, self.spec
            self._local = pyfftw.FFTW(real, self.mid, axes=inner, direction=kind,
                                      flags=(effort,), threads=threads)
        else:
            self.input_array, self.output_array = self.spec, real
            self._local = pyfftw.FFTW(self.mid, real, axes=inner, direction=kind,
                                      flags=(effort, "FFTW_DESTROY_INPUT"), threads=threads)
        self._axis0 = pyfftw.FFTW(self.spec, self.spec, axes=(1,), direction=kind,
                                  flags=(effort,), threads=threads)
        _save_wisdom(pyfftw)
        # the exchange: to rank j the columns of its spectral block, from rank j its rows
        rows_of = [sl[0] for sl in layout.blocks]
        cols_of = [sl[-1] for sl in layout.spectral_blocks]
        #: the parts of ``mid`` for each rank (its columns) and of ``spec`` from each (its rows)
        self._columns = [(Ellipsis, c) for c in cols_of]
        self._rows = [(slice(None), r) for r in rows_of]
        mine = cols_of[layout.rank]
        per_row = math.prod(half[2:-1]) * n                   # points per (row, column) pair
        self._counts_mid = [per_row * rows[0] * (c.stop - c.start) for c in cols_of]
        self._counts_spec = [per_row * (r.stop - r.start) * (mine.stop - mine.start)
                             for r in rows_of]
        self._sendbuf = np.empty(sum(self._counts_mid), dtype=np.complex128)
        self._recvbuf = np.empty(sum(self._counts_spec), dtype=np.complex128)
        self.points = math.prod(layout.shape)

    def _swap(self, source, outgoing, send, send_counts, target, incoming, recv, recv_counts):
        """One ``Alltoallv``: the parts ``outgoing[j]`` of ``source`` to rank j (packed into
        ``send``), the parts ``incoming[j]`` of ``target`` from rank j (out of ``recv``)."""
        def displacements(counts):
            return [sum(counts[:j]) for j in range(len(counts))]

        pos = 0
        for part, count in zip(outgoing, send_counts):
            send[pos:pos + count] = source[part].reshape(-1)
            pos += count
        self.comm.Alltoallv([send, (send_counts, displacements(send_counts))],
                            [recv, (recv_counts, displacements(recv_counts))])
        pos = 0
        for part, count in zip(incoming, recv_counts):
            view = target[part]
            view[...] = recv[pos:pos + count].reshape(view.shape)
            pos += count

    def _mid_to_spec(self):
        """``mid`` (this rank's rows, the whole last axis) into ``spec`` (every row, this
        rank's columns); on one rank they are one array."""
        if self.size > 1:
            self._swap(self.mid, self._columns, self._sendbuf, self._counts_mid,
                       self.spec, self._rows, self._recvbuf, self._counts_spec)

    def _spec_to_mid(self):
        """The inverse of :meth:`_mid_to_spec`."""
        if self.size > 1:
            self._swap(self.spec, self._rows, self._recvbuf, self._counts_spec,
                       self.mid, self._columns, self._sendbuf, self._counts_mid)

    def __call__(self, a=None, normalize=True):
        if a is not None:
            self.input_array[...] = a
        if self.forward:            # unnormalized, as the PFFT's forward(normalize=False)
            self._local.execute()
            self._mid_to_spec()
            self._axis0.execute()
            return self.output_array
        self._axis0.execute()
        self._spec_to_mid()
        self._local.execute()
        if normalize:
            self.output_array *= 1.0 / self.points
        return self.output_array


class _LinePlan:
    """The transform of ``n`` fields of a distributed 1D grid in ``direction``, with the calls
    of a ``PFFT``'s ``forward``/``backward`` (its ``input_array``, ``output_array``,
    ``normalize``): the blocks gathered on every rank (one allgather), the whole line transformed
    by numpy, this rank's block kept.  Each rank transforms the whole line — a 1D grid is small:
    what its distribution divides is the pointwise work; the result is the serial one to
    round-off."""

    def __init__(self, layout, n, direction):
        self.comm, self.points = layout.comm, layout.shape[0]
        self.forward = direction == "forward"
        local, spectral = layout.local_shape[0], layout.local_spectral_shape[0]
        self.input_array = np.empty((n, local) if self.forward else (n, spectral),
                                    dtype=np.float64 if self.forward else np.complex128)
        self.output_array = np.empty((n, spectral) if self.forward else (n, local),
                                     dtype=np.complex128 if self.forward else np.float64)
        self.keep = (layout.local_spectral_slice if self.forward else layout.local_slice)[0]

    def __call__(self, a=None, normalize=True):
        if a is not None:
            self.input_array[...] = a
        whole = np.concatenate(self.comm.allgather(self.input_array), axis=1)
        if self.forward:            # unnormalized, as the PFFT's forward(normalize=False)
            self.output_array[...] = np.fft.rfft(whole, axis=1)[:, self.keep]
            return self.output_array
        line = np.fft.irfft(whole, n=self.points, axis=1)
        if not normalize:
            line *= self.points
        self.output_array[...] = line[:, self.keep]
        return self.output_array


def _same_array(a, b):
    """Whether ``a`` and ``b`` are views of the same memory with the same layout."""
    return (a.shape == b.shape and a.strides == b.strides
            and a.__array_interface__["data"][0] == b.__array_interface__["data"][0])


class MPIFFTTransforms(Transforms):
    """mpi4py-fft's ``PFFT`` (FFTW underneath, slab or pencil decomposition) over the blocks of
    a distributed :class:`~inthydro.parallel.MPILayout`: ``forward`` takes a block of
    ``local_shape`` and gives this rank's block of the half spectrum, ``local_spectral_shape``,
    after the transposes (the same global half spectrum as the serial backends).  Without a
    distributed layout (``backend = "mpi4py-fft"`` named in a serial run) it is a ``PFFT`` on
    this process alone.

    A batch is transformed in chunks (:meth:`chunk`): each a ``PFFT`` over ``(m, *shape)``
    that transforms the spatial axes and never distributes the field axis, on the layout's own
    process grid (so every field's blocks are the layout's): each transpose moves the whole
    chunk in one all-to-all, ``transposes`` of them per transform (1 for a slab, 2 for a 3D
    pencil decomposition), however many fields the chunk holds.  One plan per direction and
    chunk size, built on first use and kept, as the serial backends keep theirs; the workspace
    of a one-chunk batch is its plan's own arrays.  ``exchanges`` counts the all-to-alls."""

    distributed = True

    #: a batch is transformed in chunks of as many fields as make each message of an exchange
    #: (a field's bytes for one rank) at least this long: about 3x the bytes an InfiniBand
    #: HDR link moves in its latency (1.5 µs x 12.5 GB/s ≈ 19 kB), so that latency is at most
    #: a quarter of the exchange.  Longer chunks only cost cache: here (2 ranks on 2 cores) a
    #: 256² grid's 25 fields in one PFFT ran 1.2-1.4x slower per field than one at a time,
    #: a 64³ grid's 16 fields 1.7-2x (``benchmarks/scaling.py``'s batch table).
    MIN_MESSAGE_BYTES = MIN_MESSAGE_BYTES

    def __init__(self, shape, threads=None, layout=None):
        super().__init__(shape, threads)
        if layout is None or not layout.distributed:
            from mpi4py import MPI

            from .parallel import MPILayout
            layout = MPILayout(self.shape, comm=MPI.COMM_SELF, threads=self.threads,
                               effort=fftw_effort())
        self.layout = layout
        if threads is None:     # the threads the layout's PFFT was planned with
            self.threads = layout.fft_options["threads"]
        self.local_shape = layout.local_shape
        self.local_spectral_shape = layout.local_spectral_shape
        #: slabs (the cut along axis 0, the spectrum's along the last axis): our own plans and
        #: one exchange (:class:`_SlabPlan`; a 1D line gathered, :class:`_LinePlan`); pencils:
        #: mpi4py-fft's
        self.slab = layout.slab
        self.line = layout.ndim == 1
        #: all-to-alls between ranks per transform of a chunk (:func:`transposes_of`; a
        #: transpose within one rank is a copy, not counted; a 1D grid's allgather)
        self.transposes = transposes_of(layout)
        #: bytes one field sends each rank of its smallest exchange (a slab's: its rows of the
        #: half spectrum, over the ranks)
        if self.slab:
            self.message_bytes = (16 * math.prod(layout.local_shape[:-1])
                                  * layout.spectral_shape[-1] // layout.size)
        else:
            self.message_bytes = min((16 * math.prod(t.subshapeA) // t.comm.Get_size()
                                      for t in layout.pfft.transfer if t.comm.Get_size() > 1),
                                     default=0)
        self.exchanges = 0
        self._plans = {}

    @classmethod
    def available(cls):
        return _mpi4py_fft_installed()

    def __repr__(self):
        return (f"{type(self).__name__}(shape={self.shape}, ranks={self.layout.size}, "
                f"{self.layout.decomposition})")

    def reset_counts(self):
        super().reset_counts()
        self.exchanges = 0

    def _plan(self, direction, n):
        """The transform of ``n`` fields in ``direction``: a ``PFFT`` over ``(n, *shape)``
        whose process grid is the layout's with the field axis on this process alone."""
        key = (direction, n)
        plan = self._plans.get(key)
        if self.slab:
            if plan is None:
                plan = self._plans[key] = (
                    _LinePlan(self.layout, n, direction) if self.line else
                    _SlabPlan(self.layout, n, direction, self.threads,
                              self.layout.fft_options.get("planner_effort", fftw_effort())))
            return plan
        if plan is None:
            from mpi4py import MPI
            from mpi4py_fft import PFFT
            from mpi4py_fft.pencil import Subcomm

            # the layout's communicators per axis, the field axis first: Subcomm is a tuple
            # (built this way, not by Subcomm(), so that the blocks are the layout's exactly)
            subcomm = tuple.__new__(Subcomm, (MPI.COMM_SELF, *self.layout.pfft.subcomm))
            plan = PFFT(subcomm, (n,) + self.shape, axes=tuple(range(1, self.ndim + 1)),
                        dtype=np.float64, backend="fftw", **self.layout.fft_options)
            assert plan.shape(False) == (n,) + tuple(self.local_shape)
            assert plan.shape(True) == (n,) + tuple(self.local_spectral_shape)
            self._plans[key] = plan
        return plan.forward if direction == "forward" else plan.backward

    def chunk(self, n):
        """Fields per transform of a batch of ``n``: enough for messages of
        :attr:`MIN_MESSAGE_BYTES`, at least one, at most ``n`` (all of them without exchanges)."""
        if not self.transposes or self.line:      # a 1D grid: one gather for the batch
            return max(n, 1)
        return chunk_fields(n, self.message_bytes)

    def _make_workspace(self, direction, lead):
        n = math.prod(lead)
        if self.chunk(n) < n:          # several plans: the batch in ordinary arrays
            return super()._make_workspace(direction, lead)
        plan = self._plan(direction, n)
        return (plan.input_array.reshape(lead + plan.input_array.shape[1:]),
                plan.output_array.reshape(lead + plan.output_array.shape[1:]))

    def _run(self, direction, a, out, local, **kw):
        lead = a.shape[: a.ndim - self.ndim]
        if out is not None and not out.flags.c_contiguous:
            return self._deliver(self._run(direction, a, None, local, **kw), out)
        fresh = out is None
        if fresh:
            dtype = np.complex128 if direction == "forward" else np.float64
            out = np.empty(lead + local, dtype=dtype)
        n = math.prod(lead)
        flat = a.reshape((n,) + a.shape[a.ndim - self.ndim:])
        dest = out.reshape((n,) + local)
        per = self.chunk(n)
        for k in range(0, n, per):
            plan = self._plan(direction, min(per, n - k))
            part = flat[k:k + per]
            # a workspace (the plan's own array) is not copied into itself, nor out of it
            plan(None if _same_array(part, plan.input_array) else part, **kw)
            self.exchanges += self.transposes
            if fresh or not _same_array(dest[k:k + per], plan.output_array):
                np.copyto(dest[k:k + per], plan.output_array)
        return out

    def _forward(self, a, out):
        return self._run("forward", a, out, self.local_spectral_shape, normalize=False)

    def _inverse(self, ahat, out):
        # the plan copies its input into its own arrays first: the caller's is not destroyed
        return self._run("inverse", ahat, out, self.local_shape, normalize=True)

    def _inverse_unnormalized(self, ahat, out):
        return self._run("inverse", ahat, out, self.local_shape, normalize=False)


if _mpi4py_fft_installed():
    register_backend(DISTRIBUTED, priority=-10)(MPIFFTTransforms)
