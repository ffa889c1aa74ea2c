"""Exponential integrators: the linear part about the mean state exact, the rest explicit
(docs/theory/stepping.md#stiff-stepping).

Split a model's equations as ``dy/dt = L y + N(y)``: ``L`` the equations linearized about the mean
state ``(ρ0, v0, T0)`` of the run — per wavevector the transverse rate, the longitudinal 3×3 block
of the linear modes (2×2 isothermal; the linearized Eqs. 10–12 with 13, 16, 18,
docs/theory/laws.md#linear-modes, from the model's :class:`~inthydro.models.linear.Linearization`
with its own effective wavevector ``m(k)``: ``k f̂`` for the integral model, ``k`` for the
reference) and the advection ``−i m·v0`` by the mean flow, taken to the conserved amplitudes;
``N(y) = rhs(y) − L y`` the rest, explicit.  The steppers are exponential Runge–Kutta methods given
as data (:data:`TABLEAUS`), each ``(equation, dt) -> step`` like the Runge–Kutta steppers of
:mod:`inthydro.integrators`, for the equation with its linear part split off
(:class:`MeanStateSplit`, :func:`split_equation`); their coefficients are the functions
``φ_k(c Δt L)`` per wavevector (:func:`phi_functions`).  On a distributed grid each rank holds
the operators of its own spectral block; the mean state and the rate bounds are the whole grid's.
"""
from __future__ import annotations

import math

import numpy as np

from .integrators.base import add_scheme, cfl_timestep
from .integrators.equation import Equation
from .models import fused as _fused
from .models.linear import Linearization, mean_state

#: the norm below which the scaled matrix's Taylor series is summed (16 terms: a remainder
#: below 0.5¹⁶/16! ≈ 7e-19)
_THETA = 0.5
_TERMS = 16


def _products(A, B, out=None, tmp=None):
    """``A @ B`` per mode for stacks in component-major layout, ``(n, p, M) @ (p, q, M)``:
    broadcast multiply-adds over the modes (numpy's matmul on a stack of 3×3 matrices spends
    about a microsecond a matrix in its loop; this, ten nanoseconds)."""
    n, p, q = A.shape[0], A.shape[1], B.shape[1]
    if out is None:
        out = np.empty((n, q) + A.shape[2:], dtype=np.result_type(A, B))
    if tmp is None and p > 1:
        tmp = np.empty(A.shape[2:], dtype=out.dtype)
    for i in range(n):
        for j in range(q):
            np.multiply(A[i, 0], B[0, j], out=out[i, j])
            for k in range(1, p):
                np.multiply(A[i, k], B[k, j], out=tmp)
                out[i, j] += tmp
    return out


def _add_identity(X, scale):
    for i in range(X.shape[0]):
        X[i, i] += scale
    return X


def _phi_stack(A, order):
    """:func:`phi_functions` of a stack ``A`` in component-major layout ``(n, n, M)``; returns
    a list of ``order + 1`` arrays of that layout."""
    n, M = A.shape[0], A.shape[2]
    norm = np.abs(A).sum(axis=0).max(axis=0)
    with np.errstate(divide="ignore"):
        s = np.ceil(np.log2(norm / _THETA))
    s = np.where(norm > _THETA, s, 0).astype(int)
    # sorted by their number of doublings, the matrices that still double form a suffix
    index = np.argsort(s, kind="stable")
    s = s[index]
    X = A[:, :, index] * np.ldexp(1.0, -s)
    tmp = np.empty(M, dtype=complex)
    top = _add_identity(np.zeros((n, n, M), dtype=complex), 1.0)
    for j in range(_TERMS, 0, -1):
        top = _products(X, top, tmp=tmp)
        top *= 1.0 / (order + j)
        _add_identity(top, 1.0)
    phis = [None] * (order + 1)
    phis[order] = top / math.factorial(order)
    for k in range(order - 1, -1, -1):
        phis[k] = _add_identity(_products(X, phis[k + 1], tmp=tmp), 1.0 / math.factorial(k))
    for i in range(int(s[-1]) if M else 0):
        a = int(np.searchsorted(s, i, side="right"))          # s > i from here on
        part = [p[:, :, a:] for p in phis]
        for p, new in zip(part, _doubled(part, tmp[a:])):
            p[...] = new
    out = []
    for p in phis:
        back = np.empty_like(p)
        back[:, :, index] = p
        out.append(back)
    return out


def _doubled(phis, tmp=None):
    """``φ_k(2X)`` from ``φ_0(X), …, φ_order(X)`` (component-major stacks):
    ``φ_0(2X) = φ_0(X)²``, ``φ_k(2X) = 2^{−k} [φ_0(X) φ_k(X) + Σ_{j=1}^{k} φ_j(X)/(k−j)!]``."""
    doubled = [_products(phis[0], phis[0], tmp=tmp)]
    for k in range(1, len(phis)):
        total = _products(phis[0], phis[k], tmp=tmp)
        for j in range(1, k + 1):
            total += phis[j] * (1.0 / math.factorial(k - j))
        doubled.append(total * 0.5 ** k)
    return doubled


