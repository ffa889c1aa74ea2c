"""The paper's discrete pair noise, Eqs. 42–44, on the fixed lattice of the lattice quadrature
(docs/theory/fluctuations.md#fluctuations, "The paper's pair noise on the lattice").

Every unordered pair of cells ``{x, x + s}`` within the kernel's reach (``s`` a lattice
displacement, periodic images counted as pairs of their own) carries its own random stress
``Π(x, x+s)``, symmetric in the pair, and its own random heat current ``Q(x, x+s)``, white in
time and independent of every other pair's, with the covariances of Eq. 23 and 25 read as
Eq. 44 (Kronecker deltas over pairs) and one cell of volume ΔV per pair:

    ⟨Π_ab Π_gn⟩ = 2 k_B [(T η' + T' η)(δ_ag δ_bn + δ_an δ_bg − ⅔ δ_ab δ_gn)
                         + (T ζ' + T' ζ) δ_ab δ_gn] / (ΔV Δt),
    ⟨Q_a Q_b⟩  = 2 k_B (T² κ' + T'² κ) δ_ab / (ΔV Δt),

unprimed at x, primed at x + s, the state the current one (the paper, below Eq. 44).  They
enter Eqs. 35–36 as Eq. 22 and Eq. 24 do, by the quadrature of Eq. 28 with the lattice
quadrature's own pair weight ``w = ΔV W`` (or Eq. 29's, ``kernel.weight``), pair by pair:

    ∂_t j_b(x) += Σ_{s ≠ 0} w(s) ê_a Π_ab(x, x−s),       ê = s/|s|,
    ∂_t e(x)   += Σ_{s ≠ 0} w(s) ê_a [Π_ab(x, x−s) (v_b(x) + v_b(x−s))/2 + Q_a(x, x−s)],

so what one cell of a pair gains the other loses: total mass (no noise), momentum and energy are
conserved to round-off (the work term is the pair's mean velocity, as in Eq. 36).  On a
distributed grid the fields at ``x + s`` and the flux of the pair ``{x − s, x}`` whose first cell
is a neighbouring rank's come from there (:meth:`PairOffsets.pad`): the same numbers as serially.

Per mode about a uniform state the momentum noise has the covariance per unit time (structure
factor normalisation, primitive amplitudes; :func:`pair_noise_covariance`)

    Q_vv = (4 k_B T0/ρ0²) [η tr P(k) 1 + (η/3 + ζ) P(k)],   Q_TT = 4 k_B T0² κ tr P(k)/(ρ0 c_v)²,
    P_ab(k) = Σ_{s ≠ 0} w(s)² (1 − cos k·s) ê_a ê_b,

where the discrete fluctuation–dissipation balance would need ``2 k_B T0 [η |m|² 1 + (η/3 + ζ)
m mᵀ]/ρ0²`` with ``m_a = Σ_s w ê_a sin k·s``: a sum of squares where a square of a sum is
needed (docs/theory/fluctuations.md#fluctuations says by how much it misses).
"""
from __future__ import annotations

import itertools
import math
import warnings

import numpy as np

from .._checks import finite_number
from .noise import unit_noise_layout
from .stream import DEFAULT, unit_normals

#: the pair noise's variance is ∝ w², so the pairs are cut where w falls below 1e-9 of its scale
#: (w² below 1e-18, the criterion the lattice kernel applies to w itself)
WEIGHT_RTOL = 1e-9
#: offsets per batch of the vectorized sums (bounds the working memory)
BATCH = 256


def pair_cutoff(interpolant):
    """The reach of the pairs: ``truncation(d, rtol=1e-9) · r0`` of the kernel (its support for a
    compact one)."""
    ker = interpolant.kernel
    return ker.truncation(interpolant.ndim, WEIGHT_RTOL) * ker.r0


def pair_count(grid, kernel):
    """How many pairs per cell (one of each ``±s``) the pair noise of ``kernel`` has on ``grid``
    at most: what its noise costs, ``components`` normals per pair and cell per sample."""
    cutoff = kernel.truncation(grid.ndim, WEIGHT_RTOL) * kernel.r0
    axes = [np.arange(-math.floor(cutoff / dx), math.floor(cutoff / dx) + 1) * dx for dx in grid.spacing]
    r2 = sum(a * a for a in np.meshgrid(*axes, indexing="ij", sparse=True))
    return int(np.count_nonzero((r2 > 0) & (r2 < cutoff * cutoff))) // 2


