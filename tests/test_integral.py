"""The integral laws (Eqs. 10-12): exact discrete conservation and the exact linear modes."""
import math

import numpy as np
import pytest

import inthydro
from inthydro.fluid import IdealGas, PowerLaw, Transport, VanDerWaals
from inthydro.fluid.transport import Sutherland
from inthydro.models import linear
from inthydro.models.integral import IntegralModel
from inthydro.integrators import classic_rk4

from helpers import LINEAR_PARAMS, assert_conserved, linear_fluid, run_mode_1d
from reference_integral import DirectIntegralModel


@pytest.mark.parametrize("quadrature", ["continuum", "lattice"])
def test_conservation_to_round_off_over_1000_steps(quadrature):
    """Nonlinear 2D flow, van der Waals fluid, η, ζ, κ each with its own law in ρ and T: totals
    drift <= 1e-12."""
    grid = inthydro.Grid((16, 12), (2 * math.pi, 1.5 * math.pi))
    interp = inthydro.Interpolant(grid, inthydro.kernel("wendland-c4", 1.2), quadrature)
    model = IntegralModel(interp, VanDerWaals(1.0, 1.4, a=0.3, b=0.2), TRANSPORT_CASES["own laws"])
    X, Y = grid.mesh()
    rho = 1.0 + 0.2 * np.sin(X) * np.cos(4 * Y / 3)
    v = np.stack([0.3 + 0.2 * np.cos(Y * 4 / 3) + 0 * X, 0.1 + 0.25 * np.sin(X) + 0 * Y])
    T = 1.0 + 0.15 * np.cos(X + 4 * Y / 3)
    y = assert_conserved(model, model.conserved(rho, v, T), 0.01, 1000)
    assert np.abs(y - model.conserved(rho, v, T)).max() > 1e-3  # the flow did evolve


@pytest.mark.parametrize("name,r0", [("exponential", 0.3), ("gaussian", 0.33)])
def test_small_amplitude_run_follows_the_exact_linear_modes(name, r0):
    """Sound + heat (longitudinal) and shear modes of docs/theory/laws.md#linear-modes with k_eff =
    k f̂(k)."""
    L = 2 * math.pi
    grid = inthydro.Grid((16, 16), L)
    ker = inthydro.kernel(name, r0)
    params = dict(rho0=1.0, T0=1.0, gas_constant=1.0, gamma=5 / 3, viscosity=0.05,
                  bulk_viscosity=0.01, conductivity=0.07)
    model = IntegralModel(inthydro.Interpolant(grid, ker),
                          IdealGas(1.0, 5 / 3), Transport(0.05, 0.01, 0.07))
    X, Y = grid.mesh()
    kx = 2          # longitudinal mode along x; a shear mode v_y(x) with k = 3
    amp = 1e-6
    a_rho, a_v, a_T = amp * np.array([1.0, 0.3, -0.5])
    phase = kx * X + 0 * Y
    rho = 1.0 + a_rho * np.cos(phase)
    vx = a_v * np.cos(phase)
    vy = amp * np.cos(3 * X) + 0 * Y  # transverse: v_y varying along x
    T = 1.0 + a_T * np.cos(phase)
    y = model.conserved(rho, np.stack([vx, vy]), T)
    t_end, n = 1.0, 200
    step = classic_rk4(model.rhs, t_end / n)
    for _ in range(n):
        y = step(y)
    r, vv, TT = model.primitives(y)
    # project on cos and sin of the mode: complex amplitude with e^{ikx} convention
    def amplitude(field, kvec_phase):
        return 2 * np.mean(field * np.exp(-1j * kvec_phase))
    k = float(kx)
    pred = linear.evolve(k * ker.fhat(k, 2), t_end, [a_rho, a_v, a_T], **params)
    got = [amplitude(r - 1.0, phase), amplitude(vv[0], phase), amplitude(TT - 1.0, phase)]
    assert np.max(np.abs(np.array(got) - pred)) <= 1e-5 * amp
    k3 = 3.0
    shear = amp * math.exp(linear.transverse_rate(k3 * ker.fhat(k3, 2), 1.0, 0.05) * t_end)
    assert amplitude(vv[1], 3 * X + 0 * Y).real == pytest.approx(shear, rel=1e-5)


# ---- the FFT-sharing right-hand side against the direct form --------------------------------

