"""The navier-stokes reference (Eqs. 7-9, flux form): an independent path that the integral laws
must meet at f̂ = 1, exact linear modes with k_eff = k, conservation, spectral convergence in N."""
import math

import numpy as np
import pytest

import inthydro
from inthydro.cases import build, resolve
from inthydro.fluid import IdealGas, PowerLaw, Transport, VanDerWaals
from inthydro.models import linear
from inthydro.models.integral import IntegralModel
from inthydro.models.navier_stokes import NavierStokesModel

from helpers import LINEAR_PARAMS, assert_conserved, linear_fluid, run_mode_1d, smooth_state


@pytest.mark.parametrize("eos", [IdealGas(1.0, 1.4), VanDerWaals(1.0, 1.4, a=0.3, b=0.2)])
@pytest.mark.parametrize("tr", [Transport(0.05, 0.02, 0.08, 0.7),
                                Transport(PowerLaw(0.05, 0.5, 0.7), PowerLaw(0.02, -0.3, 1.2, 1.1, 0.9),
                                          PowerLaw(0.08, 1.0, 0.4))], ids=["T^0.7", "own laws"])
def test_pair_form_with_the_delta_kernel_meets_the_flux_form(eos, tr):
    """f̂ ≡ 1 (the 'spectral' kernel): the pair identity −(Y ∂X + X ∂Y) = −∂(XY) holds exactly in
    the continuum; on a grid that resolves every product the two codes agree to round-off, also
    with η, ζ, κ each its own law in ρ and T."""
    grid = inthydro.Grid((64, 64), 2 * math.pi)
    ns = NavierStokesModel(grid, eos, tr)
    integral = IntegralModel(inthydro.Interpolant(grid, inthydro.kernel("spectral", 1.0)), eos, tr)
    y = smooth_state(ns)
    want = ns.rhs(y)
    assert np.abs(integral.rhs(y) - want).max() <= 1e-12 * np.abs(want).max()


def test_conserves_mass_momentum_energy_to_round_off():
    grid = inthydro.Grid((16, 12), (2 * math.pi, 1.5 * math.pi))
    model = NavierStokesModel(grid, VanDerWaals(1.0, 1.4, a=0.3, b=0.2),
                              Transport(PowerLaw(0.05, 0.5, 0.7), 0.02, PowerLaw(0.08, 1.0, 0.4)))
    y0 = smooth_state(model)
    y = assert_conserved(model, y0, 0.01, 300)
    assert np.abs(y - y0).max() > 1e-2  # the flow did evolve


@pytest.mark.parametrize("shape,forward,inverse", [((32,), 5, 4), ((16, 12), 10, 7), ((8, 6, 6), 16, 11)])
def test_fft_count_per_evaluation_is_the_documented_one(shape, forward, inverse):
    """Constant η, κ: forward 2d + 1 + d(d+1)/2 + d, inverse d(d+1)/2 (the strain rate) + d + 2
    (κ∇²T is spectral)."""
    grid = inthydro.Grid(shape, 2 * math.pi)
    model = NavierStokesModel(grid, IdealGas(), Transport(0.1, 0.0, 0.1))
    rho = np.ones(shape)
    y = model.conserved(rho, np.zeros((grid.ndim,) + shape), rho)
    model.transforms.reset_counts()
    model.rhs(y)
    assert model.transforms.counts == {"forward": forward, "inverse": inverse}
    assert model.fft_count() == {"forward": forward, "inverse": inverse}


def test_small_amplitude_run_follows_the_exact_linear_modes():
    """docs/theory/laws.md#linear-modes with k_eff = k: the reference is the linearized
    Navier-Stokes-Fourier."""
    grid = inthydro.Grid((16,), 2 * math.pi)
    params = LINEAR_PARAMS
    model = NavierStokesModel(grid, *linear_fluid())
    k, amp = 3, 1e-6
    a = amp * np.array([1.0, 0.3, -0.5])
    got = run_mode_1d(model, k, a, 0.005, 200)
    pred = linear.evolve(float(k), 1.0, a, **params)
    assert np.max(np.abs(got - pred)) <= 1e-5 * amp


