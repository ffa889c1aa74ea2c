"""The exponential integrators (inthydro.exponential, docs/theory/stepping.md#stiff-stepping): φ
functions against closed forms and the augmented-matrix exponential, the linear part against each
model's own rhs linearized, linear modes exact at steps far beyond RK4's limit, the measured order
on a nonlinear run and at stiff steps where RK4 is unstable, conservation to round-off, the CFL step
from advection alone."""
import math

import numpy as np
import pytest
from scipy.linalg import expm

from inthydro import Grid, Interpolant, kernel
from inthydro.exponential import (TABLEAUS, MeanStateLinearization, ladder, phi_functions,
                                  split_equation)
from inthydro.fluid import IdealGas, Transport
from inthydro.integrators.registry import scheme
from inthydro.models.integral import IntegralModel
from inthydro.models.linear import evolve_with, longitudinal_matrix
from inthydro.models.navier_stokes import NavierStokesModel
from inthydro.simulation import RunFailure, Simulation

TRANSPORT = Transport(0.05, 0.02, 0.07)
GAS = IdealGas(1.0, 1.4)


def _model(name, grid, isothermal=None, transport=TRANSPORT):
    if name == "navier-stokes":
        return NavierStokesModel(grid, GAS, transport, isothermal=isothermal)
    interp = Interpolant(grid, kernel("gaussian", 0.2), quadrature="continuum")
    return IntegralModel(interp, GAS, transport, isothermal=isothermal)


def _phi(k, z):
    """φ_k(z) from its definition, by the series where the closed form cancels."""
    if abs(z) < 1.0:
        return sum(z ** j / math.factorial(j + k) for j in range(40))
    out = np.exp(z)
    for j in range(k):
        out = (out - 1.0 / math.factorial(j)) / z
    return out


def test_phi_functions_of_numbers_and_of_matrices():
    z = np.array([0.0, 1e-9, 1e-3j, 0.3 + 0.2j, -5.0, 7j, -300 + 40j, 20.0])
    got = phi_functions(z[:, None, None], 3)
    # e^z has relative condition number |z|: allow ten ulps of it
    allowed = 1e-15 * np.maximum(1.0, np.abs(z))
    for k in range(4):
        exact = np.array([_phi(k, x) for x in z])
        assert np.all(np.abs(got[k][:, 0, 0] - exact) <= allowed * np.abs(exact)), k
    # matrices, a Jordan block among them: the top row of exp([[A, 1, 0, 0], [0, 0, 1, 0],
    # [0, 0, 0, 1], [0, 0, 0, 0]]) is (e^A, φ1(A), φ2(A), φ3(A)) (Sidje 1998, Thm 1)
    rng = np.random.default_rng(3)
    A = np.stack([rng.standard_normal((3, 3)) * 4 + 1j * rng.standard_normal((3, 3)) * 9,
                  np.array([[-2.0, 1.0, 0.0], [0.0, -2.0, 1.0], [0.0, 0.0, -2.0]]),
                  1e-7 * rng.standard_normal((3, 3))])
    got = phi_functions(A, 3)
    for i, a in enumerate(A):
        W = np.zeros((12, 12), dtype=complex)
        W[:3, :3] = a
        for b in range(3):
            W[3 * b:3 * b + 3, 3 * b + 3:3 * b + 6] = np.eye(3)
        top = expm(W)[:3]
        for k in range(4):
            np.testing.assert_allclose(got[k][i], top[:, 3 * k:3 * k + 3], rtol=0,
                                       atol=2e-13 * np.abs(top[:, 3 * k:3 * k + 3]).max())


@pytest.mark.parametrize("name,isothermal", [("gaussian", None), ("navier-stokes", None),
                                             ("gaussian", 0.8), ("navier-stokes", 0.8)])
def test_the_linear_part_is_the_models_rhs_linearized_about_a_moving_state(name, isothermal):
    """L ŷ against central differences of the model's rhs about a uniform state with a mean flow,
    for a random perturbation of every mode: the transverse rate, the longitudinal block and the
    advection −i m·v0 are the model's own."""
    grid = Grid((12, 10), (2 * np.pi, 5.0))
    model = _model(name, grid, isothermal)
    rho0, v0, T0 = 1.1, np.array([0.3, -0.2]), 0.8
    ones = np.ones(grid.shape)
    base = model.conserved(rho0 * ones, v0[:, None, None] * ones, T0 * ones)
    lin = MeanStateLinearization.of_state(model, base)
    assert lin.rho0 == pytest.approx(rho0, rel=1e-15) and lin.T0 == pytest.approx(T0, rel=1e-14)
    dy = model.project(np.random.default_rng(1).standard_normal(base.shape))
    eps = 1e-5
    jv = (model.rhs(base + eps * dy) - model.rhs(base - eps * dy)) / (2 * eps)
    F = model.transforms
    Ly = F.inverse(lin.apply(lin.matrix, F.forward(dy)))
    assert np.abs(Ly - jv).max() <= 1e-8 * np.abs(jv).max()


