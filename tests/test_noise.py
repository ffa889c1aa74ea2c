"""Random fluxes and stochastic integrators (docs/theory/fluctuations.md#fluctuations): the discrete
fluctuation–dissipation balance at every k, conservation to round-off, reproducibility by seed,
exact restart, and the equilibrium velocity structure factor."""
import numpy as np
import pytest
import xarray as xr

from inthydro import Grid, Interpolant, kernel
from inthydro.cli import main
from inthydro.fluctuations.noise import RandomFluxes
from inthydro.fluctuations.stream import generator
from inthydro.fluid import IdealGas, PowerLaw, Transport
from inthydro.models.integral import IntegralModel
from inthydro.models.navier_stokes import NavierStokesModel
from inthydro.simulation import Simulation
from inthydro.integrators import Equation
from inthydro.tableaus import RK3_BETAS

RHO0, T0, R, GAMMA = 1.2, 0.9, 1.0, 1.4
ETA, ZETA, KAPPA, KB = 0.05, 0.02, 0.07, 1e-3
CV = R / (GAMMA - 1.0)
MODELS = ["exponential", "gaussian", "wendland-c4", "navier-stokes"]


def _model(name, grid, transport=None, isothermal=None):
    eos = IdealGas(R, GAMMA)
    transport = transport or Transport(ETA, ZETA, KAPPA)
    if name == "navier-stokes":
        return NavierStokesModel(grid, eos, transport, isothermal=isothermal)
    return IntegralModel(Interpolant(grid, kernel(name, 0.5)), eos, transport,
                         isothermal=isothermal)


def _wavevectors(name, grid):
    """The model's effective wavevector ``m(k)``, from the closed forms: ``k`` (0 at the Nyquist
    entry of an even axis) for the reference, ``k f̂(|k|)`` for the integral model
    (docs/theory/laws.md#linear-modes)."""
    ks = [np.broadcast_to(k, grid.spectral_shape)
          for k in grid.broadcast(grid.derivative_wavenumbers())]
    fhat = 1.0 if name == "navier-stokes" else kernel(name, 0.5).fhat(grid.kmag, grid.ndim)
    return np.stack([k * fhat for k in ks])


def _drift_matrix(m, eta=ETA, zeta=ZETA, kappa=KAPPA):
    """``L(k)`` of the linearized fluctuating equations in ``(ρ, v_a, T)`` for one mode
    (ideal gas, ``k → m``): the closed form that the balance is checked against."""
    d = len(m)
    n = d + 2
    L = np.zeros((n, n), complex)
    L[0, 1:d + 1] = -1j * RHO0 * m
    L[1:d + 1, 0] = -1j * m * R * T0 / RHO0
    L[1:d + 1, 1:d + 1] = -(eta * (m @ m) * np.eye(d) + (eta / 3 + zeta) * np.outer(m, m)) / RHO0
    L[1:d + 1, d + 1] = -1j * m * R
    L[d + 1, 1:d + 1] = -1j * T0 * R * m / CV
    L[d + 1, d + 1] = -kappa * (m @ m) / (RHO0 * CV)
    return L


def _uniform(model):
    g = model.grid
    return model.conserved(np.full(g.shape, RHO0), np.zeros((g.ndim,) + g.shape), np.full(g.shape, T0))


def _to_primitive_rates(response):
    """Conserved-variable rates at ``v = 0`` as rates of ``(ρ, v, T)`` (ideal gas)."""
    d = response.shape[0] - 2
    out = np.empty_like(response)
    out[0] = response[0]
    out[1:d + 1] = response[1:d + 1] / RHO0
    out[d + 1] = (response[d + 1] - CV * T0 * response[0]) / (RHO0 * CV)
    return out


def _spectra(fields):
    return np.fft.rfftn(fields, axes=tuple(range(1, fields.ndim)))


