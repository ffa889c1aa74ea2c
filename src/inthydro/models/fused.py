"""Fused pointwise kernels of the models' hot path (numba, ``parallel=True``), for the common
configurations: constant η, ζ, κ and pressure terms ``g = c ρ + g_offset`` with ``h = T`` or
``h ≡ 1`` (the ideal gas, Tait, the linear law, each isothermal), with or without random
fluxes.  This module holds what they share — the two compilations of a kernel (:class:`Kernel`),
the block and chunk helpers, the batch fill, ``axpy``, the Nyquist remover, the exponential
integrators' per-mode products, and the named bundles of arguments (:class:`Fields`,
:class:`Pressure`, :class:`Transport`) — and each model's own kernels sit beside it
(``models/integral/fused.py``, ``models/navier_stokes/fused.py``), taking those bundles and
their own by name, not by position.

Each kernel is one pass over the grid (or the half spectrum) that does what the numpy path of
:class:`~.integral.IntegralModel` and :class:`~.navier_stokes.NavierStokesModel` does in several,
point by point in the same order of operations, so the two agree to round-off; the numpy path
stays the reference (``fused=False``) and the one for every other configuration.  Fields are
passed flattened, ``(components, points)``: the kernels do not depend on the dimension.

Why numba and not numexpr (benchmarks/step.py, 2 cores): numexpr evaluates one output per
expression, re-reading the inputs for each, while the tendency of the integral model is ``d + 2``
outputs sharing θ, σ and the pressure factors, and the spectral products are
``d² + d(d+1)/2 + 4d + 1`` outputs of 9 inputs; one numba pass writes them all.  On a single 10-input expression at 128³
numexpr and numba ran level (44 ms and 41 ms, numpy 69 ms), so the gain is in the fusion.

Threads: every call runs on at most the threads of the model's transforms (:func:`threads`;
by default :func:`inthydro.fft.threads_for` of the grid), within numba's own limit
(``NUMBA_NUM_THREADS``, the cores by default).  The ``workqueue`` threading layer is chosen in
numba's configuration, before any kernel runs, unless ``NUMBA_THREADING_LAYER`` says otherwise:
its idle threads sleep, and do not take the cores FFTW needs (see
:func:`inthydro.fft._import_pyfftw`).  Nothing is written into ``os.environ``.

numba is imported when a kernel is first compiled or called (:func:`load`), not when this
module or a model is: its import (0.35 s on this project's machine) and its first kernel's load
from the disk cache (0.5-0.8 s) would be most of a short run's start-up, and a command that
steps nothing needs neither.  Until then the kernels' helpers are :func:`njit` placeholders
and ``prange`` is ``range``; :func:`_bind` puts numba's objects in their place in a kernels'
module before its first compilation.
"""
from __future__ import annotations

import importlib.util
import os
import sys
import types
from collections import namedtuple

import numpy as np

#: whether numba is installed: it is imported only when a kernel is first compiled or run
#: (:func:`load`), so that a command, or a run up to its first frame, does without its import
#: (0.35 s) and its first kernel's load from the cache (0.5-0.8 s more; benchmarks/startup.py)
AVAILABLE = importlib.util.find_spec("numba") is not None
#: points per block of a kernel (its scratch: a few blocks of float64, in L1)
BLOCK = 512
#: chunks of blocks a kernel's threads share at most, each chunk allocating the kernel's scratch
#: once (a fixed number: numba's thread count read in a kernel would keep it from its disk
#: cache)
CHUNKS = 256
#: grid points per thread below which a kernel runs its serial compilation: a parallel launch
#: hands the blocks to numba's worker threads and waits for them, 5-40 µs on this project's
#: 2-core machine (more when its cores are busy), as much as a whole kernel on a 24² grid; a
#: thread's share of 8 blocks is ~40-160 µs of work
PARALLEL_POINTS = 8 * BLOCK


#: one kernel of each module of fused kernels, by its cache files' prefix: the shared kernels
#: here and those of the integral model and of the reference, beside each model
CACHE_PROBES = {"": "fused.fill", "integral": "fused.integral_assemble",
                "navier_stokes": "fused.ns_flux"}