def phi_functions(A, order):
    """``(φ_0(A), …, φ_order(A))`` of each matrix of the stack ``A`` ``(..., n, n)``, with
    ``φ_0(z) = e^z``, ``φ_{k+1}(z) = (φ_k(z) − 1/k!)/z`` (entire functions; ``φ_k(0) = 1/k!``).

    Scaling and modified squaring (Skaflestad & Wright, Appl. Numer. Math. 59, 783, 2009, §2):
    per matrix ``X = A/2^s`` with ``‖X‖_1 ≤ 1/2``, ``φ_order(X)`` by its Taylor series (Horner),
    the lower ones by ``φ_k = 1/k! + X φ_{k+1}``, then ``s`` doublings
    ``φ_k(2X) = 2^{−k} [φ_0(X) φ_k(X) + Σ_{j=1}^{k} φ_j(X)/(k−j)!]`` — no cancellation near
    ``z = 0``, none for confluent or defective eigenvalues, and no overflow for strongly damped
    ones.  Each matrix gets its own ``s``: sorted by it, each doubling runs on the matrices that
    still need it, with the products as broadcast multiply-adds over the stack."""
    A = np.asarray(A, dtype=complex)
    lead, n = A.shape[:-2], A.shape[-1]
    flat = np.moveaxis(A.reshape((-1, n, n)), 0, -1)
    return tuple(np.moveaxis(p, -1, 0).reshape(lead + (n, n)) for p in _phi_stack(flat, order))


def _compiled(kernel, threads, points):
    """The fused kernel ``kernel`` of :mod:`inthydro.models.fused` for ``threads`` threads over
    ``points`` modes (its serial or parallel compilation), or None where numba is missing."""
    return getattr(_fused, kernel).on(threads, points) if _fused.AVAILABLE else None


def _contiguous(*arrays):
    return all(a.flags.c_contiguous for a in arrays)


class ModeOperator:
    """A function ``f(L)`` of the linear part in the mode basis of a
    :class:`MeanStateLinearization`: ``block`` ``(r, r, *spectral_shape)`` on the longitudinal
    amplitudes ``(δρ, m̂·δv, δT)`` and ``scalar`` ``(*spectral_shape)`` on each transverse
    one — ``r² + 1`` complex numbers per mode, for any d.  ``threads``: those of the model's
    transforms (which compilation of the fused product runs, :func:`.models.fused.parallel`)."""

    def __init__(self, block, scalar, threads=1):
        self.block = np.ascontiguousarray(block)
        self.scalar = np.ascontiguousarray(scalar)
        r = self.block.shape[0]
        self._flat = self.block.reshape(r, r, -1), self.scalar.reshape(-1)
        self._kernel = _compiled("mode_apply", threads, self.scalar.size)

    @property
    def nbytes(self):
        return self.block.nbytes + self.scalar.nbytes

    def apply(self, z, out, tmp, mode="set"):
        """``out (=, +=, −=) f(L) z`` for mode amplitudes ``z`` ``(n, *spectral_shape)`` (not
        ``out``), with ``tmp`` one complex field of scratch: plain broadcast products, in one
        pass where numba is there (:func:`.models.fused.mode_apply`, the same to round-off)."""
        if self._kernel is not None and _contiguous(z, out):
            n = z.shape[0]
            self._kernel(*self._flat, z.reshape(n, -1), out.reshape(n, -1), _SIGNS[mode])
            return out
        B, r = self.block, self.block.shape[0]
        for i in range(r):
            for k in range(r):
                if k == 0 and mode == "set":
                    np.multiply(B[i, 0], z[0], out=out[i])
                    continue
                np.multiply(B[i, k], z[k], out=tmp)
                (np.subtract if mode == "sub" else np.add)(out[i], tmp, out=out[i])
        for q in range(r, z.shape[0]):
            if mode == "set":
                np.multiply(self.scalar, z[q], out=out[q])
            else:
                np.multiply(self.scalar, z[q], out=tmp)
                (np.subtract if mode == "sub" else np.add)(out[q], tmp, out=out[q])
        return out


#: :meth:`ModeOperator.apply`'s modes as the fused kernel's sign
_SIGNS = {"set": 0, "add": 1, "sub": -1}