@pytest.mark.parametrize("name", MODELS)
def test_noise_balances_the_linear_dissipation_at_every_k(name):
    """``L C + C L† = −ΔV B B†`` at every k of a 16² grid, C the equilibrium covariance
    ``diag(ρ0 k_B T0/c_T², k_B T0/ρ0, k_B T0/ρ0, k_B T0²/(ρ0 c_v))``, B the model's noise
    operator applied to unit noise at one cell; L is the closed form with ``k → m(k)``,
    itself checked against the model's own rhs linearized by central differences."""
    grid = Grid((16, 16))
    model = _model(name, grid)
    d, n = grid.ndim, grid.ndim + 2
    y0 = _uniform(model)
    np.testing.assert_allclose(model.rhs(y0), 0.0, atol=1e-14)
    # the model's drift, column by column: a small primitive perturbation at one cell
    eps = 1e-6
    directions = np.zeros((n, n))
    directions[0] = [1.0] + [0.0] * d + [CV * T0]          # δρ = 1 (δe = c_v T0)
    for a in range(d):
        directions[1 + a, 1 + a] = RHO0                      # δv_a = 1
    directions[d + 1, d + 1] = RHO0 * CV                     # δT = 1
    drift = []
    for c in range(n):
        dy = np.zeros_like(y0)
        dy[:, 0, 0] = eps * directions[c]
        drift.append(_spectra(_to_primitive_rates((model.rhs(y0 + dy) - model.rhs(y0 - dy)) / (2 * eps))))
    # the noise: unit noise in one component at one cell
    fluxes = RandomFluxes(model, KB)
    assert fluxes.components == d * (d + 1) // 2 + d
    noise = []
    for c in range(fluxes.components):
        z = np.zeros((fluxes.components,) + grid.shape)
        z[c, 0, 0] = 1.0
        noise.append(_spectra(_to_primitive_rates(fluxes.tendency(y0, z))))
    drift, noise = np.stack(drift, axis=1), np.stack(noise, axis=1)      # (n, cols, *spectral)
    assert np.abs(noise[0]).max() == 0.0                                  # no noise in mass
    C = np.diag([RHO0 * KB * T0 / (R * T0)] + [KB * T0 / RHO0] * d + [KB * T0**2 / (RHO0 * CV)])
    m_all = _wavevectors(name, grid)
    nyquist = np.zeros(grid.spectral_shape, bool)
    for a, N in enumerate(grid.shape):
        index = [slice(None)] * d
        index[a] = N // 2
        nyquist[tuple(index)] = True
    checked = 0
    for idx in np.ndindex(grid.spectral_shape):
        B = noise[(slice(None), slice(None)) + idx]
        L_model = drift[(slice(None), slice(None)) + idx]
        if nyquist[idx]:     # modes the model does not evolve: no drift, no noise
            assert np.abs(B).max() < 1e-15 and np.abs(L_model).max() < 1e-8
            continue
        L = _drift_matrix(m_all[(slice(None),) + idx])
        np.testing.assert_allclose(L_model, L, rtol=0, atol=2e-8 * max(1.0, np.abs(L).max()))
        balance = L @ C + C @ L.conj().T
        noise_cov = grid.cell_volume * B @ B.conj().T
        np.testing.assert_allclose(balance, -noise_cov, rtol=0,
                                   atol=1e-13 * max(np.abs(balance).max(), KB * 1e-3))
        checked += 1
    assert checked == 16 * 9 - (16 + 9 - 1)


def test_the_isothermal_noise_has_no_heat_current_and_balances_the_viscous_drift():
    """``model.energy = false``: the stress only (d(d+1)/2 normals per cell), and at every k
    ``−(L_vv + L_vv†) k_B T0/ρ0 = ΔV B B†`` for the velocity block."""
    grid = Grid((16, 16))
    for name in ("gaussian", "navier-stokes"):
        model = _model(name, grid, isothermal=T0)
        fluxes = RandomFluxes(model, KB)
        assert fluxes.components == 3
        y0 = _uniform(model)
        noise = []
        for c in range(3):
            z = np.zeros((3,) + grid.shape)
            z[c, 0, 0] = 1.0
            tend = fluxes.tendency(y0, z)
            assert tend.shape == (3,) + grid.shape and np.abs(tend[0]).max() == 0.0
            noise.append(_spectra(tend[1:] / RHO0))
        noise = np.stack(noise, axis=1)
        m_all = _wavevectors(name, grid)
        for idx in [(1, 0), (0, 3), (5, 2), (11, 7), (15, 1)]:
            m = m_all[(slice(None),) + idx]
            Lvv = -(ETA * (m @ m) * np.eye(2) + (ETA / 3 + ZETA) * np.outer(m, m)) / RHO0
            B = noise[(slice(None), slice(None)) + idx]
            np.testing.assert_allclose(-(Lvv + Lvv.T) * KB * T0 / RHO0,
                                       grid.cell_volume * B @ B.conj().T, atol=1e-17)


def _state_dependent():
    return Transport(PowerLaw(ETA, 0.5, 0.7), PowerLaw(ZETA, 1.0, 0.0), PowerLaw(KAPPA, 0.0, 0.5))


