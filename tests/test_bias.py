"""The Δt bias of the stochastic steppers (docs/theory/fluctuations.md#fluctuations): the per-mode
discrete Lyapunov prediction ``C_Δt = A C_Δt A† + Δt Σ_j P_j Q P_j†`` (inthydro.fluctuations.modes)
against

- the steppers themselves: one step of ``euler_maruyama`` / ``rk3_stochastic`` on a linear
  equation with fixed noise samples is ``A x + √Δt Σ_j P_j G z_j`` to round-off;
- closed forms: SSP-RK3's stability polynomial, the noise polynomials read off the stages by
  hand, the scalar Ornstein–Uhlenbeck variance of Euler–Maruyama ``2 C/(2 + λΔt)`` (λ < 0,
  L's eigenvalue), its first-order bias from the continuous Lyapunov equation, scipy's discrete
  Lyapunov solver;
- the real nonlinear integral model run with both steppers at two step sizes each: the measured
  static structure factors per |k| shell equal the prediction within the family-wise 3σ bound
  and are many σ away from the continuum values where the predicted bias is large.
"""
import math
import warnings

import numpy as np
import pytest
import scipy.linalg

from inthydro import Grid, Interpolant, kernel
from inthydro.fluctuations.modes import (STOCHASTIC_STAGES, LinearFluctuations,
                                         discrete_covariance, solve_discrete_lyapunov,
                                         spectral_radius, step_maps)
from inthydro.fluctuations.noise import RandomFluxes
from inthydro.fluctuations.stream import generator
from inthydro.fluctuations.structure import Wavevectors, static_structure
from inthydro.fluid import IdealGas, Transport
from inthydro.models.integral import IntegralModel
from inthydro.io.frames import GridFrames
from inthydro.simulation import Simulation
from inthydro.integrators import Equation
from inthydro.integrators.registry import scheme as integrator
from inthydro.tableaus import RK3_BETAS

from test_structure import family_bound, frames_dataset

RHO0, T0, R, GAMMA = 1.2, 0.9, 1.0, 1.4
FIELDS = ("rho", "vx", "vy", "T")


def _model(shape=(16, 16), r0=0.3, transport=(0.5, 0.5, 0.5)):
    grid = Grid(shape)
    return IntegralModel(Interpolant(grid, kernel("gaussian", r0)), IdealGas(R, GAMMA),
                         Transport(*transport))


def _random_stable_drifts(rng, count, n):
    """Complex drifts with eigenvalues in the left half plane: ``−(G G† + s) + i H``, G, H random."""
    G = rng.standard_normal((count, n, n)) + 1j * rng.standard_normal((count, n, n))
    H = rng.standard_normal((count, n, n))
    return -(G @ np.conj(np.swapaxes(G, -1, -2)) / n + 0.2 * np.eye(n)) + 1j * (H + np.swapaxes(H, -1, -2))


class _LinearEquation(Equation):
    """A :class:`~inthydro.integrators.equation.Equation` for ``dy = L y dt + G dW`` per mode
    (``y`` ``(modes, n)``), handing out the given noise samples in order (its increment is the
    drift and the noise apart: no fluxes to fold)."""

    def __init__(self, L, G, samples):
        super().__init__(self.drift, None, None)
        self.L, self.G, self.samples = L, G, list(samples)

    def drift(self, y):
        return np.einsum("...ij,...j->...i", self.L, y)

    def sample(self):
        return self.samples.pop(0)

    def noise(self, y, z):
        return np.einsum("...ij,...j->...i", self.G, z)


@pytest.mark.parametrize("scheme", list(STOCHASTIC_STAGES))
def test_one_step_of_the_stepper_is_the_predicted_linear_map(scheme):
    """The real stepper (``inthydro.stepping``) on a linear equation with fixed samples
    ``z_A (, z_B)``: ``y' = A y + √Δt Σ_j P_j G z_j`` with :func:`step_maps` to round-off, for
    random stable complex drifts of 6 modes (the linearized model's are covered by being
    matrices of the same kind)."""
    rng = np.random.default_rng(4)
    n, count, dt = 4, 6, 0.37
    L = _random_stable_drifts(rng, count, n)
    G = rng.standard_normal((count, n, 3)) + 1j * rng.standard_normal((count, n, 3))
    y = rng.standard_normal((count, n)) + 1j * rng.standard_normal((count, n))
    A, P = step_maps(L, scheme, dt)
    samples = [rng.standard_normal((count, 3)) for _ in P]
    equation = _LinearEquation(L, G, samples)
    out = integrator(scheme)(equation, dt)(y)
    assert equation.samples == []                       # the step drew exactly len(P) samples
    expected = np.einsum("...ij,...j->...i", A, y) + math.sqrt(dt) * sum(
        np.einsum("...ij,...jk,...k->...i", p, G, z) for p, z in zip(P, samples))
    np.testing.assert_allclose(out, expected, rtol=0, atol=1e-13 * np.abs(expected).max())


