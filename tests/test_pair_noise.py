"""The paper's pair noise, Eqs. 42–44, on the lattice (inthydro.fluctuations.pairs,
docs/theory/fluctuations.md#fluctuations): conservation to round-off, the closed-form per-mode
covariance against the implementation at every k, the nearest-neighbour limit in closed form, a
run's S_vv against the Lyapunov prediction, and the case key."""
import numpy as np
import pytest
import xarray as xr

from inthydro import Grid, Interpolant, kernel
from inthydro.cli import main
from inthydro.fluctuations.modes import LinearFluctuations
from inthydro.fluctuations.pairs import (PairFluxes, pair_count, pair_noise_covariance,
                                         stationary_covariance, structure_ratios)
from inthydro.fluctuations.stream import generator
from inthydro.fluid import IdealGas, PowerLaw, Transport
from inthydro.models.integral import IntegralModel
from inthydro.simulation import Simulation
from inthydro.integrators import Equation

RHO0, T0, R, GAMMA, KB = 1.2, 0.9, 1.0, 1.4, 1e-3
CV = R / (GAMMA - 1.0)


def _model(grid, name, r0, transport=None, weight="volume", isothermal=None):
    interp = Interpolant(grid, kernel(name, r0), quadrature="lattice", weight=weight)
    return IntegralModel(interp, IdealGas(R, GAMMA), transport or Transport(0.05, 0.02, 0.07),
                         isothermal=isothermal)


def _uniform(model):
    g = model.grid
    return model.conserved(np.full(g.shape, RHO0), np.zeros((g.ndim,) + g.shape), np.full(g.shape, T0))


def _spectra(fields):
    return np.fft.rfftn(fields, axes=tuple(range(1, fields.ndim)))


CLOSED_FORM = {
    "gaussian, 12x10 anisotropic": ((12, 10), (2 * np.pi, 5.0), "gaussian", 0.6, "volume", None),
    "wendland-c4, 12x10, isothermal": ((12, 10), (2 * np.pi, 5.0), "wendland-c4", 1.5, "volume", T0),
    "exponential, 9x8, Eq. 29 weight": ((9, 8), (2 * np.pi, 2 * np.pi), "exponential", 0.2, "eq29", None),
}


@pytest.mark.parametrize("case", list(CLOSED_FORM))
def test_the_closed_form_covariance_is_the_implementations_at_every_k(case):
    """``ΔV B B†`` of the implementation's response to unit noise in one pair at a time (the
    pairs of one cell: every cell's are its translates) equals ``Q(k)`` of
    :func:`pair_noise_covariance`, built from the lattice sum ``Σ_s w² (1 − cos k·s) ê ê`` by a
    transform, at every k, to round-off."""
    shape, length, name, r0, weight, isothermal = CLOSED_FORM[case]
    grid = Grid(shape, length)
    model = _model(grid, name, r0, weight=weight, isothermal=isothermal)
    modes = LinearFluctuations(model, KB, RHO0, T0)
    fluxes = PairFluxes(model, KB)
    assert fluxes.components == (5 if isothermal is None else 3)
    assert len(fluxes.offsets) == pair_count(grid, model.interp.kernel)
    y0 = _uniform(model)
    Jinv = np.linalg.inv(modes.jacobian)
    columns = []
    z = np.zeros((len(fluxes.offsets), fluxes.components) + grid.shape)
    for o in range(len(fluxes.offsets)):
        for c in range(fluxes.components):
            z[o, c, 0, 0] = 1.0
            response = fluxes.tendency(y0, z)
            z[o, c, 0, 0] = 0.0
            assert np.abs(model.totals(response)).max() <= 1e-15 * np.abs(response).max()
            columns.append(_spectra(np.tensordot(Jinv, response, axes=1)))
    B = np.moveaxis(np.stack(columns, axis=1), (0, 1), (-2, -1))
    noise = grid.cell_volume * B @ np.conj(np.swapaxes(B, -1, -2))
    Q = pair_noise_covariance(modes)
    assert np.abs(Q).max() > 0 and not Q[..., 0, :].any()          # no noise in mass
    np.testing.assert_allclose(noise, Q, rtol=0, atol=1e-13 * np.abs(Q).max())


