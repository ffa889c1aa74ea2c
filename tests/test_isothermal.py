"""The barotropic laws of particle codes (Tait, linear) and the isothermal model (no energy
equation) in both models: pair form against flux form, shared transforms against the direct
form, the documented FFT counts, conservation to round-off, and the exact linear modes."""
import math

import numpy as np
import pytest

import inthydro
from inthydro.fluid import IdealGas, LinearEOS, PowerLaw, Tait, Transport, VanDerWaals
from inthydro.models import linear
from inthydro.models.integral import BatchLayout, IntegralModel
from inthydro.models.navier_stokes import NavierStokesModel
from inthydro.integrators import classic_rk4

from helpers import assert_conserved, smooth_state
from reference_integral import DirectIntegralModel

TAIT = Tait(rest_density=1.0, sound_speed=1.3, exponent=7.0, background_pressure=0.2,
            heat_capacity=1.5)
LINEAR = LinearEOS(rest_density=1.0, sound_speed=1.3, background_pressure=0.1, heat_capacity=1.5)
VDW = VanDerWaals(1.0, 1.4, a=0.3, b=0.2)
#: (equation of state, fixed temperature or None for the energy equation)
FLUIDS = {"tait": (TAIT, None), "linear": (LINEAR, None), "tait isothermal": (TAIT, 1.0),
          "linear isothermal": (LINEAR, 1.0), "ideal isothermal": (IdealGas(1.0, 1.4), 1.1),
          "vdw isothermal": (VDW, 1.1)}
TRANSPORT = {
    "T^0.7": Transport(0.05, 0.02, 0.08, 0.7, 1.1),
    "own laws": Transport(PowerLaw(0.05, 0.5, 0.7), PowerLaw(0.02, -0.3, 1.2, 1.1, 0.9),
                          PowerLaw(0.08, 1.0, 0.4)),
    "inviscid": Transport(),
}


def _state(model, rho, v, T):
    return model.conserved(rho, v, T)


@pytest.mark.parametrize("fluid", FLUIDS)
@pytest.mark.parametrize("tr", ["T^0.7", "own laws"])
def test_pair_form_with_the_delta_kernel_meets_the_flux_form(fluid, tr):
    """f̂ ≡ 1: the integral laws in pair form and the navier-stokes flux form agree to round-off
    on a grid that resolves the state's products (Tait's (ρ/ρ0)^7 is not a short product: 96²)."""
    eos, T0 = FLUIDS[fluid]
    grid = inthydro.Grid((96, 96) if eos is TAIT else (64, 64), 2 * math.pi)
    ns = NavierStokesModel(grid, eos, TRANSPORT[tr], isothermal=T0)
    integral = IntegralModel(inthydro.Interpolant(grid, inthydro.kernel("spectral", 1.0)), eos,
                             TRANSPORT[tr], isothermal=T0)
    y = smooth_state(ns)
    assert y.shape[0] == (3 if T0 else 4)
    want = ns.rhs(y)
    assert np.abs(integral.rhs(y) - want).max() <= 1e-12 * np.abs(want).max()


@pytest.mark.parametrize("shape", [(16,), (16, 12), (8, 10, 7)])
@pytest.mark.parametrize("fluid", FLUIDS)
@pytest.mark.parametrize("tr", TRANSPORT)
def test_shared_transforms_give_the_direct_right_hand_side(shape, fluid, tr, rng):
    """g = c0² ρ + const from ρ̂ and ĵ (and g_offset I·v), Tait's g less its constant, the
    folded isothermal term, η and ζ held at T0: the one-call-per-gradient form to round-off."""
    eos, T0 = FLUIDS[fluid]
    grid = inthydro.Grid(shape, (2 * math.pi, 5.0, 4.0)[:len(shape)])
    interp = inthydro.Interpolant(grid, inthydro.kernel("wendland-c4", 1.2), "lattice")
    fast = IntegralModel(interp, eos, TRANSPORT[tr], isothermal=T0)
    direct = DirectIntegralModel(interp, eos, TRANSPORT[tr], isothermal=T0)
    rho = 1.0 + 0.1 * rng.standard_normal(shape)
    v = 0.3 * rng.standard_normal((len(shape),) + shape)
    T = 1.0 + 0.05 * rng.standard_normal(shape)
    y = fast.conserved(rho, v, T)
    want = direct.rhs(y)
    assert np.abs(fast.rhs(y) - want).max() <= 1e-13 * np.abs(want).max()