def test_step_maps_are_the_schemes_polynomials():
    """Euler–Maruyama: ``A = 1 + X``, ``P_A = 1``; rk3-stochastic: SSP-RK3's ``A = 1 + X + X²/2
    + X³/6``, ``P_A = 1 + X/2 + X²/6`` and ``P_B = (2β1 + β2) X/6 + β1 X²/6`` (the stages of
    ``rk3_stochastic`` expanded by hand), ``X = Δt L``."""
    rng = np.random.default_rng(5)
    dt = 0.3
    L = _random_stable_drifts(rng, 5, 4)
    X = dt * L
    one = np.broadcast_to(np.eye(4), X.shape)
    A, (PA,) = step_maps(L, "euler-maruyama", dt)
    np.testing.assert_allclose(A, one + X, atol=1e-15)
    np.testing.assert_allclose(PA, one, atol=0)
    X2 = X @ X
    b1, b2, _ = RK3_BETAS
    A, (PA, PB) = step_maps(L, "rk3-stochastic", dt)
    np.testing.assert_allclose(A, one + X + X2 / 2 + X2 @ X / 6, atol=1e-14)
    np.testing.assert_allclose(PA, one + X / 2 + X2 / 6, atol=1e-14)
    np.testing.assert_allclose(PB, (2 * b1 + b2) * X / 6 + b1 * X2 / 6, atol=1e-14)


def test_the_lyapunov_solver_is_scipys_and_euler_maruyama_has_the_ou_variance():
    """The batched solve equals ``scipy.linalg.solve_discrete_lyapunov`` mode by mode; for the
    scalar OU ``dx = λ x dt + √(−2λC) dW``, λ < 0 the eigenvalue of L as
    docs/theory/fluctuations.md#fluctuations has it, Euler–Maruyama's stationary variance solves
    ``(1 + λΔt)² V − 2λC Δt = V``: ``V = 2C/(2 + λΔt)``."""
    rng = np.random.default_rng(6)
    A, _ = step_maps(_random_stable_drifts(rng, 7, 4), "rk3-stochastic", 0.2)
    assert spectral_radius(A).max() < 1
    G = rng.standard_normal((7, 4, 4)) + 1j * rng.standard_normal((7, 4, 4))
    Q = G @ np.conj(np.swapaxes(G, -1, -2))
    X = solve_discrete_lyapunov(A, Q)
    for a, q, x in zip(A, Q, X):
        np.testing.assert_allclose(x, scipy.linalg.solve_discrete_lyapunov(a, q), rtol=1e-12)
    lam, C = -np.array([0.5, 3.0, 17.0]), 2.5
    for dt in (0.01, 0.1):
        A, (PA,) = step_maps(lam[:, None, None], "euler-maruyama", dt)
        V = solve_discrete_lyapunov(A, dt * PA * (-2 * lam * C)[:, None, None] * PA)[:, 0, 0]
        np.testing.assert_allclose(V, 2 * C / (2 + lam * dt), rtol=1e-13)


def test_the_bias_vanishes_as_dt_to_zero_at_first_order_for_em_and_third_for_rk3():
    """On every evolved mode of a 32² grid: Euler–Maruyama's bias ``C_Δt − C`` is ``Δt E1 +
    O(Δt²)`` with ``L E1 + E1 L† = −L C L†`` (the discrete equation expanded in Δt, solved by
    scipy's continuous Lyapunov solver), and rk3-stochastic's falls by 8 when Δt halves:
    third order, as the second noise sample is designed to give (Donev et al. 2010, Sec. 3.2)."""
    model = _model((32, 32))
    modes = LinearFluctuations(model, 1e-6, RHO0, T0)
    C, evolved = modes.covariance, modes.evolved
    L = modes.drift()[evolved]
    E1 = np.array([scipy.linalg.solve_continuous_lyapunov(m, -m @ C @ m.conj().T) for m in L])
    scale = np.abs(E1).max()
    errors = []
    for dt in (0.01, 0.005):
        E = discrete_covariance(modes, "euler-maruyama", dt)[evolved] - C
        errors.append(np.abs(E / dt - E1).max() / scale)
    assert errors[0] < 0.05 and errors[1] == pytest.approx(errors[0] / 2, rel=0.05)
    bias = [np.abs(discrete_covariance(modes, "rk3-stochastic", dt)[evolved] - C).max()
            for dt in (0.01, 0.005, 0.0025)]
    assert bias[0] < 1e-4 * np.abs(C).max()
    assert bias[0] / bias[1] == pytest.approx(8, rel=0.01)
    assert bias[1] / bias[2] == pytest.approx(8, rel=0.01)
    assert not discrete_covariance(modes, "euler-maruyama", 0.01)[~evolved].any()