class _ChangeOfBasis:
    """``z = P⁻¹ ŷ`` and ``ŷ = P z`` with per-mode real matrices stored by entry: an entry zero
    on every mode is skipped, one equal on every mode is a number, the rest real arrays (in
    one pass where numba is there: :func:`.models.fused.change_of_basis`, the same to round-off)."""

    def __init__(self, matrix, threads=1):
        n = matrix.shape[-1]
        self.rows = []
        for a in range(n):
            row = []
            for b in range(n):
                entry = matrix[..., a, b]
                first = float(entry.flat[0])
                if np.all(entry == first):
                    if first != 0.0:
                        row.append((b, first))
                else:
                    row.append((b, np.ascontiguousarray(entry)))
            self.rows.append(row)
        self.nbytes = sum(c.nbytes for row in self.rows for _, c in row if not np.isscalar(c))
        points = math.prod(matrix.shape[:-2])
        self._kernel = _compiled("change_of_basis", threads, points)
        if self._kernel is not None:
            width = max(1, max(len(row) for row in self.rows))
            count = np.array([len(row) for row in self.rows], dtype=np.int64)
            column = np.zeros((n, width), dtype=np.int64)
            slot = np.full((n, width), -1, dtype=np.int64)
            number = np.zeros((n, width))
            arrays = [c.reshape(-1) for row in self.rows for _, c in row if not np.isscalar(c)]
            q = 0
            for a, row in enumerate(self.rows):
                for e, (b, c) in enumerate(row):
                    column[a, e] = b
                    if np.isscalar(c):
                        number[a, e] = c
                    else:
                        slot[a, e], q = q, q + 1
            # the per-mode entries are the rows' own arrays, stacked once (no more memory:
            # the rows' arrays are this stack's rows)
            stack = np.stack(arrays) if arrays else np.empty((0, 0))
            q = 0
            for row in self.rows:
                for e, (b, c) in enumerate(row):
                    if not np.isscalar(c):
                        row[e] = (b, stack[q].reshape(c.shape))
                        q += 1
            self._tables = count, column, slot, number, stack

    def __call__(self, src, out, tmp):
        """``out = P src`` (``src``, ``out`` ``(n, *spectral_shape)`` complex, distinct; ``tmp``
        one complex field of scratch)."""
        if self._kernel is not None and _contiguous(src, out):
            n = out.shape[0]
            self._kernel(src.reshape(n, -1), out.reshape(n, -1), *self._tables)
            return out
        for a, row in enumerate(self.rows):
            if not row:
                out[a] = 0.0
            for i, (b, c) in enumerate(row):
                if i == 0:
                    np.multiply(src[b], c, out=out[a])
                else:
                    np.multiply(src[b], c, out=tmp)
                    out[a] += tmp
        return out