CONSTANT = Transport(0.05, 0.02, 0.08)
VISCOUS = Transport(0.05, 0.02, 0.0)


@pytest.mark.parametrize("shape,eos,T0,tr,dealias,forward,inverse", [
    # isothermal ideal gas, constant η, ζ: forward 2d+1 (ρ, v, j), inverse d²+d(d+1)/2+2d
    ((32,), IdealGas(), 1.0, CONSTANT, False, 3, 4),
    ((16, 12), IdealGas(), 1.0, CONSTANT, False, 5, 11),
    ((8, 10, 6), IdealGas(), 1.0, CONSTANT, False, 7, 21),
    # dealiasing: + (d+1) each way
    ((16, 12), IdealGas(), 1.0, CONSTANT, True, 8, 14),
    # the linear law shares ρ̂: no transform of its own
    ((16, 12), LINEAR, 1.0, CONSTANT, False, 5, 11),
    # Tait's g and the folded van der Waals terms are not ∝ ρ: +1, +d (one term)
    ((16, 12), TAIT, 1.0, CONSTANT, False, 6, 13),
    ((16, 12), VDW, 1.0, CONSTANT, False, 6, 13),
    # η, ζ ∝ T^0.7 are constants at T0
    ((16, 12), IdealGas(), 1.0, TRANSPORT["T^0.7"], False, 5, 11),
    # two density shapes (+2, +2d), η and ζ apart (+d)
    ((16, 12), IdealGas(), 1.0, TRANSPORT["own laws"], False, 7, 17),
    # inviscid: no viscous force (-d)
    ((16, 12), IdealGas(), 1.0, Transport(), False, 5, 9),
    # energy equation, linear law: the ideal gas's 2d+3, d²+d(d+1)/2+4d+1
    ((16, 12), LINEAR, None, CONSTANT, False, 7, 16),
    # ... without conductivity: no T̂, I[T], I·I[T] (-1, -d-1)
    ((16, 12), LINEAR, None, VISCOUS, False, 6, 13),
    # energy equation, Tait: +1+d, +d+1; 3D without κ: 8 + 24 before Tait's term
    ((16, 12), TAIT, None, CONSTANT, False, 10, 19),
    ((8, 10, 6), TAIT, None, VISCOUS, False, 12, 28),
])
def test_fft_count_per_evaluation_is_the_documented_one(shape, eos, T0, tr, dealias, forward,
                                                        inverse, rng):
    grid = inthydro.Grid(shape, 2 * math.pi)
    interp = inthydro.Interpolant(grid, inthydro.kernel("gaussian", 0.5), dealias=dealias)
    model = IntegralModel(interp, eos, tr, isothermal=T0)
    d = grid.ndim
    y = model.conserved(1.0 + 0.05 * rng.standard_normal(shape),
                        0.1 * rng.standard_normal((d,) + shape), np.ones(shape))
    interp.transforms.reset_counts()
    model.rhs(y)
    assert interp.transforms.counts == {"forward": forward, "inverse": inverse}
    assert model.fft_count() == {"forward": forward, "inverse": inverse}
    layout = BatchLayout(d, model.eos, model.transport, model.energy)
    assert layout.forward.size + layout.inverse.size == (forward + inverse
                                                         - (2 * (d + 1) if dealias else 0))


@pytest.mark.parametrize("shape,forward,inverse", [((32,), 3, 3), ((16, 12), 7, 6),
                                                   ((8, 6, 6), 12, 10)])