def cached():
    """Whether numba's disk cache already holds the fused kernels (an index file of one kernel,
    its parallel or serial compilation, of this module and of a model's, beside its source or
    under ``NUMBA_CACHE_DIR``), so that a run compiles none; True without numba (nothing to
    compile)."""
    if not AVAILABLE:
        return True
    here = os.path.dirname(os.path.abspath(__file__))
    extra = [os.environ["NUMBA_CACHE_DIR"]] if os.environ.get("NUMBA_CACHE_DIR") else []
    found = set()
    for package, probe in CACHE_PROBES.items():
        places = [os.path.join(here, package, "__pycache__")] + extra
        if any(f.startswith((probe + "-", probe + "_serial-")) and f.endswith(".nbi")
               for place in places for _, _, files in os.walk(place) for f in files):
            found.add(package)
    # the shared kernels and one model's: a run of one model compiles nothing of its own
    return "" in found and len(found) > 1


class _Jit:
    """A helper of the kernels, compiled by ``numba.njit(**options)`` when a kernel that calls
    it is first compiled (:func:`_bind`)."""

    def __init__(self, function, options):
        self.function, self.options, self.dispatcher = function, options, None
        self.__doc__, self.__name__ = function.__doc__, function.__name__

    def compiled(self):
        if self.dispatcher is None:
            self.dispatcher = load().njit(**self.options)(self.function)
            _bind(self.function.__globals__)
        return self.dispatcher

    def __call__(self, *args):
        return self.compiled()(*args)


def njit(**options):
    """``numba.njit(**options)``, deferred until numba is loaded (:class:`_Jit`)."""
    return lambda function: _Jit(function, options)


#: the name ``prange`` of the kernels' modules until they are compiled (then ``numba.prange``)
prange = range
_BOUND = set()
#: whether :func:`load` has configured numba
_CONFIGURED = False


def _bind(namespace):
    """Put numba's objects in place of the deferred ones in a kernels' module and in this one
    (whose helpers a kernel may call as ``_fused.helper``): the helpers (:class:`_Jit`) as
    their dispatchers, ``prange`` as ``numba.prange`` (numba reads a kernel's globals when it
    compiles it)."""
    if namespace is not globals():
        _bind(globals())
    if id(namespace) in _BOUND:
        return
    _BOUND.add(id(namespace))
    if namespace.get("prange") is range:
        namespace["prange"] = load().prange
    for name, value in list(namespace.items()):
        if isinstance(value, _Jit):
            namespace[name] = value.compiled()


def load():
    """numba, imported on first need, its ``workqueue`` threading layer chosen unless
    ``NUMBA_THREADING_LAYER`` names another (read at the first parallel launch)."""
    global _CONFIGURED
    import numba
    if not _CONFIGURED:
        if "NUMBA_THREADING_LAYER" not in os.environ:
            numba.config.THREADING_LAYER = "workqueue"
        _CONFIGURED = True
    return numba


def __getattr__(name):
    if name == "numba" and AVAILABLE:      # ``fused.numba``: the module, loaded on first need
        return load()
    raise AttributeError(f"module {__name__!r} has no attribute {name!r}")


def numba_threads():
    """numba's own limit on threads (``NUMBA_NUM_THREADS``, else the CPU affinity), read from
    numba once it is loaded, else computed as numba does, without its import."""
    if "numba" in sys.modules:
        return sys.modules["numba"].config.NUMBA_NUM_THREADS
    value = os.environ.get("NUMBA_NUM_THREADS")
    if value:
        return int(value)
    try:
        return max(1, len(os.sched_getaffinity(0)))
    except AttributeError:  # pragma: no cover - not Linux
        return max(1, os.cpu_count() or 1)


def threads(n):
    """Run the next kernels on at most ``n`` threads (numba's own limit at import caps it)."""
    if AVAILABLE:
        load().set_num_threads(max(1, min(int(n), numba_threads())))


def parallel(threads, points):
    """Whether a model on ``threads`` threads (capped by numba's) over ``points`` grid points runs
    the kernels' parallel compilations (:data:`PARALLEL_POINTS` per thread at least), else
    their serial ones (no thread launch)."""
    if not AVAILABLE:
        return False
    threads = min(int(threads), numba_threads())
    return threads > 1 and points >= threads * PARALLEL_POINTS