def test_nearest_neighbours_give_half_the_equilibrium_at_small_k():
    """Wendland C4 with support 1.2 Δx reaches the 2d nearest neighbours only. Along an axis
    ``m = 2w sin(kΔx)`` and ``P = 2w² (1 − cos kΔx)``, so the pair noise is exactly
    ``1/(2 cos²(kΔx/2))`` times what the balance needs, in every block, and the static
    covariance is that multiple of the equilibrium one: ½ as k → 0, never 1."""
    grid = Grid((16, 16))
    dx = grid.spacing[0]
    model = _model(grid, "wendland-c4", 1.2 * dx)
    assert len(PairFluxes(model, KB).offsets) == 2
    modes = LinearFluctuations(model, KB, RHO0, T0)
    S = stationary_covariance(modes, pair_noise_covariance(modes))
    for m in range(1, 8):
        k = 2 * np.pi * m / grid.length[0]
        expected = modes.covariance / (2 * np.cos(k * dx / 2) ** 2)
        for idx in ((m, 0), (0, m)):                  # k along y, then along x
            np.testing.assert_allclose(S[idx], expected, rtol=1e-12, atol=1e-12 * KB)


def test_fluctuating_nonlinear_pair_run_conserves_mass_momentum_and_energy():
    """Strong pair noise on a nonlinear wave, state-dependent η, ζ, κ, 20 RK3 steps: the totals
    of ρ, j and e move by round-off only, and the noise does act."""
    grid = Grid((16, 16))
    transport = Transport(PowerLaw(0.05, 0.5, 0.7), PowerLaw(0.02, 1.0, 0.0), PowerLaw(0.07, 0.0, 0.5))
    model = _model(grid, "gaussian", 1.5 * grid.spacing[0], transport=transport)
    x, y = grid.mesh()
    rho = RHO0 * (1 + 0.1 * np.sin(x) * np.cos(y))
    v = np.stack([0.2 * np.sin(y) + 0 * x, 0.1 * np.cos(x) + 0 * y])
    state = model.project(model.conserved(rho, v, T0 * (1 + 0.05 * np.cos(x + y))))
    equation = Equation(model.rhs, PairFluxes(model, 1e-2), generator(3))
    out, steps = Simulation(model, "rk3-stochastic", dt=2e-3, noise=equation).advance(state, 0.0, 0.04)
    assert steps == 20
    still, _ = Simulation(model, "ssp-rk3", dt=2e-3).advance(state, 0.0, 0.04)
    assert np.abs(out[1:] - still[1:]).max() > 1e-3
    scale = model.totals(np.abs(state))
    assert np.all(np.abs(model.totals(out) - model.totals(state)) <= 1e-14 * scale.max())


def test_a_pair_noise_run_has_the_predicted_velocity_structure_factor():
    """16², Wendland C4 at r0 = 2Δx (lattice), RK3 at Δt = 0.02, started from an equilibrium
    sample, 4 time units of transient (the slowest mode relaxes at 0.73), then 6 frames 2 apart:
    ``Σ ΔV |v̂|²/N`` over the modes of a low-|k| and a high-|k| shell equals the Lyapunov
    prediction ``Σ tr S_vv`` within 3σ (σ² = Σ tr S_vv² for complex Gaussian modes) and differs
    from the equilibrium ``2 k_B T0/ρ0`` per mode by more than 10σ, low below, high above."""
    grid = Grid((16, 16))
    dV = grid.cell_volume
    model = _model(grid, "wendland-c4", 2 * grid.spacing[0], transport=Transport(1.0, 1.0, 1.0))
    kB = 1e-6
    modes = LinearFluctuations(model, kB, RHO0, T0)
    S = stationary_covariance(modes, pair_noise_covariance(modes))[..., 1:3, 1:3]
    rng = generator(1)
    rho = RHO0 + np.sqrt(RHO0 * kB * T0 / (R * T0 * dV)) * rng.standard_normal(grid.shape)
    v = np.sqrt(kB * T0 / (RHO0 * dV)) * rng.standard_normal((2,) + grid.shape)
    T = T0 + np.sqrt(kB * T0**2 / (RHO0 * CV * dV)) * rng.standard_normal(grid.shape)
    y = model.project(model.conserved(rho, v, T))
    sim = Simulation(model, "rk3-stochastic", dt=0.02,
                     noise=Equation(model.rhs, PairFluxes(model, kB), rng))
    y, _ = sim.advance(y, 0.0, 4.0)
    frames = []
    for n in range(6):
        y, _ = sim.advance(y, 4.0 + 2 * n, 6.0 + 2 * n)
        frames.append(dV * np.abs(_spectra(model.primitives(y)[1])) ** 2 / grid.size)
    power = np.sum(frames, axis=(0, 1))
    ky, kx = np.fft.fftfreq(16, 1 / 16)[:, None], np.arange(9)[None, :]
    independent = ((kx > 0) | (ky > 0)) & (kx < 8) & (np.abs(ky) < 8) & modes.evolved
    kmag = np.hypot(kx, ky)
    trace = np.trace(S, axis1=-2, axis2=-1).real
    trace2 = np.einsum("...ab,...ba->...", S, S).real
    equilibrium = 2 * kB * T0 / RHO0
    for shell, sign in ((independent & (kmag < 3.5), -1), (independent & (kmag >= 6), +1)):
        measured = power[shell].sum()
        predicted = len(frames) * trace[shell].sum()
        ratio = predicted / (len(frames) * equilibrium * shell.sum())
        assert ratio == pytest.approx(0.506 if sign < 0 else 5.02, abs=0.005)   # docs/theory/fluctuations.md#fluctuations
        sigma = np.sqrt(len(frames) * trace2[shell].sum())
        assert abs(measured - predicted) < 3 * sigma, (measured / predicted, shell.sum())
        assert sign * (measured - len(frames) * equilibrium * shell.sum()) > 10 * sigma


