"""The dynamic structure factor (inthydro.fluctuations.dynamic,
docs/theory/fluctuations.md#structure-factors): the exact spectrum of the linear process against its
own autocorrelation and the closed-form lines, the expected Welch estimate against the direct sum,
and an Ornstein–Uhlenbeck run of the integral model (cases/equilibrium_fluctuations_2d.toml) whose
density spectrum shows, at three k, the Brillouin peaks at ``c_s k f̂(k)`` of width ``Γ (k f̂)²``,
the central peak of width ``D_T (k f̂)²`` and the Landau–Placzek ratio γ − 1, each within the
family-wise 3σ bound of tests/test_structure.py of its jackknife error, and each line far from where
the unsmoothed (m = k) theory puts it."""
import math
from pathlib import Path

import numpy as np
import pytest

from inthydro.cases import build, load
from inthydro.fluctuations import dynamic as dy
from inthydro.fluctuations.modes import LinearFluctuations
from test_structure import family_bound

CASE = Path(__file__).resolve().parent.parent / "cases" / "equilibrium_fluctuations_2d.toml"
#: three |k|² of the 12² box of side 2π and their modes, one of each ±k pair (independent)
GROUPS = {5: [(1, 2), (2, 1), (1, -2), (2, -1)],
          10: [(1, 3), (3, 1), (1, -3), (3, -1)],
          25: [(5, 0), (0, 5), (3, 4), (4, 3), (3, -4), (4, -3)]}
T_END, BLOCKS, SEGMENT = 4000.0, 16, 250
LINES = ("thermal", "frequency", "damping", "ratio")


#: the case's own k_B
KB = load(CASE, [])[0]["fluctuations"]["boltzmann"]


def _modes(model, rho0=1.0, T0=1.0):
    return LinearFluctuations(model, KB, rho0, T0)


@pytest.fixture(scope="module")
def built():
    case, _ = load(CASE, [])
    return build(case)


def test_the_exact_spectrum_is_the_transform_of_the_autocorrelation(built):
    """S(ω) = −(L + iω)⁻¹C + h.c. against ∫ e^{iωτ} e^{L|τ|}C dτ by quadrature, every entry,
    and the lines read off the eigenvectors against the ρρ entry in closed form."""
    modes = _modes(built.model)
    m = 1.7
    L, C = dy.longitudinal_drift(modes, m)
    tau = np.linspace(-200.0, 200.0, 40001)
    F = dy.autocorrelation(L, C, tau[::1000])
    np.testing.assert_allclose(F[::-1], np.conj(np.swapaxes(F, -1, -2)), atol=1e-20)
    lines = dy.exact_lines(modes, m)
    for omega in (0.0, 0.3, -2.2, 2.2, 5.0):
        S = dy.spectrum(L, C, [omega])[0]
        Fexact = lines.correlation(tau)
        quad = np.trapezoid(np.exp(1j * omega * tau) * Fexact, tau).real
        assert S[0, 0].real == pytest.approx(quad, rel=1e-6, abs=1e-12 * S[0, 0].real)
        assert S[0, 0].real == pytest.approx(lines.spectrum(omega), rel=1e-12)
        np.testing.assert_allclose(S, np.conj(S.T), atol=1e-20)      # Hermitian
    np.testing.assert_allclose(lines.correlation(tau[::1000]), F[:, 0, 0].real, rtol=0, atol=1e-16)
    assert lines.correlation(0.0) == pytest.approx(C[0, 0], rel=1e-12)


def test_the_sign_puts_a_wave_along_plus_k_at_plus_omega():
    L = np.array([[-0.1 - 2.0j]])                                    # e^{i(kx - 2t)}, damped
    S = dy.spectrum(L, np.eye(1), [-2.0, 2.0])[:, 0, 0].real
    assert S[1] == pytest.approx(2 / 0.1) and S[0] < 1e-2 * S[1]


def test_the_hydrodynamic_lines_are_the_small_m_limit_of_the_exact_ones(built):
    """Relative differences O(m²): divided by m² they tend to a constant as m → 0; the widths
    D_T m², Γ m², the speed c_s = √(5/3), the ratio γ − 1 = 2/3."""
    modes = _modes(built.model)
    hydro = dy.landau_placzek(modes, 1.0)
    assert hydro.frequency == pytest.approx(math.sqrt(5 / 3), rel=1e-14)
    assert hydro.thermal == pytest.approx(0.1 / 2.5, rel=1e-14)            # κ/(ρ0 c_p)
    assert hydro.damping == pytest.approx(0.5 * (4 * 0.045 / 3 + (2 / 3) * 0.04), rel=1e-14)
    assert hydro.ratio == pytest.approx(2 / 3, rel=1e-14)
    scaled = []
    for m in (0.02, 0.01, 0.005):
        e, h = dy.exact_lines(modes, m), dy.landau_placzek(modes, m)
        scaled.append([(getattr(e, x) / getattr(h, x) - 1) / m ** 2 for x in LINES])
    scaled = np.array(scaled)
    np.testing.assert_allclose(scaled[1:], scaled[:-1], rtol=2e-3, atol=1e-6)


