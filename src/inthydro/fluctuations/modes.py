"""The fluctuating equations linearized about a uniform state, mode by mode
(docs/theory/fluctuations.md#fluctuations).

About ``(ρ0, v = 0, T0)`` a model's equations with their random fluxes (the linearized Eqs. 10–12
with 13, 16, 18, and the random stress and heat current of the paper's Sec. II D) are, for each
evolved wavevector k, the linear stochastic equation ``dx = L(k) x dt + noise`` for the primitive
amplitudes ``x = (δρ, δv_a, δT)`` (``(δρ, δv_a)`` when isothermal).  The drift ``L``, the model's
effective wavevectors ``m(k)`` and the Jacobian to the conserved amplitudes are the model's
:class:`~inthydro.models.linear.Linearization` (docs/theory/laws.md#linear-modes), the one place
they are written; :class:`LinearFluctuations` adds, for Boltzmann's constant ``k_B``, the
equilibrium covariance

    C = diag(ρ0 k_B T0 / (∂P/∂ρ)_T,  k_B T0/ρ0 (d times),  k_B T0² / (ρ0 c_v)),

and the noise whose covariance per unit time is ``Q = −(L C + C L†)`` (the discrete
fluctuation–dissipation balance that :mod:`inthydro.fluctuations.noise` obeys at every k), in the
normalisation of the structure factors, ``C_AB = S_AB = ΔV ⟨δÂ δB̂*⟩ / N`` with ``Â`` the
unnormalised DFT over the N cells (:mod:`inthydro.fluctuations.structure`).  Transport
coefficients are taken at ``(ρ0, T0)``.

Everything here is per mode and closed-form: the exact Ornstein–Uhlenbeck update, the discrete
Lyapunov predictions of a stepper's Δt bias and the dynamic structure factor are built on it.
"""
from __future__ import annotations

import numpy as np

from .._checks import finite_number
from ..models.linear import Linearization
from ..tableaus import STOCHASTIC_STAGES


class LinearFluctuations(Linearization):
    """The :class:`~inthydro.models.linear.Linearization` of ``model`` about ``(rho0, 0, T0)``
    — its drift ``L(k)``, wavevectors, evolved modes and Jacobian — with, for Boltzmann's
    constant ``boltzmann``, the equilibrium covariance ``C`` and the noise covariance ``Q(k)``.

    Attributes (besides the :class:`~inthydro.models.linear.Linearization` ones)
    ----------
    boltzmann : ``k_B``
    covariance : ``C``, ``(n, n)``
    """

    def __init__(self, model, boltzmann, rho0, T0):
        self.boltzmann = kB = finite_number("boltzmann", boltzmann, above=0)
        super().__init__(model, rho0, T0)
        d, rho0, T0 = model.ndim, self.rho0, self.T0
        diag = [rho0 * kB * T0 / self.dP_drho] + [kB * T0 / rho0] * d
        if self.energy:
            diag.append(kB * T0 * T0 / (rho0 * self.cv))
        self.covariance = np.diag(diag)

    def __repr__(self):
        return (f"LinearFluctuations({self.model!r}, boltzmann={self.boltzmann!r}, "
                f"rho0={self.rho0!r}, T0={self.T0!r})")

    def noise_covariance(self, drift=None):
        """``Q(k) = −(L C + C L†)``, the covariance per unit time of the random fluxes' primitive
        amplitudes in the structure-factor normalisation: ``(*spectral_shape, n, n)``."""
        L = self.drift() if drift is None else drift
        C = self.covariance
        LC = L @ C
        return -(LC + np.conj(np.swapaxes(LC, -1, -2)))


def evolved_count(modes):
    """How many modes of the full spectrum (±k both counted) ``modes`` evolves: the half
    spectrum's entries on the last axis' 0 (and, for an even length, N/2) count once, the others
    twice."""
    n = modes.model.grid.shape[-1]
    weight = np.full(modes.evolved.shape[-1], 2)
    weight[0] = 1
    if n % 2 == 0:
        weight[-1] = 1
    return int(np.sum(modes.evolved * weight))


