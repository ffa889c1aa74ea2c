"""Pair terms of SPH schemes that are not convolutions, as pair sums over the grid's offsets
(docs/theory/particles.md#sph-limits, lattice pair sums).

A pair weight that does not factor into one-point fields — ``c̄/ρ̄`` of Monaghan's viscosity,
``1/(ρ_i + ρ_j)`` of PySPH's laminar viscosity and of XSPH — has no multiplier.  Its limit
``∫ σ(r') G(r, r') dr'`` is evaluated as the lattice quadrature of that integral
(docs/theory/interpolant.md#lattice-quadrature): a sum over the grid's offsets ``s`` inside the
kernel, ``Σ_s ΔV σ(r − s) G(r, r − s)``, each pair formed once and given to both of its points
with opposite signs, so that a pair term antisymmetric in its points conserves momentum to
round-off.  The fields are padded periodically by the reach once
(:meth:`~inthydro.parallel.Layout.pad`: on a distributed grid from the neighbouring ranks'
blocks), so that the fields at ``r − s`` are views; the reactions go into a padded sum folded
back (:meth:`~inthydro.parallel.Layout.fold`).
"""
from __future__ import annotations

import itertools
import math
from typing import Callable, NamedTuple

import numpy as np

#: Monaghan's regularization ``μ_ij = h v_ij·r_ij / (r_ij² + ε h²)``
MONAGHAN_EPSILON = 0.01
#: PySPH's ``LaminarViscosity(eta=0.01)``: ``r_ij² + η h²`` in its denominator
LAMINAR_ETA = 0.01


class LatticePairs:
    """The half of the grid's offsets ``s`` (``n > 0`` lexicographically) inside the kernel's
    reach: offsets beyond ``kernel.truncation(d, rtol)`` (where W has fallen below ``rtol`` of its
    scale; the support of a compact or cut kernel) are dropped.  ``name`` prefixes the errors."""

    def __init__(self, grid, kernel, name, rtol=1e-8):
        if kernel.name == "spectral":
            raise ValueError(f"{name}: kernel 'spectral' (a delta function) has no pair weights")
        self.layout = grid.layout
        self.cell_volume = grid.cell_volume
        d = grid.ndim
        self.cutoff = cutoff = kernel.truncation(d, rtol) * kernel.r0
        reach = [int(math.floor(cutoff / dx)) for dx in grid.spacing]
        if any(r >= N for r, N in zip(reach, grid.shape)):
            raise ValueError(f"{name}: the kernel's reach {cutoff:.4g} is not less than the box")
        #: the largest offset per axis, in cells
        self.reach = tuple(reach)
        try:                                        # the neighbours' points it needs
            grid.layout.check_halo(self.reach)
        except ValueError as exc:
            raise ValueError(f"{name}: {exc}") from None
        #: ``(n, s, |s|)``: the offset in cells, as a vector, its length
        self.offsets = []
        for n in itertools.product(*[range(-r, r + 1) for r in reach]):
            if n <= (0,) * d:                 # half the offsets: each pair once
                continue
            s = np.array(n, dtype=float) * np.array(grid.spacing)
            r = float(np.sqrt(s @ s))
            if r < cutoff:
                self.offsets.append((n, s, r))

    def pad(self, fields):
        """``fields`` (``(m, *shape)``) padded by the reach on every side."""
        return self.layout.pad(fields, self.reach)

    def window(self, n, shape):
        """The index into a padded field of the points ``r − s`` for offset ``n``."""
        return tuple(slice(r - m, r - m + N) for r, m, N in zip(self.reach, n, shape))

    def padded_zeros(self, m, shape):
        return np.zeros((m,) + tuple(N + 2 * r for N, r in zip(shape, self.reach)))

    def fold(self, back):
        """The padded reactions summed onto the points (and ranks) they belong to."""
        return self.layout.fold(back, self.reach)


class MonaghanPairs(LatticePairs):
    """Monaghan's artificial viscosity: the force density on the fluid at r,

    ``Σ_s ΔV σ(r) σ(r−s) α h c̄ min(0, v_ij·s) / (ρ̄ (s² + ε h²)) f'(|s|) s/|s|``,

    ``v_ij = v(r) − v(r−s)``, ``c̄``, ``ρ̄`` the pair's means — ``Σ_j m_j`` read as ``Σ_j ΔV σ_j``."""

    def __init__(self, grid, kernel, alpha, h, rtol=1e-8):
        super().__init__(grid, kernel, "viscosity='monaghan'", rtol)
        self.alpha, self.h = alpha, h
        d = grid.ndim
        self.pairs = []
        for n, s, r in self.offsets:
            dW = -float(kernel.W(r, d))              # f'(r) = −W (Eq. 3)
            weight = self.cell_volume * dW / (r * (r * r + MONAGHAN_EPSILON * h * h))
            self.pairs.append((n, s, weight))
        #: ``Σ_s ΔV |f'(s)| s / (s² + ε h²)`` over all offsets: bounds the operator's rate
        self.rate_factor = 2 * sum(abs(w) * float(s @ s) for _, s, w in self.pairs)

    def force(self, sigma, v, rho, c):
        """The force density (``(d, *shape)``) of the class doc at fields σ, v, ρ_SPH, c."""
        d, shape = sigma.ndim, sigma.shape
        fields = self.pad(np.concatenate([sigma[None], rho[None], c[None], v]))
        out = np.zeros(v.shape)
        back = self.padded_zeros(d, shape)
        for n, s, w in self.pairs:
            window = self.window(n, shape)
            other = fields[(slice(None),) + window]          # the fields at r − s
            x = (v[0] - other[3]) * s[0]
            for a in range(1, d):
                x += (v[a] - other[3 + a]) * s[a]
            np.minimum(x, 0.0, out=x)
            # σ_i σ_j c̄ / ρ̄ = σ_i σ_j (c_i + c_j)/(ρ_i + ρ_j)
            P = ((self.alpha * self.h * w) * (sigma * other[0])
                 * ((c + other[2]) / (rho + other[1])) * x)
            for a in range(d):
                if s[a]:
                    out[a] += s[a] * P
                    back[(a,) + window] += s[a] * P             # the reaction on r − s
        return out - self.fold(back)