def test_drift_at_the_grid_wavevectors_is_the_drift(built):
    modes = _modes(built.model)
    np.testing.assert_array_equal(dy.drift_at(modes, modes.wavevectors), modes.drift())
    with pytest.raises(ValueError, match="wavevectors shape"):
        dy.drift_at(modes, np.zeros((3, 2)))


def test_the_welch_expectation_is_the_direct_sum():
    from scipy.signal import get_window
    lines = dy.RayleighBrillouin.fitted(1.0, 0.1, 2.3, 0.12, 0.6)
    dt, segment = 0.5, 64
    w = get_window("hann", segment)
    tau = np.arange(-(segment - 1), segment)
    R = np.correlate(w, w, mode="full")
    omega = np.sort(2 * np.pi * np.fft.fftfreq(segment, dt))
    direct = (dt * (lines.correlation(tau * dt) * R * np.exp(1j * np.outer(omega, tau * dt))).sum(1)
              / np.sum(w * w)).real
    got_omega, got = dy.welch_expectation(lines.correlation, dt, segment)
    np.testing.assert_array_equal(got_omega, omega)
    np.testing.assert_allclose(got, direct, rtol=0, atol=1e-14 * direct.max())
    # Parseval: Σ E S Δω/2π = F(0)
    assert got.sum() / (segment * dt) == pytest.approx(1.0, rel=1e-12)


def test_the_run_shows_the_smoothed_lines_at_three_k(built):
    case, _ = load(CASE, [f"time.t_end={T_END}"])
    run = build(case)
    kernel = run.model.interp.kernel
    modes = _modes(run.model)
    wavenumber = {k2: math.sqrt(k2) * float(kernel.fhat(np.array([math.sqrt(k2)]), 2)[0])
                  for k2 in GROUPS}
    guesses = {k2: dy.landau_placzek(modes, m) for k2, m in wavenumber.items()}
    fits = dy.fit_mode_groups(dy.record(run), GROUPS, BLOCKS, SEGMENT, guesses)
    bound = family_bound(len(GROUPS) * (len(LINES) + 1))
    for k2, (got, err, _, _) in fits.items():
        k, m = math.sqrt(k2), wavenumber[k2]
        assert 0.3 < m / k < 0.85                                   # f̂ far from 1
        hydro, exact, bare = (dy.landau_placzek(modes, m), dy.exact_lines(modes, m),
                              dy.landau_placzek(modes, k))
        assert abs(got.S - modes.covariance[0, 0]) < bound * err["S"], (k2, got, err)
        for name in LINES:
            z_exact = (getattr(got, name) - getattr(exact, name)) / err[name]
            assert abs(z_exact) < bound, (k2, name, z_exact, got, err)
            # the hydrodynamic form's finite-m correction is below the error but for the
            # frequency, where it is -0.12 % to -0.17 %: that one is held to the exact line
            correction = (getattr(exact, name) - getattr(hydro, name)) / err[name]
            if name == "frequency":
                assert abs(getattr(exact, name) / getattr(hydro, name) - 1) < 2e-3
            else:
                assert abs(correction) < 0.6, (k2, name, correction)
                z_hydro = (getattr(got, name) - getattr(hydro, name)) / err[name]
                assert abs(z_hydro) < bound, (k2, name, z_hydro)
            if name != "ratio":     # γ − 1 whatever m: not a signature of the smoothing
                z_bare = (getattr(got, name) - getattr(bare, name)) / err[name]
                assert abs(z_bare) > 2 * bound, (k2, name, z_bare)


@pytest.mark.parametrize("name, t_end", [("equilibrium_fluctuations_2d", 5.0),
                                         ("equilibrium_fluctuations_3d", 2.0)])
def test_the_shipped_equilibrium_cases_run(name, t_end, tmp_path, capsys):
    """Each case through the command at a reduced length: frames 0.5 apart, the random stream
    saved, mass and momentum conserved, ρ fluctuating at the equilibrium level: the cell
    variance of the last frame is S_ρρ/ΔV (the ideal gas's ρ0 k_B T0/c_T² = k_B) times the share
    of the evolved modes, ((N−1)^d − 1)/N^d (no k = 0, no Nyquist modes), within 3 of its
    one-frame sampling errors √(2/cells)."""
    import xarray as xr
    from inthydro.cli import main
    out = tmp_path / "run.nc"
    case = CASE.with_name(f"{name}.toml")
    assert main(["run", str(case), "--out", str(out), "--quiet", "--set", f"time.t_end={t_end}"]) == 0
    with xr.open_dataset(out) as ds:
        assert ds.sizes["time"] == int(t_end / 0.5) + 1 and "random_state" in ds
        mass = ds["mass"].values
        assert np.all(np.abs(mass - mass[0]) <= 1e-13 * mass[0])
        assert np.all(np.abs(ds["momentum_x"].values) < 1e-13)
        dV = math.prod(float(ds[a][1] - ds[a][0]) for a in ("x", "y", "z") if a in ds.dims)
        rho = ds["rho"].isel(time=-1).values
        share = ((rho.shape[0] - 1) ** rho.ndim - 1) / rho.size
        kB = load(case, [])[0]["fluctuations"]["boltzmann"]
        assert float(rho.var()) * dV / share == pytest.approx(kB, rel=3 * math.sqrt(2 / rho.size))