class Kernel:
    """A kernel compiled two ways, each on its first call and cached on disk apart:
    :attr:`parallel` (``prange`` over numba's threads) and :attr:`serial` (``prange`` as
    ``range``: no thread launch).  The two run the same operations on every point in the same
    order: their results are the same to the bit.  :meth:`on` picks one for a model; numba is
    imported when one is first compiled or called (:func:`load`), not before."""

    def __init__(self, function):
        self.__doc__ = function.__doc__
        self.__name__ = function.__name__
        self.function = function
        self._compiled = {}

    def compiled(self, parallel):
        """The parallel (True) or serial compilation, made (numba loaded) on first need."""
        dispatcher = self._compiled.get(parallel)
        if dispatcher is None:
            function = self.function
            _bind(function.__globals__)
            if parallel:
                dispatcher = load().njit(parallel=True, cache=True, fastmath=False,
                                         nogil=True)(function)
            else:
                # a function of its own name: numba's disk cache is keyed by the function's
                # qualified name and its bytecode, not by the compilation's flags
                serial = types.FunctionType(function.__code__, function.__globals__,
                                            function.__name__ + "_serial",
                                            function.__defaults__, function.__closure__)
                serial.__qualname__ = function.__qualname__ + "_serial"
                dispatcher = load().njit(cache=True, fastmath=False, nogil=True)(serial)
            self._compiled[parallel] = dispatcher
        return dispatcher

    @property
    def parallel(self):
        return self.compiled(True)

    @property
    def serial(self):
        return self.compiled(False)

    def on(self, threads, points):
        """The compilation for ``threads`` threads over ``points`` points (:func:`parallel`),
        as a callable that makes it at its first call: a model built and never stepped
        imports no numba."""
        return _Deferred(self, parallel(threads, points))


class _Deferred:
    """One compilation of a :class:`Kernel`, made at the first call (:meth:`Kernel.on`)."""

    __slots__ = ("kernel", "parallel", "dispatcher")

    def __init__(self, kernel, parallel):
        self.kernel, self.parallel, self.dispatcher = kernel, parallel, None

    def __call__(self, *args):
        dispatcher = self.dispatcher
        if dispatcher is None:
            dispatcher = self.dispatcher = self.kernel.compiled(self.parallel)
        return dispatcher(*args)


#: where a kernel finds the fields of a forward batch: the row offset of ρ, v, j, e, T (< 0:
#: not in the batch), by name
Fields = namedtuple("Fields", "rho v j e T")
#: the pressure terms ``(c ρ + offset) h`` a kernel takes, ``h = T`` where ``h_is_T``
#: (:func:`terms_of`): three arrays of one entry per term
Pressure = namedtuple("Pressure", "c offset h_is_T")
#: constant transport coefficients η, ζ, κ
Transport = namedtuple("Transport", "eta zeta kappa")


def flat(a, lead=1):
    """``a`` as ``(components, points)``: a view, never a copy (a kernel writing into a copy
    would write nowhere)."""
    if not a.flags.c_contiguous:
        raise ValueError(f"array of shape {a.shape} and strides {a.strides}: not C-contiguous")
    return a.reshape(a.shape[:lead] + (-1,))


def padded(real, spectrum):
    """``(buffer, pad)``: a batch of real fields ``real`` as ``(components, points)`` for a
    kernel — itself (``pad = 0``) when C-contiguous, else the in-place inverse's padded layout
    (:meth:`inthydro.fft.Transforms.workspace`: ``real`` the first ``n`` entries of each row of
    the real view of ``spectrum``, ``pad`` entries more a row)."""
    if real.flags.c_contiguous:
        return flat(real), 0
    buf = spectrum.view(np.float64)
    n = real.shape[-1]
    if (buf.shape[:-1] != real.shape[:-1] or real.strides != buf.strides
            or real.__array_interface__["data"][0] != buf.__array_interface__["data"][0]):
        raise ValueError(f"array of shape {real.shape} and strides {real.strides}: neither "
                         "C-contiguous nor the padded real view of its spectra")
    return flat(buf), buf.shape[-1] - n


def axpy(out, y, c, x):
    """``out = y + c x`` in one pass (numba) for C-contiguous float64 arrays of one shape, else
    numpy's two; ``out`` may be ``y`` or ``x``.  Returns ``out``."""
    arrays = (out, y, x)
    if (AVAILABLE and all(a.dtype == np.float64 and a.flags.c_contiguous for a in arrays)
            and out.shape == y.shape == x.shape):
        numba = load()
        _axpy.compiled(parallel(numba.get_num_threads(), out.size))(
            out.reshape(-1), y.reshape(-1), float(c), x.reshape(-1))
        return out
    if out is y:
        out += c * x
    else:
        np.multiply(x, c, out=out)
        out += y
    return out