def _taylor_green(n, dealias, t_end=1.0, dt=0.005):
    case = resolve({"grid": {"shape": [n, n]}, "model": {"equations": "navier-stokes",
                                                         "dealias": dealias},
                    "fluid": {"viscosity": 0.02, "conductivity": 0.03},
                    "initial": {"type": "taylor_green", "amplitude": 0.387, "pressure": 1.0},
                    "time": {"t_end": t_end, "dt": dt}})
    run = build(case)
    return run.simulation.advance(run.state, 0.0, t_end)[0]


@pytest.mark.parametrize("dealias", [False, True])
def test_reference_converges_spectrally_in_n(dealias):
    """Nonlinear 2D Taylor-Green (Mach 0.3): the error against N = 64, read at the coarse grid's
    points, falls faster than any power of N — the order measured over each doubling of N grows
    (an algebraic method of order p would show p every time).  Orders measured: plain 8.2, 14.4;
    dealiased 6.6, 9.2 (the 2/3 rule keeps fewer modes)."""
    fine = _taylor_green(64, dealias)
    err = np.array([np.abs(_taylor_green(n, dealias) - fine[:, ::64 // n, ::64 // n]).max()
                    for n in (8, 16, 32)])
    order = np.log2(err[:-1] / err[1:])
    assert order[1] > 1.3 * order[0] > 1.3 * 6, order


def test_dealiased_and_plain_runs_agree_on_resolved_flow():
    """At N = 48 Taylor-Green keeps its energy far below the 2/3 cut-off: the 2/3 rule changes
    the solution by no more than the N = 32 resolution error (≈1e-9 of U)."""
    plain, dealiased = _taylor_green(48, False), _taylor_green(48, True)
    diff = np.abs(plain - dealiased).max()
    assert 1e-13 < diff <= 1e-8  # the mask acts, and only on what the flow does not hold


@pytest.mark.parametrize("shape", [(64,), (64, 48), (8, 6, 6)])
@pytest.mark.parametrize("tr", [Transport(0.05, 0.02, 0.08), Transport(0.05, 0.02, 0.0),
                                Transport(0.0, 0.0, 0.08), Transport()],
                         ids=["viscous, conducting", "viscous", "conducting", "inviscid"])
def test_every_transport_combination_meets_the_pair_form_and_the_mass_balance(shape, tr, rng):
    """Batches of equal size share a workspace (in 2D, ∇v with d² = 4 fields and the tendency
    with d + 2 = 4): no combination may let one overwrite the other.  ∂ρ/∂t is −∇·j by numpy's
    FFT, and (where the grid resolves the state's products: 1D, 2D) the whole tendency equals
    the pair form with f̂ = 1."""
    grid = inthydro.Grid(shape, (2 * math.pi,) * len(shape))
    eos = IdealGas(1.0, 1.4)
    ns = NavierStokesModel(grid, eos, tr)
    X = grid.mesh(sparse=False)
    rho = 1.0 + 0.1 * np.sin(X[0]) * np.cos(X[-1])
    v = np.stack([0.3 * np.cos(X[0] + a) * np.sin(X[-1]) for a in range(len(shape))])
    T = 1.0 + 0.1 * np.cos(X[0] + X[-1])
    y = ns.conserved(rho, v, T)
    got = ns.rhs(y)
    div = 0.0
    for a, n in enumerate(shape):
        k = np.fft.fftfreq(n, 1.0 / n).reshape([n if b == a else 1 for b in range(len(shape))])
        div = div + np.fft.ifftn(1j * k * np.fft.fftn(y[1 + a])).real
    assert np.abs(got[0] + div).max() <= 1e-13
    if len(shape) == 3:
        return
    integral = IntegralModel(inthydro.Interpolant(grid, inthydro.kernel("spectral", 1.0)), eos, tr)
    np.testing.assert_allclose(integral.rhs(y), got, rtol=0, atol=1e-12 * np.abs(got).max())
