"""The per-mode linearization (inthydro.models.linear, with the covariances of
inthydro.fluctuations.modes) against each model's own right-hand side and random fluxes: the
drift read off ``rhs`` by central differences, the noise covariance from unit noise at one
cell, at every k of a 12×10 grid, for the integral model (continuum and lattice quadratures, ideal gas and van der Waals, isothermal)
and the reference; and that it is one linearization, under the covariances, the exponential
integrators and the closed forms alike."""
import numpy as np
import pytest

from inthydro import Grid, Interpolant, kernel
from inthydro.fluctuations.modes import LinearFluctuations
from inthydro.fluctuations.noise import RandomFluxes
from inthydro.fluid import IdealGas, LinearEOS, Transport, VanDerWaals
from inthydro.models.integral import IntegralModel
from inthydro.models.navier_stokes import NavierStokesModel

RHO0, T0, KB = 1.1, 0.8, 1e-3
TRANSPORT = Transport(0.05, 0.02, 0.07)
VDW = VanDerWaals(1.0, 1.4, a=0.3, b=0.2)

CASES = {
    "gaussian, ideal gas": ("gaussian", "continuum", IdealGas(1.0, 1.4), None),
    "exponential lattice, ideal gas": ("exponential", "lattice", IdealGas(1.0, 5 / 3), None),
    "wendland-c4, van der Waals": ("wendland-c4", "continuum", VDW, None),
    "navier-stokes, van der Waals": ("navier-stokes", None, VDW, None),
    "gaussian, linear EOS with energy": ("gaussian", "continuum", LinearEOS(1.0, 2.0), None),
    "gaussian, isothermal van der Waals": ("gaussian", "continuum", VDW, T0),
    "navier-stokes, isothermal": ("navier-stokes", None, IdealGas(1.0, 1.4), T0),
}


def _model(name, quadrature, eos, isothermal, grid):
    if name == "navier-stokes":
        return NavierStokesModel(grid, eos, TRANSPORT, isothermal=isothermal)
    interp = Interpolant(grid, kernel(name, 0.9), quadrature=quadrature)
    return IntegralModel(interp, eos, TRANSPORT, isothermal=isothermal)


def _spectra(fields):
    return np.fft.rfftn(fields, axes=tuple(range(1, fields.ndim)))


@pytest.mark.parametrize("case", list(CASES))
def test_drift_and_noise_are_the_models_own_at_every_k(case):
    grid = Grid((12, 10), (2 * np.pi, 5.0))
    model = _model(*CASES[case], grid)
    modes = LinearFluctuations(model, KB, RHO0, T0)
    n, J = modes.size, modes.jacobian
    y0 = model.conserved(np.full(grid.shape, RHO0), np.zeros((2,) + grid.shape), np.full(grid.shape, T0))
    np.testing.assert_allclose(model.rhs(y0), 0.0, atol=1e-13)
    # J is ∂(ρ, j, e)/∂(ρ, v, T): check it against the model's own conserved()
    eps = 1e-6
    for c in range(n):
        x = np.zeros(n)
        x[c] = eps
        hi = model.conserved(np.full((1, 1), RHO0 + x[0]), np.array(x[1:3]).reshape(2, 1, 1),
                             np.full((1, 1), T0 + (x[3] if n == 4 else 0.0)))
        lo = model.conserved(np.full((1, 1), RHO0 - x[0]), -np.array(x[1:3]).reshape(2, 1, 1),
                             np.full((1, 1), T0 - (x[3] if n == 4 else 0.0)))
        np.testing.assert_allclose((hi - lo)[:, 0, 0] / (2 * eps), J[:, c], rtol=1e-8, atol=1e-9)
    Jinv = np.linalg.inv(J)
    # the model's drift, one primitive direction at one cell at a time
    columns = []
    for c in range(n):
        dy = np.zeros_like(y0)
        dy[:, 0, 0] = eps * J[:, c]
        rate = (model.rhs(y0 + dy) - model.rhs(y0 - dy)) / (2 * eps)
        columns.append(_spectra(np.tensordot(Jinv, rate, axes=1)))
    measured = np.moveaxis(np.stack(columns, axis=1), (0, 1), (-2, -1))     # (..., n, n)
    L = modes.drift()
    scale = np.abs(L).max()
    np.testing.assert_allclose(measured, L, rtol=0, atol=3e-8 * scale)
    assert not L[~modes.evolved].any()
    # the model's noise: ΔV B B† (primitive amplitudes) is Q = −(L C + C L†) at every k
    fluxes = RandomFluxes(model, KB)
    columns = []
    for c in range(fluxes.components):
        z = np.zeros((fluxes.components,) + grid.shape)
        z[c, 0, 0] = 1.0
        columns.append(_spectra(np.tensordot(Jinv, fluxes.tendency(y0, z), axes=1)))
    B = np.moveaxis(np.stack(columns, axis=1), (0, 1), (-2, -1))
    noise = grid.cell_volume * B @ np.conj(np.swapaxes(B, -1, -2))
    Q = modes.noise_covariance(L)
    np.testing.assert_allclose(noise, Q, rtol=0, atol=1e-12 * np.abs(Q).max())
    assert np.abs(Q).max() > 0