def _check_lattice(model):
    interp = model.interp
    if interp is None or interp.quadrature != "lattice":
        raise ValueError("noise='pair': the paper's pair noise (Eqs. 42-44) needs the integral "
                         "model with kernel.quadrature = 'lattice'")
    return interp


class PairOffsets:
    """The lattice displacements of the pairs, one of each ``±s``: integer shifts ``shift``
    ``(n, d)`` (not folded into the box: an image is a pair of its own), unit vectors ``unit``
    ``(n, d)`` and weights ``weight`` ``(n,)``, the lattice quadrature's ``w(|s|)``, nonzero."""

    def __init__(self, interpolant):
        g, d = interpolant.grid, interpolant.ndim
        cutoff = pair_cutoff(interpolant)
        reach = [int(math.floor(cutoff / dx)) for dx in g.spacing]
        shifts = np.array(list(itertools.product(*[range(-r, r + 1) for r in reach])), dtype=np.int64)
        first = np.argmax(shifts != 0, axis=1)               # the first nonzero component
        lead = shifts[np.arange(len(shifts)), first]
        shifts = shifts[lead > 0]                            # one of each ±s, not s = 0
        s = shifts * np.asarray(g.spacing)
        r = np.sqrt(np.sum(s * s, axis=1))
        inside = r < cutoff
        shifts, s, r = shifts[inside], s[inside], r[inside]
        w = np.asarray(interpolant.pair_weight(r), dtype=float)
        keep = w != 0
        self.shift, self.unit, self.weight = shifts[keep], (s / r[:, None])[keep], w[keep]
        self.grid = g

        #: the largest shift per axis, in cells: how far :meth:`pad` reaches
        self.reach = tuple(int(r) for r in np.abs(self.shift).max(axis=0)) if len(self.shift) \
            else (0,) * d

    def __len__(self):
        return len(self.weight)

    def pad(self, a):
        """``a`` (leading axes, then this process's block) padded by :attr:`reach` with the
        periodic grid's values (from the neighbouring ranks' blocks on a distributed grid,
        :meth:`~inthydro.parallel.Layout.pad`)."""
        return self.grid.layout.pad(a, self.reach)

    def at(self, padded, sl, sign, paired=False):
        """The values at ``x + sign·s`` of a :meth:`pad`-ded ``padded`` for every cell x of this
        process's block and every offset s of ``sl``: ``(n, *lead, N)``, N the block's points
        (``paired``: ``padded``'s first axis is the offsets of ``sl``, each taken at its own)."""
        local = self.grid.local_shape
        rows = [(padded[i] if paired else padded)[
                    (Ellipsis,) + tuple(slice(r + sign * int(k), r + sign * int(k) + n)
                                        for r, k, n in zip(self.reach, shift, local))]
                for i, shift in enumerate(self.shift[sl])]
        return np.stack(rows).reshape((len(rows),) + rows[0].shape[:-len(local)]
                                      + (math.prod(local),))