def test_navier_stokes_fft_count_isothermal(shape, forward, inverse):
    """No energy flux, no T̂: forward 2d + d(d+1)/2, inverse d(d+1)/2 + d + 1."""
    grid = inthydro.Grid(shape, 2 * math.pi)
    model = NavierStokesModel(grid, IdealGas(), Transport(0.1, 0.0, 0.1), isothermal=1.0)
    y = model.conserved(np.ones(shape), np.zeros((grid.ndim,) + shape), None)
    assert y.shape == (grid.ndim + 1,) + shape
    model.transforms.reset_counts()
    model.rhs(y)
    assert model.transforms.counts == {"forward": forward, "inverse": inverse}
    assert model.fft_count() == {"forward": forward, "inverse": inverse}


@pytest.mark.parametrize("eos,T0", [(LINEAR, 1.0), (VDW, 1.1), (TAIT, None)],
                         ids=["linear isothermal", "vdw isothermal", "tait with energy"])
def test_conservation_to_round_off_over_1000_steps(eos, T0):
    """Nonlinear 2D flow, η, ζ (and κ) each with its own law: the totals of ρ, j (and e) drift
    <= 1e-12 over 1000 steps."""
    grid = inthydro.Grid((16, 12), (2 * math.pi, 1.5 * math.pi))
    interp = inthydro.Interpolant(grid, inthydro.kernel("wendland-c4", 1.2), "lattice")
    model = IntegralModel(interp, eos, TRANSPORT["own laws"], isothermal=T0)
    X, Y = grid.mesh()
    rho = 1.0 + 0.05 * np.sin(X) * np.cos(4 * Y / 3)
    v = np.stack([0.3 + 0.2 * np.cos(Y * 4 / 3) + 0 * X, 0.1 + 0.25 * np.sin(X) + 0 * Y])
    T = 1.0 + 0.15 * np.cos(X + 4 * Y / 3)
    y0 = model.conserved(rho, v, T)
    assert y0.shape[0] == (4 if T0 is None else 3)
    y = assert_conserved(model, y0, 0.01, 1000)
    assert np.abs(y - y0).max() > 1e-3  # the flow did evolve


def _amplitude(field, phase):
    return 2 * np.mean(field * np.exp(-1j * phase))


@pytest.mark.parametrize("eos,T0", [(LINEAR, 1.0), (TAIT, 1.0), (IdealGas(1.0, 5 / 3), 1.0),
                                    (TAIT, None)],
                         ids=["linear isothermal", "tait isothermal", "ideal isothermal",
                              "tait with energy"])
@pytest.mark.parametrize("reference", [False, True], ids=["integral", "navier-stokes"])
def test_small_amplitude_run_follows_the_exact_linear_modes(eos, T0, reference):
    """The 2×2 isothermal block (c_T² = (∂P/∂ρ)_T: c0² for Tait and linear, R T0 for the ideal
    gas) or, with the energy equation, the barotropic 3×3 matrix whose δT decouples, with
    k_eff = k f̂(k) (exponential kernel, r0 = 0.3) or k (the reference); and the shear mode."""
    grid = inthydro.Grid((16, 16), 2 * math.pi)
    ker = inthydro.kernel("exponential", 0.3)
    eta, zeta, kappa = 0.05, 0.01, 0.07
    tr = Transport(eta, zeta, kappa if T0 is None else 0.0)
    if reference:
        model = NavierStokesModel(grid, eos, tr, isothermal=T0)
    else:
        model = IntegralModel(inthydro.Interpolant(grid, ker), eos, tr, isothermal=T0)
    X, Y = grid.mesh()
    kx, amp = 2, 1e-6
    a = amp * np.array([1.0, 0.3, -0.5])
    phase = kx * X + 0 * Y
    rho = 1.0 + a[0] * np.cos(phase)
    v = np.stack([a[1] * np.cos(phase), amp * np.cos(3 * X) + 0 * Y])
    T = 1.0 + (a[2] if T0 is None else 0.0) * np.cos(phase)
    y = model.conserved(rho, v, T)
    step = classic_rk4(model.rhs, 1.0 / 200)
    for _ in range(200):
        y = step(y)
    r, vv, TT = model.primitives(y)
    k_eff = (lambda k: float(k)) if reference else (lambda k: k * ker.fhat(k, 2))
    if T0 is None:
        pred = linear.evolve_with(linear.eos_longitudinal_matrix(k_eff(kx), eos, 1.0, 1.0, eta,
                                                                 zeta, kappa), 1.0, a)
        got = [_amplitude(f, phase) for f in (r - 1.0, vv[0], TT - 1.0)]
    else:
        c2 = float(eos.dP_drho(1.0, T0))
        pred = linear.evolve_with(linear.isothermal_matrix(k_eff(kx), 1.0, c2, eta, zeta), 1.0, a[:2])
        got = [_amplitude(f, phase) for f in (r - 1.0, vv[0])]
        assert np.all(TT == T0)
    assert np.max(np.abs(np.array(got) - pred)) <= 1e-5 * amp
    assert np.max(np.abs(pred - a[:len(pred)])) > 0.1 * amp           # the mode did move
    shear = amp * math.exp(linear.transverse_rate(k_eff(3), 1.0, eta))
    assert _amplitude(vv[1], 3 * X + 0 * Y).real == pytest.approx(shear, rel=1e-5)