class PairTerm(NamedTuple):
    """One pair sum of :class:`PairSums`: ``Σ_s C(r, r − s) ΔV K(|s|) D``, the coefficient C
    symmetric in its two points, ``D = u(r) − u(r − s)`` for an ``operand`` u (``difference``,
    the shape of u) or ``D = s/|s|`` (``operand = None``: ``gradient``, d components)."""
    name: str
    coefficient: str
    weight: Callable
    operand: str | None = None


class PairSums(LatticePairs):
    """Pair sums whose weights do not factor into one-point fields (the module doc), several at
    once: ``terms`` (:class:`PairTerm`) name a coefficient, a radial weight ``K(r)`` (vectorized,
    physical units) and an operand.  Each is antisymmetric in its points (C symmetric, D odd):
    ``∫`` of each is 0 to round-off.

    PySPH's ``LaminarViscosity`` is ``K = 4ν r f'(r)/(r² + η h²)`` on ``C = σσ'/(ρ + ρ')``, D the
    velocity difference; ``XSPHCorrection`` ``K = −2ε f`` on the same C; the transport-velocity
    pressure ``K = −f'`` on ``C = σσ'(1/ρ² + 1/ρ'²) p̄``, D = ŝ."""

    def __init__(self, grid, kernel, terms, name, rtol=1e-8):
        super().__init__(grid, kernel, name, rtol)
        self.terms = tuple(terms)
        r = np.array([r for _, _, r in self.offsets])
        #: name -> ``ΔV K(|s|)`` per offset (times ``s/|s|`` for a gradient term)
        self.weights = {}
        for t in self.terms:
            w = self.cell_volume * np.asarray(t.weight(r), dtype=float)
            if t.operand is None:
                w = w[:, None] * np.array([s / r for _, s, r in self.offsets])
            self.weights[t.name] = w

    def rate(self, name):
        """``2 Σ_s ΔV |K(s)|`` over all offsets, the largest rate of ``u ↦ Σ_s ΔV K (u − u_s)``."""
        return 2.0 * float(np.sum(np.abs(self.weights[name])))

    def sums(self, fields, coefficients, operands=None, only=None):
        """``{name: the term's sum}`` at the one-point ``fields`` (name -> array of the grid's
        shape), the ``coefficients`` (name -> ``C(here, there)``, each a dict of the fields at r
        and at r − s) and the ``operands`` (name -> ``(c, *shape)``); ``only``: the names of the
        terms to sum (default: all; each sum is the same whichever others are summed)."""
        operands = operands or {}
        terms = [t for t in self.terms if only is None or t.name in only]
        if set(fields) & set(operands):
            raise ValueError(f"operands {sorted(set(fields) & set(operands))}: also fields")
        names = list(fields) + list(operands)
        parts = [fields[k][None] for k in fields] + [operands[k] for k in operands]
        sizes = [1] * len(fields) + [len(operands[k]) for k in operands]
        starts = np.cumsum([0] + sizes)
        here_all = np.concatenate(parts)
        shape = here_all.shape[1:]
        d = len(shape)
        padded = self.pad(here_all)
        here = {k: here_all[starts[i]] if i < len(fields) else here_all[starts[i]:starts[i + 1]]
                for i, k in enumerate(names)}
        width = {t.name: (d if t.operand is None else len(operands[t.operand])) for t in terms}
        out = {t.name: np.zeros((width[t.name],) + shape) for t in terms}
        slots = np.cumsum([0] + [width[t.name] for t in terms])
        back = self.padded_zeros(int(slots[-1]), shape)
        for i, (n, _, _) in enumerate(self.offsets):
            window = self.window(n, shape)
            other = padded[(slice(None),) + window]          # the fields at r − s
            there = {k: other[starts[m]] if m < len(fields) else other[starts[m]:starts[m + 1]]
                     for m, k in enumerate(names)}
            C = {}
            for m, t in enumerate(terms):
                if t.coefficient not in C:
                    C[t.coefficient] = coefficients[t.coefficient](here, there)
                w = self.weights[t.name][i]
                if t.operand is None:
                    P = C[t.coefficient][None] * w.reshape((d,) + (1,) * d)
                else:
                    P = (w * C[t.coefficient]) * (here[t.operand] - there[t.operand])
                out[t.name] += P
                back[(slice(slots[m], slots[m + 1]),) + window] += P   # the reaction on r − s
        back = self.fold(back)
        return {t.name: out[t.name] - back[slots[m]:slots[m + 1]]
                for m, t in enumerate(terms)}


def laminar_weight(kernel, ndim, h, nu):
    """``K(r) = 4ν r f'(r)/(r² + η h²)`` (``f' = −W``, η = :data:`LAMINAR_ETA`): PySPH's
    ``4ν r_ij·∇_i W_ij/(r_ij² + 0.01 h²)``, the radial weight of its laminar viscosity, of the
    transport-velocity viscosity and of EDAC's pressure damping (each with its own ν)."""
    a = LAMINAR_ETA * h * h
    return lambda r: -4.0 * nu * r * kernel.W(r, ndim) / (r * r + a)


def density_pair(here, there):
    """``σσ'/(ρ + ρ')``: the pair weight of PySPH's laminar viscosity and of XSPH."""
    return here["sigma"] * there["sigma"] / (here["rho"] + there["rho"])