class PairFluxes:
    """The pair noise of Eqs. 42–44 for an :class:`~inthydro.models.integral.IntegralModel` with
    the lattice quadrature and Boltzmann's constant ``boltzmann``: the interface of
    :class:`~inthydro.fluctuations.noise.RandomFluxes` (``sample(rng)``, ``tendency(y, z)`` per
    unit ``1/√Δt``) that the stochastic steppers use.

    ``z`` is ``(len(offsets), components, *grid.shape)``: for the pair ``{x, x+s}`` of each
    offset s, ``d(d+1)/2`` unit normals for the stress (when viscous; built as in
    :mod:`~inthydro.fluctuations.noise`) and ``d`` for the heat current (when conducting)."""

    #: the pair fluxes do not fold into one evaluation of the model's rhs (RandomFluxes'
    #: ``increment`` does): the steppers take the drift and the noise apart
    increment = None

    def __init__(self, model, boltzmann, generator=DEFAULT):
        self.interp = _check_lattice(model)
        self.model = model
        self.boltzmann = finite_number("boltzmann", boltzmann, above=0)
        (self._pairs, self._viscous, self._heat, self._stress_size,
         self.components) = unit_noise_layout(model)
        self.offsets = PairOffsets(self.interp)
        try:                                    # the neighbours' points the pairs reach
            model.grid.layout.check_halo(self.offsets.reach)
        except ValueError as exc:
            raise ValueError(f"fluctuations.noise='pair': {exc}") from None
        self.normals = unit_normals(generator, model.grid.layout,
                                    getattr(model.transforms, "threads", 1))
        n = len(self.offsets)
        self._batches = [slice(i, min(i + BATCH, n)) for i in range(0, n, BATCH)]

    def __repr__(self):
        return f"PairFluxes({self.model!r}, boltzmann={self.boltzmann!r})"

    def sample(self, rng, out=None):
        """Unit white noise for one evaluation, drawn with the numpy Generator ``rng`` by
        :attr:`normals` (``plain``: with ``generator = "pcg64"``, ``rng.standard_normal``), into
        ``out`` when given: the same numbers."""
        n, shape = len(self.offsets) * self.components, self.model.grid.local_shape
        flat = self.normals.plain(rng, n, None if out is None else out.reshape((n,) + shape))
        return flat.reshape((len(self.offsets), self.components) + shape)

    def tendency(self, y, z):
        """``d y/dt`` of the pair noise at state ``y`` for unit noise ``z``, per unit ``1/√Δt``,
        projected on the model's modes like its rhs."""
        model, d = self.model, self.model.ndim
        out = np.zeros_like(y)
        if not self.components or not len(self.offsets):
            return out
        offsets = self.offsets
        shape = model.grid.local_shape
        N = math.prod(shape)
        rho, v, T = model.primitives(y)
        tr, kB, dV = model.transport, self.boltzmann, model.grid.cell_volume
        full = lambda a: np.broadcast_to(a, rho.shape)  # noqa: E731
        T_f, v_f = full(T).reshape(N), v.reshape(d, N)
        # the fields at x + s: padded once by the pairs' reach (from the neighbouring ranks)
        fields = [full(T)]
        if self._viscous:
            eta = full(tr.eta(rho, T))
            zeta = full(tr.zeta(rho, T)) + eta * (2.0 / d - 2.0 / 3.0)
            fields += [eta, zeta]
            eta, zeta = eta.reshape(N), zeta.reshape(N)
        if self._heat:
            kappa = full(tr.kappa(rho, T))
            fields.append(kappa)
            kappa = kappa.reshape(N)
        at_kappa = len(fields) - 1                   # κ's place (with heat), then v's
        if model.energy:
            fields += list(v)
        there = offsets.pad(np.stack(fields))
        zf = z.reshape(z.shape[0], self.components, N)
        mom = np.zeros((d, N))
        energy = np.zeros(N) if model.energy else None
        for sl in self._batches:
            moved = offsets.at(there, sl, +1)                              # (n, fields, N)
            e_hat = offsets.unit[sl]                                        # (n, d)
            w = offsets.weight[sl][:, None]                                 # (n, 1)
            Tn = moved[:, 0]
            count = Tn.shape[0]
            flux = np.zeros((count, d, N))                                  # w ê_a Π_ab
            if self._viscous:
                shear = np.sqrt(2.0 * kB * (T_f * moved[:, 1] + Tn * eta) / dV)
                bulk = np.sqrt(2.0 * kB * (T_f * moved[:, 2] + Tn * zeta) / dV)
                # S (⟨S_ab S_gn⟩ = δ_ag δ_bn + δ_an δ_bg) contracted with ê: (S ê)_b, tr S
                trace = np.zeros((count, N))
                for c, (a, b) in enumerate(self._pairs):
                    zc = zf[sl, c]
                    if a == b:
                        zc = math.sqrt(2.0) * zc
                        trace += zc
                        flux[:, a] += e_hat[:, a, None] * zc
                    else:
                        flux[:, b] += e_hat[:, a, None] * zc
                        flux[:, a] += e_hat[:, b, None] * zc
                # Π ê = shear (S − tr S/d) ê + bulk (tr S/√(2d)) ê, times w
                iso = (bulk * (1.0 / math.sqrt(2.0 * d)) - shear * (1.0 / d)) * trace
                flux *= shear[:, None]
                flux += e_hat[:, :, None] * iso[:, None]
                flux *= w[:, None]
            # the pair {x, x+s}: x gains −flux, x+s gains +flux (ê from x+s to x is +s/|s|):
            # the flux of the pair {x − s, x}, from the neighbouring ranks where x − s is theirs
            back = offsets.at(offsets.pad(flux.reshape((count, d) + shape)), sl, -1, paired=True)
            mom += back.sum(axis=0) - flux.sum(axis=0)
            if model.energy:
                work = np.zeros((count, N))
                v_n = moved[:, -d:]                                          # (n, d, N)
                for b in range(d):
                    work += flux[:, b] * (v_f[b] + v_n[:, b])
                work *= 0.5
                if self._heat:
                    amp = np.sqrt(2.0 * kB * (T_f * T_f * moved[:, at_kappa] + Tn * Tn * kappa)
                                  / dV)
                    q = zf[sl, self._stress_size:]                           # (n, d, N)
                    heat = e_hat[:, 0, None] * q[:, 0]
                    for a in range(1, d):
                        heat += e_hat[:, a, None] * q[:, a]
                    work += w * amp * heat
                back = offsets.at(offsets.pad(work.reshape((count,) + shape)), sl, -1,
                                  paired=True)
                energy += back.sum(axis=0) - work.sum(axis=0)
        out[1:d + 1] = mom.reshape((d,) + shape)
        if model.energy:
            out[d + 1] = energy.reshape(shape)
        return model.project(out)


