"""The pair terms of PySPH's schemes in the SPH limit (docs/theory/particles.md#pysph-schemes):
the laminar viscosity and XSPH as lattice pair sums, held to independent direct sums, to their
continuum multipliers and to exact conservation; kernels cut as the codes cut them; PySPH's
vortex as the initial state."""
from __future__ import annotations

import math

import numpy as np
import pytest
from scipy import integrate, special

from inthydro import Grid, Interpolant, kernel
from inthydro.fluid import Tait, Transport
from inthydro.integrators import classic_rk4
from inthydro.models.sph import LAMINAR_ETA, SPHModel
from inthydro.smoothing.cut import CutKernel

from helpers import lattice_offsets, mass_momentum_drift


def _model(grid, ker, **forms):
    eos = Tait(1.0, 10.0, 7.0)
    return SPHModel(Interpolant(grid, ker), eos, Transport(0.07), 1.0, **forms)


def _state(grid, amplitude=0.3):
    X, Y = grid.mesh(sparse=False)
    sigma = 1.0 + 0.05 * np.cos(X) * np.cos(Y)
    rho = 1.0 + 0.04 * np.sin(Y + 0.3)
    v = amplitude * np.stack([np.sin(X) * np.cos(Y) + 0.5 * np.cos(Y), 0.3 * np.sin(2 * X)])
    return sigma, rho, v