def _run(model, integrator, y, t_end, dt):
    return Simulation(model, integrator, dt=dt).advance(y, 0.0, t_end)[0]


@pytest.mark.parametrize("name", ["gaussian", "navier-stokes"])
def test_an_advected_shear_wave_is_exact_far_beyond_rk4s_limit(name):
    """Isothermal, ``v = (U0, ε sin kx)`` is an exact solution of both models:
    ``v_y = ε e^{λ⊥ t} sin(k (x − U0 t))`` with ``λ⊥ = −η k_eff²/ρ0`` and, for the integral model,
    the advection at ``k_eff`` too.  Every nonlinear term vanishes, so ETDRK4 and IF-RK4 are
    exact to round-off in 3 steps each 40 times RK4's stable step; the mean flow is in L."""
    grid = Grid((16, 8), (2 * np.pi, 2.0))
    model = _model(name, grid, isothermal=1.0, transport=Transport(0.3, 0.1, 0.0))
    X = grid.mesh()[0] + 0 * grid.mesh()[1]
    U0, eps, k = 0.7, 1e-3, 3
    kx = model.wavevectors[0][k, 0]
    y0 = model.conserved(np.ones(grid.shape), np.stack([U0 + 0 * X, eps * np.sin(k * X)]), None)
    limit = Simulation(model, "rk4", cfl=1.0).dt_limit(y0)
    t_end = 120 * limit
    decay = math.exp(-0.3 * kx ** 2 * t_end)
    exact = eps * decay * np.imag(np.exp(1j * (k * X - kx * U0 * t_end)))
    for integrator in ("etdrk4", "if-rk4"):
        y = _run(model, integrator, y0, t_end, t_end / 3)
        np.testing.assert_allclose(y[2], exact, rtol=0, atol=1e-15)
        np.testing.assert_allclose(y[:2], y0[:2], rtol=0, atol=1e-15)
    with np.errstate(all="ignore"):
        rk4 = _run(model, "rk4", y0, t_end, t_end / 3)
    assert not np.abs(rk4[2] - exact).max() < 1e-3 * eps


@pytest.mark.parametrize("name", ["gaussian", "navier-stokes"])
def test_a_sound_and_heat_mode_is_exact_far_beyond_rk4s_limit(name):
    """With energy, a longitudinal mode ``(δρ, δv_∥, δT) e^{ikx}`` in a mean flow U0, amplitude ±ε:
    the odd part of the two runs is the linear evolution ``e^{−i k_eff U0 t} exp(M t) a``
    (docs/theory/laws.md#linear-modes, :func:`inthydro.models.linear.longitudinal_matrix` at
    ``k_eff``), the nonlinear terms' share ``O(ε³)`` (1e-18 at ε = 1e-6); ETDRK4 gets it to the
    round-off of the state in 4 steps, each more than 10 times RK4's stable step."""
    grid = Grid((32, 8), (2 * np.pi, 2.0))
    model = _model(name, grid)
    X = grid.mesh()[0] + 0 * grid.mesh()[1]
    U0, eps, k = 0.4, 1e-6, 2
    kx = float(model.wavevectors[0][k, 0])
    amp = np.array([1.0, 0.5 - 0.3j, 0.2j])
    waves = [np.real(a * np.exp(1j * k * X)) for a in amp]

    def start(sign):
        return model.conserved(1.0 + sign * eps * waves[0],
                               np.stack([U0 + sign * eps * waves[1], 0 * X]),
                               1.0 + sign * eps * waves[2])

    t_end = 8.0
    assert t_end / 4 > 10 * Simulation(model, "rk4", cfl=1.0).dt_limit(start(1))
    odd = []
    for sign in (1, -1):
        rho, v, T = model.primitives(_run(model, "etdrk4", start(sign), t_end, t_end / 4))
        odd.append(np.stack([rho - 1.0, v[0] - U0, v[1], T - 1.0]))
    odd = 0.5 * (odd[0] - odd[1])
    M = longitudinal_matrix(kx, rho0=1.0, T0=1.0, gas_constant=1.0, gamma=1.4, viscosity=0.05,
                            bulk_viscosity=0.02, conductivity=0.07)
    a = np.exp(-1j * kx * U0 * t_end) * evolve_with(M, t_end, eps * amp)
    exact = [np.real(c * np.exp(1j * k * X)) for c in a]
    for got, want in zip(odd[[0, 1, 3]], exact):
        np.testing.assert_allclose(got, want, rtol=0, atol=2e-15)
    np.testing.assert_allclose(odd[2], 0.0, rtol=0, atol=1e-18)
    assert np.abs(exact[0]).max() > 0.1 * eps          # the mode is still there to be got right


