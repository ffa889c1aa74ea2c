"""The continuum limits of SPH schemes (inthydro.models.sph, docs/theory/particles.md#sph-limits):
each form's linear-mode matrix against the model's own rhs linearized at every k of a 12×10 grid,
mass and momentum conserved to round-off, the summation density equal to ``f * σ``, Morris's weight
against its closed form, Monaghan's viscosity against its small-k limit, and every form approaching
its r0 → 0 limit (navier-stokes for the inviscid forms) at O(r0²)."""
import numpy as np
import pytest

from inthydro import Grid, Interpolant, kernel
from inthydro.convolutions import Convolutions, morris_symbol
from inthydro.fluid import LinearEOS, Tait, Transport
from inthydro.models.navier_stokes import NavierStokesModel
from inthydro.models.sph import (MONAGHAN_EPSILON, SPHModel, mode_matrix, monaghan_regularization,
                                 monaghan_viscosity)
from inthydro.integrators import classic_rk4

from helpers import mass_momentum_drift

RHO0 = 1.1
FORMS = [(p, v, d) for p in ("symmetric", "sum-over-product") for v in ("none", "morris")
         for d in ("continuity", "summation")]


def _spectra(fields):
    return np.fft.rfftn(fields, axes=tuple(range(1, fields.ndim)))


@pytest.mark.parametrize("form", FORMS, ids=["-".join(f) for f in FORMS])
def test_mode_matrix_is_the_models_own_at_every_k(form):
    pressure, viscosity, density = form
    grid = Grid((12, 10), (2 * np.pi, 5.0))
    eos = Tait(1.0, 1.5, 7.0, background_pressure=0.4)       # p0 = P(1.1) != 0 and c != c0
    model = SPHModel(Interpolant(grid, kernel("gaussian", 0.9)), eos, Transport(0.07), 1.0,
                     pressure, viscosity, density)
    y0 = model.conserved(np.full(grid.shape, RHO0), np.zeros((2,) + grid.shape), 1.0)
    np.testing.assert_allclose(model.rhs(y0), 0.0, atol=1e-13)
    n, eps = y0.shape[0], 1e-6
    columns = []
    for c in range(n):              # primitives (σ, v, [ρ]) one at a time at one cell
        dy = np.zeros_like(y0)
        dy[c, 0, 0] = eps * (RHO0 if 1 <= c <= 2 else 1.0)
        rate = (model.rhs(y0 + dy) - model.rhs(y0 - dy)) / (2 * eps)
        rate[1:3] /= RHO0
        columns.append(_spectra(rate))
    measured = np.moveaxis(np.stack(columns, axis=1), (0, 1), (-2, -1))
    # reorder the state (σ, v, [ρ]) as the matrix's (σ, [ρ], v)
    order = [0, 3, 1, 2] if density == "continuity" else [0, 1, 2]
    measured = measured[..., order, :][..., :, order]
    conv = Convolutions(model.interp)
    kd = np.stack([np.broadcast_to(k, grid.spectral_shape) for k in
                   grid.broadcast(grid.derivative_wavenumbers())])
    m = model.interp.multiplier.imag
    c2 = float(eos.dP_drho(RHO0, 1.0))
    p0 = float(eos.pressure(RHO0, 1.0))
    mu = 0.07 if viscosity == "morris" else 0.0
    worst = 0.0
    probe = np.ones(grid.spectral_shape, complex)
    nyquist = grid.remove_nyquist_modes(probe[None])[0] == 0
    for index in np.ndindex(grid.spectral_shape):
        if nyquist[index]:          # removed from every tendency (docs/theory/laws.md#nyquist)
            np.testing.assert_allclose(measured[index], 0.0, atol=1e-9)
            continue
        M = mode_matrix(kd[(slice(None),) + index], m[(slice(None),) + index],
                        conv.smoothing[index], conv.laplacian[index], RHO0, c2, p0, mu, density)
        worst = max(worst, np.abs(measured[index] - M).max() / max(np.abs(M).max(), 1.0))
    assert worst < 1e-7