def test_an_unstable_step_and_an_unknown_scheme_are_refused():
    modes = LinearFluctuations(_model((8, 8)), 1e-6, RHO0, T0)
    with pytest.raises(ValueError, match=r"^dt=0\.5: euler-maruyama is unstable at the mode "
                                         r"\(\d+, \d+\) .*spectral radius 1\.\d+ .*no stationary"):
        discrete_covariance(modes, "euler-maruyama", 0.5)
    with pytest.raises(ValueError, match=r"^scheme='rk4': must be one of euler-maruyama, "
                                         "rk3-stochastic$"):
        discrete_covariance(modes, "rk4", 0.1)
    with pytest.raises(ValueError, match=r"^dt=-0\.1: must be"):
        discrete_covariance(modes, "rk3-stochastic", -0.1)


def test_neutral_modes_take_the_covariance_and_the_others_are_unchanged():
    """A wide kernel (gaussian r0 = 1.2 on 16² of 2π, weak damping): its corner modes are within
    NEUTRAL_MARGIN of neutral at dt = 0.05, which is refused; ``neutral=True`` gives them C
    exactly and solves the others (their diagonal within 5 % of C at this dt)."""
    model = _model((16, 16), 1.2, (0.05, 0.02, 0.07))
    modes = LinearFluctuations(model, 1e-6, RHO0, T0)
    with pytest.raises(ValueError, match="no stationary covariance"):
        discrete_covariance(modes, "rk3-stochastic", 0.05)
    got = discrete_covariance(modes, "rk3-stochastic", 0.05, neutral=True)
    A, _ = step_maps(modes.drift(), "rk3-stochastic", 0.05)
    radius = np.where(modes.evolved, spectral_radius(A), 0.0)
    neutral = radius >= 1 - 1e-10
    assert neutral.any() and (~neutral & modes.evolved).any()
    np.testing.assert_array_equal(got[neutral], np.broadcast_to(modes.covariance,
                                                                got[neutral].shape))
    far = modes.evolved & ~neutral
    assert np.all(np.abs(np.diagonal(got[far], axis1=-2, axis2=-1) / np.diag(modes.covariance)
                         - 1) < 0.05)


# ---- the measured bias of the real model ---------------------------------------------------
#: k_B: the cells' relative fluctuations sqrt(C/ΔV)/value are ~2e-3 (δρ/ρ0, δT/T0, |v|/c), so
#: the nonlinear terms change a mode's drift by ~0.2 % of itself, and the structure factor —
#: whose first-order change vanishes for Gaussian fluctuations — by O(δ²) ~ 1e-5 relative,
#: a thousandth of the statistical errors here (~1 %)
KB = 1e-6
#: (scheme, Δt, steps measured): EM's step is forward Euler, stable here at every evolved k only
#: because every mode is heavily damped (η = ζ = κ = 0.5 and the Gaussian kernel's m(k) =
#: k f̂(k) ≤ 2.9); rk3-stochastic's bias is O(Δt³), so its step sizes are larger
RUNS = [("euler-maruyama", 0.05, 3000), ("euler-maruyama", 0.1, 2000),
        ("rk3-stochastic", 0.2, 2000), ("rk3-stochastic", 0.25, 1500)]


def _full_spectrum(half, grid):
    """A real field's spectral quantity on the half spectrum ``(N_x, N_y//2 + 1)`` on the
    whole FFT grid, by ``value(−k) = value(k)*``."""
    nx, ny = grid.shape
    out = np.empty(grid.shape, dtype=half.dtype)
    out[:, :half.shape[1]] = half
    flip = (-np.arange(nx)) % nx
    for j in range(half.shape[1], ny):
        out[:, j] = np.conj(half[flip, ny - j])
    return out