EOS_CASES = {"ideal": IdealGas(1.0, 1.4), "vdw": VanDerWaals(1.0, 1.4, a=0.3, b=0.2)}
TRANSPORT_CASES = {
    "constant": Transport(0.05, 0.02, 0.08),
    "T^0.7": Transport(0.05, 0.02, 0.08, 0.7, 1.1),
    "heat only, T^0.7": Transport(0.0, 0.0, 0.08, 0.7),
    "inviscid": Transport(),
    # each coefficient its own law: three shapes, η and ζ apart (two viscous forces)
    "own laws": Transport(PowerLaw(0.05, 0.5, 0.7), PowerLaw(0.02, -0.3, 1.2, 1.1, 0.9),
                          PowerLaw(0.08, 0.0, 0.4)),
    # η constant; ζ and κ ∝ ρ share one shape
    "zeta, kappa ∝ rho": Transport(0.05, PowerLaw(0.02, 1.0), PowerLaw(0.08, 1.0)),
    # η(ρ, T) and κ share a shape, ζ constant; no bulk viscosity at all
    "eta, kappa ∝ rho^2 T": Transport(PowerLaw(0.05, 2.0, 1.0), 0.0, PowerLaw(0.08, 2.0, 1.0)),
    # Sutherland's law: η and κ of one S share its shape, ζ ∝ ρ another (η and ζ apart)
    "sutherland eta, kappa": Transport(Sutherland(0.05, 0.4, 1.1), PowerLaw(0.02, 1.0),
                                       Sutherland(0.08, 0.4, 1.1)),
}


def _random_state(model, rng):
    shape, d = model.grid.shape, model.ndim
    rho = 1.0 + 0.1 * rng.standard_normal(shape)
    v = 0.3 * rng.standard_normal((d,) + shape)
    T = 1.0 + 0.05 * rng.standard_normal(shape)
    return model.conserved(rho, v, T)


@pytest.mark.parametrize("shape", [(16,), (16, 12), (8, 10, 7)])
@pytest.mark.parametrize("quadrature", ["continuum", "lattice"])
@pytest.mark.parametrize("eos", EOS_CASES)
@pytest.mark.parametrize("transport", TRANSPORT_CASES)
def test_shared_transforms_give_the_direct_right_hand_side(shape, quadrature, eos, transport, rng):
    """Every shortcut (spectral I_a[σ_ab], I·I[T], ρ̂ for g = Rρ, ĵ for g v, one transform for
    η, ζ, κ) agrees with the one-call-per-gradient form to round-off."""
    grid = inthydro.Grid(shape, (2 * math.pi, 5.0, 4.0)[:len(shape)])
    interp = inthydro.Interpolant(grid, inthydro.kernel("wendland-c4", 1.2), quadrature)
    fast = IntegralModel(interp, EOS_CASES[eos], TRANSPORT_CASES[transport])
    direct = DirectIntegralModel(interp, EOS_CASES[eos], TRANSPORT_CASES[transport])
    y = _random_state(fast, rng)
    want = direct.rhs(y)
    got = fast.rhs(y)
    assert np.abs(got - want).max() <= 1e-13 * np.abs(want).max()


@pytest.mark.parametrize("shape,eos,transport,dealias,forward,inverse", [
    # ideal gas, constant η, ζ, κ: forward 2d+3, inverse d²+d(d+1)/2+4d+1 (I[j], the strain
    # rate E of I[v]; I·j is the trace of I[j])
    ((32,), "ideal", "constant", False, 5, 7),
    ((16, 12), "ideal", "constant", False, 7, 16),
    ((8, 10, 6), "ideal", "constant", False, 9, 28),
    # dealiasing: + (d+2) each way
    ((16, 12), "ideal", "constant", True, 11, 20),
    # T-dependent transport: +1+d forward, +d+d(d+1)/2 inverse
    ((16, 12), "ideal", "T^0.7", False, 10, 21),
    # van der Waals: g1 = Rρ/(1-bρ) and g2 = -aρ² are not ∝ ρ (+1+d, +d+1 each)
    ((16, 12), "vdw", "constant", False, 13, 22),
    ((8, 10, 6), "vdw", "T^0.7", False, 21, 45),
    # inviscid, non-conducting: no viscous force (-d), no I·I[T] (-1)
    ((16, 12), "ideal", "inviscid", False, 7, 13),
    # three shapes (+3 fwd, +3d inv), η's s v (+d fwd, +d(d+1)/2 inv), ζ's own s v (+d fwd, +1 inv),
    # η and ζ apart (+d inv)
    ((16, 12), "ideal", "own laws", False, 14, 28),
    # one shape (+1, +d), ζ's own s v (+d, +1), η (constant) and ζ apart (+d)
    ((16, 12), "ideal", "zeta, kappa ∝ rho", False, 10, 21),
    # one shape shared by η and κ (+1, +d), η's s v (+d, +d(d+1)/2); no ζ
    ((16, 12), "ideal", "eta, kappa ∝ rho^2 T", False, 10, 21),
    # two shapes (+2, +2d), η's s v (+d, +d(d+1)/2), ζ's own s v (+d, +1), η and ζ apart (+d)
    ((16, 12), "ideal", "sutherland eta, kappa", False, 13, 26),
])
def test_fft_count_per_evaluation_is_the_documented_one(shape, eos, transport, dealias, forward,
                                                        inverse, rng):
    grid = inthydro.Grid(shape, 2 * math.pi)
    interp = inthydro.Interpolant(grid, inthydro.kernel("gaussian", 0.5), dealias=dealias)
    model = IntegralModel(interp, EOS_CASES[eos], TRANSPORT_CASES[transport])
    y = _random_state(model, rng)
    interp.transforms.reset_counts()
    model.rhs(y)
    assert interp.transforms.counts == {"forward": forward, "inverse": inverse}
    assert model.fft_count() == {"forward": forward, "inverse": inverse}