def _taylor_green(model, U=0.387, v0=(0.0, 0.0)):
    X, Y = model.grid.mesh()
    v = np.stack([U * np.sin(X) * np.cos(Y) + v0[0], -U * np.cos(X) * np.sin(Y) + v0[1]])
    p = 1.0 + U ** 2 / 4 * (np.cos(2 * X) + np.cos(2 * Y))
    return model.project(model.conserved(1.0 + 0.1 * np.cos(X + Y), v, p / (1.0 + 0.1 * np.cos(X + Y))))


@pytest.fixture(scope="module")
def taylor_green_run():
    """The model, start and RK4 at Δt = 0.5/400 of the order test."""
    grid = Grid((16, 16), (2 * np.pi, 2 * np.pi))
    interp = Interpolant(grid, kernel("exponential", 0.3), quadrature="continuum")
    model = IntegralModel(interp, IdealGas(1.0, 5 / 3), Transport(0.02, 0.01, 0.03))
    y0 = _taylor_green(model)
    return model, y0, _run(model, "rk4", y0, 0.5, 0.5 / 400)


@pytest.mark.parametrize("integrator", list(TABLEAUS))
def test_fourth_order_on_a_nonlinear_taylor_green_run(integrator, taylor_green_run):
    """The Taylor–Green vortex at Mach 0.3 with a density wave, integral model: the error at
    t = 0.5 against RK4 at 1/400 of it falls as Δt⁴ (both are fourth order)."""
    model, y0, reference = taylor_green_run
    steps = np.array([6, 12, 24, 48])
    errors = [np.abs(_run(model, integrator, y0, 0.5, 0.5 / n) - reference).max() for n in steps]
    slope = -np.polyfit(np.log(steps), np.log(errors), 1)[0]
    assert slope == pytest.approx(4.0, abs=0.15), errors


#: the stiff order test's run: to t = 0.4 in 4 … 32 steps, 33 down to 4 times RK4's CFL step
STIFF_T, STIFF_STEPS = 0.4, np.array([4, 8, 16, 32])
#: the order fitted there, as measured (±0.15 asserted; docs/theory/stepping.md#stiff-stepping)
STIFF_ORDER = {"etdrk4": 3.68, "if-rk4": 3.65}


@pytest.fixture(scope="module")
def stiff_run():
    """The Navier–Stokes reference at 32², η = κ = 0.5, γ = 5/3, on a smooth random flow
    (Fourier amplitudes ∝ e^{−(k/3)²}, |v| ≤ 0.3, ρ and T within 10 % of 1); RK4's CFL step
    there (cfl = 1: the viscous rate's), and RK4 to STIFF_T at a quarter of it as the reference
    (its error, from a run at half its step, 3.5e-13: 2e-4 of the smallest error measured)."""
    n = 32
    grid = Grid((n, n), (2 * np.pi, 2 * np.pi))
    model = NavierStokesModel(grid, IdealGas(1.0, 5 / 3), Transport(0.5, 0.0, 0.5))
    rng = np.random.default_rng(7)
    k = np.sqrt(sum(a * a for a in np.meshgrid(*[np.fft.fftfreq(n, 1 / n)] * 2, indexing="ij")))

    def smooth():
        c = rng.standard_normal(k.shape) + 1j * rng.standard_normal(k.shape)
        c *= np.exp(-(k / 3) ** 2)
        c[0, 0] = 0.0
        f = np.fft.ifft2(c).real
        return f / np.abs(f).max()

    y0 = model.project(model.conserved(1.0 + 0.1 * smooth(), 0.3 * np.stack([smooth(), smooth()]),
                                       1.0 + 0.1 * smooth()))
    rk4_step = Simulation(model, "rk4", cfl=1.0).dt_limit(y0)
    reference = _run(model, "rk4", y0, STIFF_T, STIFF_T / math.ceil(STIFF_T / (0.25 * rk4_step)))
    return model, y0, rk4_step, reference