class MeanStateLinearization:
    """The linear operator ``L`` of ``model`` about the uniform state ``(rho0, v0, T0)``, per
    wavevector of the half spectrum, and the functions of it that a step needs.

    In primitive amplitudes ``x = (δρ, δv, δT)`` (``(δρ, δv)`` isothermal), with ``m̂ = m/|m|``,
    ``L_x = B M Bᵀ + λ_⊥ (1 − m̂ m̂ᵀ)_v − i (m·v0) 1``: ``M`` the longitudinal block of
    docs/theory/laws.md#linear-modes for ``(δρ, δv_∥, δT)`` at ``k_eff = |m|``, ``B`` its embedding
    (``δv = m̂ δv_∥``), ``λ_⊥ = −η0 |m|²/ρ0`` the shear rate; linearized about a moving state the
    primitive equations are those at rest plus the advection ``v0·∇`` (Galilean invariance of
    the linear terms, in both models), so the mean flow is exact too.  On the conserved
    amplitudes ``L = J L_x J⁻¹`` with ``J = ∂(ρ, j[, e])/∂(ρ, v[, T])`` at ``(ρ0, v0, T0)``.

    The steppers work in the **mode basis** ``z = P⁻¹ ŷ``, ``P = J Q̃ᵀ``, with ``Q̃`` the
    per-mode rotation of the velocity onto ``(m̂, e_1[, e_2])`` (an orthonormal frame with
    ``m̂`` first): ``z = (δρ, m̂·δv[, δT], e_1·δv[, e_2·δv])``.  There every function of ``L`` is
    block diagonal, ``f(L) = diag(f(M − i m·v0), f(λ_⊥ − i m·v0) 1)``: a
    :class:`ModeOperator`, ``r² + 1`` complex numbers per mode (``r = 3``, 2 isothermal)
    instead of ``n²``.  The modes the model does not evolve (``m = 0``: ``k = 0``, removed
    Nyquist and dealiased modes) have ``L = 0`` and ``f(L) = f(0) 1`` exactly, and ``P = 1``
    there, so the totals move only by what ``N`` moves them: round-off."""

    def __init__(self, model, rho0, v0, T0):
        modes = Linearization(model, rho0, T0)
        d, n = model.ndim, modes.size
        self.model, self.size, self.ndim = model, n, d
        self.rho0, self.T0 = rho0, T0
        self.v0 = v0 = np.asarray(v0, dtype=float)
        m = modes.wavevectors
        self.evolved = modes.evolved
        self.spectral_shape = self.evolved.shape
        length = np.sqrt(np.sum(m * m, axis=0))
        #: the number of longitudinal amplitudes, 3 (2 isothermal)
        self.block_size = r = 3 if modes.energy else 2
        self.longitudinal = modes.longitudinal(length)     # M of (δρ, δv_∥[, δT]) at |m|
        self.transverse = modes.transverse(length)
        self.advection = -1j * np.tensordot(v0, m, axes=1)
        unit = np.where(self.evolved, m / np.where(self.evolved, length, 1.0), 0.0)
        unit[0] = np.where(self.evolved, unit[0], 1.0)
        frame = _frame(unit)                              # (d, d, ...): rows m̂, e_1, e_2
        J = modes.jacobian_at(v0)
        self.jacobian, self._inverse = J, np.linalg.inv(J)
        # x = R z: the primitive amplitudes from the mode amplitudes (R = Q̃ᵀ, orthogonal)
        R = np.zeros(self.spectral_shape + (n, n))
        R[..., 0, 0] = 1.0
        if modes.energy:
            R[..., d + 1, 2] = 1.0
        vel = np.moveaxis(frame, (0, 1), (-1, -2))         # (..., a, row): δv_a = Σ frame_row,a z
        R[..., 1:d + 1, 1] = vel[..., :, 0]
        R[..., 1:d + 1, r:] = vel[..., :, 1:]
        P = J @ R
        Pinv = np.swapaxes(R, -1, -2) @ self._inverse
        P[~self.evolved] = np.eye(n)
        Pinv[~self.evolved] = np.eye(n)
        #: the threads of the model's transforms (which compilation the fused products run)
        self.threads = threads = model.transforms.threads
        self.from_modes = _ChangeOfBasis(P, threads)
        self.to_modes = _ChangeOfBasis(Pinv, threads)
        self._unit = np.moveaxis(unit, 0, -1)             # m̂, (..., d): for the full matrices
        self._matrix = None

    @classmethod
    def of_state(cls, model, y):
        """The linearization about the mean state of ``y`` (:func:`~.models.linear.mean_state`)."""
        return cls(model, *mean_state(model, y))

    @property
    def nbytes(self):
        """Bytes held for the change of basis (the operators are the steppers')."""
        return self.from_modes.nbytes + self.to_modes.nbytes

    # ---- the compact operators (the steppers' path) ----------------------------------------
    def _shifted(self, scale):
        r = self.block_size
        block = scale * (self.longitudinal + self.advection[..., None, None] * np.eye(r))
        return np.moveaxis(block, (-2, -1), (0, 1)), scale * (self.transverse + self.advection)

    def generator(self):
        """``L`` itself as a :class:`ModeOperator`."""
        block, scalar = self._shifted(1.0)
        return ModeOperator(np.ascontiguousarray(block, dtype=complex), scalar.astype(complex),
                            self.threads)

    def operators(self, scale, order):
        """``(φ_0(scale L), …, φ_order(scale L))`` as :class:`ModeOperator` s: the functions of
        the r×r block and of the transverse number per mode (:func:`phi_functions`)."""
        return self.operators_at({scale: order})[scale]

    def operators_at(self, orders):
        """``{scale: [φ_0(scale L), …, φ_order(scale L)]}`` for ``orders`` ``{scale: order}``:
        where half a scale is there too (ETDRK4's h/2 and h), the functions at the scale are
        one doubling (:func:`_doubled`, the step of scaling and squaring) of those at its half,
        made to the larger of the two orders — half the work of making each."""
        shape, made, out = self.spectral_shape, {}, {}
        for scale in sorted(orders, key=abs):
            order = orders[scale]
            half = made.get(scale / 2)
            if half is not None and len(half[0]) > order:
                blocks, scalars = (_doubled(half[0][:order + 1]),
                                   [p[0, 0] for p in _doubled([q[None, None] for q in
                                                               half[1][:order + 1]])])
            else:
                order_here = max(order, orders.get(2 * scale, -1))
                block, scalar = self._shifted(scale)
                blocks = _phi_stack(block.reshape(block.shape[:2] + (-1,)), order_here)
                scalars = _scalar_phis(scalar.reshape(-1), order_here)
            made[scale] = (blocks, scalars)
            out[scale] = [ModeOperator(b.reshape(b.shape[:2] + shape), q.reshape(shape),
                                       self.threads)
                          for b, q in zip(blocks[:order + 1], scalars[:order + 1])]
        return out

    # ---- the full n×n matrices (for tests: the reference the compact path is checked against)
    def _assemble(self, op, zero):
        """``J [B block Bᵀ + scalar (1 − m̂ m̂ᵀ)_v] J⁻¹`` as ``(n, n, *spectral_shape)``, and
        ``zero 1`` on the modes not evolved (built here, for tests: a run holds only the
        compact operators)."""
        n, r, d, u = self.size, self.block_size, self.ndim, self._unit
        B = np.zeros(self.spectral_shape + (n, r))                  # the embedding, δv = m̂ δv_∥
        B[..., 0, 0] = 1.0
        B[..., 1:d + 1, 1] = u
        if r == 3:
            B[..., d + 1, 2] = 1.0
        perp = np.zeros(self.spectral_shape + (n, n))               # (1 − m̂ m̂ᵀ) on δv
        perp[..., 1:d + 1, 1:d + 1] = np.eye(d) - u[..., :, None] * u[..., None, :]
        block = np.moveaxis(op.block, (0, 1), (-2, -1))
        full = B @ block @ np.swapaxes(B, -1, -2) + op.scalar[..., None, None] * perp
        full = self.jacobian @ full @ self._inverse
        full[~self.evolved] = zero * np.eye(self.size)
        return np.moveaxis(full, (-2, -1), (0, 1)).copy()

    @property
    def matrix(self):
        """``L`` on the conserved amplitudes, ``(n, n, *spectral_shape)`` (made on first use)."""
        if self._matrix is None:
            self._matrix = self._assemble(self.generator(), zero=0.0)
        return self._matrix

    def functions(self, scale, order):
        """``(φ_0(scale L), …, φ_order(scale L))`` as full matrices, each
        ``(n, n, *spectral_shape)``."""
        return [self._assemble(op, 1.0 / math.factorial(k))
                for k, op in enumerate(self.operators(scale, order))]

    def apply(self, matrix, spectrum):
        """``matrix ŷ`` mode by mode: ``(n, n, *spectral_shape)`` on ``(n, *spectral_shape)``."""
        return np.einsum("ab...,b...->a...", matrix, spectrum)

    def apply_operator(self, op, spectrum):
        """``f(L) ŷ`` for a :class:`ModeOperator` on conserved amplitudes ``ŷ``, through the
        mode basis: a new array."""
        tmp = np.empty(self.spectral_shape, dtype=complex)
        z = self.to_modes(spectrum, np.empty_like(spectrum, dtype=complex), tmp)
        fz = op.apply(z, np.empty_like(z), tmp)
        return self.from_modes(fz, z, tmp)