def test_the_equilibrium_covariance_is_thermodynamics():
    """C = diag(ρ0 k_B T0/(∂P/∂ρ)_T, k_B T0/ρ0, k_B T0/ρ0, k_B T0²/(ρ0 c_v)) for van der Waals
    by hand: (∂P/∂ρ)_T = RT/(1−bρ)² − 2aρ, c_v = R/(γ−1)."""
    model = _model("gaussian", "continuum", VDW, None, Grid((8, 8)))
    modes = LinearFluctuations(model, KB, RHO0, T0)
    cT2 = T0 / (1 - 0.2 * RHO0) ** 2 - 2 * 0.3 * RHO0
    expected = [RHO0 * KB * T0 / cT2, KB * T0 / RHO0, KB * T0 / RHO0, KB * T0**2 / (RHO0 * 2.5)]
    np.testing.assert_allclose(np.diag(modes.covariance), expected, rtol=1e-14)
    assert modes.variables == ("rho", "vx", "vy", "T")
    with pytest.raises(ValueError, match=r"^\(dP/drho\)_T=-.*must be > 0"):
        LinearFluctuations(_model("gaussian", "continuum", VanDerWaals(1.0, 1.4, a=3.0), None,
                                  Grid((8, 8))), KB, 1.0, 0.5)


@pytest.mark.parametrize("case", list(CASES))
def test_one_linearization_under_covariances_exponential_integrators_and_closed_forms(case):
    """The drift is written once (models.linear.mode_drift): LinearFluctuations is the model's
    Linearization plus k_B (same drift, Jacobian and modes, bit for bit; only C scales with k_B);
    the exponential integrators' longitudinal block and transverse rate are the Linearization's (no
    k_B there at all); the closed forms of docs/theory/laws.md#linear-modes are its drift of one
    mode along m̂; its drift along m̂ has that block and the shear rate on the perpendicular
    velocity."""
    from inthydro.exponential import MeanStateLinearization
    from inthydro.models import linear
    grid = Grid((6, 5), (2 * np.pi, 5.0))
    model = _model(*CASES[case], grid)
    lin = linear.Linearization(model, RHO0, T0)
    assert not hasattr(lin, "boltzmann") and not hasattr(lin, "covariance")
    modes = LinearFluctuations(model, KB, RHO0, T0)
    assert isinstance(modes, linear.Linearization)
    np.testing.assert_array_equal(modes.drift(), lin.drift())
    np.testing.assert_array_equal(modes.jacobian, lin.jacobian)
    np.testing.assert_array_equal(modes.evolved, lin.evolved)
    np.testing.assert_array_equal(LinearFluctuations(model, 2 * KB, RHO0, T0).covariance,
                                  2 * modes.covariance)
    np.testing.assert_array_equal(lin.jacobian_at(np.zeros(model.ndim)), lin.jacobian)
    exp = MeanStateLinearization(model, RHO0, np.zeros(model.ndim), T0)
    length = np.sqrt(np.sum(lin.wavevectors ** 2, axis=0))
    np.testing.assert_array_equal(exp.longitudinal, lin.longitudinal(length))
    np.testing.assert_array_equal(exp.transverse, lin.transverse(length))
    k = 1.7
    along = np.zeros(model.ndim)
    along[0] = k
    L = lin.drift(along)
    r = 3 if model.energy else 2
    idx = [0, 1] + ([model.ndim + 1] if model.energy else [])
    np.testing.assert_array_equal(L[np.ix_(idx, idx)], lin.longitudinal(k))
    assert L[2, 2] == lin.transverse(k) == linear.transverse_rate(k, RHO0, TRANSPORT.viscosity)
    eos = model.eos
    if model.energy:
        closed = linear.eos_longitudinal_matrix(k, eos, RHO0, T0, TRANSPORT.viscosity,
                                                TRANSPORT.bulk_viscosity, TRANSPORT.conductivity)
        if type(eos) is IdealGas:       # (VanDerWaals is one too, with a, b)
            np.testing.assert_array_equal(
                closed, linear.longitudinal_matrix(k, RHO0, T0, eos.gas_constant, eos.gamma,
                                                   TRANSPORT.viscosity, TRANSPORT.bulk_viscosity,
                                                   TRANSPORT.conductivity))
    else:
        closed = linear.isothermal_matrix(k, RHO0, float(eos.dP_drho(RHO0, T0)),
                                          TRANSPORT.viscosity, TRANSPORT.bulk_viscosity)
    assert closed.shape == (r, r)
    np.testing.assert_array_equal(closed, lin.longitudinal(k))