@pytest.mark.parametrize("integrator", list(TABLEAUS))
def test_the_order_in_the_stiff_regime_where_rk4_is_unstable(integrator, stiff_run):
    """Steps of 4 to 33 times RK4's CFL step on a flow whose harmonics reach the stiff modes:
    RK4 at the shortest of them leaves the physical states; ETDRK4 and IF-RK4 converge, with
    more than a fifth of their error at the longest step (measured 37 % and 71 %) in the modes
    where RK4's amplification |R(hλ)| exceeds 1, and a fitted order of 3.68 (ETDRK4) and 3.65
    (IF-RK4), ±0.15, the order per halving rising as h falls.

    The band: both are fourth order once h|λ| is small on every mode that carries error (the
    Taylor–Green test above). Where it is not, ETDRK4 (Cox & Matthews) meets the stiff order
    conditions of Hochbruck & Ostermann (SIAM J. Numer. Anal. 43, 1069, 2005; Acta Numer. 19,
    209, 2010, Ex. 2.19) only in weakened form: for parabolic problems, order 2 in the worst
    case. Lawson's IF-RK4 meets none of them and keeps its order only for regular data, such as
    smooth periodic ones (Hochbruck, Leibold & Ostermann, Numer. Math. 145, 553, 2020). With
    smooth periodic data the loss is partial and goes as the stiff modes' share of the error
    does. So the band lies below 4, which would mean that no error sits in stiff modes (no
    stiff regime), and above 3: steppers of order 2 or 3 put in their place (ETDRK2,
    Lawson–Heun, Cox & Matthews' ETDRK3) fail it; ±0.15 as in the Taylor–Green test."""
    model, y0, rk4_step, reference = stiff_run
    h = STIFF_T / STIFF_STEPS
    assert h.min() >= 4 * rk4_step and h.max() <= 33 * rk4_step
    with np.errstate(all="ignore"), pytest.raises(RunFailure, match="non-physical state"):
        _run(model, "rk4", y0, STIFF_T, h.min())
    errors = [_run(model, integrator, y0, STIFF_T, dt) - reference for dt in h]
    # the modes where RK4 at the longest step is unstable: |R(z)| > 1 for an eigenvalue z of hL
    op = MeanStateLinearization.of_state(model, y0).generator()
    z = h.max() * np.concatenate([np.linalg.eigvals(np.moveaxis(op.block, (0, 1), (-2, -1))),
                                  op.scalar[..., None]], axis=-1)
    unstable = np.abs(1 + z + z ** 2 / 2 + z ** 3 / 6 + z ** 4 / 24).max(axis=-1) > 1
    energy = np.sum(np.abs(model.transforms.forward(errors[0])) ** 2, axis=0)
    energy[:, 1:-1] *= 2                               # the half spectrum's conjugate modes
    assert energy[unstable].sum() > 0.2 * energy.sum()
    sizes = np.array([np.abs(e).max() for e in errors])
    slope = -np.polyfit(np.log(STIFF_STEPS), np.log(sizes), 1)[0]
    assert slope == pytest.approx(STIFF_ORDER[integrator], abs=0.15), sizes
    local = np.log2(sizes[:-1] / sizes[1:])
    assert local[-1] > local[0], local


@pytest.mark.parametrize("name", ["gaussian", "navier-stokes"])
def test_conservation_to_round_off_with_a_mean_flow(name):
    grid = Grid((16, 16), (2 * np.pi, 2 * np.pi))
    model = _model(name, grid)
    y = _taylor_green(model, v0=(0.3, -0.1))
    totals0 = model.totals(y)
    step = scheme("etdrk4")(split_equation(model), 0.2)
    for _ in range(20):
        y = step(y)
    scale = np.abs(y).reshape(y.shape[0], -1).sum(axis=1) * grid.cell_volume
    assert np.all(np.abs(model.totals(y) - totals0) / scale <= 1e-14)