def test_isothermal_rates_use_the_isothermal_sound_speed():
    """The CFL rates of an isothermal ideal gas: acoustic ``c_T k_max = √(R T0) k_max``, no
    thermal rate whatever κ."""
    grid = inthydro.Grid((16, 16), 2 * math.pi)
    model = IntegralModel(inthydro.Interpolant(grid, inthydro.kernel("gaussian", 0.3)),
                          IdealGas(1.3, 1.4), Transport(0.1, 0.0, 5.0), isothermal=2.0)
    y = model.conserved(np.ones(grid.shape), np.zeros((2,) + grid.shape), None)
    rates = model.rates(y)
    assert set(rates) == {"acoustic", "viscous"}
    assert rates["acoustic"] == pytest.approx(math.sqrt(1.3 * 2.0) * model.max_wavenumber, rel=1e-14)
    T = model.primitives(y)[2]
    assert T.shape == grid.shape and np.all(T == 2.0)
    assert model.fields(y).keys() == {"rho", "vx", "vy", "T", "p"}
    np.testing.assert_array_equal(model.fields(y)["p"], 1.3 * 2.0 * np.ones(grid.shape))


# ---- from the CLI: the SPHERIC / PySPH Taylor–Green of weakly compressible SPH -----------------

WCSPH_CASE = """
# Taylor-Green at Re = 100 (L = 1, U = 1, eta = 0.01), linear EOS with c0 = 10 U, isothermal
[grid]
shape = [24, 24]
length = 1.0

[kernel]
name = "gaussian"
r0 = 0.02

[model]
equations = "integral"
energy = false

[fluid]
eos = "linear"
rest_density = 1.0
sound_speed = 10.0
viscosity = 0.01

[initial]
type = "taylor_green"
amplitude = 1.0

[time]
t_end = 0.1

[output]
every = 0.025
"""


def _cli(*args):
    from inthydro.cli import main
    return main(["run", *args, "--quiet"])


@pytest.mark.parametrize("equations", ["integral", "navier-stokes"])
def test_isothermal_case_runs_from_the_cli_and_restarts(tmp_path, equations):
    """Both models run the case; the file has no e, T = T0 and p = c0² (ρ − ρ0) + p_b; mass
    and momentum keep to round-off; a restart from t = 0.05 equals the uninterrupted run."""
    import xarray as xr

    case = tmp_path / "tg_wcsph.toml"
    case.write_text(WCSPH_CASE)
    model = ["--set", f"model.equations={equations}", "--set", "time.dt=0.001"]
    whole, part = tmp_path / "whole.nc", tmp_path / "part.nc"
    assert _cli(str(case), "--out", str(whole), *model) == 0
    assert _cli(str(case), "--out", str(part), *model, "--set", "time.t_end=0.05") == 0
    assert _cli(str(case), "--restart", str(part), *model) == 0
    with xr.open_dataset(whole) as a, xr.open_dataset(part) as b:
        assert "e" not in a and "energy" not in a and a.attrs["model_energy"] == 0
        np.testing.assert_array_equal(a.T.values, 1.0)
        np.testing.assert_allclose(a.p, 100.0 * (a.rho - 1.0), rtol=0, atol=1e-12)
        assert float(a.p.isel(time=0).min()) == pytest.approx(-0.5, rel=1e-6)   # p0 - ρ0U²/2
        for name in ("mass", "momentum_x", "momentum_y"):
            assert np.ptp(a[name].values) <= 1e-12 * max(1.0, float(np.abs(a[name]).max()))
        assert float(a.kinetic_energy[-1]) < 0.99 * float(a.kinetic_energy[0])   # viscous decay
        np.testing.assert_array_equal(a.time.values, b.time.values)
        for name in ("rho", "vx", "vy", "p"):
            scale = float(np.abs(a[name]).max())
            assert float(np.abs(a[name] - b[name]).max()) <= 1e-12 * scale, name