def _frame(unit):
    """Rows ``m̂, e_1[, e_2]`` of an orthonormal frame per mode, ``(d, d, ...)``, for unit
    vectors ``unit`` ``(d, ...)``: in 2D ``e_1 = (−m̂_y, m̂_x)``; in 3D ``e_1`` the normalized
    cross product of m̂ with the axis it is least aligned with, ``e_2 = m̂ × e_1``."""
    d = unit.shape[0]
    if d == 1:
        return unit[None]
    if d == 2:
        return np.stack([unit, np.stack([-unit[1], unit[0]])])
    least = np.argmin(np.abs(unit), axis=0)
    axis = np.stack([least == a for a in range(3)]).astype(float)
    e1 = np.cross(unit, axis, axis=0)
    e1 /= np.sqrt(np.sum(e1 * e1, axis=0))
    return np.stack([unit, e1, np.cross(unit, e1, axis=0)])


def _scalar_phis(z, order):
    """``φ_0(z), …, φ_order(z)`` of numbers (:func:`phi_functions` of 1×1 matrices)."""
    return [p[0, 0] for p in _phi_stack(z[None, None].astype(complex), order)]


class MeanStateSplit:
    """The linear part ``L`` of ``dy/dt = L y + N(y)`` that an exponential scheme splits off a
    model's equation (:attr:`~inthydro.integrators.equation.Equation.linear`): the model's
    linearization about the mean state of the states it is asked about
    (:class:`MeanStateLinearization`, made on first use and again only when the mean state
    moves by more than round-off — the totals are conserved, so in a run it is made once);
    ``N = rhs − L`` is what the scheme steps explicitly.

    :meth:`rates` are what is left to limit the step: the rates of ``N``.  A model whose linear
    modes are not those of :mod:`inthydro.models.linear` (``model.linear_modes`` false: the
    SPH forms) is refused."""

    def __init__(self, model):
        if not model.linear_modes:
            raise ValueError(f"integrator: the exponential integrators linearize the integral "
                             f"model or the reference, not {type(model).__name__} (model.equations = "
                             "'sph' has other linear modes, docs/theory/particles.md#sph-limits)")
        self.model = model
        self.transforms = model.transforms
        self._linear = None
        self._buffers = {}

    def buffers(self, lin, kept, evaluated):
        """The arrays the steps of every step size share (they never run at once): the stages
        ``kept`` and the ``N`` of the stages ``evaluated`` in the mode basis, the current stage,
        a sum of them, one complex field of scratch and a stage on the grid (aligned for the
        transforms' plans)."""
        shape = (lin.size,) + lin.spectral_shape
        if self._buffers.get("linear") is not lin:
            self._buffers = {
                "linear": lin, "z": {}, "N": {},
                "stage": np.empty(shape, dtype=complex), "sum": np.empty(shape, dtype=complex),
                "tmp": np.empty(lin.spectral_shape, dtype=complex),
                "field": _aligned_empty((lin.size,) + self.model.grid.local_shape, float)}
        for name, wanted in (("z", kept), ("N", evaluated)):
            for i in wanted:
                if i not in self._buffers[name]:
                    self._buffers[name][i] = np.empty(shape, dtype=complex)
        return {k: v for k, v in self._buffers.items() if k != "linear"}


    def linearization(self, y):
        """The :class:`MeanStateLinearization` about the mean state of ``y``."""
        rho0, v0, T0 = mean_state(self.model, y)
        lin = self._linear
        if lin is not None:
            scale = math.sqrt(lin.model.eos.sound_speed_squared(lin.rho0, lin.T0))
            if (abs(rho0 - lin.rho0) <= 1e-12 * lin.rho0 and abs(T0 - lin.T0) <= 1e-12 * lin.T0
                    and float(np.max(np.abs(v0 - lin.v0), initial=0.0)) <= 1e-12 * scale):
                return lin
        self._linear = lin = MeanStateLinearization(self.model, rho0, v0, T0)
        return lin

    def rates(self, y):
        """Upper bounds of the rates of ``N`` at ``y`` (cf. :meth:`FluidModel.rates`), with
        ``k_max`` the model's :attr:`~inthydro.models.base.FluidModel.max_wavenumber` and the
        mean state's ``v0, c0, ν0, χ0``:

        ``advective``  ``(max|v − v0| + max|c − c0|) k_max``: advection by the flow less the
                       mean, and the sound speed's departure from the mean state's,
        ``viscous``    ``max|ν − ν0| k_max²``, ``ν = (4/3 η + ζ)/ρ``,
        ``thermal``    ``max|χ − χ0| k_max²``, ``χ = κ/(ρ c_v)`` (not there when isothermal).

        Sound and diffusion at the mean state are in ``L``, exact; none of them limits the step."""
        model = self.model
        lin = self.linearization(y)
        rho, v, T = model.primitives(y)
        eos, tr, k = model.eos, model.transport, model.max_wavenumber
        rho0, T0 = lin.rho0, lin.T0
        flow = np.sqrt(np.sum((v - lin.v0.reshape((-1,) + (1,) * model.ndim)) ** 2, axis=0))
        c = eos.sound_speed(rho, T)
        c0 = float(np.sqrt(eos.sound_speed_squared(rho0, T0)))
        nu = lambda r, t: (4.0 / 3.0 * tr.eta(r, t) + tr.zeta(r, t)) / r  # noqa: E731
        largest = lambda a: float(model.grid.layout.max(np.max(a)))  # noqa: E731  (all ranks)
        rates = {"advective": (largest(flow) + largest(np.abs(c - c0))) * k,
                 "viscous": largest(np.abs(nu(rho, T) - nu(rho0, T0))) * k * k}
        if model.energy:
            chi = lambda r, t: tr.kappa(r, t) / (r * eos.cv)  # noqa: E731
            rates["thermal"] = largest(np.abs(chi(rho, T) - chi(rho0, T0))) * k * k
        return rates