@pytest.mark.parametrize("name", ["exponential", "navier-stokes"])
def test_fluctuating_nonlinear_run_conserves_mass_momentum_and_energy(name):
    """Strong noise on a nonlinear wave, state-dependent η, ζ, κ, 40 RK3 steps: the totals of
    ρ, j and e move by round-off only."""
    grid = Grid((16, 16))
    model = _model(name, grid, transport=_state_dependent())
    x, y = grid.mesh()
    rho = RHO0 * (1 + 0.1 * np.sin(x) * np.cos(y))
    v = np.stack([0.2 * np.sin(y) + 0 * x, 0.1 * np.cos(x) + 0 * y])
    state = model.project(model.conserved(rho, v, T0 * (1 + 0.05 * np.cos(x + y))))
    equation = Equation(model.rhs, RandomFluxes(model, 1e-2), generator(3))
    sim = Simulation(model, "rk3-stochastic", dt=2e-3, noise=equation)
    totals0 = model.totals(state)
    out, steps = sim.advance(state, 0.0, 0.08)
    assert steps == 40
    still, _ = Simulation(model, "ssp-rk3", dt=2e-3).advance(state, 0.0, 0.08)
    assert np.abs(out[1:] - still[1:]).max() > 1e-3          # the noise acts on j and e
    scale = model.totals(np.abs(state))
    assert np.all(np.abs(model.totals(out) - totals0) <= 1e-14 * scale.max())


def test_rk3_noise_weights_give_one_sample_of_variance_and_cancel_the_second():
    """The stage weights (1/6, 1/6, 2/3) of SSP-RK3 put weight 1 on W_A and 0 on W_B."""
    b1, b2, b3 = RK3_BETAS
    assert b1 / 6 + b2 / 6 + 2 * b3 / 3 == pytest.approx(0.0, abs=1e-15)
    assert (b1, b2, b3) == pytest.approx(((2 * 2**0.5 + 3**0.5) / 5, (-4 * 2**0.5 + 3 * 3**0.5) / 5,
                                          (2**0.5 - 2 * 3**0.5) / 10))


def test_deterministic_and_stochastic_integrators_refuse_the_other_kind_of_run():
    grid = Grid((8, 8))
    model = _model("gaussian", grid)
    equation = Equation(model.rhs, RandomFluxes(model, KB), generator(0))
    with pytest.raises(ValueError, match="^integrator='rk4': a deterministic integrator cannot"):
        Simulation(model, "rk4", dt=0.01, noise=equation)
    with pytest.raises(ValueError, match="^integrator='euler-maruyama': a stochastic integrator needs"):
        Simulation(model, "euler-maruyama", dt=0.01)
    with pytest.raises(ValueError, match="^boltzmann=0: must be a finite number > 0"):
        RandomFluxes(model, 0)


CASE = """[grid]
shape = [12, 12]
[kernel]
name = "gaussian"
r0 = 0.5
[fluid]
viscosity = 0.05
bulk_viscosity = 0.02
conductivity = 0.07
[initial]
type = "sound_wave"
amplitude = 0.01
[time]
t_end = 0.2
dt = 0.01
integrator = "{integrator}"
[output]
every = 0.05
[fluctuations]
enabled = true
boltzmann = 1e-3
seed = {seed}
"""


def _case(tmp_path, integrator="rk3-stochastic", seed=7):
    path = tmp_path / f"{integrator}_{seed}.toml"
    path.write_text(CASE.format(integrator=integrator, seed=seed))
    return str(path)


def _fields(path):
    with xr.open_dataset(path) as ds:
        return {name: ds[name].values for name in ("rho", "vx", "vy", "T", "e")}, ds.random_state.values


@pytest.mark.parametrize("integrator", ["rk3-stochastic", "euler-maruyama"])
def test_the_same_seed_gives_the_same_run_bit_for_bit(tmp_path, integrator):
    case = _case(tmp_path, integrator)
    other = _case(tmp_path, integrator, seed=8)
    for out, path in (("a.nc", case), ("b.nc", case), ("c.nc", other)):
        assert main(["run", path, "--quiet", "--out", str(tmp_path / out)]) == 0
    (a, sa), (b, sb), (c, _) = (_fields(tmp_path / f) for f in ("a.nc", "b.nc", "c.nc"))
    for name in a:
        np.testing.assert_array_equal(a[name], b[name])
    assert list(sa) == list(sb) and len(set(sa)) == len(sa)     # one new state per frame
    assert np.abs(a["vx"][-1] - c["vx"][-1]).max() > 1e-4      # another seed, another run