@pytest.mark.parametrize("scheme, dt, steps", RUNS)
def test_the_measured_bias_of_the_nonlinear_model_is_the_discrete_lyapunov_prediction(scheme, dt, steps):
    """A 16² integral model (Gaussian kernel, r0 = 0.3, ideal gas, η = ζ = κ = 0.5) started from
    a sample of the continuum equilibrium ``C`` (white cell noise of variance ``C/ΔV``), run with
    ``scheme`` at fixed ``dt``; after the transient (the number of steps that brings the
    slowest mode's excess ``A^n (C − C_Δt) A^n†`` below 1e-3 of C) the frames of every step give
    ``S_AA`` per |k| shell (``static_structure``, errors from the integrated autocorrelation time)
    for ρ, v_x, v_y, T and ``Re S_ρT``.  Each equals the shell mean of the prediction
    ``C_Δt(k)`` within the family-wise 3σ bound (all 50 values pass together as often as one
    passes 3σ: tests/test_structure.py), while on the shells where the prediction lies more
    than twice that bound from the continuum value — at least 3 of them by the choice of Δt —
    the measurement lies beyond the bound from it: the bias is measured, not absorbed in the
    errors."""
    model = _model()
    grid, dV = model.grid, model.grid.cell_volume
    modes = LinearFluctuations(model, KB, RHO0, T0)
    C, evolved = modes.covariance, modes.evolved
    predicted = discrete_covariance(modes, scheme, dt)
    A, _ = step_maps(modes.drift(), scheme, dt)
    radius = spectral_radius(A)[evolved]
    assert radius.max() < 1                                  # stable at every evolved k
    discard = math.ceil(math.log(1e-3) / (2 * math.log(radius.max())))
    excess = np.linalg.matrix_power(A[evolved], discard)
    excess = excess @ (C - predicted[evolved]) @ np.conj(np.swapaxes(excess, -1, -2))
    assert np.abs(excess).max() < 1e-3 * np.diag(C).min()   # what is left of the start
    rng = generator(2024)
    x = np.sqrt(np.diag(C) / dV)[:, None, None] * rng.standard_normal((4,) + grid.shape)
    state = model.project(model.conserved(RHO0 + x[0], x[1:3], T0 + x[3]))
    sim = Simulation(model, scheme, dt=dt, noise=Equation(model.rhs, RandomFluxes(model, KB), rng))
    state, done = sim.advance(state, 0.0, discard * dt)
    frames, sizes = [], []

    def record(y, t, step, h):
        rho, v, T = model.primitives(y)
        frames.append(np.stack([rho, v[0], v[1], T]))
        sizes.append(h)

    _, done = sim.advance(state, discard * dt, (discard + steps) * dt, step=done, on_step=record)
    assert done == discard + steps                      # fixed steps (to round-off in t)
    np.testing.assert_allclose(sizes, dt, rtol=1e-9, atol=0)
    frames = np.array(frames)
    # the fluctuations are as small as KB says: cell rms of δρ/ρ0, δT/T0 and |v|/c
    c = math.sqrt(GAMMA * R * T0)
    for values, scale in ((frames[:, 0] - RHO0, RHO0), (frames[:, 1:3], c), (frames[:, 3] - T0, T0)):
        assert np.sqrt(np.mean(values ** 2)) / scale < 5e-3
    ds = frames_dataset({name: frames[:, a] for a, name in enumerate(FIELDS)}, grid.length, dt=dt)
    with warnings.catch_warnings():
        # every correlation window closes (the flag-1 warning of an uncertain error may come)
        warnings.filterwarnings("error", message=".*Sokal's window never closed")
        S = static_structure(ds, per_mode=False)
    wv = Wavevectors(GridFrames(ds))
    quantities = [(f"S_{a}_{a}", i, i) for i, a in enumerate(FIELDS)] + [("S_rho_T", 0, 3)]
    z_pred, resolved = [], []
    for name, i, j in quantities:
        pred = wv.shell_mean(_full_spectrum(predicted[..., i, j], grid).real)
        meas, err = S[name].values, S[f"{name}_stderr"].values
        z_pred.append((meas - pred) / err)
        resolved.append(((pred - C[i, j]) / err, (meas - C[i, j]) / err))
    z_pred = np.concatenate(z_pred)
    bound = family_bound(z_pred.size)
    assert np.all(np.abs(z_pred) < bound), (scheme, dt, np.round(z_pred, 1))
    z_bias = np.concatenate([p for p, _ in resolved])
    z_cont = np.concatenate([m for _, m in resolved])
    large = np.abs(z_bias) > 2 * bound
    assert large.sum() >= 3, (scheme, dt, np.round(z_bias, 1))
    assert np.all(np.abs(z_cont[large]) > bound)