def _aligned_empty(shape, dtype, align=64):
    """An uninitialized C-contiguous array whose data starts on an ``align``-byte boundary (the
    FFT plans write into such arrays directly instead of through a copy)."""
    dtype = np.dtype(dtype)
    nbytes = math.prod(shape) * dtype.itemsize
    raw = np.empty(nbytes + align, dtype=np.uint8)
    start = (-raw.ctypes.data) % align
    return raw[start:start + nbytes].view(dtype).reshape(shape)


class _SpectralIO:
    """The exponential steppers' transforms, all in one place (on a distributed grid, of the
    rank's blocks): batches of the ``n`` conserved fields in the transforms' own workspaces
    (:meth:`~inthydro.fft.Transforms.workspace`), so that nothing is allocated per transform
    and the plans read and write their own aligned arrays."""

    def __init__(self, transforms, n):
        self.transforms = transforms
        self.lead = (n,)

    def forward(self, y):
        """``ŷ`` of a state ``y``: the forward workspace's output, valid until the next forward
        transform of ``n`` fields (anyone's: use it at once)."""
        F = self.transforms
        return F.forward(y, out=F.workspace("forward", self.lead)[1])

    def inverse_input(self):
        """The array :meth:`inverse` transforms: fill it, then call :meth:`inverse`."""
        return self.transforms.workspace("inverse", self.lead)[0]

    def inverse(self, out=None):
        """The field of :meth:`inverse_input`'s spectrum, into ``out`` (a new array if None)."""
        F = self.transforms
        return F.inverse(F.workspace("inverse", self.lead)[0], out=out)


def _stage_plan(stages):
    """Each stage as ``[((k, f), [(kind, j, w), ...]), ...]``: the terms sharing one function
    ``φ_k(f h L)`` grouped, their sources ``("z", b, 1)`` (the stage ``U_b``, not times h) or
    ``("N", j, w)`` (``w h N(U_j)``), with the groups of an operator first."""
    plan = []
    for b, gamma, terms in stages:
        groups = {(0, gamma): [("z", b, 1.0)]}
        for j, entry in terms.items():
            for k, f, w in entry:
                groups.setdefault((k, f), []).append(("N", j, w))
        plan.append(sorted(groups.items(), key=lambda item: item[0][1] == 0))
    return plan


def _needs(stages):
    """What a tableau's steps need: ``{f: highest k}`` of the functions ``φ_k(f h L)`` (f > 0),
    the stages that a later one starts from (kept in the mode basis) and the stages whose ``N``
    a later one uses."""
    needed = {}
    for groups in _stage_plan(stages):
        for (k, f), _ in groups:
            if f != 0:
                needed[f] = max(needed.get(f, 0), k)
    kept = sorted({b for b, _, _ in stages})
    evaluated = sorted({j for _, _, terms in stages for j in terms})
    return needed, kept, evaluated


def memory_per_mode(ndim, energy, integrator, step_sizes=1):
    """``(bytes per mode of the half spectrum, bytes per grid point)`` that the exponential
    stepper ``integrator`` holds with ``step_sizes`` step sizes made: per step size its
    operators (``r² + 1`` complex numbers each, and ``L``); once the linearization's change of
    basis (at most ``2 (d + 1)²`` real numbers), the stages' mode arrays (``n`` complex each)
    and the transient of making one step size's operators (their stacks at the highest order,
    sorted copies, products); per grid point a stage on the grid (``n`` reals)."""
    n = ndim + (2 if energy else 1)
    r = 3 if energy else 2
    needed, kept, evaluated = _needs(TABLEAUS[integrator])
    operators = sum(order + 1 for order in needed.values()) + 1
    top = max(needed.values())
    per_mode = (16 * (r * r + 1) * operators * step_sizes + 8 * 2 * (ndim + 1) ** 2
                + 16 * n * (len(kept) + len(evaluated) + 2) + 16
                + 16 * (r * r + 1) * (2 * (top + 1) + 4))
    return per_mode, 8 * n