def test_the_cfl_step_comes_from_advection_alone():
    """A low-Re Taylor–Green vortex on the reference at 64²: RK4's step is the viscous one; the
    exponential step is ``cfl / ((max|v − v0| + max|c − c0|) k_max)`` on the ladder (the
    density is uniform, so ν and χ are those of the mean state: no diffusive limit), the same
    with a mean flow."""
    grid = Grid((64, 64), (2 * np.pi, 2 * np.pi))
    model = NavierStokesModel(grid, GAS, Transport(0.1, 0.0, 0.1))
    for v0 in ((0.0, 0.0), (0.5, 0.2)):
        X, Y = grid.mesh()
        U = 0.3
        v = np.stack([U * np.sin(X) * np.cos(Y) + v0[0], -U * np.cos(X) * np.sin(Y) + v0[1]])
        y = model.conserved(np.ones(grid.shape), v, 1.0 + U ** 2 / 4 * (np.cos(2 * X) + np.cos(2 * Y)))
        rk4 = Simulation(model, "rk4", cfl=0.5)
        rates = model.rates(y)
        assert rk4.dt_limit(y) == 0.5 / rates["viscous"]
        etd = Simulation(model, "etdrk4", cfl=0.5)
        rho, v, T = model.primitives(y)
        speed = np.sqrt((v[0] - v0[0]) ** 2 + (v[1] - v0[1]) ** 2).max()
        c = GAS.sound_speed(rho, T)
        # the mean state: the uniform one with the same totals of ρ, j, e (ρ0 = 1)
        T0 = (np.mean(y[3]) - 0.5 * (v0[0] ** 2 + v0[1] ** 2)) / GAS.cv
        c0 = GAS.sound_speed(1.0, T0)
        expected = 0.5 / ((speed + np.abs(c - c0).max()) * model.max_wavenumber)
        assert etd.dt_limit(y) == pytest.approx(ladder(expected), rel=1e-12)
        assert etd.dt_limit(y) > 10 * rk4.dt_limit(y)


def test_ladder_rounds_down_by_at_most_an_eighth_octave():
    for limit in (1e-3, 0.0173, 1.0, 2.0, 77.7):
        assert limit * 2 ** (-1 / 8) < ladder(limit) <= limit
        assert math.log2(ladder(limit)) * 8 == pytest.approx(round(math.log2(ladder(limit)) * 8),
                                                             abs=1e-9)


def test_a_cli_run_with_etdrk4_restarts_and_agrees_with_an_uninterrupted_one(tmp_path):
    from test_restart import _assert_same_run, _run as run

    etd = ["--set", "time.integrator=etdrk4"]
    whole, part = tmp_path / "whole.nc", tmp_path / "part.nc"
    assert run("--out", str(whole), "--set", "time.t_end=0.8", *etd) == 0
    assert run("--out", str(part), "--set", "time.t_end=0.4", *etd) == 0
    assert run("--restart", str(part), "--set", "time.t_end=0.8", *etd) == 0
    _assert_same_run(whole, part)
    # the integrator is kept: continued without repeating its --set, refused when changed
    assert run("--restart", str(part), "--set", "time.t_end=1.2", "--set", "time.integrator=rk4") == 2
    assert run("--restart", str(part), "--set", "time.t_end=1.2") == 0
    import netCDF4
    with netCDF4.Dataset(part) as ds:
        assert ds.time_integrator == "etdrk4" and ds.time_t_end == 1.2


def test_an_exponential_integrator_refuses_fluctuations():
    grid = Grid((8, 8), (1.0, 1.0))
    with pytest.raises(ValueError, match="^integrator='etdrk4': a deterministic integrator cannot"):
        Simulation(_model("navier-stokes", grid), "etdrk4", cfl=0.5, noise=object())


@pytest.mark.parametrize("name,isothermal,shape", [("gaussian", None, (8, 6)),
                                                   ("navier-stokes", 0.8, (8, 6)),
                                                   ("navier-stokes", None, (6, 5, 4)),
                                                   ("gaussian", 0.8, (6, 5, 4))])
