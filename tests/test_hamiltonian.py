"""The isothermal integral laws in Hamiltonian form (``[integral] form = "hamiltonian"``,
:mod:`inthydro.models.integral.hamiltonian`): the bracket conserves H and phase-space volume
exactly where the pair form does neither, mass and momentum are conserved to round-off, the
linear part is the pair form's, the random stress folds in, and what the form does not take is
refused."""
import math
import re

import numpy as np
import pytest

from inthydro import Grid, Interpolant, kernel as make_kernel
from inthydro.fluid import IdealGas, LinearEOS, Tait, Transport, VanDerWaals
from inthydro.models.integral.hamiltonian import HamiltonianModel
from inthydro.models.integral.model import IntegralModel

ROOT = __import__("pathlib").Path(__file__).resolve().parent.parent


def _models(n, quadrature="continuum", viscosity=0.0, r0=None, dealias=False):
    grid = Grid((n, n), (2 * math.pi, 2 * math.pi))
    r0 = 1.5 * grid.spacing[0] if r0 is None else r0
    interp = Interpolant(grid, make_kernel("gaussian", r0), quadrature, dealias=dealias)
    tr = Transport(viscosity, 0.4 * viscosity)
    eos = IdealGas(gamma=5 / 3, gas_constant=1.0)
    return (HamiltonianModel(interp, eos, tr, 1.0, conserve_momentum=False),
            HamiltonianModel(interp, eos, tr, 1.0),
            IntegralModel(interp, eos, tr, isothermal=1.0))


def _state(model, amplitude, seed=0):
    rng = np.random.default_rng(seed)
    shape = model.grid.shape
    y = np.concatenate([1 + amplitude * rng.standard_normal((1,) + shape),
                        amplitude * rng.standard_normal((2,) + shape)])
    return model.project(y)


def _gradient_of_H(model, y):
    """``(φ, v)`` on the evolved modes: ``δH/δρ = c ln ρ − |v|²/2`` (c = 1 here; the constant c
    of ``d(c ρ ln ρ)/dρ`` sees no tendency: mass is conserved), ``δH/δj = v``."""
    rho, j = y[0], y[1:]
    v = j / rho
    phi = model.project(np.log(rho) - 0.5 * np.sum(v * v, axis=0))
    return phi, model.project(v)


def _dH_dt(model, f, y):
    phi, v = _gradient_of_H(model, y)
    terms = np.concatenate([(phi * f[0]).ravel(), (v * f[1:]).ravel()])
    return terms.sum() / np.abs(terms).sum()


def _divergence(rhs, y, h=1e-6):
    """``Σ_i ∂f_i/∂y_i`` by central differences, and the sum of the magnitudes of its terms."""
    flat = y.reshape(-1)
    diag = np.empty(flat.size)
    for i in range(flat.size):
        e = np.zeros_like(flat)
        e[i] = h
        diag[i] = (rhs((flat + e).reshape(y.shape)).reshape(-1)[i]
                   - rhs((flat - e).reshape(y.shape)).reshape(-1)[i]) / (2 * h)
    return diag.sum(), np.abs(diag).sum()


@pytest.mark.parametrize("n, quadrature, dealias", [(10, "continuum", False), (9, "continuum", False),
                                                    (10, "lattice", False), (10, "continuum", True)])
def test_the_bracket_conserves_H_and_phase_space_volume_exactly(n, quadrature, dealias):
    """At a state 5 % from uniform, the reversible part's dH/dt is round-off (relative to the
    sum of its terms' magnitudes) and so is its phase-space divergence (central differences,
    h = 1e-6: to 1e-8 of the diagonal's magnitudes), on even (Nyquist modes projected) and odd
    grids, both quadratures and the 2/3 rule (its mask the projection); the pair form misses
    both by more than 1e-5."""
    bracket, _, pairs = _models(n, quadrature, dealias=dealias)
    y = _state(pairs, 0.05)
    assert abs(_dH_dt(bracket, bracket.rhs(y), y)) < 1e-14
    assert abs(_dH_dt(pairs, pairs.rhs(y), y)) > 1e-4
    div, scale = _divergence(bracket.rhs, y)
    assert abs(div) < 1e-8 * scale, div / scale
    div, scale = _divergence(pairs.rhs, y)
    assert abs(div) > 1e-5 * scale, div / scale