@pytest.mark.parametrize("name", ["quintic-spline", "cut-gaussian"])
def test_laminar_and_xsph_pair_sums_are_the_direct_double_sums(name):
    """``Σ_s ΔV K(s) σσ'(v − v')/(ρ + ρ')`` of the model (each pair once, reactions folded back)
    equals the same sum written out over every offset of the periodic 24² grid (nearest images),
    both K of the scheme: ``4ν r f'(r)/(r² + η h²)`` and ``−2ε f(r)``, f the code's value kernel
    (for PySPH's gaussian, cut at 3h, the untruncated one inside)."""
    N, L = 24, 2 * np.pi
    grid = Grid((N, N), (L, L))
    dx = L / N
    h = 2.2 * dx
    ker = (kernel("quintic-spline", 3 * h) if name == "quintic-spline"
           else CutKernel(kernel("gaussian", h), 3.0))
    model = _model(grid, ker, viscosity="laminar", xsph=0.5, h=h)
    sigma, rho, v = _state(grid)
    got = model.pair_sums(sigma, rho, v)
    nu, eps = model.nu, model.xsph
    n = np.arange(N)
    wrapped = (n + N // 2) % N - N // 2
    direct = {"viscous": np.zeros_like(v), "xsph": np.zeros_like(v)}
    g = kernel("gaussian", h)
    for p in range(N):
        for q in range(N):
            r = math.hypot(wrapped[p] * dx, wrapped[q] * dx)
            if r == 0.0 or r >= 3 * h:
                continue
            if name == "quintic-spline":
                f, W = float(ker.f(r, 2)), float(ker.W(r, 2))
            else:                                   # PySPH: exp(−q²)/(π h²), its own gradient
                f, W = float(g.f(r, 2)), float(g.W(r, 2))
            sj, rj, vj = (np.roll(A, (p, q), axis=(-2, -1)) for A in (sigma, rho, v))
            weight = dx * dx * sigma * sj / (rho + rj) * (v - vj)
            direct["viscous"] += -4 * nu * r * W / (r * r + LAMINAR_ETA * h * h) * weight
            direct["xsph"] += -2 * eps * f * weight
    for key in direct:
        scale = np.abs(direct[key]).max()
        np.testing.assert_allclose(got[key], direct[key], rtol=0, atol=1e-12 * scale)


def _radial(g, R):
    """``2π ∫_0^R g(r) r dr`` (2D), adaptive quadrature."""
    return 2 * np.pi * integrate.quad(lambda r: g(r) * r, 0.0, R, limit=400, epsabs=1e-15,
                                      epsrel=1e-12)[0]


def test_laminar_viscosity_damps_a_shear_wave_at_its_continuum_rate():
    """About rest at ``σ = ρ = 1`` the laminar viscosity of a shear wave ``v_y = cos kx`` is
    ``2ν ∫ K̃(s) (1 − cos k·s) d²s v_y`` with ``K̃ = −r W/(r² + η h²) ≤ 0``
    (``4ν/(ρ + ρ') = 2ν``): the continuum integral by radial quadrature (``1 − J0(k r)``).  The
    model's lattice sum converges to it as Δx falls at fixed h = L/16: its relative error at two
    k is below 1e-4 at Δx = h/4 and below 1e-5 at h/8, at least ten times smaller (measured
    6.4e-5, 2.9e-6: the regularization ``η h²`` puts a feature of width 0.1 h at r = 0 that the
    lattice resolves only as Δx → 0.1 h).  At small k the rate is ``ν k²`` times
    ``(1/2)∫ r³ W/(r² + η h²) d²r``, 0.990 of the unregularized ν k² here."""
    h, L = 1 / 16, 1.0
    ker = kernel("quintic-spline", 3 * h)
    a = LAMINAR_ETA * h * h
    K = lambda r: -r * float(ker.W(r, 2)) / (r * r + a)          # noqa: E731
    errors = []
    for N in (64, 128):
        grid = Grid((N, N), (L, L))
        model = _model(grid, ker, viscosity="laminar", h=h)
        X, _ = grid.mesh(sparse=False)
        one = np.ones((N, N))
        worst = 0.0
        for mode in (1, 3):
            k = 2 * np.pi * mode / L
            v = np.stack([np.zeros((N, N)), np.cos(k * X)])
            got = model.pair_sums(one, one, v)["viscous"][1]
            rate = 2 * model.nu * _radial(lambda r: K(r) * (1 - special.j0(k * r)), 3 * h)
            worst = max(worst, float(np.max(np.abs(got / (rate * v[1]) - 1)[np.abs(v[1]) > 0.5])))
        errors.append(worst)
    assert errors[0] < 1e-4 and errors[1] < 1e-5 and errors[1] < errors[0] / 10
    small = 0.5 * _radial(lambda r: r**3 * float(ker.W(r, 2)) / (r * r + a), 3 * h)
    assert 0.985 < small < 0.995


def test_xsph_moves_a_shear_wave_by_its_smoothing_multiplier():
    """At ``σ = ρ = ρ0`` XSPH's ``σ(v̂ − v) = −2ε Σ ΔV f σσ'(v − v')/(ρ + ρ')`` is
    ``−ε ρ0 (1 − f̂(k)) v`` for a shear wave of amplitude 1: the lattice sum holds it to 3e-8 at
    Δx = h/4 with the quintic for k h ≤ 1.8 (measured 1.6e-8), and to a thirtieth of that at
    h/8 (measured 1/57: the sum of a C⁴ kernel converges at about the sixth order)."""
    L, rho0, h = 1.0, 1.3, 1 / 32
    ker = kernel("quintic-spline", 3 * h)
    errors = []
    for N in (128, 256):
        grid = Grid((N, N), (L, L))
        model = _model(grid, ker, xsph=0.5, h=h)
        X, _ = grid.mesh(sparse=False)
        c = np.full((N, N), rho0)
        worst = 0.0
        for mode in (1, 4, 9):
            k = 2 * np.pi * mode / L
            v = np.stack([np.zeros((N, N)), np.cos(k * X)])
            got = model.pair_sums(c, c, v)["xsph"][1]
            want = -0.5 * rho0 * (1 - float(ker.fhat(k, 2))) * v[1]
            worst = max(worst, float(np.abs(got - want).max()))
        errors.append(worst)
    assert errors[0] < 3e-8 * rho0 and errors[1] < errors[0] / 30


def test_laminar_and_xsph_conserve_mass_and_momentum_to_round_off():
    """With PySPH's laminar viscosity and XSPH the totals ``∫σ``, ``∫j`` stay to 1e-13 of
    ``∫|σ|``, ``∫|j|`` over ten rk4 steps (every pair term antisymmetric; the advection by v̂ a pair
    of the antisymmetric spectral derivative)."""
    grid = Grid((20, 18), (2 * np.pi, 2 * np.pi))
    for density in ("continuity", "summation"):
        model = _model(grid, kernel("quintic-spline", 1.3), viscosity="laminar", xsph=0.5,
                       density=density, h=1.3 / 3)
        sigma, rho, v = _state(grid, 0.5)
        y = model.project(model.conserved(sigma, v, 1.0))
        assert np.all(mass_momentum_drift(model, y, 0.005) <= 1e-13)


def test_xsph_advects_the_particle_fields_by_the_smoothed_velocity():
    """XSPH changes only what carries the fields: σ's rate is ``−∇·(σ v̂)`` with
    ``σ v̂ = j + σ(v̂ − v)`` from the pair sum, and so the difference of the model's σ rate with and
    without XSPH is minus the spectral divergence of that pair sum."""
    grid = Grid((24, 24), (2 * np.pi, 2 * np.pi))
    ker = kernel("quintic-spline", 1.2)
    with_x = _model(grid, ker, xsph=0.5, h=0.4)
    without = _model(grid, ker, h=0.4)
    sigma, rho, v = _state(grid)
    y = np.concatenate([sigma[None], sigma * v, rho[None]])
    shift = with_x.pair_sums(sigma, rho, v)["xsph"]
    T = with_x.interp.transforms
    div = T.inverse(sum(g * T.forward(s) for g, s in zip(with_x.conv.gradient, shift)))
    got = with_x.rhs(y)[0] - without.rhs(y)[0]
    np.testing.assert_allclose(got, with_x.project(-div), rtol=0, atol=1e-13)


# ---- kernels cut as the codes cut them ----------------------------------------------------------
@pytest.mark.parametrize("d", [1, 2, 3])
def test_a_cut_gaussian_has_the_mass_of_its_pieces(d):
    """PySPH's gaussian cut at R = 3h: its value kernel holds the mass ``P(d/2, 9)`` inside R (the
    regularized incomplete gamma function), its gradient's kernel ``f − f(R)`` inside R that less
    ``f(R) V_R``: both transforms at k = 0 to 1e-12."""
    h = 0.1
    g, c = kernel("gaussian", h), CutKernel(kernel("gaussian", h), 3.0)
    P = special.gammainc(d / 2, 9.0)
    V = math.pi ** (d / 2) / math.gamma(d / 2 + 1) * (3 * h) ** d
    assert float(c.value_fhat(0.0, d)) == pytest.approx(P, abs=1e-12)
    assert float(c.fhat(0.0, d)) == pytest.approx(P - float(g.f(3 * h, d)) * V, abs=1e-12)
    assert c.missing_mass(d) == pytest.approx(1 - P + float(g.f(3 * h, d)) * V, abs=1e-12)


def test_the_cut_gaussians_missing_weights_are_the_ones_the_theory_page_prints():
    """docs/theory/interpolant.md#cut-kernels: the gradient misses ``10 e^{−9} = 1.23e-3`` of its
    small-k weight in 2D, 4.4e-4 in 1D, 2.9e-3 in 3D; the value kernel 1.2e-4 in 2D."""
    c = CutKernel(kernel("gaussian", 1.0), 3.0)
    assert c.missing_mass(2) == pytest.approx(10 * math.exp(-9), rel=1e-12)
    assert round(c.missing_mass(2), 5) == 1.23e-3
    assert round(c.missing_mass(1), 5) == 4.4e-4 and round(c.missing_mass(3), 4) == 2.9e-3
    assert round(1 - float(c.value_fhat(0.0, 2)), 5) == 1.2e-4


def test_a_cut_gaussian_transforms_are_its_hankel_integrals_and_its_gradient_the_codes():
    """In 2D the transforms are ``2π ∫_0^R f(r) J0(kr) r dr`` (value) and the same of
    ``f − f(R)`` (gradient), by scipy's adaptive quadrature to 1e-10; W is the untruncated
    gaussian's inside R (PySPH's ``dwdq``: no ring at the cut) and 0 beyond."""
    h, R = 0.1, 0.3
    g, c = kernel("gaussian", h), CutKernel(kernel("gaussian", h), 3.0)
    fR = float(g.f(R, 2))
    for k in (0.0, 7.0, 25.0, 60.0, 140.0):
        value = _radial(lambda r: float(g.f(r, 2)) * special.j0(k * r), R)
        grad = _radial(lambda r: (float(g.f(r, 2)) - fR) * special.j0(k * r), R)
        assert float(c.value_fhat(k, 2)) == pytest.approx(value, abs=1e-10)
        assert float(c.fhat(k, 2)) == pytest.approx(grad, abs=1e-10)
    r = np.array([0.05, 0.2, 0.299, 0.301, 0.5])
    np.testing.assert_allclose(c.W(r, 2), np.where(r < R, g.W(r, 2), 0.0), rtol=1e-14, atol=0)
    np.testing.assert_allclose(c.value(r, 2), np.where(r < R, g.f(r, 2), 0.0), rtol=1e-14, atol=0)


def test_a_case_cuts_its_kernel_at_the_codes_radius(tmp_path, capsys):
    """``kernel.cutoff`` (units of the code's h) cuts the case's gaussian; the compact quintic is
    refused in one line naming the key, exit status 2, nothing written."""
    from inthydro.cases import build, load
    from inthydro.cli import main

    path = tmp_path / "tg.toml"
    path.write_text('[grid]\nshape = [32, 32]\nlength = 1.0\n[kernel]\nconvention = "pysph"\n'
                    'name = "Gaussian"\nh = 0.0625\ncutoff = 3.0\n[model]\nequations = "sph"\n'
                    'energy = false\n[fluid]\neos = "linear"\nsound_speed = 10.0\n'
                    '[initial]\ntype = "taylor_green"\namplitude = 1.0\n[time]\nt_end = 0.01\n')
    case, *_ = load(path)
    ker = build(case).model.interp.kernel
    assert isinstance(ker, CutKernel) and ker.support == pytest.approx(3.0)
    out = tmp_path / "out.nc"
    status = main(["run", str(path), "--set", 'kernel.name="QuinticSpline"', "--out", str(out)])
    err = capsys.readouterr().err.strip().splitlines()
    assert status == 2 and not out.exists()
    assert err[-1].startswith("inthydro: error: kernel.cutoff=3.0: kernel 'quintic-spline'")


# ---- PySPH's vortex ----------------------------------------------------------------------------
def test_the_shifted_vortex_is_pysphs_and_starts_at_the_rest_density():
    """``initial.shift = 0.25`` with ``uniform_density`` is PySPH's ``exact_solution`` at t = 0,
    ``u = −cos 2πx sin 2πy``, ``v = sin 2πx cos 2πy``, at ``ρ = ρ0`` (to round-off); a shift of
    the wrong length is refused naming the key."""
    from inthydro.cases import build, load

    text = ('[grid]\nshape = [24, 20]\nlength = 1.0\n[model]\nequations = "navier-stokes"\n'
            'energy = false\n[fluid]\neos = "tait"\nsound_speed = 10.0\n[initial]\n'
            'type = "taylor_green"\namplitude = 1.0\nshift = 0.25\nuniform_density = true\n'
            '[time]\nt_end = 0.1\n')
    import tempfile
    with tempfile.TemporaryDirectory() as tmp:
        path = f"{tmp}/tg.toml"
        with open(path, "w") as fh:
            fh.write(text)
        run = build(load(path)[0])
        rho, v, _ = run.model.primitives(run.state)
        X, Y = run.grid.mesh(sparse=False)
        tau = 2 * np.pi
        np.testing.assert_allclose(v[0], -np.cos(tau * X) * np.sin(tau * Y), rtol=0, atol=1e-15)
        np.testing.assert_allclose(v[1], np.sin(tau * X) * np.cos(tau * Y), rtol=0, atol=1e-15)
        np.testing.assert_array_equal(rho, 1.0)
        with pytest.raises(ValueError, match=r"initial.shift=\[0.25, 0.25, 0.25\]"):
            build(load(path, ["initial.shift=[0.25, 0.25, 0.25]"])[0])


def test_the_reference_of_a_limit_case_is_one_override_away():
    """``--set model.equations=navier-stokes`` on a case of the SPH limit drops the file's
    ``[sph]`` (the model it replaces reads it), so the same file gives the navier-stokes
    reference; an ``[sph]`` key given by an override with it is still refused, naming the
    section."""
    from pathlib import Path

    from inthydro.cases import build, load
    from inthydro.models.navier_stokes import NavierStokesModel

    path = Path(__file__).resolve().parent.parent / "cases" / "pysph_taylor_green_wcsph.toml"
    case, *_ = load(path, ["model.equations=navier-stokes", "grid.shape=[16, 16]"])
    assert "sph" not in case and isinstance(build(case).model, NavierStokesModel)
    with pytest.raises(ValueError, match=r"^\[sph\]: read only by model.equations = \"sph\""):
        load(path, ["model.equations=navier-stokes", "sph.xsph=0.1"])


# ---- the transport-velocity schemes (TVF, EDAC) ---------------------------------------------------
def _pysph_tvf_direct(grid, ker, sigma, v, p_state, *, h, c0, nu, pb, tau, nu_e=None):
    """PySPH's ``pysph.sph.wc.transport_velocity`` (and ``edac``) per-particle formulas, written
    out over every pair of the grid's points as particles of mass 1 and number density σ (so
    ``Σ_j → Σ_offsets ΔV σ_j``, ``V_i = 1/Σ_j W_ij``, ``ρ_i = Σ_j W_ij``): SummationDensity,
    StateEquation (``p = c0²(ρ − 1)``, or the given EDAC pressure), the pressure gradient with
    its background pressure, the viscosity, the artificial stress with ``ṽ = v + τ â``, and
    EDACEquation's rate.  Returns the force density ``σ a``, the flux ``σ ṽ`` and the EDAC rate."""
    dx = grid.spacing[0]
    offsets = lattice_offsets(grid, 3 * h)
    roll = lambda A, ab: np.roll(A, ab, axis=(-2, -1))            # noqa: E731  (A at r − s)
    rho = sum(dx * dx * roll(sigma, ab) * float(ker.f(r, 2)) for ab, _, r in offsets)
    V = 1.0 / rho
    p = c0 * c0 * (rho - 1.0) if p_state is None else p_state
    DW = lambda s, r: (-float(ker.W(r, 2)) / r * s if r > 0 else np.zeros(2))  # noqa: E731
    a_hat = np.zeros_like(v)
    for ab, s, r in offsets:
        dw = DW(s, r)
        w = dx * dx * roll(sigma, ab) * (V**2 + roll(V, ab) ** 2)
        a_hat += -pb * w * dw[:, None, None]
    u_hat = v + tau * a_hat
    A = rho * v[:, None] * (u_hat - v)[None, :]
    acc = np.zeros_like(v)
    rate = np.zeros_like(sigma)
    for ab, s, r in offsets:
        if r == 0:
            continue
        dw = DW(s, r)
        rj, pj, vj, Aj, Vj = (roll(X, ab) for X in (rho, p, v, A, V))
        w = dx * dx * roll(sigma, ab) * (V**2 + Vj**2)
        pij = (rj * p + rho * pj) / (rho + rj)
        acc += -w * pij * dw[:, None, None]
        etaij = 2 * (nu * rho) * (nu * rj) / (nu * rho + nu * rj)
        Fij = float(s @ dw)
        acc += w * etaij * Fij / (r * r + 0.01 * h * h) * (v - vj)
        acc += w * 0.5 * np.einsum("ab...,b->a...", A + Aj, dw)
        if nu_e is not None:
            rate += dx * dx * roll(sigma, ab) * rho / rj * c0 * c0 * np.einsum(
                "a...,a->...", v - vj, dw)
            eta_e = 2 * nu_e * rho * rj / (rho + rj)
            rate += w * eta_e * Fij / (r * r + 0.01 * h * h) * (p - pj)
    return sigma * acc, sigma * u_hat, rate


@pytest.mark.parametrize("scheme", ["tvf", "edac"])
def test_the_transport_velocity_terms_are_pysphs_formulas_summed_over_the_grid(scheme):
    """The model's force density, particle flux and EDAC rate (``TransportVelocity.terms``) against
    PySPH's per-particle formulas summed directly over every pair of a 32² grid's points
    (:func:`_pysph_tvf_direct`: V, ρ by SummationDensity on the lattice, every term as PySPH
    writes it): the same to 2e-6 of each term's largest value — the lattice sums of the quintic at
    h = 4Δx against the model's spectral ``f * σ`` and interpolants (measured 2.4e-8 for the force,
    4e-9 for the flux, 5e-7 for the EDAC rate, whose damping has the ``η h²`` feature; the shift's
    artificial stress is 1e-2 of the force here).  EDAC without its average pressure here (the
    next test holds that)."""
    from inthydro.fluid import LinearEOS

    N, L = 32, 2 * np.pi
    grid = Grid((N, N), (L, L))
    h = 4 * L / N
    ker = kernel("quintic-spline", 3 * h)
    c0, nu, pb, tau = 2.0, 0.07, 4.0, 0.05
    edac = {"viscosity": 0.03, "sound_speed": c0, "average": False} if scheme == "edac" else None
    model = SPHModel(Interpolant(grid, ker), LinearEOS(1.0, c0), Transport(nu), 1.0,
                     pressure="adami", viscosity="adami", density="summation", h=h,
                     background_pressure=pb, shift_time=tau, edac=edac)
    X, Y = grid.mesh(sparse=False)
    sigma = 1.0 + 0.05 * np.cos(X) * np.cos(Y)
    v = 0.3 * np.stack([np.sin(X) * np.cos(Y) + 0.5 * np.cos(Y), 0.3 * np.sin(2 * X)])
    p = 0.2 * np.cos(X + 2 * Y) if edac else None
    y = np.concatenate([sigma[None], sigma * v] + ([p[None]] if edac else []))
    got = model.transport_velocity.terms(y)
    force, flux, rate = _pysph_tvf_direct(grid, ker, sigma, v, p, h=h, c0=c0, nu=nu, pb=pb,
                                          tau=tau, nu_e=edac and edac["viscosity"])
    for name, want in (("force", force), ("flux", flux)):
        np.testing.assert_allclose(got[name], want, rtol=0, atol=2e-6 * np.abs(want).max())
    if edac:
        np.testing.assert_allclose(got["pressure_rate"], rate, rtol=0,
                                   atol=2e-6 * np.abs(rate).max())


@pytest.mark.parametrize("d", [1, 2, 3])
def test_the_support_balls_symbol_is_its_fourier_integral(d):
    """``ball_symbol``, the multiplier of EDAC's average over the kernel's support: the transform
    of the ball's indicator, ``S_d ∫_0^R Ω_d(kr) r^{d−1} dr`` by adaptive quadrature, to 1e-12 at
    six k (the small-k series included)."""
    from inthydro.convolutions import ball_symbol
    from inthydro.smoothing.base import radial_wave, sphere_measure

    R = 0.3
    for k in (0.0, 1e-4, 2.0, 11.0, 40.0, 95.0):
        want = sphere_measure(d) * integrate.quad(lambda r: radial_wave(d, k * r) * r ** (d - 1),
                                                  0, R, limit=400, epsabs=1e-15)[0]
        assert float(ball_symbol(R, k, d)) == pytest.approx(want, rel=1e-12, abs=1e-15)


def test_edacs_averaged_pressure_exerts_no_force_when_the_pressure_is_uniform():
    """With Basa, Quinlan & Lastiwka's average, ``p̄_ij − p_avg,i`` vanishes for a uniform p
    whatever the particles' density: the EDAC force at ``p = 3`` with the average is the force
    at ``p = 0`` (its viscosity and stress alone), to 1e-12 of the pressure pair's size, on a
    nonuniform σ; without the average a uniform p pushes (its pair sum does not vanish)."""
    from inthydro.fluid import LinearEOS

    N, L = 24, 2 * np.pi
    grid = Grid((N, N), (L, L))
    h = 3 * L / N
    ker = kernel("quintic-spline", 3 * h)
    X, Y = grid.mesh(sparse=False)
    sigma = 1.0 + 0.1 * np.cos(X) * np.cos(Y)
    v = 0.3 * np.stack([np.sin(X) * np.cos(Y), 0.3 * np.sin(2 * X)])

    def force(p, average):
        edac = {"viscosity": 0.03, "sound_speed": 2.0, "average": average}
        model = SPHModel(Interpolant(grid, ker), LinearEOS(1.0, 2.0), Transport(0.05), 1.0,
                         pressure="adami", viscosity="adami", density="summation", h=h,
                         background_pressure=4.0, shift_time=0.05, edac=edac)
        y = np.concatenate([sigma[None], sigma * v, np.full((1, N, N), float(p))])
        return model.transport_velocity.terms(y)["force"]

    base, pushed = force(0.0, True), force(3.0, False) - force(0.0, False)
    assert np.abs(pushed).max() > 1e-2
    np.testing.assert_allclose(force(3.0, True), base, rtol=0, atol=1e-12 * np.abs(pushed).max())


@pytest.mark.parametrize("scheme", ["tvf", "edac"])
def test_the_transport_velocity_schemes_conserve_mass_and_momentum(scheme):
    """TVF, and EDAC without its average pressure, keep ``∫σ`` and ``∫j`` to 1e-13 of ``∫|σ|``,
    ``∫|j|`` over ten rk4 steps (the pair sums antisymmetric, the artificial stress pairs
    ``X I[Y] + Y I[X]`` of one interpolant); EDAC's average pressure is not a pair term and moves
    the momentum (by more than 1e-6 here), as it does PySPH's."""
    from inthydro.fluid import LinearEOS

    grid = Grid((20, 18), (2 * np.pi, 2 * np.pi))
    X, Y = grid.mesh(sparse=False)
    for average in ((False, True) if scheme == "edac" else (False,)):
        edac = ({"viscosity": 0.03, "sound_speed": 2.0, "average": average}
                if scheme == "edac" else None)
        model = SPHModel(Interpolant(grid, kernel("quintic-spline", 1.3)), LinearEOS(1.0, 2.0),
                         Transport(0.05), 1.0, pressure="adami", viscosity="adami",
                         density="summation", h=1.3 / 3, background_pressure=4.0,
                         shift_time=0.05, edac=edac)
        sigma, _, v = _state(grid, 0.5)
        p = 0.3 * np.cos(X + 2 * Y + 0.4) + 0.2 * np.sin(2 * X)
        parts = [sigma[None], sigma * v] + ([p[None]] if edac else [])
        drift = mass_momentum_drift(model, model.project(np.concatenate(parts)), 0.005)
        assert drift[0] <= 1e-13
        assert (drift[1:].max() > 1e-6) if average else (drift[1:].max() <= 1e-13)


def test_a_runs_drift_is_of_its_conserved_totals_only(capsys):
    """The progress line's drift is that of ∫σ and ∫j: with continuity density and XSPH, whose
    ρ_SPH total moves (it is not conserved), a run of PySPH's wcsph limit reports a drift at
    round-off (below 1e-14), not ρ_SPH's."""
    import re
    from pathlib import Path

    from inthydro.cli import main

    path = Path(__file__).resolve().parent.parent / "cases" / "pysph_taylor_green_wcsph.toml"
    import tempfile
    with tempfile.TemporaryDirectory() as tmp:
        assert main(["run", str(path), "--set", "grid.shape=[32, 32]", "--set", "time.t_end=0.02",
                     "--set", "output.times=[0.02]", "--out", f"{tmp}/d.nc"]) == 0
    drifts = [float(x) for x in re.findall(r"drift (\S+)", capsys.readouterr().err)]
    assert drifts and max(drifts) < 1e-14


def test_the_incompressible_limit_decays_a_vortex_at_its_viscositys_rate():
    """With the exact projection (``sph.incompressible``) the Taylor–Green vortex keeps its shape
    and decays at the rate of PySPH's laminar viscosity for its wavevector,
    ``γ = −2ν Σ_s ΔV K̃(s) (1 − cos k·s)`` (σ = ρ = 1; the advection is a gradient, projected out
    to round-off): the model at t = 0.1 is ``v0 e^{−γt}`` to 1e-12, and ``∫σ`` stays."""
    from inthydro.fluid import LinearEOS

    N, L, h, nu = 64, 1.0, 1 / 16, 0.01
    grid = Grid((N, N), (L, L))
    ker = kernel("quintic-spline", 3 * h)
    model = SPHModel(Interpolant(grid, ker), LinearEOS(1.0, 10.0), Transport(nu), 1.0,
                     viscosity="laminar", density="summation", h=h, incompressible=True)
    X, Y = grid.mesh(sparse=False)
    k = 2 * np.pi
    v0 = np.stack([-np.cos(k * X) * np.sin(k * Y), np.sin(k * X) * np.cos(k * Y)])
    y = np.concatenate([np.ones((1, N, N)), v0])
    step = classic_rk4(model.rhs, 2e-3)
    for _ in range(50):
        y = step(y)
    a = LAMINAR_ETA * h * h
    gamma = 0.0
    dx = L / N
    for n, s, r in model.pairs.offsets:                  # each half offset stands for ±s
        Kt = -r * float(ker.W(r, 2)) / (r * r + a)
        gamma += -2 * nu * 2 * dx * dx * Kt * (1 - np.cos(k * s[0] + k * s[1]))
    np.testing.assert_allclose(y[1:], v0 * np.exp(-gamma * 0.1), rtol=0, atol=1e-12)
    np.testing.assert_array_equal(y[0], 1.0)


def test_the_incompressible_limits_pressure_is_the_vortexs():
    """The pressure the projection removes, for the Taylor–Green vortex of amplitude U at ρ0 = 1,
    is the incompressible Euler pressure ``−(U²/4)(cos 2kx + cos 2ky)`` (PySPH's
    ``exact_solution`` at t = 0; the viscous rate is solenoidal), to 1e-12."""
    from inthydro.fluid import LinearEOS

    N, L, h = 32, 1.0, 1 / 8
    grid = Grid((N, N), (L, L))
    model = SPHModel(Interpolant(grid, kernel("quintic-spline", 3 * h)), LinearEOS(1.0, 10.0),
                     Transport(0.01), 1.0, viscosity="laminar", density="summation", h=h,
                     incompressible=True)
    X, Y = grid.mesh(sparse=False)
    k = 2 * np.pi
    v0 = np.stack([-np.cos(k * X) * np.sin(k * Y), np.sin(k * X) * np.cos(k * Y)])
    p = model.fields(np.concatenate([np.ones((1, N, N)), v0]))["p"]
    np.testing.assert_allclose(p, -0.25 * (np.cos(2 * k * X) + np.cos(2 * k * Y)), rtol=0,
                               atol=1e-12)


@pytest.mark.parametrize("override, message", [
    ("sph.pressure='adami'", "sph.viscosity='laminar': the transport-velocity forms go together"),
    ("sph.shift_time=0.1", "sph.shift_time=0.1, background_pressure=0.0, edac=False: the "
                           "transport velocity and EDAC need pressure='adami'"),
    ("sph.incompressible=true", "sph.incompressible=True: needs pressure other than 'adami', "
                                "density='summation' and no xsph"),
    ("sph.xsph=-0.5", "sph.xsph=-0.5: must be >= 0")])
def test_forms_that_do_not_go_together_are_refused_in_one_line(override, message, tmp_path,
                                                                capsys):
    """A scheme's options that do not go together are refused before the run, in one line naming
    the key, exit status 2, nothing written."""
    from pathlib import Path

    from inthydro.cli import main

    path = Path(__file__).resolve().parent.parent / "cases" / "pysph_taylor_green_wcsph.toml"
    out = tmp_path / "x.nc"
    assert main(["run", str(path), "--set", override, "--out", str(out)]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and err[0].startswith("inthydro: error: " + message), err
    assert not out.exists()