def test_the_compact_operators_are_the_exponentials_of_the_full_matrix(name, isothermal, shape):
    """Per mode, φ_0(hL) ŷ through the mode basis and the r×r block equals scipy's expm of the
    full n×n matrix L (assembled with the projector 1 − m̂ m̂ᵀ, not the frame) on ŷ, and the
    assembled full φ_k equal the compact ones, to round-off; the step size h/2 doubled to h
    equals h made directly.  2D and 3D (the frame m̂, e_1, e_2), a mean flow, both models."""
    grid = Grid(shape, (2 * np.pi, 5.0, 3.0)[:len(shape)])
    model = _model(name, grid, isothermal)
    v0 = np.array([0.3, -0.2, 0.1])[:len(shape)]
    lin = MeanStateLinearization(model, 1.1, v0, 0.8)
    F = model.transforms
    yhat = F.forward(model.project(np.random.default_rng(2).standard_normal(
        (model.state.size,) + grid.shape)))
    h = 0.7
    compact = lin.operators(h, 3)
    got = lin.apply_operator(compact[0], yhat)
    L = lin.matrix
    for index in np.ndindex(*lin.spectral_shape):
        want = expm(h * L[(...,) + index]) @ yhat[(...,) + index]
        np.testing.assert_allclose(got[(...,) + index], want, rtol=0,
                                   atol=1e-14 * np.abs(yhat).max())
    for op, full in zip(compact, lin.functions(h, 3)):
        np.testing.assert_allclose(lin.apply_operator(op, yhat), lin.apply(full, yhat), rtol=0,
                                   atol=1e-14 * np.abs(yhat).max())
    np.testing.assert_allclose(lin.apply_operator(lin.generator(), yhat), lin.apply(L, yhat),
                               rtol=0, atol=1e-14 * np.abs(lin.apply(L, yhat)).max())
    doubled = lin.operators_at({h / 2: 1, h: 3})[h]
    for a, b in zip(doubled, compact):
        np.testing.assert_allclose(a.block, b.block, rtol=0, atol=1e-14 * np.abs(b.block).max())
        np.testing.assert_allclose(a.scalar, b.scalar, rtol=0, atol=1e-14)


@pytest.mark.parametrize("name", ["gaussian", "navier-stokes"])
def test_a_step_transforms_as_its_docstring_says_and_never_reuses_a_returned_state(name):
    """Per step 5n forward and 4n inverse field transforms beside the model's own in four rhs
    evaluations (exponential_stages' doc); a returned state is a new array that later steps (of
    any step size, which share the stages' arrays) leave alone, and sharing changes nothing."""
    grid = Grid((16, 16), (2 * np.pi, 2 * np.pi))
    model = _model(name, grid)
    y0 = _taylor_green(model)
    equation = split_equation(model)
    step, other = (scheme("etdrk4")(equation, h) for h in (0.05, 0.02))
    step.prepare(y0)
    F, n = model.transforms, model.state.size
    own = model.fft_count()
    F.reset_counts()
    y1 = step(y0)
    assert F.counts == {"forward": 5 * n + 4 * own["forward"], "inverse": 4 * n + 4 * own["inverse"]}
    kept = y1.copy()
    y2 = other(y1)
    y3 = step(y2)
    assert y1 is not y2 and y3 is not y2 and np.array_equal(y1, kept)
    alone = scheme("etdrk4")(split_equation(model), 0.05)
    alone.prepare(y0)                        # the same linearization (y2's mean is y0's ± ulps)
    np.testing.assert_array_equal(alone(y2), y3)


def test_the_coefficients_held_are_within_the_memory_estimate_and_the_cache_keeps_two_sizes():
    """What a step holds (operators, and the equation's shared stage arrays and change of basis)
    is below :func:`memory_per_mode`, which the case's memory check counts; a run with landing
    steps keeps the coefficients of two step sizes at most, the run's own among them."""
    from inthydro.exponential import memory_per_mode

    grid = Grid((16, 12, 10), (2 * np.pi,) * 3)
    model = _model("navier-stokes", grid)
    X, Y, Z = (a + np.zeros(grid.shape) for a in grid.mesh())
    y0 = model.conserved(1.0 + 0.01 * np.cos(X), np.stack([0.1 * np.sin(Y), 0 * X, 0 * X]),
                         1.0 + 0 * X)
    sim = Simulation(model, "etdrk4", dt=0.03)
    y, _ = sim.advance(y0, 0.0, 0.1)        # steps 0.03, 0.03, then 0.02 twice (rest split)
    y, _ = sim.advance(y, 0.1, 0.27)        # 0.03 ×4, then 0.025 twice: a third size
    assert scheme("etdrk4").kept_steps == 2
    assert sorted(sim._steps) == pytest.approx([0.025, 0.03], rel=1e-12)   # 0.02 went
    step = sim._steps[0.03]
    split = sim.equation.linear
    lin = split.linearization(y)                  # the one made on the first step
    buffers = split.buffers(lin, [], [])
    held = (step.nbytes + lin.nbytes
            + sum(a.nbytes for v in buffers.values()
                  for a in (v.values() if isinstance(v, dict) else [v])))
    per_mode, per_point = memory_per_mode(3, True, "etdrk4", 1)
    modes = np.prod(lin.spectral_shape)
    assert (per_mode * modes + per_point * grid.size) / 3 < held
    assert held <= per_mode * modes + per_point * grid.size