def test_mass_and_momentum_are_conserved_to_round_off_with_noise():
    """The projected form: the tendency's totals of ρ and j vanish to round-off, with and
    without a random stress; the bracket alone leaves j's total (ρ D φ is not a divergence), and
    the projection moves H at fourth order or higher in the amplitude δ of a state at rest on the
    whole (relative to the terms, O(δ²): halving δ divides it by 4 or more — 6.5 here, between
    the δ⁴ of ``Σ v`` and the δ⁵ its product with the mean force has where ``Σ δρ D δρ = 0``),
    the pair form at third (by 2)."""
    bracket, model, _ = _models(10, viscosity=0.05)
    y = _state(model, 0.05, seed=1)
    stress = np.random.default_rng(2).standard_normal((3,) + model.grid.shape)
    for f in (model.rhs(y), model.rhs(y, random=(stress, None))):
        scale = np.abs(f).reshape(3, -1).sum(axis=1) * model.grid.cell_volume
        assert np.all(np.abs(model.totals(f)) <= 1e-14 * scale)
    loose = bracket.totals(bracket.rhs(y))[1:]
    assert np.all(np.abs(loose) > 1e-8)
    _, inviscid, pairs = _models(10)
    rates = []
    for amplitude in (0.04, 0.02):
        y = _state(inviscid, amplitude, seed=6)
        y[1:] -= y[1:].mean(axis=(1, 2), keepdims=True)
        rates.append([_dH_dt(m, m.rhs(y), y) for m in (inviscid, pairs)])
    assert rates[0][0] / rates[1][0] > 3.6
    assert rates[0][1] / rates[1][1] == pytest.approx(2, rel=0.1)
    assert abs(rates[0][0]) < 0.05 * abs(rates[0][1])


def test_the_linear_part_is_the_pair_forms():
    """About the uniform state the two forms differ at second order: the difference of their
    tendencies falls by 10 when the perturbation does (relative to the tendency), and their
    wavevectors — what the linearization, the exact update and the noise's balance read — are
    the same array."""
    _, model, pairs = _models(12, viscosity=0.05)
    y0 = model.project(np.concatenate([np.ones((1, 12, 12)), np.zeros((2, 12, 12))]))
    y = _state(model, 1.0, seed=3)
    rel = []
    for eps in (1e-3, 1e-4):
        ys = y0 + eps * (y - y0)
        rel.append(np.abs(model.rhs(ys) - pairs.rhs(ys)).max() / np.abs(pairs.rhs(ys)).max())
    assert rel[1] == pytest.approx(rel[0] / 10, rel=0.02)
    np.testing.assert_array_equal(model.wavevectors, pairs.wavevectors)


def test_the_random_stress_folds_into_the_evaluation():
    """``rhs(y, random=(Σ, None))`` is ``rhs(y) + random_flux_tendency(v, Σ)`` to round-off, Σ by
    independent components or in full."""
    _, model, _ = _models(10, viscosity=0.05)
    y = _state(model, 0.05, seed=4)
    comp = np.random.default_rng(5).standard_normal((3,) + model.grid.shape)
    full = np.stack([np.stack([comp[0], comp[1]]), np.stack([comp[1], comp[2]])])
    want = model.rhs(y) + model.random_flux_tendency(y[1:] / y[0], full)
    want[1:] -= want[1:].mean(axis=(1, 2), keepdims=True)
    for stress in (comp, full):
        got = model.rhs(y, random=(stress, None))
        assert np.abs(got - want).max() <= 1e-13 * np.abs(want).max()


@pytest.mark.parametrize("eos, tr, message", [
    (VanDerWaals(gas_constant=1.0, a=0.35, b=0.15), Transport(0.05),
     "needs a pressure c*rho + const at T0"),
    (Tait(rest_density=1.0, sound_speed=10.0, exponent=7.0), Transport(0.05),
     "needs a pressure c*rho + const at T0"),
    (IdealGas(), Transport(0.05, density_exponent=1.0), "needs constant fluid.viscosity"),
])
def test_what_the_form_does_not_take_is_refused(eos, tr, message):
    grid = Grid((8, 8), (1.0, 1.0))
    interp = Interpolant(grid, make_kernel("gaussian", 0.2))
    with pytest.raises(ValueError, match=re.escape(message)):
        HamiltonianModel(interp, eos, tr, 1.0)
    HamiltonianModel(interp, LinearEOS(rest_density=1.0, sound_speed=10.0), Transport(0.05), 1.0)


H = "integral.form=hamiltonian"