def test_isothermal_case_refuses_what_it_cannot_hold(tmp_path, capsys):
    """A heat pulse needs T to vary: refused (exit 2, one line); a conductivity warns."""
    case = tmp_path / "tg_wcsph.toml"
    case.write_text(WCSPH_CASE)
    assert _cli(str(case), "--set", "initial.type=heat_pulse", "--out", str(tmp_path / "a.nc")) == 2
    err = capsys.readouterr().err
    lowest = 1 + math.exp(-4 / math.pi**2)      # the bump at a corner: q = 2 (L/π)², w = 0.5 L
    assert (f"initial.type='heat_pulse': T varies from {lowest:.6g} to 2, but model.energy=false "
            "holds it at T0 = 1") in err
    assert _cli(str(case), "--set", "fluid.conductivity=0.1", "--set", "time.t_end=0.01",
                "--out", str(tmp_path / "b.nc")) == 0
    assert ("inthydro: warning: fluid.conductivity=0.1: model.energy=false has no heat current"
            in capsys.readouterr().err)


def test_barotropic_background_from_the_pressure():
    """With a barotropic law, ``initial.pressure`` sets ρ0 (``P(ρ0) = p0``); an isothermal ideal
    gas takes T0 from it and keeps ρ0 = density; Taylor–Green's ρ follows P(ρ) = p."""
    from inthydro.cases import build, resolve

    raw = {"grid": {"shape": [16, 16]}, "kernel": {"r0": 0.2},
           "fluid": {"eos": "tait", "rest_density": 1.0, "sound_speed": 2.0, "background_pressure": 0.5},
           "initial": {"type": "taylor_green", "amplitude": 0.2, "pressure": 0.5},
           "time": {"t_end": 0.1}}
    from inthydro.cases.initial import taylor_green

    case = resolve(raw)
    run = build(case)
    rho, _, T = taylor_green(run.grid, run.model.eos, case["initial"])   # before the projection
    p = run.model.eos.pressure(rho, T)
    X, Y = run.grid.mesh()
    np.testing.assert_allclose(p, 0.5 + 0.01 * (np.cos(2 * X) + np.cos(2 * Y)), rtol=0, atol=1e-12)
    np.testing.assert_allclose(T, 1.0, rtol=1e-13)
    raw.update(fluid={"eos": "ideal"}, model={"energy": False},
               initial={"type": "uniform", "pressure": 2.0, "density": 1.0})
    run = build(resolve(raw))
    assert run.model.state.temperature == pytest.approx(2.0, rel=1e-14)
    np.testing.assert_allclose(run.state[0], 1.0, rtol=1e-14)


def test_a_restart_file_without_the_new_keys_reads_them_as_their_defaults():
    """A file written before ``model.energy`` and the barotropic keys existed continues as the
    defaults (energy on, ...); a case that sets one otherwise is refused naming it."""
    from inthydro.cases import resolve
    from inthydro.driver import check_restart_case

    new = resolve({"grid": {"shape": [8]}, "initial": {"type": "uniform"}, "time": {"t_end": 1.0}})
    new_keys = {"energy", "rest_density", "sound_speed", "tait_exponent", "background_pressure",
                "heat_capacity"}
    old = {s: {k: v for k, v in e.items() if k not in new_keys} for s, e in new.items()}
    check_restart_case(old, new)
    new["model"]["energy"] = False
    with pytest.raises(ValueError, match="^model.energy=False: differs from the restart file's True"):
        check_restart_case(old, new)