def pair_tensor(interpolant):
    """``P_ab(k) = Σ_{s ≠ 0} w(s)² (1 − cos k·s) ê_a ê_b`` on the half spectrum,
    ``(d, d, *spectral_shape)``: the lattice sum over every displacement within the pairs'
    reach (images included), done as ``G(0) − Re Ĝ(k)`` of the folded ``G_ab(x) = Σ_{s ≡ x}
    w² ê_a ê_b`` — a transform, not the pair loop of :class:`PairFluxes`."""
    g, d = interpolant.grid, interpolant.ndim
    cutoff = pair_cutoff(interpolant)
    base = [np.arange(n) * dx for n, dx in zip(g.shape, g.spacing)]      # x in [0, L)
    reach = [int(math.ceil(cutoff / L)) + 1 for L in g.length]
    G = np.zeros((d, d) + g.shape)
    for image in itertools.product(*[range(-r, r + 1) for r in reach]):
        comps = g.broadcast([b + n * L for b, n, L in zip(base, image, g.length)])
        r = np.sqrt(sum(c * c for c in comps))
        inside = (r > 0) & (r < cutoff)
        if not inside.any():
            continue
        r_in = np.where(inside, r, 1.0)
        w2 = np.where(inside, interpolant.pair_weight(r_in), 0.0) ** 2
        for a in range(d):
            for b in range(d):
                G[a, b] += w2 * comps[a] * comps[b] / (r_in * r_in)
    total = G.reshape(d, d, -1).sum(axis=2)
    Ghat = interpolant.transforms.forward(G).real
    return total.reshape((d, d) + (1,) * d) - Ghat


def pair_noise_covariance(modes, tensor=None):
    """``Q(k)`` of the pair noise for the linearized ``modes``
    (:class:`~inthydro.fluctuations.modes.LinearFluctuations` of an integral model with the
    lattice quadrature): ``(*spectral_shape, n, n)`` in its primitive amplitudes and structure
    factor normalisation, zero on the modes the model's projection removes."""
    interp = _check_lattice(modes.model)
    P = pair_tensor(interp) if tensor is None else tensor
    P = np.moveaxis(P, (0, 1), (-2, -1))                                  # (..., d, d)
    d, n, kB, rho0, T0 = modes.model.ndim, modes.size, modes.boltzmann, modes.rho0, modes.T0
    trace = np.trace(P, axis1=-2, axis2=-1)
    Q = np.zeros(P.shape[:-2] + (n, n))
    v = slice(1, d + 1)
    Q[..., v, v] = (4.0 * kB * T0 / rho0**2) * (modes.eta * trace[..., None, None] * np.eye(d)
                                              + (modes.eta / 3.0 + modes.zeta) * P)
    if modes.energy:
        Q[..., d + 1, d + 1] = 4.0 * kB * T0 * T0 * modes.kappa * trace / (rho0 * modes.cv) ** 2
    kept = np.ones(interp.grid.spectral_shape)
    if modes.model.dealias:
        kept = kept * interp.grid.dealias_mask
    kept = interp.grid.remove_nyquist_modes(kept) > 0
    return np.where(kept[..., None, None], Q, 0.0)