def test_a_restart_continues_the_same_random_stream(tmp_path):
    """Stopped at t = 0.1 and restarted to 0.2, the run equals the uninterrupted one to 1e-15."""
    case = _case(tmp_path)
    whole, part = tmp_path / "whole.nc", tmp_path / "part.nc"
    assert main(["run", case, "--quiet", "--out", str(whole)]) == 0
    assert main(["run", case, "--quiet", "--out", str(part), "--set", "time.t_end=0.1"]) == 0
    assert main(["run", case, "--quiet", "--restart", str(part)]) == 0
    (a, sa), (b, sb) = _fields(whole), _fields(part)
    assert list(sa) == list(sb)
    for name in a:
        scale = np.abs(a[name]).max()
        assert np.abs(a[name] - b[name]).max() <= 1e-15 * scale, name


def test_fluctuations_keys_are_checked(tmp_path, capsys):
    case = _case(tmp_path)
    assert main(["run", case, "--quiet", "--set", "fluctuations.boltzmann=-1"]) == 2
    assert "fluctuations.boltzmann=-1.0: must be > 0" in capsys.readouterr().err
    assert main(["run", case, "--quiet", "--set", "fluctuations.seed=-3"]) == 2
    assert "fluctuations.seed=-3: must be an integer >= 0" in capsys.readouterr().err
    assert main(["run", case, "--quiet", "--set", "time.integrator=rk4"]) == 2
    assert "time.integrator='rk4': a deterministic integrator cannot" in capsys.readouterr().err
    assert main(["run", case, "--quiet", "--set", "fluctuations.enabled=false"]) == 2
    assert "time.integrator='rk3-stochastic': a stochastic integrator needs" in capsys.readouterr().err


def _linear_deficit(m, t, transport):
    """``Σ_a [e^{Lt} C e^{L†t}]_{v_a v_a} / Σ_a C_{v_a v_a}``: the fraction of the equilibrium
    ``⟨|v̂|²⟩`` that a mode started at rest still lacks at time ``t`` under the closed-form
    linear drift ``L(m)`` (:func:`_drift_matrix`, with ``transport``'s η, ζ, κ), C the
    equilibrium covariance (per unit k_B)."""
    from scipy.linalg import expm

    L = _drift_matrix(m, transport.viscosity, transport.bulk_viscosity, transport.conductivity)
    d = len(m)
    C = np.diag([RHO0 / (R * T0)] + [T0 / RHO0] * d + [T0**2 / (RHO0 * CV)])
    E = expm(L * t)
    D = (E @ C @ E.conj().T).real
    return np.trace(D[1:d + 1, 1:d + 1]) / np.trace(C[1:d + 1, 1:d + 1])


def test_equilibrium_velocity_structure_factor_is_flat_at_kT_over_rho():
    """A 32² integral model (Gaussian kernel, r0 = 0.25) started at rest — uniform ρ0, T0, no
    fluctuation — and run with RK3 for 4 time units: ``S_vv(k) = ΔV ⟨|v̂|²⟩/N`` at the last
    frame equals ``k_B T0/ρ0`` within 3σ on the low-|k| (< 8) and high-|k| (≥ 8, where
    f̂ ≤ 0.37) shells, σ = S/√n for n independent modes (|v̂|² of a complex normal mode is
    exponential: its spread is its mean).  Only the modes that the closed-form linear drift says
    have relaxed count: those that still lack less than 1 % of their equilibrium ⟨|v̂|²⟩ at
    t = 4 (≤ 0.2σ of either shell); there every bit of the velocity variance was put in by the
    noise and taken out by the dissipation in the run, so a noise variance off by ×1.56 or
    ×0.64 moves the expected S by 4.8σ or more (when the test was written, ×0.64 read z = −4.1
    to −5.2 in the low shell and −6.0, −6.2 in the high one for seeds 11–14, ×1.56 z ≥ +6.4)."""
    grid = Grid((32, 32))
    heavy = Transport(1.0, 1.0, 1.0)
    model = IntegralModel(Interpolant(grid, kernel("gaussian", 0.25)), IdealGas(R, GAMMA), heavy)
    kB, dV, t_end = 1e-6, grid.cell_volume, 4.0
    rng = generator(11)
    equation = Equation(model.rhs, RandomFluxes(model, kB), rng)
    out, _ = Simulation(model, "rk3-stochastic", dt=0.02, noise=equation).advance(
        _uniform(model), 0.0, t_end)
    _, v, _ = model.primitives(out)
    vhat = _spectra(v - v.mean(axis=(1, 2), keepdims=True))
    S = dV * np.abs(vhat) ** 2 / grid.size                        # (2, 32, 17)
    kx, ky = np.meshgrid(np.arange(17), np.fft.fftfreq(32, 1 / 32))
    independent = (kx > 0) & (kx < 16) & (np.abs(ky) < 16)       # one of each ±k pair, no Nyquist
    kmag = np.hypot(kx, ky)
    fhat = kernel("gaussian", 0.25).fhat(kmag, 2)
    relaxed = np.zeros_like(independent)
    for i, j in zip(*np.nonzero(independent)):
        m = np.array([kx[i, j], ky[i, j]]) * fhat[i, j]
        relaxed[i, j] = _linear_deficit(m, t_end, heavy) < 0.01
    expected = kB * T0 / RHO0
    for shell, least in ((kmag < 8, 80), (kmag >= 8, 150)):
        modes = independent & relaxed & shell
        samples = S[:, modes].ravel()
        assert modes.sum() >= least, modes.sum()
        sigma = expected / np.sqrt(samples.size)
        assert abs(samples.mean() - expected) < 3 * sigma, (samples.mean() / expected, samples.size)