def cell_rms(modes, grid=None):
    """The rms of ``δρ/ρ0`` in one cell in the equilibrium of ``modes`` (a
    :class:`LinearFluctuations`): its covariance is flat, ``S_ρρ = ρ0 k_B T0/c_T²`` on every evolved
    mode and nothing on the others (k = 0, Nyquist), so ``var(δρ_cell) = (n_evolved/N)
    S_ρρ/ΔV``, the sum over the modes of ``⟨|δρ̂|²⟩/N² = S/(N ΔV)``.  It is the variance of the
    equilibrium start (:mod:`.equilibrium`: white cell noise of variance ``S_ρρ/ΔV``, its mean
    and its Nyquist modes removed) and of the stationary linear process."""
    grid = modes.model.grid if grid is None else grid
    var = evolved_count(modes) / grid.size * modes.covariance[0, 0] / grid.cell_volume
    return float(np.sqrt(var)) / modes.rho0

# ---- the Δt bias of the stochastic steppers (docs/theory/fluctuations.md#fluctuations)
# ---------------------------- : The stages of each stochastic stepper,
# :data:`inthydro.tableaus.STOCHASTIC_STAGES` — the data : the steppers themselves are built from
# (``tests/test_bias.py`` also holds the two to each other : on a linear equation): stage i is
# ``y_i = a_i y + c_i (y_{i−1} + Δt f(y_{i−1}) + √Δt g : (w_i · z))`` from ``y_0 = y``.


def _stages(scheme):
    if scheme not in STOCHASTIC_STAGES:
        raise ValueError(f"scheme={scheme!r}: must be one of {', '.join(STOCHASTIC_STAGES)}")
    return STOCHASTIC_STAGES[scheme]


def step_maps(drift, scheme, dt):
    """One step of the stochastic stepper ``scheme`` on the linear equation ``dx = L x dt +
    B dW`` of each mode, ``x' = A x + √Δt Σ_j P_j B z_j``: returns ``(A, (P_A[, P_B]))``, each
    ``(..., n, n)`` for the drift ``L`` ``(..., n, n)`` (:meth:`LinearFluctuations.drift`).

    Propagated through the stages of :data:`STOCHASTIC_STAGES` with ``X = Δt L``: from
    ``A_0 = 1``, ``P_{j,0} = 0``, stage i gives ``A_i = a_i 1 + c_i (1 + X) A_{i−1}`` and
    ``P_{j,i} = c_i ((1 + X) P_{j,i−1} + w_{ij} 1)``.  Euler–Maruyama: ``A = 1 + X``,
    ``P_A = 1``; rk3-stochastic: ``A = 1 + X + X²/2 + X³/6`` (SSP-RK3's), ``P_A = 1 + X/2 +
    X²/6``, ``P_B = O(X)`` (the weights of ``β`` sum to 0)."""
    dt = finite_number("dt", dt, above=0)
    stages = _stages(scheme)
    L = np.asarray(drift)
    eye = np.broadcast_to(np.eye(L.shape[-1], dtype=L.dtype), L.shape)
    one_plus = eye + dt * L
    A = eye.copy()
    P = [np.zeros_like(L) for _ in stages[0][2]]
    for a, c, weights in stages:
        A = a * eye + c * (one_plus @ A)
        P = [c * (one_plus @ p + w * eye) for p, w in zip(P, weights)]
    return A, tuple(P)


def _adjoint(matrices):
    return np.conj(np.swapaxes(matrices, -1, -2))


def spectral_radius(matrices):
    """``max |eigenvalue|`` of each of ``matrices`` ``(..., n, n)``: ``(...)``."""
    return np.abs(np.linalg.eigvals(matrices)).max(axis=-1)