CASE = """[grid]
shape = [8, 8]
[kernel]
name = "wendland-c4"
r0 = 1.6
quadrature = "lattice"
[fluid]
viscosity = 0.05
conductivity = 0.07
[initial]
type = "uniform"
[time]
t_end = 0.05
dt = 0.01
integrator = "rk3-stochastic"
[fluctuations]
enabled = true
boltzmann = 1e-3
noise = "pair"
"""


def test_the_noise_key_runs_pairs_on_the_lattice_and_refuses_them_elsewhere(tmp_path, capsys):
    path = tmp_path / "pair.toml"
    path.write_text(CASE)
    out = tmp_path / "pair.nc"
    assert main(["run", str(path), "--quiet", "--out", str(out)]) == 0
    with xr.open_dataset(out) as ds:
        assert ds.attrs["fluctuations_noise"] == "pair"
        assert np.abs(ds.vx.values[-1]).max() > 0
    capsys.readouterr()
    for override in ("kernel.quadrature=continuum", "model.equations=navier-stokes"):
        assert main(["run", str(path), "--quiet", "--out", str(tmp_path / "x.nc"), "--set", override]) == 2
        err = capsys.readouterr().err
        assert "fluctuations.noise='pair': the paper's pair noise (Eqs. 42-44) needs" in err
        assert len(err.strip().splitlines()) == 1
    assert main(["run", str(path), "--quiet", "--set", "fluctuations.noise=pairs"]) == 2
    assert "fluctuations.noise='pairs'" in capsys.readouterr().err
    # the exact update's statistics are those of the balanced noise, not the pairs': refused
    assert main(["run", str(path), "--quiet", "--out", str(tmp_path / "x.nc"),
                 "--set", "time.integrator=ornstein-uhlenbeck"]) == 2
    err = capsys.readouterr().err
    assert "fluctuations.noise='pair': time.integrator='ornstein-uhlenbeck' updates" in err
    assert len(err.strip().splitlines()) == 1 and not (tmp_path / "x.nc").exists()


def test_the_pairs_per_cell_of_the_docs():
    """docs/theory/fluctuations.md#fluctuations's pair counts on 32² (L = 2π): Wendland C4 at 2Δx,
    gaussian at 2Δx, exponential at Δx and 2Δx (cut at 20.7 r0, where e^{−r/r0} = 1e-9)."""
    grid = Grid((32, 32))
    dx = grid.spacing[0]
    counts = [pair_count(grid, kernel(name, q * dx)) for name, q in
              (("wendland-c4", 2), ("gaussian", 2), ("exponential", 1), ("exponential", 2))]
    assert counts == [4, 162, 676, 2704]
    assert kernel("exponential", 1.0).truncation(2, 1e-9) == pytest.approx(20.7, abs=0.05)


def test_the_first_shell_factors_of_the_docs():
    """docs/theory/fluctuations.md#fluctuations's table (``pair_structure_table``) is too cold in
    its first shell (|k| = 1 ± ½ on 32²) by the factors ``S_eq/S`` the text prints: 2.6 to 67 in vv,
    2.8 to 76 in ρρ, 2.7 to 72 in TT over its six (kernel, r0/Δx), the least at Wendland C4 at 2Δx,
    the most at the gaussian at 4Δx."""
    cases = [("exponential", 2), ("exponential", 4), ("gaussian", 2), ("gaussian", 4),
             ("wendland-c4", 2), ("wendland-c4", 4)]
    factors = {case: {key: 1 / values[0] for key, values in
                      structure_ratios(*case, shells=(1,)).items()} for case in cases}
    for key, (low, high) in {"v": ("2.6", "67"), "rho": ("2.8", "76"), "T": ("2.7", "72")}.items():
        column = [factors[case][key] for case in cases]
        assert f"{min(column):.1f}" == low and f"{max(column):.0f}" == high, (key, column)
        assert min(column) == factors[("wendland-c4", 2)][key]
        assert max(column) == factors[("gaussian", 4)][key]