def exponential_fields(shape, energy, integrator, step_sizes):
    """:func:`memory_per_mode` on a grid of ``shape`` in fields' worth (16 bytes a grid point,
    the unit of :func:`~inthydro.cases.resources.bytes_per_point`), rounded up."""
    per_mode, per_point = memory_per_mode(len(shape), energy, integrator, step_sizes)
    points = math.prod(shape)
    modes = points // shape[-1] * (shape[-1] // 2 + 1)
    return math.ceil((per_mode * modes + per_point * points) / (16 * points))


def exponential_stages(stages):
    """The stepper ``(equation, dt) -> step`` of an exponential Runge–Kutta method given as data
    (Hochbruck & Ostermann, Acta Numerica 19, 209, 2010, §2.3).  From ``U_0 = y``, stage i is

        U_i = φ_0(γ_i Δt L) U_{b_i} + Δt Σ_j a_ij(Δt L) N(U_j),
        a_ij = Σ w φ_k(f Δt L)   over the terms (k, f, w) of stage i's entry j,

    for ``stages[i-1] = (b_i, γ_i, {j: ((k, f, w), …)})`` (``φ_k(0 · Δt L) = 1/k!``); the last
    stage is the step.  ``equation`` is an :class:`~inthydro.integrators.equation.Equation`
    with its linear part split off (:class:`MeanStateSplit`, :func:`split_equation`); the
    operators are made on the first state stepped (and again if its mean state moves).

    The stages live in the mode basis of :class:`MeanStateLinearization` (``z = P⁻¹ ŷ``), where
    every coefficient is a :class:`ModeOperator`; terms that share a function ``φ_k(f Δt L)``
    are summed before it is applied once (ETDRK4: ten applications per step and four of ``L``,
    for ``N = rhs − L``), in arrays made on the first step.  FFTs per step, in batches of the
    ``n`` conserved fields (:class:`_SpectralIO`): one forward of the state, and per stage one
    inverse (the stage; the last one is the step) and one forward (its rhs) — ``5n`` forward
    and ``4n`` inverse for four stages — plus the model's own in each of its four rhs
    evaluations.  The step's ``nbytes`` is what its operators hold; the stages' arrays are the
    equation's (:meth:`MeanStateSplit.buffers`), shared by its step sizes.  The memory of both:
    :func:`memory_per_mode`."""
    plan = _stage_plan(stages)
    needed, kept, evaluated = _needs(stages)

    def factory(equation, dt):
        split = equation.linear
        io = _SpectralIO(split.transforms, split.model.state.size)
        cache = {}

        def prepare(y):
            lin = split.linearization(y)
            if cache.get("linear") is lin:
                return cache
            cache.clear()
            ops = {}
            made = lin.operators_at({f * dt: order for f, order in needed.items()})
            for f in needed:
                for k, op in enumerate(made[f * dt]):
                    ops[k, f] = op
            ops["L"] = lin.generator()
            cache.update(linear=lin, ops=ops, **split.buffers(lin, kept, evaluated))
            step.nbytes = sum(op.nbytes for op in ops.values())
            return cache

        def evaluate(j, field, c):
            """``N(U_j)`` in the mode basis, from the field ``U_j`` and its modes."""
            lin, tmp = c["linear"], c["tmp"]
            out = c["N"][j]
            lin.to_modes(io.forward(equation(field)), out, tmp)
            c["ops"]["L"].apply(c["z"].get(j, c["stage"]), out, tmp, mode="sub")

        def step(y):
            c = prepare(y)
            lin, ops, tmp = c["linear"], c["ops"], c["tmp"]
            lin.to_modes(io.forward(y), c["z"][0], tmp)
            if 0 in c["N"]:
                evaluate(0, y, c)
            for i, groups in enumerate(plan, start=1):
                out = c["z"][i] if i in c["z"] else c["stage"]
                first = True
                for (k, f), sources in groups:
                    terms = [(c["z"][j] if kind == "z" else c["N"][j], w * (1.0 if kind == "z" else dt))
                             for kind, j, w in sources]
                    if f == 0:                       # φ_k(0) = 1/k!: a number
                        for src, w in terms:
                            w = w / math.factorial(k)
                            if first:
                                np.multiply(src, w, out=out)
                            else:
                                _axpy(out, w, src, tmp)
                            first = False
                        continue
                    if len(terms) == 1 and terms[0][1] == 1.0:
                        combined = terms[0][0]
                    else:
                        combined = c["sum"]
                        np.multiply(terms[0][0], terms[0][1], out=combined)
                        for src, w in terms[1:]:
                            _axpy(combined, w, src, tmp)
                    ops[k, f].apply(combined, out, tmp, mode="set" if first else "add")
                    first = False
                lin.from_modes(out, io.inverse_input(), tmp)
                if i == len(plan):
                    return io.inverse()
                io.inverse(out=c["field"])
                if i in c["N"]:
                    evaluate(i, c["field"], c)

        step.nbytes = 0
        #: make the operators for the mean state of a state now (else on its first step)
        step.prepare = prepare
        return step

    return factory