def terms_of(eos):
    """The :class:`Pressure` of the terms ``g = c ρ + offset``, ``h ∈ {T, 1}``, or None when a
    term is of another form (the numpy path then runs)."""
    terms = eos.pressure_terms
    if not all(t.g_per_density is not None and (t.h is None or t.h_is_temperature)
               for t in terms):
        return None
    return Pressure(np.array([t.g_per_density for t in terms], dtype=float),
                    np.array([t.g_offset for t in terms], dtype=float),
                    np.array([t.h is not None for t in terms], dtype=np.bool_))


def pressure_terms(model, fused, also=True, needs=""):
    """The pressure terms (:func:`terms_of`) the fused kernels take for ``model``, or None where
    the numpy path runs: numba installed, constant η, ζ, κ, pressure terms ``(c ρ + offset) h``
    with ``h = T`` or 1, and ``also`` (a model's own condition, ``needs`` saying what it is);
    on a distributed grid each rank's kernels run over its own block (they are pointwise, in
    physical or in spectral space).  ``fused``: None takes the kernels where they apply, False
    never, True requires them (else a one-line ValueError)."""
    terms = terms_of(model.eos) if AVAILABLE else None
    applies = terms is not None and model.transport.constant and also
    if fused and not applies:
        why = "numba is not installed" if not AVAILABLE else (
            "it needs constant transport and pressure terms "
            f"(c rho + offset) h, h = T or 1{needs}")
        raise ValueError(f"fused={fused!r}: no fused kernel for {model!r}: {why}")
    return terms if applies and fused is not False else None