def test_sound_and_shear_rates_in_closed_form():
    """The eigenvalues of mode_matrix for a plane wave, p0 = 0: ``λ = −Γ ± i√(c²k²f̂² − Γ²)``
    with ``Γ = μΛ/(2ρ0)``, and the shear rate ``−μΛ/ρ0``; continuity density has a zero mode
    more (``δρ − f̂ δσ``)."""
    k, fh, lam, mu, c2 = 2.0, 0.6, 3.5, 0.1, 4.0
    G = mu * lam / (2 * RHO0)
    sound = -G + 1j * np.sqrt(c2 * (k * fh) ** 2 - G**2)
    for density in ("continuity", "summation"):
        M = mode_matrix([k, 0.0], [k * fh, 0.0], fh, -lam, RHO0, c2, 0.0, mu, density)
        ev = np.sort_complex(np.linalg.eigvals(M))
        want = [sound.conjugate(), sound, -2 * G] + ([0.0] if density == "continuity" else [])
        np.testing.assert_allclose(ev, np.sort_complex(np.array(want)), atol=1e-12)


def test_morris_symbol_closed_forms():
    """Λ = 2∫_0^k q f̂ dq: (4/r0²)(1 − e^{−k²r0²/4}) for the gaussian, k² for the spectral
    kernel, and ``k²(1 − c2 (k r0)²/2)`` at small k for a compact kernel."""
    k = np.linspace(0.0, 40.0, 97)
    r0 = 0.3
    np.testing.assert_allclose(morris_symbol(kernel("gaussian", r0), k, 2),
                               4 / r0**2 * (1 - np.exp(-(k * r0) ** 2 / 4)), rtol=1e-12, atol=1e-12)
    np.testing.assert_allclose(morris_symbol(kernel("spectral", r0), k, 3), k**2, rtol=1e-13)
    ker = kernel("wendland-c4", 1.0)
    ks = np.array([0.01, 0.02])
    c2 = ker.c2(2) if callable(getattr(ker, "c2", None)) else ker.c2
    rel = morris_symbol(ker, ks, 2) / ks**2 - (1 - c2 * ks**2 / 2)
    assert np.all(np.abs(rel) < 3 * ks**4)