@pytest.mark.parametrize("name", ["gaussian", "gaussian-dealiased", "navier-stokes"])
@pytest.mark.parametrize("transport", ["constant", "state-dependent", "no heat"])
@pytest.mark.parametrize("isothermal", [None, T0])
def test_the_random_fluxes_folded_into_the_rhs_equal_the_two_apart(name, transport, isothermal):
    """``model.rhs(y, random=(Σ, Q))`` — the random fluxes folded into one evaluation, which the
    steppers use — is ``rhs(y) + random_flux_tendency(v, Σ, Q)`` to round-off, for a van der
    Waals fluid on a nonlinear state; and the integral model's evaluation takes the documented
    ``d(d+1)/2 + d`` forward and ``1`` inverse transforms more with constant coefficients (I·Σ
    in the viscous force's transform), ``d + 1`` with state-dependent ones (fewer without heat
    current), the reference's none more."""
    from inthydro.fluid import VanDerWaals

    grid = Grid((16, 12))
    tr = {"constant": Transport(ETA, ZETA, KAPPA), "state-dependent": _state_dependent(),
          "no heat": Transport(ETA, ZETA, 0.0)}[transport]
    eos = VanDerWaals(R, GAMMA, 0.1, 0.1)
    if name == "navier-stokes":
        model = NavierStokesModel(grid, eos, tr, isothermal=isothermal)
    else:
        interp = Interpolant(grid, kernel("gaussian", 0.5), dealias=name.endswith("dealiased"))
        model = IntegralModel(interp, eos, tr, isothermal=isothermal)
    x, y = grid.mesh()
    state = model.project(model.conserved(RHO0 * (1 + 0.1 * np.sin(x) * np.cos(y)),
                                          np.stack([0.2 * np.sin(y) + 0 * x, 0.1 * np.cos(x) + 0 * y]),
                                          T0 * (1 + 0.05 * np.cos(x + y))))
    fluxes = RandomFluxes(model, 1e-2)
    z = fluxes.sample(generator(5))
    v, stress, heat = fluxes.fluxes(state, z)
    assert (heat is None) == (isothermal is not None or transport == "no heat")
    apart = model.rhs(state) + model.random_flux_tendency(v, stress, heat)
    F = model.transforms
    F.reset_counts()
    folded = model.rhs(state, random=(stress, heat))
    assert np.abs(folded - apart).max() <= 1e-14 * np.abs(apart).max()
    deterministic = model.fft_count()
    if name == "navier-stokes":
        assert F.counts == deterministic
    else:
        d, heat_fields = 2, heat is not None
        folded = transport != "state-dependent"
        more = {"forward": d * (d + 1) // 2 + d * heat_fields,
                "inverse": d * (not folded) + heat_fields}
        expected = {k: deterministic[k] + more[k] for k in more}
        assert F.counts == expected == model.fft_count(random=True)
    # the stepper's increment is the folded evaluation, and the two apart for another drift
    equation = Equation(model.rhs, fluxes, generator(0))
    dt = 1e-3
    np.testing.assert_allclose(equation.increment(state, z, dt),
                               dt * model.rhs(state) + np.sqrt(dt) * fluxes.tendency(state, z),
                               rtol=0, atol=1e-14 * np.abs(apart).max())
    other = Equation(lambda s: 2.0 * model.rhs(s), fluxes, generator(0))
    np.testing.assert_allclose(other.increment(state, z, dt),
                               2 * dt * model.rhs(state) + np.sqrt(dt) * fluxes.tendency(state, z),
                               rtol=1e-13, atol=0)