def stationary_covariance(modes, noise):
    """The static covariance ``S(k)`` that noise of covariance ``noise`` (``Q(k)``, as from
    :func:`pair_noise_covariance`) produces under the model's own linear drift ``L(k)``: the
    solution of ``L S + S L† = −Q`` per evolved mode, ``(*spectral_shape, n, n)`` complex; NaN on
    the modes without drift (k = 0, the removed modes)."""
    from scipy.linalg import solve_continuous_lyapunov   # only here: 0.25 s to import
    L = modes.drift()
    S = np.full(L.shape, np.nan, dtype=complex)
    for idx in zip(*np.nonzero(modes.evolved)):
        S[idx] = solve_continuous_lyapunov(L[idx], -noise[idx])
    return S


#: the fluid of :func:`pair_structure_table`: ideal gas, R = 1, γ = 1.4, ρ0 = T0 = 1
TABLE_FLUID = {"eta": 0.05, "zeta": 0.02, "kappa": 0.07}


def structure_ratios(name, r0_over_dx, shape=(32, 32), shells=(1, 4, 8, 12)):
    """``S/S_eq`` of ρρ, the velocity (``tr S_vv/d``) and TT that the pair noise gives by the
    Lyapunov equation with the model's own drift, averaged over the shells ``|k| = n ± ½`` of
    a ``2π``-periodic ``shape`` grid, for the kernel ``name`` at ``r0 = r0_over_dx · Δx`` with
    the lattice quadrature and the fluid :data:`TABLE_FLUID`: ``{"rho": [...], "v": [...],
    "T": [...]}``, one value per shell."""
    from ..fluid import IdealGas, Transport
    from ..grid import Grid
    from ..interpolant import Interpolant
    from ..models.integral import IntegralModel
    from ..smoothing import kernel
    from .modes import LinearFluctuations
    grid = Grid(shape)
    ker = kernel(name, r0_over_dx * grid.spacing[0])
    model = IntegralModel(Interpolant(grid, ker, quadrature="lattice"), IdealGas(1.0, 1.4),
                          Transport(TABLE_FLUID["eta"], TABLE_FLUID["zeta"], TABLE_FLUID["kappa"]))
    # S/S_eq is k_B-free (the pair noise and C both scale with k_B): k_B = 1, as the fluid's ρ0, T0
    modes = LinearFluctuations(model, boltzmann=1.0, rho0=1.0, T0=1.0)
    with warnings.catch_warnings():     # modes all but frozen (k f̂ ≈ 0): S ≫ 1e4, shown so
        warnings.simplefilter("ignore", RuntimeWarning)
        S = stationary_covariance(modes, pair_noise_covariance(modes)).real
    C = np.diag(modes.covariance)
    d = grid.ndim
    values = {"rho": S[..., 0, 0] / C[0],
              "v": np.trace(S[..., 1:d + 1, 1:d + 1], axis1=-2, axis2=-1) / (d * C[1]),
              "T": S[..., d + 1, d + 1] / C[d + 1]}
    kmag = np.sqrt(np.sum(np.stack(np.broadcast_arrays(*grid.broadcast(grid.wavenumbers)))**2, axis=0))
    out = {key: [] for key in values}
    for n in shells:
        shell = (np.abs(kmag - n) < 0.5) & modes.evolved
        for key, value in values.items():
            out[key].append(float(np.mean(value[shell])))
    return out


def pair_structure_table(cases=(("exponential", 2), ("exponential", 4), ("gaussian", 2),
                                ("gaussian", 4), ("wendland-c4", 2), ("wendland-c4", 4)),
                         shells=(1, 4, 8, 12)):
    """The table of docs/theory/fluctuations.md#fluctuations: :func:`structure_ratios` on 32² for
    each ``(kernel, r0/Δx)`` of ``cases``, 3 significant digits, values above 1e4 shown as ``>1e4``
    (modes the lattice interpolant all but freezes: their drift is too small for 3 digits)."""
    dx = 2.0 * math.pi / 32
    head = (f"{'kernel':<12} {'r0/dx':>5} {'S/S_eq':<7}"
            + "".join(f"{f'|k|dx={n * dx:.2f}':>13}" for n in shells))
    lines = [head, "-" * len(head)]
    for name, q in cases:
        ratios = structure_ratios(name, q, shells=shells)
        for key, label in (("v", "vv"), ("rho", "rho rho"), ("T", "TT")):
            cells = "".join(f"{'>1e4' if x > 1e4 else f'{x:.3g}':>13}" for x in ratios[key])
            lines.append(f"{name:<12} {q:>5g} {label:<7}{cells}")
    return "\n".join(lines)