def solve_discrete_lyapunov(A, Q):
    """``X = A X A† + Q`` for each of the stacks ``A``, ``Q`` ``(..., n, n)``, by the ``n²``
    linear equations ``(1 − A ⊗ A*) vec X = vec Q`` (row-major ``vec``; scipy's
    ``solve_discrete_lyapunov(A, Q, method="direct")`` mode by mode).  Needs the spectral
    radius of each ``A`` below 1 (otherwise no stationary ``X`` exists); not checked here."""
    A, Q = np.asarray(A), np.asarray(Q)
    n = A.shape[-1]
    kron = np.einsum("...ik,...jl->...ijkl", A, np.conj(A)).reshape(A.shape[:-2] + (n * n, n * n))
    system = np.eye(n * n) - kron
    x = np.linalg.solve(system, Q.reshape(Q.shape[:-2] + (n * n, 1)))
    return x.reshape(Q.shape)


#: a step whose spectral radius at some evolved mode is within this of 1 (or above) has no
#: stationary covariance that can be computed: unstable, or too close to neutral
NEUTRAL_MARGIN = 1e-10


def discrete_covariance(modes, scheme, dt, neutral=False):
    """The stationary covariance ``C_Δt`` of the stochastic stepper ``scheme`` (a name in
    :data:`STOCHASTIC_STAGES`: ``euler-maruyama`` or ``rk3-stochastic``) at step ``dt`` for the
    linearized equations ``modes`` (a :class:`LinearFluctuations`), per wavevector of the half
    spectrum: ``(*spectral_shape, n, n)`` complex, in the normalisation of the structure factors
    (its diagonal is the static ``S_AA(k)`` that a run with that stepper has; ``modes.covariance``
    is the Δt → 0 limit).  It is the solution of the discrete Lyapunov equation of one step
    ``x' = A x + √Δt Σ_j P_j B z_j`` (:func:`step_maps`; docs/theory/fluctuations.md#fluctuations),

        C_Δt = A C_Δt A† + Δt Σ_j P_j Q P_j†,      Q = B B† = −(L C + C L†),

    solved mode by mode for the bias ``E = C_Δt − C`` (``E = A E A† + R``, ``R = Δt Σ_j P_j Q
    P_j† + A C A† − C``), so that a small bias keeps its digits.  Zero on the modes the model
    does not evolve (as the drift and the noise).  A ``ValueError`` where the step is unstable
    at an evolved mode (spectral radius of ``A`` ≥ 1 − :data:`NEUTRAL_MARGIN`: no stationary
    state), naming the worst mode — unless ``neutral``: then the modes within the margin of 1
    whose drift is that small (every rate times Δt below 1e-3, the nearly undamped modes of a
    wide kernel) take ``C`` itself, their bias being of the order of that product cubed."""
    L = modes.drift()
    Q = modes.noise_covariance(L)
    A, P = step_maps(L, scheme, dt)
    evolved = modes.evolved
    radius = np.where(evolved, spectral_radius(A), 0.0)
    exact = np.zeros_like(evolved)
    if neutral:
        exact = evolved & (radius >= 1.0 - NEUTRAL_MARGIN) & (
            dt * np.max(np.abs(L), axis=(-2, -1)) < 1e-3)
        radius = np.where(exact, 0.0, radius)
    if radius.max() >= 1.0 - NEUTRAL_MARGIN:
        worst = np.unravel_index(np.argmax(radius), radius.shape)
        m = modes.wavevectors[(slice(None),) + worst]
        raise ValueError(f"dt={dt!r}: {scheme} is unstable at the mode {tuple(int(i) for i in worst)} "
                         f"of the half spectrum (|m| = {np.sqrt(np.sum(m * m)):.6g}: spectral radius "
                         f"{radius.max():.12g} of its step, >= 1 - {NEUTRAL_MARGIN:g}); no "
                         "stationary covariance")
    C = modes.covariance
    out = np.zeros(L.shape, dtype=complex)
    out[exact] = C
    evolved = evolved & ~exact
    A, P, Q = A[evolved], [p[evolved] for p in P], Q[evolved]
    residual = dt * sum(p @ Q @ _adjoint(p) for p in P) + A @ C @ _adjoint(A) - C
    out[evolved] = C + solve_discrete_lyapunov(A, residual)
    return out