def test_morris_term_is_its_pair_integral():
    """Morris's acceleration in the limit is ``(2μ/ρ) ∫ Z(r') F(r − r') [v(r) − v(r')] dr'`` with
    ``F = f'/r`` (≤ 0), ``Z = σ/ρ`` (docs/theory/particles.md#sph-limits): the model's term (its rhs
    with ``viscosity='morris'`` less the one without) equals that integral done as a direct sum over
    every offset of a 32² periodic grid, and ``Convolutions.laplacian`` is
    ``Δ_F[X] = 2 ∫ F(r − r') [X(r) − X(r')] dr'``, the multiplier −Λ, not +Λ.  A gaussian of r0 =
    3Δx, whose lattice sum is the continuum integral to its aliasing, ``e^{−(π r0/Δx)²/4} ≈ 2e-10``:
    both agree to 1e-9 of their largest value (measured: 2e-12)."""
    N, L, mu = 32, 2 * np.pi, 0.07
    grid = Grid((N, N), (L, L))
    dx, r0 = L / N, 3 * L / N
    model = SPHModel(Interpolant(grid, kernel("gaussian", r0)), LinearEOS(1.0, 2.0),
                     Transport(mu), 1.0, viscosity="morris")
    inviscid = SPHModel(Interpolant(grid, kernel("gaussian", r0)), LinearEOS(1.0, 2.0),
                        Transport(), 1.0)
    X, Y = grid.mesh(sparse=False)
    sigma = 1.0 + 0.1 * np.cos(X) * np.cos(Y)
    rho = 1.0 + 0.1 * np.sin(Y)                          # continuity density: ρ ≠ σ, Z ≠ 1
    v = np.stack([np.sin(X) * np.cos(Y) + 0.5 * np.cos(Y), 0.3 * np.sin(2 * X)])
    y = np.concatenate([sigma[None], sigma * v, rho[None]])
    Z = sigma / rho
    n = np.arange(N)
    wrapped = (n + N // 2) % N - N // 2                  # offsets to the nearest image
    direct_a, direct_lap = np.zeros_like(v), np.zeros_like(Z)
    for p in range(N):
        for q in range(N):
            s2 = (wrapped[p] ** 2 + wrapped[q] ** 2) * dx**2
            F = -2 / r0**2 * np.exp(-s2 / r0**2) / (np.pi * r0**2)        # f'(s)/s
            Zs, vs = (np.roll(A, (p, q), axis=(-2, -1)) for A in (Z, v))     # at r − s
            direct_a += dx**2 * F * Zs * (v - vs)
            direct_lap += 2 * dx**2 * F * (Z - Zs)
    direct_a *= 2 * mu / rho
    T = model.interp.transforms
    got_lap = T.inverse(model.conv.laplacian * T.forward(Z))
    np.testing.assert_allclose(got_lap, direct_lap, rtol=0, atol=1e-9 * np.abs(direct_lap).max())
    got_a = (model.rhs(y)[1:3] - inviscid.rhs(y)[1:3]) / sigma
    np.testing.assert_allclose(got_a, direct_a, rtol=0, atol=1e-9 * np.abs(direct_a).max())


def _flow(grid, amplitude=0.1):
    X, Y = grid.mesh()
    rho = 1.0 + 0.05 * np.cos(X) * np.cos(2 * Y)
    v = amplitude * np.stack([np.sin(X) * np.cos(Y) + 0.5 * np.cos(Y),
                              -np.cos(X) * np.sin(Y) + 0.3 * np.sin(2 * X)])
    return rho, v


@pytest.mark.parametrize("viscosity", ["none", "morris", "monaghan"])
def test_mass_and_momentum_are_conserved_to_round_off(viscosity):
    grid = Grid((16, 18), (2 * np.pi, 2 * np.pi))
    for pressure, density in [("symmetric", "continuity"), ("sum-over-product", "summation")]:
        model = SPHModel(Interpolant(grid, kernel("wendland-c2", 1.2)), LinearEOS(1.0, 2.0, 0.5),
                         Transport(0.05), 1.0, pressure, viscosity, density, alpha=0.8)
        rho, v = _flow(grid, 0.5)
        y = model.project(model.conserved(rho, v, 1.0))
        assert np.all(mass_momentum_drift(model, y, 0.02) <= 1e-13)


def test_summation_density_is_the_smoothed_mass_density():
    """ρ_SPH = f * σ: for σ a sum of modes, ``Σ f̂(k) a_k cos(k·x)`` with the gaussian's f̂."""
    grid = Grid((20, 16), (2 * np.pi, 4.0))
    r0 = 0.7
    model = SPHModel(Interpolant(grid, kernel("gaussian", r0)), LinearEOS(1.0, 1.0), Transport(),
                     1.0, density="summation")
    X, Y = grid.mesh()
    ky = 2 * np.pi / 4.0
    sigma = 1.0 + 0.2 * np.cos(X) + 0.1 * np.sin(3 * X + 2 * ky * Y)
    want = (1.0 + 0.2 * np.exp(-r0**2 / 4) * np.cos(X)
            + 0.1 * np.exp(-(9 + 4 * ky**2) * r0**2 / 4) * np.sin(3 * X + 2 * ky * Y))
    y = model.conserved(sigma, np.zeros((2,) + grid.shape), 1.0)
    np.testing.assert_allclose(model.fields(y)["rho"], want, rtol=0, atol=1e-14)
    np.testing.assert_array_equal(model.fields(y)["sigma"], sigma)


def test_monaghan_regularization_closed_forms():
    """The regularization ``s² + ε h²`` (ε = 0.01) of Monaghan's ``μ_ij`` lowers the fourth
    moment of its weight by ``R = 1 − (ε h²/d) ∫ s W/(s² + ε h²) d^d s``; for the gaussian at
    r0 = h, with ``t = s²/h²``, ``R = 1 − ε ∫ t^{d/2} e^{−t}/(t + ε) dt / Γ(d/2 + 1)``:
    ``1 − ε + ε² e^ε E1(ε) = 0.990408`` in 2D, 0.993445 in 3D."""
    from scipy import integrate, special
    eps, h = MONAGHAN_EPSILON, 1 / 24
    assert eps == 0.01
    two = 1 - eps + eps**2 * np.exp(eps) * special.exp1(eps)
    three = 1 - eps * integrate.quad(lambda t: t**1.5 * np.exp(-t) / (t + eps), 0, np.inf,
                                     epsabs=0, epsrel=1e-12)[0] / special.gamma(2.5)
    assert monaghan_regularization(kernel("gaussian", h), h, 2) == pytest.approx(two, rel=1e-11)
    assert monaghan_regularization(kernel("gaussian", h), h, 3) == pytest.approx(three, rel=1e-11)
    assert round(two, 6) == 0.990408 and round(three, 6) == 0.993445


def _monaghan_continuum_rate(k, h, alpha, c, compression):
    """The decay rate of ``v = sin(k x)`` (along y: shear; along x: compression) under the
    switch-free Monaghan operator in the continuum, 2D gaussian ``f = e^{−s²/h²}/(π h²)``, the
    regularization kept, at any k: ``α h c ∫ (1 − cos(k s_x)) s_b² |f'(s)|/(s (s² + ε h²)) d²s``,
    whose angular integral is ``π(1 − 2J1(z)/z)`` (shear, b = y) or
    ``π(1 − 2J0(z) + 2J1(z)/z)`` (compression, b = x), ``z = k s`` — their power series
    ``π Σ_{m≥1} (−1)^{m+1} (z/2)^{2m} (1 or 2m + 1)/(m! (m+1)!)`` below z = 1, free of the
    cancellation of the closed forms there."""
    from scipy import integrate, special

    def angular(z):
        if z < 1:
            m = np.arange(1, 13)
            terms = (-1.0) ** (m + 1) * (z / 2) ** (2 * m) / (special.factorial(m)
                                                              * special.factorial(m + 1))
            return np.pi * np.sum(terms * (2 * m + 1 if compression else 1))
        if compression:
            return np.pi * (1 - 2 * special.j0(z) + 2 * special.j1(z) / z)
        return np.pi * (1 - 2 * special.j1(z) / z)

    def radial(s):       # s ds × s² × |f'(s)|/(s (s² + ε h²)), |f'| = 2 s f/h²
        f = np.exp(-(s / h) ** 2) / (np.pi * h**2)
        return s**3 * (2 / h**2) * f / (s**2 + MONAGHAN_EPSILON * h**2) * angular(k * s)

    return alpha * h * c * integrate.quad(radial, 0, 12 * h, limit=400, epsabs=0,
                                          epsrel=1e-12)[0]


def test_monaghan_is_homogeneous_and_its_odd_part_has_the_regularized_viscosity():
    """Monaghan's force is positively homogeneous of degree 1 in v (the switch), and
    ``a(v) − a(−v)`` (the switch-free operator) damps a shear wave and a sound-free compression
    wave (k h = 0.26) at the rates of its continuum integral with the regularization kept
    (:func:`_monaghan_continuum_rate`, at this k), which tend to ``R ν k²`` and ``3 R ν k²``,
    ``ν = α h c/(2(d+2))``, ``R = 0.990408`` (the regularized moment), as k h → 0.  What remains
    is the lattice sum's quadrature of that integral at Δx = h/4 — its integrand
    ``s_b²/(s² + ε h²)`` is not smooth at s = 0 —: measured 4.5e-4 (shear) and 2.5e-4
    (compression) here, 1.1e-2 and 4.3e-3 at Δx = h/2 and 8e-6 at h/8; the tolerance 1e-3.  The
    unregularized prediction (R = 1) sits 1.0 % above these rates: outside it."""
    L, N, h, alpha, c = 1.0, 96, 1 / 24, 1.0, 1.0
    grid = Grid((N, N), (L, L))
    model = SPHModel(Interpolant(grid, kernel("gaussian", h)), LinearEOS(1.0, c), Transport(), 1.0,
                     viscosity="monaghan", alpha=alpha, h=h)
    pairs = model.monaghan
    X, _ = grid.mesh()
    k = 2 * np.pi / L
    ones = np.ones(grid.shape)
    nu = monaghan_viscosity(alpha, h, c, 2)
    R = monaghan_regularization(kernel("gaussian", h), h, 2)
    for component, factor in ((1, 1.0), (0, 3.0)):
        compression = component == 0
        # the continuum rate's small-k limit is R ν k² (shear), 3 R ν k² (compression)
        small = 1e-3 * k
        assert (_monaghan_continuum_rate(small, h, alpha, c, compression)
                == pytest.approx(factor * R * nu * small**2, rel=1e-6))
        v = np.zeros((2,) + grid.shape)
        v[component] = 1e-3 * np.sin(k * X) * ones
        f = pairs.force(ones, v, ones, c * ones)
        np.testing.assert_allclose(pairs.force(ones, 2.5 * v, ones, c * ones), 2.5 * f,
                                   rtol=0, atol=1e-12 * np.abs(f).max())
        odd = f - pairs.force(ones, -v, ones, c * ones)
        rate = -2 * np.mean(odd[component] * np.sin(k * X)) / 1e-3
        want = _monaghan_continuum_rate(k, h, alpha, c, compression)
        assert rate == pytest.approx(want, rel=1e-3)
        unregularized = want / R
        assert abs(rate / unregularized - 1) > 5e-3


def _advance(model, y, dt, steps):
    step = classic_rk4(model.rhs, dt)
    for _ in range(steps):
        y = step(y)
    return y


def test_every_form_approaches_its_limit_as_r0_squared():
    """On a smooth 2D flow (24², t = 0.5): each inviscid form against navier-stokes, Morris's
    against its own r0 → 0 limit (the spectral kernel: ``ν∇²v``, navier-stokes with ζ = −η/3),
    the velocity error at r0 = 0.05 and 0.025; the measured order is 2 (1.95–2.05)."""
    grid = Grid((24, 24), (2 * np.pi, 2 * np.pi))
    eos, dt, steps = LinearEOS(1.0, 2.0), 0.01, 50
    rho, v = _flow(grid)

    def run(model):
        y = _advance(model, model.project(model.conserved(rho, v, 1.0)), dt, steps)
        return model.primitives(y)[1]

    ns = run(NavierStokesModel(grid, eos, Transport(), isothermal=1.0))
    limits = {}
    forms = [("symmetric", "none", "continuity"), ("sum-over-product", "none", "summation"),
             ("symmetric", "morris", "continuity")]
    for form in forms:
        errors = []
        for r0 in (0.05, 0.025, None):
            name = "spectral" if r0 is None else "gaussian"
            model = SPHModel(Interpolant(grid, kernel(name, r0 or 1.0)), eos, Transport(0.05),
                             1.0, *form)
            errors.append(run(model))
        ref = ns if form[1] == "none" else errors[2]
        e = [np.sqrt(np.mean((u - ref) ** 2)) for u in errors[:2]]
        limits[form] = np.sqrt(np.mean((errors[2] - ns) ** 2))
        assert 1.95 < np.log2(e[0] / e[1]) < 2.05, (form, e)
    # the inviscid forms' r0 → 0 limit is navier-stokes up to the grid's aliasing
    for form in forms[:2]:
        assert limits[form] < 1e-8


CASE = """[grid]
shape = [16, 16]
length = 1.0
[kernel]
convention = "pysph"
name = "Gaussian"
h = 0.0625
[model]
equations = "sph"
energy = false
[sph]
viscosity = "morris"
[fluid]
eos = "linear"
sound_speed = 10.0
viscosity = 0.01
[initial]
type = "taylor_green"
[time]
t_end = 0.004
dt = 0.001
"""


def test_a_case_runs_the_sph_form_and_writes_rho_and_sigma(tmp_path, capsys):
    import xarray as xr

    from inthydro.cli import main

    case = tmp_path / "tg.toml"
    case.write_text(CASE)
    assert main(["run", str(case), "--out", str(tmp_path / "tg.nc"), "--quiet"]) == 0
    with xr.open_dataset(tmp_path / "tg.nc") as ds:
        assert {"rho", "sigma", "vx", "vy", "p"} <= set(ds.data_vars)
        np.testing.assert_array_equal(ds.rho[0], ds.sigma[0])     # σ = ρ_SPH = ρ at t = 0
        assert float(np.abs(ds.rho[-1] - ds.sigma[-1]).max()) > 0  # continuity density drifts
        assert ds.attrs["model_equations"] == "sph" and ds.attrs["sph_viscosity"] == "morris"
    bad = {"sph.viscosity=bogus": "sph.viscosity='bogus': must be one of none, morris, monaghan",
           "model.energy=true": "model.equations='sph': needs model.energy=false",
           "kernel.quadrature=lattice": "kernel.quadrature='lattice': model.equations='sph' needs",
           "sph.viscosity_alpha=-1": "sph.viscosity_alpha=-1",
           "time.integrator=etdrk4": "time.integrator='etdrk4': the exponential integrators "
                                     "linearize the integral model or the reference, not "
                                     "model.equations='sph'"}
    # (an override of model.equations drops the file's [sph]: tests/test_sph_schemes.py holds
    # that, and the refusal of an [sph] key given with another model)
    for override, message in bad.items():
        capsys.readouterr()
        assert main(["run", str(case), "--out", str(tmp_path / "x.nc"), "--set", override]) == 2
        err = capsys.readouterr().err.strip().splitlines()
        assert len(err) == 1 and message in err[0], err
    capsys.readouterr()
    assert main(["run", str(case), "--out", str(tmp_path / "y.nc"), "--quiet",
                 "--set", "sph.viscosity=none"]) == 0
    assert ("inthydro: warning: fluid.viscosity=0.01: model.equations='sph' with sph.viscosity="
            "'none' does not use it") in capsys.readouterr().err


@pytest.mark.parametrize("override, message", [
    ("model.form=sph", "model.form='sph': moved: use model.equations = \"sph\" (its options in [sph])"),
    ("model.form=paper", "model.form='paper': removed: model.equations chooses the model"),
    ("model.pressure=symmetric", "model.pressure='symmetric': moved to sph.pressure (with "
                                 "model.equations = \"sph\")"),
    ("model.viscosity=morris", "model.viscosity='morris': moved to sph.viscosity"),
    ("model.density=summation", "model.density='summation': moved to sph.density"),
    ("model.viscosity_alpha=2", "model.viscosity_alpha=2: moved to sph.viscosity_alpha"),
    ("fluctuations.form=pair", "fluctuations.form='pair': moved to fluctuations.noise"),
])
def test_an_old_key_is_refused_naming_its_new_place(tmp_path, capsys, override, message):
    """The SPH scheme's keys moved from [model] to [sph], ``model.form = "sph"`` became
    ``model.equations = "sph"``, ``fluctuations.form`` is ``fluctuations.noise``: an old key is
    refused in one line that names where it went (exit 2), never read as an alias."""
    from inthydro.cli import main

    case = tmp_path / "tg.toml"
    case.write_text(CASE)
    assert main(["run", str(case), "--out", str(tmp_path / "x.nc"), "--set", override]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and message in err[0], err


def test_old_records_read_in_todays_keys():
    """A case a file recorded before the keys moved (``model_form``, ``fluctuations_form``) is
    read by a restart in today's keys (:func:`inthydro.cases.schema.upgrade`)."""
    from inthydro.cases.schema import upgrade

    old = {"model": {"equations": "integral", "form": "sph", "pressure": "symmetric",
                     "viscosity": "morris", "density": "continuity", "viscosity_alpha": 1.0},
           "fluctuations": {"enabled": False, "form": "interpolant"}}
    assert upgrade(old) == {"model": {"equations": "sph"},
                            "sph": {"pressure": "symmetric", "viscosity": "morris",
                                    "density": "continuity", "viscosity_alpha": 1.0},
                            "fluctuations": {"enabled": False, "noise": "interpolant"}}
    paper = {"model": {"equations": "navier-stokes", "form": "paper", "viscosity": "none"},
             "fluctuations": {"form": "pair"}}
    assert upgrade(paper) == {"model": {"equations": "navier-stokes"},
                              "fluctuations": {"noise": "pair"}}
    assert upgrade(upgrade(old)) == upgrade(old)
    assert "form" in old["model"]                       # a copy: the record is left as it was


def test_continuity_density_started_at_f_sigma_is_summation_density():
    """``D(ρ − f*σ)/Dt = 0`` in the limit (docs/theory/particles.md#sph-limits): started at
    ``ρ = f * σ`` the continuity density stays the summation density, to round-off; and for
    ``p = c² ρ`` the two pressure forms are one scheme."""
    grid = Grid((16, 16), (2 * np.pi, 2 * np.pi))
    interp = Interpolant(grid, kernel("wendland-c4", 1.5))
    eos = LinearEOS(1.0, 2.0, 0.3)
    rho, v = _flow(grid, 0.5)
    cont = SPHModel(interp, eos, Transport(0.05), 1.0, viscosity="morris")
    summ = SPHModel(interp, eos, Transport(0.05), 1.0, viscosity="morris", density="summation")
    ys = summ.project(summ.conserved(rho, v, 1.0))
    yc = np.concatenate([ys, summ.density(ys)[None]])
    ys, yc = _advance(summ, ys, 0.02, 20), _advance(cont, yc, 0.02, 20)
    np.testing.assert_allclose(yc[:3], ys, rtol=0, atol=1e-13)
    np.testing.assert_allclose(yc[3], summ.density(ys), rtol=0, atol=1e-13)
    # started at ρ = σ instead, they differ by the advected ρ(0) − f*σ(0)
    y0 = cont.project(cont.conserved(rho, v, 1.0))
    apart = _advance(cont, y0, 0.02, 20)[3] - summ.density(_advance(summ, y0[:3], 0.02, 20))
    assert np.abs(apart).max() > 1e-3
    proportional = LinearEOS(1.0, 2.0, 4.0)               # p_b = ρ0 c0²: p = c² ρ
    y = cont.project(cont.conserved(rho, v, 1.0))
    a, b = (SPHModel(interp, proportional, Transport(), 1.0, pressure=p).rhs(y)
            for p in ("symmetric", "sum-over-product"))
    np.testing.assert_allclose(a, b, rtol=0, atol=1e-12 * np.abs(a).max())


def test_bad_state_names_sigma_and_the_sph_density():
    grid = Grid((8, 8), (1.0, 1.0))
    model = SPHModel(Interpolant(grid, kernel("gaussian", 0.1)), LinearEOS(1.0, 1.0), Transport(),
                     1.0)
    y = model.conserved(np.ones(grid.shape), np.zeros((2,) + grid.shape), 1.0)
    assert model.bad_state(y) is None
    y[3, 2, 5] = -0.5
    assert model.bad_state(y) == ("rho = -0.5", (2, 5))
    y[0, 1, 1] = 0.0
    assert model.bad_state(y) == ("sigma = 0", (1, 1))
    y[1, 0, 3] = np.nan
    assert model.bad_state(y) == ("jx = nan", (0, 3))


def test_particles_of_the_summation_limit_carry_sigma_as_their_mass():
    """Particles from an SPH run (``inthydro particles``): ``m = σ ΔV`` (= ρ ΔV at t = 0), and
    with summation density the sampled rho is ``f * σ``, what the particle code's own sum gives
    in the limit."""
    import tomllib

    from inthydro.cases import resolve
    from inthydro.cases.build import build
    from inthydro.particles.initial import particle_state

    raw = tomllib.loads(CASE)
    raw["sph"]["density"] = "summation"
    raw["initial"]["amplitude"] = 1.0
    run = build(resolve(raw))
    state = particle_state(run, 1 / 16)
    # Taylor–Green's density, from P(ρ) = p: ρ = 1 + (cos 4πx + cos 4πy)/(4 c0²)
    x, y = state.x.values, state.y.values
    want = 1.0 + (np.cos(4 * np.pi * x) + np.cos(4 * np.pi * y)) / 400.0
    np.testing.assert_allclose(state.m.values / (1 / 16) ** 2, want, rtol=1e-12)
    fhat = np.exp(-(4 * np.pi / 16) ** 2 / 4)                  # the gaussian's, r0 = h = 1/16
    np.testing.assert_allclose(state.rho.values, 1.0 + fhat * (want - 1.0), rtol=1e-12)


def test_the_sph_form_runs_on_several_ranks_and_its_halo_folds_what_it_pads(rng):
    """Distributed (tests/test_mpi.py runs it on 2 and 4 ranks): not refused on several ranks;
    the halo Monaghan's pair sum takes — :meth:`Layout.pad`, the periodic neighbourhood — and
    the fold of its reactions (:meth:`Layout.fold`) are adjoint, ``⟨pad a, b⟩ = ⟨a, fold b⟩``,
    so that what a pair gives to a point in the margin reaches the point it stands for."""
    import tomllib
    from types import SimpleNamespace

    from inthydro.cases import resolve
    from inthydro.cases.build import _check_distributed
    from inthydro.parallel import Layout

    case = resolve(tomllib.loads(CASE))
    _check_distributed(case, SimpleNamespace(size=2))
    for shape, reach in (((7, 6), (3, 2)), ((5, 4, 6), (2, 0, 3))):
        layout = Layout(shape)
        a = rng.standard_normal((2,) + shape)
        padded = layout.pad(a, reach)
        assert padded.shape == (2,) + tuple(n + 2 * r for n, r in zip(shape, reach))
        np.testing.assert_array_equal(padded, np.pad(a, ((0, 0),) + tuple((r, r) for r in reach),
                                                     mode="wrap"))
        b = rng.standard_normal(padded.shape)
        folded = layout.fold(b.copy(), reach)
        assert folded.shape == a.shape
        assert float(np.sum(padded * b)) == pytest.approx(float(np.sum(a * folded)), rel=1e-13)