@pytest.mark.parametrize("sets, message", [
    ([H], "integral.form='hamiltonian': needs model.energy=false"),
    ([H, "model.energy=false", "fluid.eos=van-der-waals", "fluid.a=0.35", "fluid.b=0.15"],
     "integral.form='hamiltonian': needs a pressure c*rho + const at T0"),
    ([H, "model.energy=false", "fluctuations.noise=pair", "kernel.quadrature=lattice"],
     "fluctuations.noise='pair': integral.form='hamiltonian' takes noise = 'interpolant'"),
    (["model.energy=false", "integral.form=hamiltonain"],
     "integral.form='hamiltonain': must be one of pairs, hamiltonian"),
    ([H, "model.energy=false", "model.equations=navier-stokes"],
     "[integral]: read only by model.equations = \"integral\""),
])
def test_the_case_refuses_it_in_one_line(tmp_path, capsys, sets, message):
    """Exit 2, one line naming the key and the value, nothing written."""
    from inthydro.cli import main
    out = tmp_path / "out.nc"
    argv = ["run", str(ROOT / "cases" / "equilibrium_fluctuations_2d.toml"), "--out", str(out),
            "--quiet", "--set", "fluid.conductivity=0", "--set", "time.t_end=1"]
    for s in sets:
        argv += ["--set", s]
    assert main(argv) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and message in err[0], err
    assert not out.exists()


def test_fft_count_is_the_documented_one():
    """9 forward and 9 inverse transforms in 2D, 12 forward with the random stress
    (docs/theory/fluctuations.md#finite-amplitude); the isothermal pair form's 5 + 11."""
    _, model, pairs = _models(8, viscosity=0.05)
    assert model.fft_count() == {"forward": 9, "inverse": 9}
    assert model.fft_count(random=True) == {"forward": 12, "inverse": 9}
    assert pairs.fft_count() == {"forward": 5, "inverse": 11}


def test_nonlinear_flow_converges_to_the_reference_at_second_order_in_r0():
    """The isothermal Taylor–Green vortex (Mach 0.3, 32², t = 0.5): the order of the largest
    state error against navier-stokes over r0 = 0.2 → 0.1 → 0.05 rises to 2 (1.81 then 1.95:
    the finer pair within 0.15 of it), as the pair form's does (Eq. 6: both are the same
    equations to O(r0²))."""
    import warnings
    from inthydro.cases import build, load

    base = ["model.energy=false", "fluid.conductivity=0", "time.t_end=0.5", "grid.shape=[32,32]",
            "time.dt=0.005"]

    def final(sets):
        with warnings.catch_warnings():
            warnings.simplefilter("ignore")
            run = build(load(ROOT / "cases" / "taylor_green_2d.toml", base + sets)[0])
        return run.simulation.advance(run.state, run.times[0], run.times[-1], 0)[0]

    ref = final(["model.equations=navier-stokes"])
    errors = [np.abs(final([f"kernel.r0={r0}", "integral.form=hamiltonian"]) - ref).max()
              for r0 in (0.2, 0.1, 0.05)]
    orders = np.log2(np.array(errors[:-1]) / np.array(errors[1:]))
    assert abs(orders[1] - 2) < 0.15 and orders[1] > orders[0] > 1.7, orders


def test_H_drifts_only_by_the_steppers_error():
    """Inviscid, from a 5 % state: the bracket's H (``free_energy``) changes over t = 1 of RK4 by
    an amount that falls at least 16-fold when dt halves (28 here: the stepper's error alone, the
    semi-discrete dH/dt being 0), while the pair form's change, 2.2e-4, does not move with dt
    (its own dH/dt ≠ 0)."""
    from inthydro.integrators import classic_rk4

    bracket, _, pairs = _models(10)
    y0 = _state(pairs, 0.05, seed=7)

    def change(model, dt):
        step, y = classic_rk4(model.rhs, dt), y0.copy()
        for _ in range(round(1.0 / dt)):
            y = step(y)
        return abs(bracket.free_energy(y) - bracket.free_energy(y0))

    coarse, fine = change(bracket, 0.1), change(bracket, 0.05)
    assert coarse / fine > 16, coarse / fine
    p_coarse, p_fine = change(pairs, 0.1), change(pairs, 0.05)
    assert p_fine > 100 * fine and abs(p_coarse / p_fine - 1) < 0.05


def test_dealiased_fft_count_counts_the_projections():
    """Dealiased, u, φ and the tendency are projected on the 2/3-rule modes, a transform there
    and back each: 2(d + 1) more each way than the count without (the transforms' own count)."""
    _, model, _ = _models(12, viscosity=0.05, dealias=True)
    y = _state(model, 0.05)
    F = model.transforms
    F.reset_counts()
    model.rhs(y)
    assert model.fft_count() == {"forward": 15, "inverse": 15} == F.counts