def test_dealiased_run_conserves_and_keeps_the_tendency_on_the_kept_modes(rng):
    grid = inthydro.Grid((18, 16), 2 * math.pi)
    interp = inthydro.Interpolant(grid, inthydro.kernel("gaussian", 0.4), dealias=True)
    model = IntegralModel(interp, EOS_CASES["vdw"], TRANSPORT_CASES["T^0.7"])
    y = _random_state(model, rng)
    y = interp.inverse(interp.forward(y) * grid.dealias_mask)
    dy = model.rhs(y)
    spectrum = interp.forward(dy)
    assert np.abs(spectrum * (1 - grid.dealias_mask)).max() <= 1e-13 * np.abs(spectrum).max()
    assert_conserved(model, y, 0.005, 200)


@pytest.mark.parametrize("shape", [(24,), (10, 8, 6)])
def test_conservation_in_1d_and_3d(shape):
    """The pair structure does not depend on the dimension: 1D and 3D vdW flow with η, κ ∝ T^0.7."""
    grid = inthydro.Grid(shape, (2 * math.pi, 5.0, 4.0)[:len(shape)])
    model = IntegralModel(inthydro.Interpolant(grid, inthydro.kernel("gaussian", 0.6), "lattice"),
                          VanDerWaals(1.0, 1.4, a=0.3, b=0.2), Transport(0.05, 0.02, 0.08, 0.7))
    X = grid.mesh(sparse=False)
    rho = 1.0 + 0.2 * np.sin(X[0])
    v = np.stack([0.3 * np.cos(X[0]) + 0.1 * (a + 1) for a in range(grid.ndim)])
    T = 1.0 + 0.1 * np.cos(X[0] + X[-1])
    y0 = model.conserved(rho, v, T)
    y = assert_conserved(model, y0, 0.01, 300)
    assert np.abs(y - y0).max() > 1e-3


def test_lattice_linear_modes_use_the_lattice_multiplier():
    """docs/theory/laws.md#linear-modes holds for any odd multiplier: with the lattice quadrature
    k_eff is the DFT of the sampled kernel, m(k), not k f̂(k) — from which it differs by 4 % with
    two cells per r0."""
    L = 2 * math.pi
    grid = inthydro.Grid((16,), L)
    ker = inthydro.kernel("wendland-c2", 2 * L / 16)        # support = 2 cells
    interp = inthydro.Interpolant(grid, ker, "lattice")
    params = LINEAR_PARAMS
    model = IntegralModel(interp, *linear_fluid())
    k, amp = 3, 1e-6
    a = amp * np.array([1.0, 0.3, -0.5])
    got = run_mode_1d(model, k, a, 0.01, 100)
    m = interp.multiplier[0, k].imag
    assert abs(m - k * ker.fhat(k, 1)) > 0.03 * m      # 4 % apart at this coarse sampling
    pred = linear.evolve(m, 1.0, a, **params)
    assert np.max(np.abs(got - pred)) <= 1e-5 * amp
    wrong = linear.evolve(k * ker.fhat(k, 1), 1.0, a, **params)
    assert np.max(np.abs(got - wrong)) > 1e-3 * amp