def _axpy(y, a, x, tmp):
    """``y += a x`` in place (``tmp`` a scratch array of one field)."""
    if a == 1.0:
        y += x
        return
    for yi, xi in zip(y, x):
        np.multiply(xi, a, out=tmp)
        yi += tmp


#: the exponential Runge–Kutta methods as data (:func:`exponential_stages`)
TABLEAUS = {
    # Cox & Matthews, J. Comput. Phys. 176, 430 (2002), Eqs. 26–29: a = e^{Lh/2} u + (h/2) φ1(Lh/2)
    # N(u), b likewise from N(a), c = e^{Lh/2} a + (h/2) φ1(Lh/2) (2N(b) − N(u)), and
    # u' = e^{Lh} u + h [(φ1 − 3φ2 + 4φ3) N(u) + 2(φ2 − 2φ3)(N(a) + N(b)) + (4φ3 − φ2) N(c)]
    "etdrk4": ((0, 0.5, {0: ((1, 0.5, 0.5),)}),
               (0, 0.5, {1: ((1, 0.5, 0.5),)}),
               (1, 0.5, {0: ((1, 0.5, -0.5),), 2: ((1, 0.5, 1.0),)}),
               (0, 1.0, {0: ((1, 1.0, 1.0), (2, 1.0, -3.0), (3, 1.0, 4.0)),
                         1: ((2, 1.0, 2.0), (3, 1.0, -4.0)),
                         2: ((2, 1.0, 2.0), (3, 1.0, -4.0)),
                         3: ((2, 1.0, -1.0), (3, 1.0, 4.0))})),
    # Lawson, SIAM J. Numer. Anal. 4, 372 (1967): classical RK4 in the variable e^{−tL} y
    "if-rk4": ((0, 0.5, {0: ((0, 0.5, 0.5),)}),
               (0, 0.5, {1: ((0, 0, 0.5),)}),
               (0, 1.0, {2: ((0, 0.5, 1.0),)}),
               (0, 1.0, {0: ((0, 1.0, 1 / 6),), 1: ((0, 0.5, 1 / 3),), 2: ((0, 0.5, 1 / 3),),
                         3: ((0, 0, 1 / 6),)})),
}


#: step sizes whose coefficients a simulation keeps (the latest used): the run's step and the
#: landing step of the current output interval (each holds ``r² + 1`` complex numbers per mode
#: for each of its functions: :func:`memory_per_mode`)
KEPT_STEPS = 2


def split_equation(model):
    """The :class:`~inthydro.integrators.equation.Equation` of ``model`` with its linear part
    about the mean state split off (:class:`MeanStateSplit`): what an exponential scheme steps
    (its :meth:`~inthydro.integrators.base.Scheme.equation`)."""
    return Equation(model.rhs, linear=MeanStateSplit(model))


def _cfl_step(equation, model, y, cfl):
    """The CFL step of the rates of ``N`` alone (:meth:`MeanStateSplit.rates`), rounded down to
    the :func:`ladder` so that a run's steps repeat and their coefficients are made once."""
    return ladder(cfl_timestep(equation.linear.rates(y), cfl))


def _exponential_scheme(name):
    return add_scheme(name, kind="exponential", tableau=TABLEAUS[name], linear=MeanStateSplit,
                      cfl_step=_cfl_step, kept_steps=KEPT_STEPS)


@_exponential_scheme("etdrk4")
def etdrk4(equation, dt):
    """ETDRK4 of Cox & Matthews (J. Comput. Phys. 176, 430, 2002): fourth order, exact for the
    linear part ``L``, four evaluations of the rhs per step; its φ functions by
    :func:`phi_functions` (for diagonal L, Kassam & Trefethen's contour integrals, SIAM J. Sci.
    Comput. 26, 1214, 2005, solve the same cancellation).  :data:`TABLEAUS` ``["etdrk4"]``."""
    return exponential_stages(TABLEAUS["etdrk4"])(equation, dt)


@_exponential_scheme("if-rk4")
def integrating_factor_rk4(equation, dt):
    """The integrating-factor RK4 of Lawson (SIAM J. Numer. Anal. 4, 372, 1967): classical RK4
    for ``e^{−tL} y``, fourth order, exact for ``L``, its coefficients ``e^{L h/2}`` and
    ``e^{L h}`` only.  :data:`TABLEAUS` ``["if-rk4"]``."""
    return exponential_stages(TABLEAUS["if-rk4"])(equation, dt)


def ladder(limit):
    """``limit`` rounded down to a step of the ladder ``2^(i/8)``: an adaptive run's steps take
    a few values only, so that the coefficients of each are made once (at most 9 % below the
    limit)."""
    if not (math.isfinite(limit) and limit > 0):
        return limit
    return 2.0 ** (math.floor(8.0 * math.log2(limit) + 1e-9) / 8.0)