if AVAILABLE:

    @njit(cache=True, inline="always")
    def times_im(out, m, x, scale):
        """``out = (i m) x scale`` on 1D slices of one length."""
        for pt in range(out.shape[0]):
            out[pt] = (complex(0.0, m[pt]) * x[pt]) * scale

    @njit(cache=True, inline="always")
    def i_dot(out0, m, x, o, rows, p0, p1):
        """``out0 = Σ_a (i m_a) x[o + rows[a]]`` at points ``p0 … p1 − 1`` (``rows`` of
        length d; ``out0`` the slice of those points): a divergence in spectral space, its
        terms added in the order of a."""
        nb = p1 - p0
        m0, x0 = m[0, p0:p1], x[o + rows[0], p0:p1]
        for pt in range(nb):
            out0[pt] = complex(0.0, m0[pt]) * x0[pt]
        for a in range(1, rows.shape[0]):
            m0, x0 = m[a, p0:p1], x[o + rows[a], p0:p1]
            for pt in range(nb):
                out0[pt] += complex(0.0, m0[pt]) * x0[pt]

    @njit(cache=True, inline="always")
    def strain(out, o, m, hat, i_v, d, p0, p1, scale):
        """``out[o + q] = (i m_a v̂_b + i m_b v̂_a)/2 · scale`` for the q-th pair a <= b
        (:func:`~.layout.symmetric_pairs`), points ``p0 … p1 − 1``: the strain rate of the
        velocity spectra ``hat[i_v …]``."""
        q = 0
        for a in range(d):
            for b in range(a, d):
                out0 = out[o + q, p0:p1]
                ma, mb = m[a, p0:p1], m[b, p0:p1]
                va, vb = hat[i_v + a, p0:p1], hat[i_v + b, p0:p1]
                for pt in range(p1 - p0):
                    out0[pt] = (0.5 * (complex(0.0, ma[pt]) * vb[pt]
                                       + complex(0.0, mb[pt]) * va[pt])) * scale
                q += 1

    @njit(cache=True, inline="always")
    def ideal_gas_T(T, y, jv, d, p0, p1, cv, T0):
        """``T = (e − ½ j·v)/(ρ c_v)`` of the state ``y`` at points ``p0 … p1 − 1``, given
        ``jv = j·v`` there, or ``T0`` when ``cv <= 0`` (an isothermal fluid)."""
        if cv > 0.0:
            e, rho = y[d + 1, p0:p1], y[0, p0:p1]
            for pt in range(p1 - p0):
                T[pt] = (e[pt] - 0.5 * jv[pt]) / (rho[pt] * cv)
        else:
            T[:] = T0

    @njit(cache=True)
    def chunk_count(blocks):
        """How many chunks ``blocks`` blocks are cut in (:data:`CHUNKS` at most), each
        allocating its scratch once (:func:`scratch_size`)."""
        return min(blocks, CHUNKS)

    @njit(cache=True, inline="always")
    def chunk_blocks(chunk, blocks, chunks):
        """The blocks of chunk ``chunk``: ``range(*chunk_blocks(…))``."""
        return chunk * blocks // chunks, (chunk + 1) * blocks // chunks

    @njit(cache=True)
    def scratch_size(chunk):
        """BLOCK, as a function of the chunk: numba may hoist an allocation whose size does not
        depend on the prange index out of the loop (its allocation hoisting); one whose size
        does stays each chunk's own."""
        return BLOCK + 0 * chunk

    @njit(cache=True, inline="always")
    def row_blocks(n, row):
        """``(per_row, blocks)`` of a batch of ``n`` points in rows of ``row``, each row cut in
        ``per_row`` pieces of at most BLOCK points (:func:`row_block`)."""
        per_row = (row + BLOCK - 1) // BLOCK
        return per_row, (n // row) * per_row

    @njit(cache=True, inline="always")
    def row_block(block, row, per_row, pad):
        """Block ``block`` of a batch of rows of ``row`` points, each cut in ``per_row`` pieces
        of at most BLOCK points (consecutive in a padded batch): its points ``p0 … p1 − 1`` and
        the offset ``s`` of point p in a batch padded by ``pad`` a row (``[., p + s]``)."""
        r, part = block // per_row, block % per_row
        p0 = r * row + part * BLOCK
        return p0, min(p0 + BLOCK, (r + 1) * row), r * pad

    @njit(cache=True, inline="always")
    def force_and_work(out, inv, fwd, o, i_v, d, p0, p1, s, work, energy):
        """Add the force ``inv[o … o + d − 1]`` to the momentum tendencies ``out[1 … d]`` of
        points ``p0 … p1 − 1`` and, with ``energy``, put its work ``v·force`` in ``work``."""
        nb = p1 - p0
        for b in range(d):
            out0 = out[1 + b, p0:p1]
            inv0 = inv[o + b, p0 + s:p1 + s]
            for pt in range(nb):
                out0[pt] += inv0[pt]
        if energy:
            work[:] = 0.0
            for b in range(d):
                fwd0 = fwd[i_v + b, p0:p1]
                inv0 = inv[o + b, p0 + s:p1 + s]
                for pt in range(nb):
                    work[pt] += fwd0[pt] * inv0[pt]

    # Every kernel runs over blocks of BLOCK points, one field at a time within a block: a
    # point-by-point loop over 40 fields spaced by a power of two in memory maps them all
    # to the same cache sets (45 such streams ran 5-10x slower per byte than 10 here).
    # Within a block each loop runs over 1D slices of its fields (``x = a[c, p0:p1]``,
    # ``x[pt]`` for pt = 0 … nb − 1): an index known to be ≥ 0 needs no wraparound check,
    # and LLVM vectorizes the loop, which it did not for ``a[c, p]`` with p from p0.

    @Kernel
    def _axpy(out, y, c, x):
        """:func:`axpy` of flat arrays."""
        n = out.shape[0]
        for block in prange((n + BLOCK - 1) // BLOCK):
            p0, p1 = block * BLOCK, min(n, (block + 1) * BLOCK)
            o, y0, x0 = out[p0:p1], y[p0:p1], x[p0:p1]
            for pt in range(p1 - p0):
                o[pt] = y0[pt] + c * x0[pt]

    @Kernel
    def fill(d, y, fwd, fields, cv):
        """The fields of a forward batch from the state ``y`` (``(ρ, j[, e])``), each into its
        slot of ``fwd`` (``fields``, :class:`Fields`; an offset < 0: not wanted): copies of ρ, j, e; ``v = j/ρ``; and the
        ideal gas' ``T = (e − ½ j·v)/(ρ c_v)`` (:meth:`~.state.StateLayout.velocity_and_temperature`
        with :class:`~inthydro.fluid.IdealGas`, in its order of operations)."""
        i_rho, i_j, i_e, i_v, i_T = fields.rho, fields.j, fields.e, fields.v, fields.T
        n = y.shape[1]
        blocks = (n + BLOCK - 1) // BLOCK
        chunks = chunk_count(blocks)
        for chunk in prange(chunks):      # scratch allocated once a chunk of blocks
            jv = np.empty(scratch_size(chunk))
            v = np.empty(scratch_size(chunk))
            for block in range(*chunk_blocks(chunk, blocks, chunks)):
                p0, p1 = block * BLOCK, min(n, (block + 1) * BLOCK)
                nb = p1 - p0
                rho = y[0, p0:p1]
                if i_rho >= 0:
                    fwd[i_rho, p0:p1] = rho
                if i_e >= 0:
                    fwd[i_e, p0:p1] = y[d + 1, p0:p1]
                for a in range(d):
                    j = y[1 + a, p0:p1]
                    if i_j >= 0:
                        fwd[i_j + a, p0:p1] = j
                    for pt in range(nb):
                        v[pt] = j[pt] / rho[pt]
                    if i_v >= 0:
                        fwd[i_v + a, p0:p1] = v[:nb]
                    if i_T >= 0:
                        if a == 0:
                            for pt in range(nb):
                                jv[pt] = j[pt] * v[pt]
                        else:
                            for pt in range(nb):
                                jv[pt] += j[pt] * v[pt]
                if i_T >= 0:
                    e = y[d + 1, p0:p1]
                    T = fwd[i_T, p0:p1]
                    for pt in range(nb):
                        T[pt] = (e[pt] - 0.5 * jv[pt]) / (rho[pt] * cv)

    @Kernel
    def _planes(a, sx, sy, sz, ex, ey, ez, Ax, Ay, Az):
        """The alternating means of ``a`` (components, nx, ny, nz) along each even axis (``e* =
        1``; an odd one's plane is not formed): ``Ax[c, j, k] = mean_i s_i a[c, i, j, k]`` and
        likewise ``Ay``, ``Az``."""
        nc, nx, ny, nz = a.shape
        if ex != 0.0:
            for q in prange(nc * ny):
                c, j = q // ny, q % ny
                for k in range(nz):
                    Ax[c, j, k] = 0.0
                for i in range(nx):
                    for k in range(nz):
                        Ax[c, j, k] += sx[i] * a[c, i, j, k]
                for k in range(nz):
                    Ax[c, j, k] /= nx
        if ey != 0.0 or ez != 0.0:                       # Ay and Az in one pass
            for q in prange(nc * nx):
                c, i = q // nx, q % nx
                if ey != 0.0:
                    for k in range(nz):
                        Ay[c, i, k] = 0.0
                for j in range(ny):
                    t = 0.0
                    if ey != 0.0 and ez != 0.0:
                        for k in range(nz):
                            Ay[c, i, k] += sy[j] * a[c, i, j, k]
                            t += sz[k] * a[c, i, j, k]
                    elif ey != 0.0:
                        for k in range(nz):
                            Ay[c, i, k] += sy[j] * a[c, i, j, k]
                    else:
                        for k in range(nz):
                            t += sz[k] * a[c, i, j, k]
                    if ez != 0.0:
                        Az[c, i, j] = t / nz
                if ey != 0.0:
                    for k in range(nz):
                        Ay[c, i, k] /= ny

    @Kernel
    def _subtract(a, sx, sy, sz, ex, ey, ez, Ax, Ay, Az):
        """``a`` less its Nyquist modes: ``(1 − N_x)(1 − N_y)(1 − N_z) a`` expanded, the ``N``
        of odd axes (``e* = 0``) left out; every product from the planes: ``N_x a = s_i Ax``,
        ``N_x N_y a = s_i s_j Bxy[k]`` with ``Bxy = mean_j s_j Ax``, and so on (a product with
        an odd axis is not formed: its plane is not either)."""
        nc, nx, ny, nz = a.shape
        Bxy = np.zeros((nc, nz))
        Bxz = np.zeros((nc, ny))
        Byz = np.zeros((nc, nx))
        C = np.zeros(nc)
        for c in range(nc):
            if ex != 0.0 and (ey != 0.0 or ez != 0.0):
                for j in range(ny):
                    for k in range(nz):
                        Bxy[c, k] += sy[j] * Ax[c, j, k] / ny
                        Bxz[c, j] += sz[k] * Ax[c, j, k] / nz
            if ey != 0.0 and ez != 0.0:
                for i in range(nx):
                    for k in range(nz):
                        Byz[c, i] += sz[k] * Ay[c, i, k] / nz
            for k in range(nz):
                C[c] += sz[k] * Bxy[c, k] / nz
        # row by row along the last axis: a[k] −= ex s_i Ax[k] + ey s_j Ay[k]
        # − ex ey s_i s_j Bxy[k] + s_k S, the terms along k of the planes of even axes only
        # (an odd axis' plane is not formed), S the row's ez (Az − ex s_i Bxz − ey s_j Byz
        # + ex ey s_i s_j C)
        for q in prange(nc * nx):
            c, i = q // nx, q % nx
            for j in range(ny):
                row = a[c, i, j]
                S = 0.0
                if ez != 0.0:
                    S = Az[c, i, j] - ex * sx[i] * Bxz[c, j] - ey * sy[j] * Byz[c, i] + (
                        ex * ey * sx[i] * sy[j] * C[c])
                if ex != 0.0 and ey != 0.0:
                    ax, ay, bxy = Ax[c, j], Ay[c, i], Bxy[c]
                    fx, fy = sx[i], sy[j]
                    for k in range(nz):
                        row[k] -= fx * ax[k] + fy * ay[k] - (fx * fy) * bxy[k] + sz[k] * S
                elif ex != 0.0:
                    ax, fx = Ax[c, j], sx[i]
                    for k in range(nz):
                        row[k] -= fx * ax[k] + sz[k] * S
                elif ey != 0.0:
                    ay, fy = Ay[c, i], sy[j]
                    for k in range(nz):
                        row[k] -= fy * ay[k] + sz[k] * S
                else:
                    for k in range(nz):
                        row[k] -= sz[k] * S


    # ---- the exponential steppers' per-mode products (inthydro.exponential) ----------------
    # Each is the loop of numpy products it replaces, point by point in the same order: the same
    # numbers to round-off (numpy's complex products use fused multiply-adds where the CPU has
    # them, these do not).

    @Kernel
    def mode_apply(block, scalar, z, out, sign):
        """``out (=, +=, −=) f(L) z`` of :meth:`inthydro.exponential.ModeOperator.apply`:
        ``block`` ``(r, r, M)`` on the first r amplitudes of ``z`` ``(n, M)``, ``scalar``
        ``(M,)`` on the rest; ``sign`` 0 sets ``out``, +1 adds to it, −1 subtracts."""
        r, n, M = block.shape[0], z.shape[0], z.shape[1]
        for blk in prange((M + BLOCK - 1) // BLOCK):
            p0, p1 = blk * BLOCK, min(M, (blk + 1) * BLOCK)
            nb = p1 - p0
            for i in range(r):
                for k in range(r):
                    if k == 0 and sign == 0:
                        out0 = out[i, p0:p1]
                        block0 = block[i, 0, p0:p1]
                        z0 = z[0, p0:p1]
                        for pt in range(nb):
                            out0[pt] = block0[pt] * z0[pt]
                    elif sign < 0:
                        out0 = out[i, p0:p1]
                        block0 = block[i, k, p0:p1]
                        z0 = z[k, p0:p1]
                        for pt in range(nb):
                            out0[pt] = out0[pt] - block0[pt] * z0[pt]
                    else:
                        out0 = out[i, p0:p1]
                        block0 = block[i, k, p0:p1]
                        z0 = z[k, p0:p1]
                        for pt in range(nb):
                            out0[pt] = out0[pt] + block0[pt] * z0[pt]
            for q in range(r, n):
                if sign == 0:
                    out0 = out[q, p0:p1]
                    scalar0 = scalar[p0:p1]
                    z0 = z[q, p0:p1]
                    for pt in range(nb):
                        out0[pt] = scalar0[pt] * z0[pt]
                elif sign < 0:
                    out0 = out[q, p0:p1]
                    scalar0 = scalar[p0:p1]
                    z0 = z[q, p0:p1]
                    for pt in range(nb):
                        out0[pt] = out0[pt] - scalar0[pt] * z0[pt]
                else:
                    out0 = out[q, p0:p1]
                    scalar0 = scalar[p0:p1]
                    z0 = z[q, p0:p1]
                    for pt in range(nb):
                        out0[pt] = out0[pt] + scalar0[pt] * z0[pt]

    @Kernel
    def change_of_basis(src, out, count, column, slot, number, arrays):
        """``out = P src`` of :class:`inthydro.exponential._ChangeOfBasis`: row ``a`` sums
        ``count[a]`` entries, entry ``e`` ``src[column[a, e]]`` times ``arrays[slot[a, e]]`` (a
        real ``(M,)`` per mode) or, where ``slot < 0``, the number ``number[a, e]``; a row
        without entries is zero."""
        n, M = out.shape[0], out.shape[1]
        for blk in prange((M + BLOCK - 1) // BLOCK):
            p0, p1 = blk * BLOCK, min(M, (blk + 1) * BLOCK)
            nb = p1 - p0
            for a in range(n):
                if count[a] == 0:
                    out0 = out[a, p0:p1]
                    for pt in range(nb):
                        out0[pt] = 0.0
                for e in range(count[a]):
                    b, q, c = column[a, e], slot[a, e], number[a, e]
                    if e == 0:
                        if q >= 0:
                            out0 = out[a, p0:p1]
                            src0 = src[b, p0:p1]
                            arrays0 = arrays[q, p0:p1]
                            for pt in range(nb):
                                out0[pt] = src0[pt] * arrays0[pt]
                        else:
                            out0 = out[a, p0:p1]
                            src0 = src[b, p0:p1]
                            for pt in range(nb):
                                out0[pt] = src0[pt] * c
                    elif q >= 0:
                        out0 = out[a, p0:p1]
                        src0 = src[b, p0:p1]
                        arrays0 = arrays[q, p0:p1]
                        for pt in range(nb):
                            out0[pt] = out0[pt] + src0[pt] * arrays0[pt]
                    else:
                        out0 = out[a, p0:p1]
                        src0 = src[b, p0:p1]
                        for pt in range(nb):
                            out0[pt] = out0[pt] + src0[pt] * c


class NyquistRemover:
    """:meth:`Grid.remove_nyquist` of a ``(components, *grid.shape)`` array in one read pass and one
    write pass (numba; numpy's version takes two passes and a transposed copy per axis): with the
    projections ``N_a`` on the Nyquist mode of each even axis, which commute,
    ``(1 − N_x)(1 − N_y)(1 − N_z) = 1 − ΣN_a + ΣN_aN_b − N_xN_yN_z``, every product formed from the
    three planes of alternating means (docs/theory/laws.md#nyquist).  A 2D (1D) grid is a 3D one
    with a first axis (two axes) of length 1: odd, no Nyquist mode.  ``threads``: those of the
    model's transforms (:func:`parallel` picks the kernels' compilation)."""

    def __init__(self, grid, components, threads=1):
        self.parallel = parallel(threads, grid.size)
        self._planes = _planes.on(threads, grid.size)
        self._subtract = _subtract.on(threads, grid.size)
        shape = (1,) * (3 - grid.ndim) + tuple(grid.shape)
        self.shape3 = shape
        self.signs = [(-1.0) ** np.arange(n) for n in shape]
        self.even = [1.0 if n % 2 == 0 and n > 1 else 0.0 for n in shape]
        nx, ny, nz = shape
        # the plane of an odd axis is not formed (a 2D grid's Ax would be a whole field)
        ex, ey, ez = self.even
        self.Ax = np.empty((components, ny, nz) if ex else (components, 1, 1))
        self.Ay = np.empty((components, nx, nz) if ey else (components, 1, 1))
        self.Az = np.empty((components, nx, ny) if ez else (components, 1, 1))

    def __call__(self, a):
        """Remove the Nyquist modes of ``a`` in place; returns ``a``."""
        if not any(self.even):
            return a
        a3 = a.reshape((a.shape[0],) + self.shape3)
        sx, sy, sz = self.signs
        self._planes(a3, sx, sy, sz, *self.even, self.Ax, self.Ay, self.Az)
        self._subtract(a3, sx, sy, sz, *self.even, self.Ax, self.Ay, self.Az)
        return a
