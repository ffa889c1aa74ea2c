"""Where the grid's points live: the layout of a (possibly distributed) run.

A :class:`Layout` knows the global shape of the grid, the block of it this process holds in
physical space (``local_slice``, ``local_shape``) and in spectral space after the transforms'
transposes (``local_spectral_slice``, ``local_spectral_shape``: the real-FFT half spectrum
``(N_1, …, N_{d-1}, N_d//2 + 1)``), and the collective operations that a run needs on top of
pointwise work: reductions (:meth:`~Layout.sum`, :meth:`~Layout.max`, :meth:`~Layout.min`,
:meth:`~Layout.any`), a sum along one axis (:meth:`~Layout.axis_sum`), the first offending point
of a check (:meth:`~Layout.first`), gathering to and scattering from rank 0, and whether this
process is the one that writes and prints (:attr:`~Layout.is_root`).

The serial layout (``Layout(shape)``) is one rank holding everything: every collective is the
identity, and mpi4py is never imported.  :func:`make_layout` gives a distributed one
(:class:`MPILayout`, over mpi4py-fft's ``PFFT``) when the process runs under ``mpirun`` with more
than one rank: the decomposition is ``$INTHYDRO_DECOMPOSITION`` — ``slab`` (the default: physical
space cut along x, spectral space along y in 2D and z in 3D), ``pencil`` (3D: cut along two axes), or an explicit
process grid such as ``1x2`` (ranks per axis, ``-1`` for mpi4py's choice).
"""
from __future__ import annotations

import os

import numpy as np

ENV_DECOMPOSITION = "INTHYDRO_DECOMPOSITION"
#: environment variables by which MPI launchers tell a process the size of its job
_WORLD_SIZE_VARS = ("OMPI_COMM_WORLD_SIZE", "PMI_SIZE", "MV2_COMM_WORLD_SIZE")


def launched_rank() -> int:
    """This process's rank in the launcher's job (0 when not under ``mpirun``), read from the
    launcher's environment without importing mpi4py: whether it prints."""
    for name in ("OMPI_COMM_WORLD_RANK", "PMI_RANK", "PMIX_RANK"):
        value = os.environ.get(name, "")
        if value.isdigit():
            return int(value)
    return 0


def launched_ranks() -> int:
    """The number of ranks the MPI launcher started (1 when not under ``mpirun``), read from
    the launcher's environment without importing mpi4py."""
    for name in _WORLD_SIZE_VARS:
        value = os.environ.get(name, "")
        if value.isdigit() and int(value) > 0:
            return int(value)
    return 1


def _exchange(near, a, axis, r):
    """The margins of width ``r`` of ``a`` along ``axis`` traded with the neighbours ``near =
    (comm, left, right)``: ``(the left neighbour's last, the right neighbour's first)`` — what
    :meth:`MPILayout.pad` puts before and after a block, and what :meth:`MPILayout.fold` adds
    back onto its first and last points."""
    comm, left, right = near
    first, last = (np.ascontiguousarray(m) for m in _margins(a, axis, r))
    from_left, from_right = np.empty_like(last), np.empty_like(first)
    comm.Sendrecv(last, dest=right, recvbuf=from_left, source=left)
    comm.Sendrecv(first, dest=left, recvbuf=from_right, source=right)
    return from_left, from_right


def _margins(padded, ax, r):
    """The two margins of width ``r`` of axis ``ax`` of a padded array: ``(low, high)``."""
    n = padded.shape[ax]
    return np.take(padded, range(0, r), axis=ax), np.take(padded, range(n - r, n), axis=ax)


def _body_plus(padded, ax, r, to_end, to_start):
    """The padded array without its margins along ``ax``, ``to_end`` added to its last ``r``
    points and ``to_start`` to its first ``r``."""
    N = padded.shape[ax] - 2 * r
    body = np.take(padded, range(r, r + N), axis=ax)
    end = [slice(None)] * padded.ndim
    end[ax] = slice(N - r, N)
    start = [slice(None)] * padded.ndim
    start[ax] = slice(0, r)
    body[tuple(end)] += to_end
    body[tuple(start)] += to_start
    return body


def _fold_axis(padded, ax, r):
    """Fold the margins of width ``r`` of axis ``ax`` of a periodically padded array back onto
    its body (the serial grid's wrap): the low margin stands for the last points, the high
    one for the first."""
    low, high = _margins(padded, ax, r)
    return _body_plus(padded, ax, r, low, high)


def _block(n, parts, part):
    """Part ``part`` of ``range(n)`` cut into ``parts`` contiguous blocks, the first ``n % parts``
    one longer (as ``numpy.array_split``)."""
    size, extra = divmod(n, parts)
    start = part * size + min(part, extra)
    return slice(start, start + size + (part < extra))


def _spectral_shape(shape):
    return tuple(shape[:-1]) + (shape[-1] // 2 + 1,)


class Layout:
    """One rank holding the whole grid of ``shape``: the serial layout, collectives the
    identity.  :class:`MPILayout` is the distributed one, with the same interface."""

    comm = None
    rank = 0
    size = 1
    decomposition = "serial"

    def __init__(self, shape):
        self.shape = tuple(int(n) for n in shape)
        self.ndim = len(self.shape)
        self.spectral_shape = _spectral_shape(self.shape)
        self.local_slice = tuple(slice(0, n) for n in self.shape)
        self.local_spectral_slice = tuple(slice(0, n) for n in self.spectral_shape)
        self._slices, self._spectral_slices = [self.local_slice], [self.local_spectral_slice]

    def __repr__(self):
        return f"{type(self).__name__}({self.shape}, ranks={self.size}, {self.decomposition})"

    @property
    def distributed(self) -> bool:
        return self.size > 1

    @property
    def is_root(self) -> bool:
        """Whether this process writes files and prints (rank 0)."""
        return self.rank == 0

    @property
    def local_shape(self):
        return tuple(s.stop - s.start for s in self.local_slice)

    @property
    def blocks(self):
        """Every rank's ``local_slice``, in rank order."""
        return self._slices

    @property
    def spectral_blocks(self):
        """Every rank's ``local_spectral_slice``, in rank order."""
        return self._spectral_slices

    @property
    def local_spectral_shape(self):
        return tuple(s.stop - s.start for s in self.local_spectral_slice)

    def local(self, a):
        """This rank's block of a global array ``a`` (trailing axes the grid's)."""
        return a[(Ellipsis,) + self.local_slice]

    def local_spectral(self, vectors_1d):
        """This rank's part of one 1D array per axis of the half spectrum."""
        return tuple(v[s] for v, s in zip(vectors_1d, self.local_spectral_slice))

    def local_physical(self, vectors_1d):
        """This rank's part of one 1D array per axis of physical space (coordinates)."""
        return tuple(v[s] for v, s in zip(vectors_1d, self.local_slice))

    def global_index(self, index):
        """The global grid index of a point given by its index in this rank's block."""
        return tuple(int(i) + s.start for i, s in zip(index, self.local_slice))

    def spectral_index(self, axis, j):
        """The local index of global spectral index ``j`` along ``axis``, or None when this
        rank holds no part of that plane."""
        s = self.local_spectral_slice[axis]
        return j - s.start if s.start <= j < s.stop else None

    # ---- collectives (the identity on one rank) ------------------------------------------
    def sum(self, x):
        """The sum over ranks of ``x`` (a number or an array of partial sums)."""
        return x

    def max(self, x):
        return x

    def min(self, x):
        return x

    def any(self, flag) -> bool:
        return bool(flag)

    def all(self, flag) -> bool:
        return bool(flag)

    def axis_sum(self, partial, axis):
        """Sum of ``partial`` over the ranks that split physical ``axis`` (the others hold
        the same points of the remaining axes): completes a sum along that axis."""
        return partial

    def first(self, found):
        """The first offending point of a check over the whole grid, on every rank: ``found``
        is this rank's ``(key, what, index)`` (``key`` orders the findings, index local) or
        None; returns ``(what, global index)`` of the smallest key, or None."""
        if found is None:
            return None
        key, what, index = found
        return what, self.global_index(index)

    def node_ranks(self) -> int:
        """How many of the ranks share this process's node (its memory)."""
        return 1

    # ---- halos: the periodic neighbourhood of a block ------------------------------------
    def check_halo(self, reach):
        """Refuse, with a one-line error on every rank, a halo of ``reach[i]`` points along
        axis i that this layout cannot give (:meth:`pad`): none on one process."""

    def pad(self, a, reach):
        """``a`` (leading axes, then this rank's block) padded by ``reach[i]`` points at both
        ends of grid axis i with the periodic grid's values there (from the neighbouring
        blocks on a distributed grid): the fields at ``r − s`` for ``|s_i| <= reach[i]`` as
        views.  The serial grid's is ``np.pad(…, mode="wrap")``."""
        lead = a.ndim - self.ndim
        return np.pad(a, ((0, 0),) * lead + tuple((r, r) for r in reach), mode="wrap")

    def fold(self, padded, reach):
        """The inverse of :meth:`pad` for sums: a padded array's values in the margins added to
        the points of the periodic grid they stand for (on other ranks' blocks, sent there),
        the block returned."""
        lead = padded.ndim - self.ndim
        for axis, r in enumerate(reach):
            if r:
                padded = _fold_axis(padded, lead + axis, r)
        return padded

    def barrier(self):
        """Wait until every rank is here."""

    def gather(self, a):
        """The global array on rank 0 from every rank's block ``a`` (leading axes kept);
        None on the other ranks."""
        return a

    def on_root(self, fn, *args, **kwargs):
        """``fn(*args, **kwargs)`` run on rank 0, its result (or its exception, raised) on every
        rank: checks of files and paths that one process makes for all."""
        return fn(*args, **kwargs)


def _process_grid(text, ndim):
    """mpi4py-fft's ``grid`` argument for a decomposition named ``text``."""
    if text == "slab":
        return (-1,)
    if text == "pencil":
        return (-1,) * max(1, ndim - 1)
    try:
        dims = tuple(int(p) for p in text.lower().split("x"))
    except ValueError:
        dims = ()
    if not dims or len(dims) >= ndim or any(p == 0 or p < -1 for p in dims):
        raise ValueError(f"{ENV_DECOMPOSITION}={text!r}: must be slab, pencil or ranks per "
                         f"axis such as 1x2 (fewer than {ndim} numbers, -1 for any)")
    return dims


class MPILayout(Layout):
    """The grid of ``shape`` distributed over the ranks of ``comm`` by mpi4py-fft's ``PFFT``
    (``decomposition``: ``slab``, ``pencil`` or a process grid, see the module doc); the
    transforms of the run (:class:`~inthydro.fft.MPIFFTTransforms`) are that same ``PFFT``.
    Slabs (:attr:`slab`: every rank along axis 0, and a 1D line, ``slab`` only) are cut here,
    and transformed by our own plans (no ``PFFT``: :attr:`pfft` is None)."""

    def __init__(self, shape, comm=None, decomposition="slab", threads=1, effort=None):
        from mpi4py import MPI
        from mpi4py_fft import PFFT
        from mpi4py_fft.pencil import Subcomm

        super().__init__(shape)
        self.comm = comm = MPI.COMM_WORLD if comm is None else comm
        self._MPI = MPI
        self.rank, self.size = comm.Get_rank(), comm.Get_size()
        self.decomposition = decomposition
        kw = {"threads": threads}
        if effort:
            kw["planner_effort"] = effort
        #: the FFTW options of this layout's transforms (threads, planner effort)
        self.fft_options = kw
        if self._is_slab(decomposition):
            self._slabs(decomposition)
        else:
            self._pencils(decomposition, Subcomm, PFFT)
        self._slices = comm.allgather(self.local_slice)
        self._spectral_slices = comm.allgather(self.local_spectral_slice)
        self._axis_comms = {}
        #: by axis, ``(comm, left, right)`` (:meth:`_neighbours`); the reaches :meth:`pad` has
        #: checked (:meth:`check_halo`)
        self._neighbour_ranks, self._halos = {}, set()

    def _slabs(self, decomposition):
        """Slabs: the physical grid cut along axis 0 only, the half spectrum along its last axis
        only, one block per rank in rank order — what :class:`~inthydro.fft._SlabPlan` (and for
        a 1D line :class:`~inthydro.fft._LinePlan`) transforms.  No mpi4py-fft ``PFFT`` is made:
        its plans would never run."""
        self.pfft, self.slab = None, True
        n, m = self.shape[0], self.spectral_shape[-1]
        if n < self.size or m < self.size:
            raise ValueError(f"grid.shape={self.shape!r}: too few points for {self.size} ranks "
                             f"in the {decomposition} decomposition")
        whole = [slice(0, k) for k in self.shape]
        whole_spectral = [slice(0, k) for k in self.spectral_shape]
        self.local_slice = (_block(n, self.size, self.rank), *whole[1:])
        self.local_spectral_slice = (*whole_spectral[:-1], _block(m, self.size, self.rank))

    def _is_slab(self, decomposition):
        """Whether ``decomposition`` cuts the grid into slabs (:meth:`_slabs`): every rank along
        axis 0; in 3D no more ranks than the half spectrum's last axis has planes (its y and z
        transformed as one plane); a 1D line always."""
        if self.ndim == 1:
            if decomposition not in ("slab", "pencil"):
                raise ValueError(f"{ENV_DECOMPOSITION}={decomposition!r}: a 1D grid is cut "
                                 "into blocks along its one axis (slab)")
            return True
        dims = list(_process_grid(decomposition, self.ndim))
        dims += [1] * (self.ndim - len(dims))
        return (dims[0] in (-1, self.size) and all(k == 1 for k in dims[1:])
                and (self.ndim == 2 or self.size <= self.spectral_shape[-1]))

    def _pencils(self, decomposition, Subcomm, PFFT):
        """A 2D or 3D grid that is not cut into slabs: the blocks of mpi4py-fft's ``PFFT`` on
        ``decomposition``, which also transforms them."""
        MPI, comm, kw = self._MPI, self.comm, self.fft_options
        grid = _process_grid(decomposition, self.ndim)
        try:
            dims = list(grid) + [1] * (self.ndim - len(grid))
            subcomm = Subcomm(comm, dims)
            self.pfft = PFFT(subcomm, self.shape, axes=tuple(range(self.ndim)),
                             dtype=np.float64, backend="fftw", **kw)
        except (AssertionError, ValueError, TypeError, MPI.Exception) as exc:
            raise ValueError(f"{ENV_DECOMPOSITION}={decomposition!r}: mpi4py-fft cannot lay out "
                             f"grid.shape={self.shape!r} on {self.size} ranks ({exc})") from None
        if any(n == 0 for n in self.pfft.shape(False)) or any(n == 0 for n in self.pfft.shape(True)):
            raise ValueError(f"grid.shape={self.shape!r}: too few points for {self.size} ranks "
                             f"in the {decomposition} decomposition")
        self.local_slice = tuple(self.pfft.local_slice(False))
        self.local_spectral_slice = tuple(self.pfft.local_slice(True))
        self.slab = False

    # ---- collectives ----------------------------------------------------------------------
    def _reduce(self, x, op):
        if np.ndim(x) == 0:
            return self.comm.allreduce(x, op=op)
        x = np.ascontiguousarray(x)
        out = np.empty_like(x)
        self.comm.Allreduce(x, out, op=op)
        return out

    def sum(self, x):
        return self._reduce(x, self._MPI.SUM)

    def max(self, x):
        return self._reduce(x, self._MPI.MAX)

    def min(self, x):
        return self._reduce(x, self._MPI.MIN)

    def any(self, flag):
        return bool(self.comm.allreduce(bool(flag), op=self._MPI.LOR))

    def all(self, flag):
        return bool(self.comm.allreduce(bool(flag), op=self._MPI.LAND))

    def _axis_comm(self, axis):
        """The ranks holding the same block of every physical axis but ``axis``."""
        comm = self._axis_comms.get(axis)
        if comm is None:
            others = lambda sl: tuple((s.start, s.stop) for a, s in enumerate(sl) if a != axis)  # noqa: E731
            colors = sorted(set(others(sl) for sl in self._slices))
            comm = self.comm.Split(colors.index(others(self.local_slice)), self.rank)
            self._axis_comms[axis] = comm
        return comm

    def _neighbours(self, axis):
        """``(comm, left, right)`` along ``axis``: the ranks that cut it and this rank's
        periodic neighbours among them, by the blocks' starts."""
        found = self._neighbour_ranks.get(axis)
        if found is None:
            comm = self._axis_comm(axis)
            starts = comm.allgather(self.local_slice[axis].start)
            order = sorted(range(len(starts)), key=starts.__getitem__)
            at = order.index(comm.Get_rank())
            found = comm, order[at - 1], order[(at + 1) % len(order)]
            self._neighbour_ranks[axis] = found
        return found

    def check_halo(self, reach):
        """Refuse, on every rank, a halo wider than the smallest block along its axis (the
        neighbours' points would not be enough)."""
        for axis, r in enumerate(reach):
            n = int(self.min(self.local_shape[axis]))
            if r > n:
                raise ValueError(f"a reach of {r} points along axis {axis} is more than the "
                                 f"smallest block ({n} points) on {self.size} ranks; use fewer "
                                 "ranks or another decomposition")

    def _halo_axes(self, reach, lead, reverse=False):
        """``(array axis, r, neighbours)`` of each grid axis with a reach ``r > 0`` (in reverse
        order for :meth:`fold`): ``neighbours`` :meth:`_neighbours`' triple where the axis is
        cut, None where this rank holds it whole."""
        axes = reversed(range(self.ndim)) if reverse else range(self.ndim)
        for axis in axes:
            r = reach[axis]
            if r:
                cut = self._axis_comm(axis).Get_size() > 1
                yield lead + axis, r, (self._neighbours(axis) if cut else None)

    def pad(self, a, reach):
        reach = tuple(int(r) for r in reach)
        if reach not in self._halos:               # a collective: once per reach
            self.check_halo(reach)
            self._halos.add(reach)
        for ax, r, near in self._halo_axes(reach, a.ndim - self.ndim):
            if near is None:
                width = [(0, 0)] * a.ndim
                width[ax] = (r, r)
                a = np.pad(a, width, mode="wrap")
                continue
            below, above = _exchange(near, a, ax, r)
            a = np.concatenate([below, a, above], axis=ax)
        return a

    def fold(self, padded, reach):
        # the last padded first: the corners go back through the edges they were padded from
        for ax, r, near in self._halo_axes(reach, padded.ndim - self.ndim, reverse=True):
            if near is None:
                padded = _fold_axis(padded, ax, r)
                continue
            from_left, from_right = _exchange(near, padded, ax, r)
            padded = _body_plus(padded, ax, r, from_right, from_left)
        return padded

    def axis_sum(self, partial, axis):
        comm = self._axis_comm(axis)
        if comm.Get_size() == 1:
            return partial
        partial = np.ascontiguousarray(partial)
        out = np.empty_like(partial)
        comm.Allreduce(partial, out, op=self._MPI.SUM)
        return out

    def first(self, found):
        if found is not None:
            key, what, index = found
            index = self.global_index(index)
            found = (key, index, what)
        found = [f for f in self.comm.allgather(found) if f is not None]
        if not found:
            return None
        key, index, what = min(found, key=lambda f: (f[0], f[1]))
        return what, index

    def node_ranks(self):
        node = self.comm.Split_type(self._MPI.COMM_TYPE_SHARED)
        try:
            return self.max(node.Get_size())
        finally:
            node.Free()

    def barrier(self):
        self.comm.Barrier()

    def gather(self, a):
        blocks = self.comm.gather(np.ascontiguousarray(a), root=0)
        if not self.is_root:
            return None
        lead = blocks[0].shape[:blocks[0].ndim - self.ndim]
        out = np.empty(lead + self.shape, dtype=blocks[0].dtype)
        for sl, block in zip(self._slices, blocks):
            out[(Ellipsis,) + sl] = block
        return out

    def on_root(self, fn, *args, **kwargs):
        result = error = None
        if self.is_root:
            try:
                result = fn(*args, **kwargs)
            except Exception as exc:   # raised on every rank, not only on rank 0
                error = exc
        result, error = self.comm.bcast((result, error), root=0)
        if error is not None:
            raise error
        return result


class World:
    """The processes ``mpirun`` started, for work that is split between them rather than
    distributed over a grid (a study's runs, one after another on each rank): this one's
    ``rank`` of ``size``, a :meth:`barrier` and :meth:`allgather`.  One process (no ``mpirun``,
    or one rank) is rank 0 of 1, and mpi4py is not imported."""

    def __init__(self):
        self.comm, self.rank, self.size = None, 0, 1
        if launched_ranks() > 1:
            try:
                from mpi4py import MPI
            except ImportError:
                raise ValueError(f"mpirun -n {launched_ranks()}: work on several ranks needs "
                                 "mpi4py (pip install -e \".[mpi]\")") from None
            self.comm = MPI.COMM_WORLD
            self.rank, self.size = self.comm.Get_rank(), self.comm.Get_size()

    def __repr__(self):
        return f"World(rank={self.rank}, size={self.size})"

    @property
    def is_root(self) -> bool:
        return self.rank == 0

    def share(self, items):
        """This rank's part of ``items``: every ``size``-th one from the ``rank``-th."""
        return list(items)[self.rank::self.size]

    def barrier(self):
        if self.comm is not None:
            self.comm.Barrier()

    def allgather(self, value):
        """Every rank's ``value`` (picklable), in rank order, on every rank."""
        return [value] if self.comm is None else self.comm.allgather(value)


def make_layout(shape, decomposition=None, threads=1, effort=None, serial=False):
    """The layout of a run on ``shape``: serial unless this process is one of several ranks
    started by ``mpirun`` (and not ``serial``: a run of this process alone, such as a study's,
    one a rank), then an :class:`MPILayout` over ``COMM_WORLD`` with ``decomposition``
    (default ``$INTHYDRO_DECOMPOSITION``, else ``slab``)."""
    if serial or launched_ranks() == 1:
        return Layout(shape)
    decomposition = decomposition or os.environ.get(ENV_DECOMPOSITION) or "slab"
    try:
        import mpi4py_fft  # noqa: F401
    except ImportError:
        raise ValueError(f"mpirun -n {launched_ranks()}: a distributed run needs mpi4py and "
                         "mpi4py-fft (pip install -e \".[mpi]\")") from None
    layout = MPILayout(shape, decomposition=decomposition, threads=threads, effort=effort)
    if layout.size == 1:     # a launcher of one rank: the serial layout, its PFFT dropped
        return Layout(shape)
    return layout


__all__ = ["Layout", "MPILayout", "World", "make_layout", "launched_rank", "launched_ranks"]
