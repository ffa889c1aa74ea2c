"""Structure factors (docs/theory/fluctuations.md#structure-factors) against synthetic frames whose
statistics are known in closed form: white noise (S = ΔV σ²), filtered white noise (S = M(k)² ΔV
σ²), AR(1) sequences of frames (correlated in time), and Ornstein–Uhlenbeck modes (Lorentzian S(k,
ω)).  Tolerances are 3 of the reported standard errors, or the sampling error of the z-scores'
variance.

"Every k within 3σ" is read family-wise: M values are held to the bound that all M normal
z-scores pass as often as one passes 3σ (P = 0.9973), 3.8σ for 10 values, 4.2σ for 40; a
fixed 3σ on each of 90 values would fail one in four honest runs and reward picking the seed."""
import math
import warnings

import numpy as np
import pytest
import xarray as xr

from inthydro.fluctuations.structure import (FLAG_U, MIN_RUN_TAU, dynamic_structure, error_uncertainty, flags,
                                            gaussian_modes_error, independent_modes_error, integrated_time,
                                            markov_modes_error, mean_and_error, static_structure)


def frames_dataset(fields, length, dt=0.1, units=None):
    """A run-like Dataset: ``fields`` {name: (time, x, y, z)-ordered array}, CF dims (time, z, y, x)."""
    first = next(iter(fields.values()))
    shape = first.shape[1:]
    axes = ("x", "y", "z")[:len(shape)]
    units = units or {}
    coords = {ax: (ax, np.arange(n) * L / n, {"units": units.get("length", "1")})
              for ax, n, L in zip(axes, shape, length)}
    coords["time"] = ("time", np.arange(first.shape[0]) * dt, {"units": units.get("time", "1")})
    order = (0,) + tuple(reversed(range(1, len(shape) + 1)))
    data = {name: (("time",) + tuple(reversed(axes)), np.transpose(a, order),
                   {"units": units.get(name, "1")}) for name, a in fields.items()}
    return xr.Dataset(data, coords=coords)


def cell_volume(shape, length):
    return math.prod(L / n for n, L in zip(shape, length))


def family_bound(m, p=0.0027):
    """|z| that m independent standard normals all stay below with probability 1 - p."""
    from scipy.stats import norm
    return float(norm.isf(0.5 * (1 - (1 - p) ** (1.0 / m))))


def within(z):
    z = np.asarray(z).ravel()
    return bool(np.all(np.abs(z) < family_bound(z.size)))


def reflect(values):
    """values(-k) on a centred (fftshift) mode grid: index i <-> -i about the k = 0 index."""
    for axis, n in enumerate(values.shape):
        centre = n // 2
        index = (2 * centre - np.arange(n)) % n
        values = np.take(values, index, axis=axis)
    return values


def shell_z(S, name, expected):
    return (S[name].values - expected) / S[f"{name}_stderr"].values


@pytest.mark.parametrize("shape, length", [((16, 12), (2.0, 1.5)), ((15, 13), (1.0, 1.0)),
                                           ((8, 7, 6), (1.0, 0.9, 0.8))])
def test_white_noise_is_flat_at_dV_sigma2_with_zero_cross_terms(shape, length, rng):
    sigma = {"rho": 0.5, "vx": 2.0, "T": 0.1}
    n = 300
    fields = {f: rng.normal(0.0, s, size=(n,) + shape) for f, s in sigma.items()}
    S = static_structure(frames_dataset(fields, length))
    dV = cell_volume(shape, length)
    for f, s in sigma.items():
        z = shell_z(S, f"S_{f}_{f}", dV * s ** 2)
        assert within(z), (f, z)
        # every wavevector, pooled: E[z^2] = 1 (±k are one sample, hence half the modes)
        zm = ((S[f"S_{f}_{f}_mode"] - dV * s ** 2) / S[f"S_{f}_{f}_mode_stderr"]).where(S.shell > 0)
        m = int(zm.count()) // 2
        assert abs(float((zm ** 2).mean()) - 1) < 3 * math.sqrt(2.0 / m) * 1.5, float((zm ** 2).mean())
    for a, b in (("rho", "vx"), ("rho", "T"), ("vx", "T")):
        z = shell_z(S, f"S_{a}_{b}", 0.0)
        assert within(z), (a, b, z)
        for part in ("", "_imag"):                  # per wavevector, pooled
            name = f"S_{a}_{b}{part}_mode"
            zm = (S[name] / S[f"{name}_stderr"]).where(S.shell > 0)
            m = int(zm.count()) // 2
            assert abs(float((zm ** 2).mean()) - 1) < 3 * math.sqrt(2.0 / m) * 1.5, (name, float((zm ** 2).mean()))
        assert f"S_{a}_{b}_imag" not in S                 # odd in k: its shell average is 0
        odd = S[f"S_{a}_{b}_imag_mode"].values
        assert np.allclose(reflect(odd), -odd, rtol=0, atol=1e-12 * np.abs(odd).max())
    assert int(S.modes.sum()) == math.prod(shape) - 1 - int(S.nyquist.sum())
    assert S.attrs["frames"] == n and S.attrs["cells"] == math.prod(shape)


def test_nyquist_modes_are_reported_and_join_the_shells_when_asked(rng):
    shape, length, s = (16, 16), (1.0, 1.0), 1.3
    a = rng.normal(0.0, s, size=(200,) + shape)
    S = static_structure(frames_dataset({"rho": a}, length), include_nyquist=True)
    dV = cell_volume(shape, length)
    assert int(S.nyquist.sum()) == 31 and int(S.modes.sum()) == 255
    assert within(shell_z(S, "S_rho_rho", dV * s ** 2))
    # a white field's Nyquist modes hold the same S as the rest (they are real coefficients)
    ny = ((S.S_rho_rho_mode - dV * s ** 2) / S.S_rho_rho_mode_stderr).where(S.nyquist == 1)
    assert abs(float((ny ** 2).mean()) - 1) < 3 * math.sqrt(2.0 / 16) * 1.5


def test_the_standard_error_is_the_scatter_over_repetitions(rng):
    """200 independent runs of white noise: in every shell the scatter of S over the runs is the
    reported standard error (their ratio within 3 of its sampling error, 1/√(2·200)), and the
    z-scores have mean 0 and variance 1 within that variance's sampling error.  (With a few
    hundred frames the z-scores' variance exceeds 1 by the error of the estimated τ, a
    Student-like tail: 1.18 ± 0.06 at 256 frames; 1024 frames are used here.)"""
    shape, length, s, n, runs = (8, 8), (1.0, 1.0), 1.0, 1024, 200
    dV = cell_volume(shape, length)
    values, errors = [], []
    for _ in range(runs):
        S = static_structure(frames_dataset({"rho": rng.normal(0.0, s, (n,) + shape)}, length),
                             per_mode=False)
        values.append(S.S_rho_rho.values)
        errors.append(S.S_rho_rho_stderr.values)
    values, errors = np.array(values), np.array(errors)
    ratio = values.std(axis=0, ddof=1) / np.sqrt((errors ** 2).mean(axis=0))
    assert np.all(np.abs(ratio - 1) < 3 / math.sqrt(2 * runs)), ratio
    z = ((values - dV * s ** 2) / errors).ravel()
    assert abs(z.mean()) < 3 / math.sqrt(z.size)
    spread = math.sqrt(np.var(z ** 2) / z.size)                    # sampling error of E[z^2]
    assert abs(np.mean(z ** 2) - 1) < 3 * spread, (np.mean(z ** 2), spread)


def filtered(rng, n, shape, length, sigma, multiplier):
    """White noise of variance σ² filtered by the real, isotropic multiplier M(|k|)."""
    k = np.meshgrid(*[2 * np.pi * np.fft.fftfreq(m, L / m) for m, L in zip(shape, length)],
                    indexing="ij")
    kk = np.sqrt(sum(c ** 2 for c in k))
    axes = tuple(range(1, len(shape) + 1))
    white = rng.normal(0.0, sigma, (n,) + shape)
    return np.fft.ifftn(np.fft.fftn(white, axes=axes) * multiplier(kk), axes=axes).real, kk


def test_a_filtered_field_has_the_multiplier_squared_spectrum(rng):
    shape, length, s = (24, 20), (1.0, 1.0), 0.7
    M = lambda k: 1.0 / (1.0 + (k / 20.0) ** 2)                     # noqa: E731
    a, kk = filtered(rng, 300, shape, length, s, M)
    S = static_structure(frames_dataset({"rho": a}, length))
    dV = cell_volume(shape, length)
    shell = np.fft.ifftshift(S.shell.values.T)                      # back to (x, y) FFT order
    expected = np.array([np.mean(M(kk[shell == m]) ** 2) for m in np.unique(shell[shell > 0])])
    expected *= dV * s ** 2
    assert expected[0] / expected[-1] > 5                           # the spectrum is not flat
    z = (S.S_rho_rho.values - expected) / S.S_rho_rho_stderr.values
    assert within(z), z


def test_correlated_frames_get_the_error_of_their_correlation_time(rng):
    """Frames from an AR(1) sequence, x' = a x + √(1 − a²) σ ξ: |Â|² has autocorrelation a^{2t},
    τ = (1 + a²)/(2(1 − a²)) frames; the errors account for it (z-scores of variance 1) where
    the frames' own scatter (τ = ½) would be too small by √(2τ)."""
    shape, length, s, a, n = (12, 12), (1.0, 1.0), 1.0, 0.9, 1500
    dV = cell_volume(shape, length)
    tau_true = (1 + a * a) / (2 * (1 - a * a))
    z, taus, naive = [], [], []
    for _ in range(12):
        x = np.empty((n,) + shape)
        x[0] = rng.normal(0.0, s, shape)
        noise = rng.normal(0.0, s * math.sqrt(1 - a * a), (n,) + shape)
        for t in range(1, n):
            x[t] = a * x[t - 1] + noise[t]
        S = static_structure(frames_dataset({"rho": x}, length), per_mode=False)
        z.append(shell_z(S, "S_rho_rho", dV * s ** 2))
        taus.append(S.S_rho_rho_tau.values)
        naive.append(z[-1] * np.sqrt(2 * S.S_rho_rho_tau.values))
    z, taus, naive = map(np.concatenate, (z, taus, naive))
    spread = math.sqrt(np.var(z ** 2) / z.size)
    assert abs(np.mean(z ** 2) - 1) < 3 * spread, (np.mean(z ** 2), spread)
    assert np.mean(naive ** 2) > 2 * tau_true * 0.7                 # the naive error: far too small
    assert abs(taus.mean() - tau_true) < 3 * taus.std() / math.sqrt(taus.size) + 0.1 * tau_true


def ar1(rng, phi, n, m):
    """m stationary AR(1) series of n samples, x' = φ x + √(1 − φ²) ξ: τ = (1 + φ)/(2(1 − φ))."""
    x = np.empty((n, m))
    x[0] = rng.normal(size=m)
    noise = rng.normal(0.0, math.sqrt(1 - phi * phi), (n, m))
    for t in range(1, n):
        x[t] = phi * x[t - 1] + noise[t]
    return x


def test_tau_of_ar1_series_its_spread_and_the_z_scores():
    """200 AR(1) series (φ = 0.8, τ = 4.5) of 4000 samples: the mean τ over Sokal's window is τ
    within 3 of its sampling error plus the window's known bias (the mean's subtraction takes
    ≈ 2Wτ/n); τ's scatter is the √(2(2W + 1)/n) of :func:`error_uncertainty` (×2) within 3 of the
    scatter's sampling error; the z-scores of the means have variance 1 within 3 of its
    sampling error; and none is flagged (u ≈ 0.15 < 0.25), while the same process over 150
    samples is (u ≈ 0.55), and so is a random walk of 400."""
    phi, n, m = 0.8, 4000, 200
    tau_true = (1 + phi) / (2 * (1 - phi))
    x = ar1(np.random.default_rng(20), phi, n, m)
    tau, closed, W = integrated_time(x, window=True)
    assert closed.all()
    bias = 2 * W.mean() * tau_true / n
    assert abs(tau.mean() - tau_true + bias) < 3 * tau.std() / math.sqrt(m), (tau.mean(), bias)
    spread = tau.std() / tau_true
    predicted = 2 * float(error_uncertainty(W.mean(), n))
    assert abs(spread / predicted - 1) < 3 / math.sqrt(2 * m), (spread, predicted)
    mean, err, _, _ = mean_and_error(x)
    z = mean / err
    assert abs(np.mean(z ** 2) - 1) < 3 * math.sqrt(np.var(z ** 2) / m), np.mean(z ** 2)
    assert not flags(W, closed, n).any()
    _, c_short, W_short = integrated_time(x[:150, :20], window=True)
    assert (error_uncertainty(W_short, 150) > FLAG_U).all()
    assert (flags(W_short, c_short, 150) == 1).all()
    drift = np.cumsum(np.random.default_rng(3).normal(size=(400, 1)), axis=0)   # a random walk
    assert flags(*integrated_time(drift, window=True)[1:][::-1], 400)[0] >= 1


def test_a_short_run_is_flagged_and_warns(rng):
    """1D runs of AR(1) frames (a = 0.95: each mode's ``|Â|²`` has τ = (1 + a²)/(2(1 − a²)) = 9.76
    frames; each shell one distinct mode ±k), 32 cells: 1000 frames (102 τ, shorter than
    :data:`MIN_RUN_TAU`) flag S_ρρ 1 on every shell whose estimated τ puts the run under 150 τ or
    whose u exceeds 0.25 (most of them), 2 where the window did not close, and warn naming the
    flag; 400 frames of a random walk (no window with 2W + 1 ≤ n/2 reaches 10 τ) flag 2 and warn
    that the window never closed; 6000 frames (615 τ) and 3000 white-noise frames flag none."""
    shape, length, a = (32,), (1.0,), 0.95

    def frames(n):
        x = np.empty((n,) + shape)
        x[0] = rng.normal(size=shape)
        noise = rng.normal(0.0, math.sqrt(1 - a * a), (n,) + shape)
        for t in range(1, n):
            x[t] = a * x[t - 1] + noise[t]
        return frames_dataset({"rho": x}, length)

    n = 1000
    with pytest.warns(UserWarning, match=r"or their errors are uncertain by more than 25 % \(flag 1\)"):
        S = static_structure(frames(n), per_mode=False)
    flag, u, tau = S.S_rho_rho_flag.values, S.S_rho_rho_u.values, S.S_rho_rho_tau.values
    window_closed = flag != 2
    assert (S.independent_modes.values == 1).all()
    np.testing.assert_array_equal(flag[window_closed] == 1,
                                  ((u > FLAG_U) | (n < MIN_RUN_TAU * tau))[window_closed])
    assert (flag == 1).mean() > 0.5, flag
    with pytest.warns(UserWarning, match=r"Sokal's window never closed"):
        walk = np.cumsum(rng.normal(size=(400,) + shape), axis=0)
        short = static_structure(frames_dataset({"rho": walk}, length), per_mode=False)
    assert (short.S_rho_rho_flag.values == 2).all()
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        long = static_structure(frames(6000), per_mode=False)
        white = static_structure(frames_dataset({"rho": rng.normal(size=(3000,) + shape)}, length),
                                 per_mode=False)
    assert (long.S_rho_rho_flag.values == 0).all()
    assert (white.S_rho_rho_flag.values == 0).all() and "S_rho_rho_window" in white


def test_tau_from_the_modes_own_autocovariances_is_sqrt_m_less_noisy():
    """Shells of m = 8 independent AR(1) modes (φ = 0.8, τ = 4.5), 2000 samples, 300 seeds:
    the τ of the shell average from the modes' own autocovariances
    (:func:`independent_modes_error`) scatters √m less than Sokal's τ of the average itself
    (their ratio within 3 of its sampling error, 1/√(2·300) each), its mean is the exact τ
    within 3 of its sampling error (the mean-subtraction bias corrected), and the z-scores of the shell means have variance 1 within 3 of
    that variance's sampling error, m_eff = 8."""
    phi, n, m, seeds = 0.8, 2000, 8, 300
    tau_true = (1 + phi) / (2 * (1 - phi))
    x = ar1(np.random.default_rng(21), phi, n, m * seeds)
    groups = np.repeat(np.arange(seeds), m)
    err, tau, closed, W, m_eff = independent_modes_error(x, groups, np.full(m * seeds, 1.0 / m),
                                                         seeds)
    assert closed.all() and np.allclose(m_eff, m)
    shell = x.reshape(n, seeds, m).mean(axis=2)
    tau_direct, closed_direct = integrated_time(shell)
    assert closed_direct.all()
    ratio = tau_direct.std() / tau.std()
    assert abs(ratio / math.sqrt(m) - 1) < 3 * math.sqrt(2 / (2 * seeds)), ratio
    assert abs(tau.mean() - tau_true) < 3 * tau.std() / math.sqrt(seeds), tau.mean()
    z = shell.mean(axis=0) / err
    z2 = z ** 2
    assert abs(z2.mean() - 1) < 3 * z2.std() / math.sqrt(seeds), z2.mean()
    assert not flags(W, closed, n, m_eff).any()


def complex_ou(rng, n, m, decay, omega, amplitude=None):
    """``m`` stationary circular complex AR(1) series of ``n`` samples, ``z' = a z + √(1 − |a|²)
    ξ`` with ``a = e^{−decay + iω}``, ``⟨|z|²⟩ = 1``: ``F(t) = a^t``, so the series ``|z|²`` has
    autocovariance ``|a|^{2t}``.  With ``amplitude`` (``(2, 2)``, lower triangular) two fields
    ``L z`` of the same modes, whose cross series ``Re(z_0 z_1*)`` tests the pair's terms."""
    a = np.exp(-decay + 1j * omega)
    q = math.sqrt(1 - abs(a) ** 2)
    fields = 1 if amplitude is None else 2
    z = np.empty((n, fields, m), dtype=complex)
    z[0] = (rng.normal(size=(fields, m)) + 1j * rng.normal(size=(fields, m))) / math.sqrt(2)
    noise = (rng.normal(size=(n, fields, m)) + 1j * rng.normal(size=(n, fields, m))) * q / math.sqrt(2)
    for t in range(1, n):
        z[t] = a * z[t - 1] + noise[t]
    return z if amplitude is None else np.einsum("ij,tjm->tim", amplitude, z)


def exact_error_of_mean(acov, n):
    """√((1/n)[A(0) + 2 Σ_{t=1}^{n−1} (1 − t/n) A(t)]) for the autocovariance ``acov(t)``."""
    t = np.arange(1, n)
    return math.sqrt((acov(0) + 2 * ((1 - t / n) * acov(t)).sum()) / n)


@pytest.mark.parametrize("m, decay, n, seeds", [(4, 0.03, 2001, 400), (8, 0.1, 1001, 300)])
def test_gaussian_shell_errors_their_own_uncertainty_and_the_z_scores(m, decay, n, seeds):
    """Shells of ``m`` independent circular complex AR(1) modes (``|a| = e^{−decay}``, a phase
    of 0.5 per frame: a damped oscillation, as a sound mode's), n/τ = 120 and 200 frames long:
    by Isserlis' theorem the shell mean of ``|z|²`` has autocovariance ``|a|^{2t}/m``, whence the
    exact error of its mean.  Over the seeds (:func:`gaussian_modes_error`): the mean of
    ``σ̂²/σ²`` is 1 within 3 of its sampling error plus 5 %; the relative variance of ``σ̂²`` is
    the ``4u²`` the function derives for it within 35 % (each seed's u from its own estimate: a
    plug-in, and a first-order expansion; measured 15 and 19 % below); it is at least 2.5 times
    (measured 3.9 and 2.8) smaller than that of the
    modes' own |z|² autocovariances (:func:`independent_modes_error`, whose relative variance
    Madras–Sokal's formula puts at 4·(2W + 1)/(2 n m)); and the z-scores of the shell means have
    variance 1 + 4u² (Student's ν/(ν − 2), ν = 1/(2u²)) within 3 of its sampling error."""
    rng = np.random.default_rng(31)
    r = math.exp(-2 * decay)
    sigma = exact_error_of_mean(lambda t: r ** np.asarray(t, dtype=float) / m, n)
    groups = np.repeat(np.arange(seeds), m)
    z = np.concatenate([complex_ou(rng, n, m, decay, 0.5) for _ in range(seeds)], axis=2)
    err, tau, closed, W, m_eff, u = gaussian_modes_error(z, [(0, 0)], groups, np.full(m * seeds, 1.0 / m),
                                                         seeds)
    err, u = err[0], u[0]
    assert closed.all() and np.allclose(m_eff, m)
    ratio = (err / sigma) ** 2
    assert abs(ratio.mean() - 1) < 3 * ratio.std() / math.sqrt(seeds) + 0.05, ratio.mean()
    predicted = (4 * u ** 2).mean()
    assert abs(ratio.var() / predicted - 1) < 0.35, (ratio.var(), predicted)
    other = independent_modes_error(np.abs(z[:, 0]) ** 2, groups,
                                    np.full(m * seeds, 1.0 / m), seeds)[0]
    assert ((other / sigma) ** 2).var() > 2.5 * ratio.var()
    shell = (np.abs(z[:, 0]) ** 2).reshape(n, seeds, m).mean(axis=2).mean(axis=0)
    z2 = ((shell - 1) / err) ** 2
    assert abs(z2.mean() - (1 + predicted)) < 3 * z2.std() / math.sqrt(seeds), (z2.mean(), predicted)


def two_stage_modes(rng, n, m):
    """``m`` modes of a three-field vector AR(1), ``z' = E z + ξ`` (complex circular ξ of unit
    covariance): a damped oscillation (|λ| = 0.9, a phase of 0.6 per frame: sound) and a slow
    real decay (λ = 0.99: a heat mode), mixed into every field, so that ``|z_0|²`` decorrelates
    in two stages as a fluid's density does.  Returns the series ``(n, 3, m)``, ``E`` and the
    stationary covariance ``C`` (``C = E C E† + 1``, scipy's discrete Lyapunov solver)."""
    from scipy.linalg import solve_discrete_lyapunov

    lam = np.array([0.9 * np.exp(0.6j), 0.9 * np.exp(-0.6j), 0.99])
    V = np.array([[1.0, 1.0, 0.3], [0.8j, -0.8j, 0.1], [0.3, 0.3, 1.0]])
    E = V @ np.diag(lam) @ np.linalg.inv(V)
    C = solve_discrete_lyapunov(E, np.eye(3))
    L = np.linalg.cholesky(C)
    z = np.empty((n, 3, m), dtype=complex)
    white = lambda *s: (rng.normal(size=s) + 1j * rng.normal(size=s)) / math.sqrt(2)  # noqa: E731
    z[0] = L @ white(3, m)
    xi = white(n, 3, m)
    for t in range(1, n):
        z[t] = E @ z[t - 1] + xi[t]
    return z, E, C


def test_markov_errors_are_unbiased_where_the_window_cuts_a_slow_tail():
    """Modes whose ``|z_0|²`` decorrelates in two stages (:func:`two_stage_modes`: τ = 10.5
    frames, the slow decay's exponential time 50 frames, and 11 % of σ² beyond 10 τ), 4000
    frames, 300 seeds of 4 modes: the exact error of the shell mean by Isserlis from ``F(t) =
    E^t C``, summed lag by lag (not the function's closed form).  The Markov estimate
    (:func:`markov_modes_error`, jackknife bias-corrected) has ``⟨σ̂²/σ²⟩`` = 1 within 3 of its
    sampling error; Sokal's 10 τ window (:func:`gaussian_modes_error`) reads it more than 5 %
    low (the slow tail beyond the window); the scatter of the Markov ``σ̂²`` is its jackknife
    ``4u²`` within 35 %, and the z-scores of the shell means have variance ``1 + 4u²`` within
    3 of its sampling error."""
    rng = np.random.default_rng(41)
    n, m, seeds = 4000, 4, 300
    z, E, C = two_stage_modes(rng, n, m * seeds)
    lags = np.arange(n)
    F00 = np.array([(np.linalg.matrix_power(E, t) @ C)[0, 0] for t in range(n)])
    sigma = exact_error_of_mean(lambda t: np.abs(F00[t]) ** 2 / m, n)
    groups = np.repeat(np.arange(seeds), m)
    weight = np.full(m * seeds, 1.0 / m)
    err, tau, closed, W, m_eff, u = markov_modes_error(z, [(0, 0)], groups, weight, seeds)
    window = gaussian_modes_error(z, [(0, 0)], groups, weight, seeds)[0][0]
    err, u = err[0], u[0]
    assert closed.all() and (W == 0).all() and np.allclose(m_eff, m)
    ratio, low = (err / sigma) ** 2, (window / sigma) ** 2
    assert abs(ratio.mean() - 1) < 3 * ratio.std() / math.sqrt(seeds), ratio.mean()
    assert low.mean() < 0.95 and ratio.mean() - low.mean() > 3 * (ratio - low).std() / math.sqrt(seeds)
    predicted = (4 * u ** 2).mean()
    assert abs(ratio.var() / predicted - 1) < 0.35, (ratio.var(), predicted)
    shell = (np.abs(z[:, 0]) ** 2 - C[0, 0].real).reshape(n, seeds, m).mean(axis=(0, 2))
    z2 = (shell / err) ** 2
    expected = 1 + 4 * (u ** 2).mean()
    assert abs(z2.mean() - expected) < 3 * z2.std() / math.sqrt(seeds), (z2.mean(), expected)


def test_markov_errors_refuse_a_fit_that_is_not_stationary_and_a_state_not_whole(rng):
    """A mode growing from frame to frame (a fitted |λ| ≥ 1), or a field that fluctuates in some
    modes only, has no Markov estimate (None: the caller falls back to the window), and a mode
    without any fluctuation changes no error; static_structure's ``errors`` chooses the Markov estimate
    only where the frames say that the fields hold the state (ρ, v, T of an integral or
    navier-stokes run), refuses it for a subset in one line, and names the one it used."""
    z, _, _ = two_stage_modes(np.random.default_rng(3), 2000, 4)
    group, weight = np.array([0, 0, 1, 1]), np.full(4, 0.5)
    base = markov_modes_error(z, [(0, 0), (0, 1)], group, weight, 2)
    # a mode without any fluctuation (a Nyquist mode the model removes) changes nothing
    still = np.concatenate([z, np.zeros((2000, 3, 1))], axis=2)
    with_it = markov_modes_error(still, [(0, 0), (0, 1)], np.array([0, 0, 1, 1, 1]),
                                 np.full(5, 0.5), 2)
    for i in (0, 1, 5):                                      # error, τ, u (not m_eff)
        np.testing.assert_allclose(with_it[i], base[i], rtol=1e-12, atol=0)
    # a field that fluctuates in some modes only: no mode's whole state is known
    part = z.copy()
    part[:, 2, 0] = 0
    assert markov_modes_error(part, [(0, 0)], group, weight, 2) is None
    n = 400
    grow = np.cumsum(rng.normal(size=(n, 1, 2)) + 1j * rng.normal(size=(n, 1, 2)), axis=0) \
        * np.exp(0.01 * np.arange(n))[:, None, None]
    assert markov_modes_error(grow, [(0, 0)], np.zeros(2, dtype=int), np.full(2, 0.5), 1) is None
    shape, length = (8, 8), (1.0, 1.0)
    fields = {f: rng.normal(size=(200,) + shape) for f in ("rho", "vx", "vy", "T")}
    plain = frames_dataset(fields, length)
    assert static_structure(plain, per_mode=False).attrs["errors"] == "window"
    ran = plain.assign_attrs(model_equations="integral", model_energy=1)
    assert static_structure(ran, per_mode=False).attrs["errors"] == "markov"
    assert static_structure(ran, per_mode=False, errors="window").attrs["errors"] == "window"
    assert static_structure(ran, fields=["rho", "vx", "vy"], per_mode=False).attrs["errors"] == "window"
    with pytest.raises(ValueError, match=r"^errors='markov': fields=\['rho'\] do not hold"):
        static_structure(ran, fields=["rho"], errors="markov")
    with pytest.raises(ValueError, match=r"^errors='sokal': must be one of auto, markov, window$"):
        static_structure(ran, errors="sokal")
    isothermal = plain.drop_vars("T").assign_attrs(model_equations="navier-stokes", model_energy=0)
    assert static_structure(isothermal, per_mode=False).attrs["errors"] == "markov"
    sph = plain.assign_attrs(model_equations="sph", model_energy=0)
    assert static_structure(sph, per_mode=False).attrs["errors"] == "window"


def test_gaussian_errors_of_a_cross_pair():
    """Two correlated fields ``(z_0, z_1) = L(x, y)`` of the same AR(1) modes (L lower triangular,
    correlation 0.6): the cross series ``Re(z_0 z_1*)`` has by Isserlis' theorem the
    autocovariance ``½ Re[F_01 F_10* + F_00 F_11*](t) = ½(c_01² + c_00 c_11)|a|^{2t}`` (``c =
    LLᵀ``), and its shell errors (pair (0, 1)) have mean ``σ̂²/σ²`` 1 within 3 of its sampling error
    plus 5 %, and z-scores of variance ``1 + 4u²`` within 3 of its sampling error."""
    rng = np.random.default_rng(32)
    n, m, seeds, decay = 1001, 6, 300, 0.05
    L = np.array([[1.0, 0.0], [0.6, 0.8]])
    c = L @ L.T
    r = math.exp(-2 * decay)
    sigma = exact_error_of_mean(lambda t: 0.5 * (c[0, 1] ** 2 + c[0, 0] * c[1, 1])
                                * r ** np.asarray(t, dtype=float) / m, n)
    groups = np.repeat(np.arange(seeds), m)
    z = np.concatenate([complex_ou(rng, n, m, decay, 0.5, L) for _ in range(seeds)], axis=2)
    err, _, closed, _, _, u = gaussian_modes_error(z, [(0, 1)], groups, np.full(m * seeds, 1.0 / m), seeds)
    err, u = err[0], u[0]
    ratio = (err / sigma) ** 2
    assert closed.all()
    assert abs(ratio.mean() - 1) < 3 * ratio.std() / math.sqrt(seeds) + 0.05, ratio.mean()
    shell = (z[:, 0] * np.conj(z[:, 1])).real.reshape(n, seeds, m).mean(axis=2).mean(axis=0)
    z2 = ((shell - c[0, 1]) / err) ** 2
    predicted = (4 * u ** 2).mean()
    assert abs(z2.mean() - (1 + predicted)) < 3 * z2.std() / math.sqrt(seeds), (z2.mean(), predicted)



def test_gaussian_errors_of_a_lagged_cross_pair():
    """A cross pair out of equilibrium's time symmetry: ``z_1(t) = z_0(t − d) + noise`` (white,
    variance 0.3), so ``|F_01(t)| ≠ |F_10(t)|``; Isserlis' ``A(t) = ½ Re[F_01 F_10* + F_00
    F_11*](t)`` with ``F_00 = a^t``, ``F_01(t) = F_00(t + d)``, ``F_10(t) = F_00(t − d)``,
    ``F_11 = F_00 + 0.3 δ_t``, whence the exact error of the shell mean of ``Re(z_0 z_1*)``:
    the estimate's mean ``σ̂²/σ²`` is 1 within 3 of its sampling error plus 3 % (the lag
    covariance B summed over both signs of the lag; over one sign, doubled, it read 1.15)."""
    rng = np.random.default_rng(33)
    n, m, seeds, decay, omega, d = 1001, 4, 300, 0.05, 0.5, 15
    a = np.exp(-decay + 1j * omega)

    def F00(t):
        t = np.asarray(t)
        return np.where(t >= 0, a ** np.abs(t), np.conj(a) ** np.abs(t))

    lags = np.arange(-(n - 1), n)
    F01, F10 = F00(lags + d), F00(lags - d)
    F11 = F00(lags) + 0.3 * (lags == 0)
    acov = 0.5 * (F01 * np.conj(F10) + F00(lags) * np.conj(F11)).real / m
    sigma = math.sqrt(((1 - np.abs(lags) / n) * acov).sum() / n)
    groups = np.repeat(np.arange(seeds), m)
    z = np.empty((n, 2, m * seeds), dtype=complex)
    for s in range(seeds):
        x = complex_ou(rng, n + d, m, decay, omega)[:, 0]
        noise = (rng.normal(size=(n, m)) + 1j * rng.normal(size=(n, m))) * math.sqrt(0.3 / 2)
        z[:, 0, s * m:(s + 1) * m] = x[d:]
        z[:, 1, s * m:(s + 1) * m] = x[:n] + noise
    err = gaussian_modes_error(z, [(0, 1)], groups, np.full(m * seeds, 1.0 / m), seeds)[0][0]
    ratio = (err / sigma) ** 2
    assert abs(ratio.mean() - 1) < 3 * ratio.std() / math.sqrt(seeds) + 0.03, ratio.mean()

def test_mean_and_error_of_uncorrelated_samples_is_s_over_root_n(rng):
    x = rng.normal(size=(500, 3))
    mean, err, tau, closed = mean_and_error(x, tau=np.full(3, 0.5))
    assert np.allclose(err, x.std(axis=0, ddof=1) / math.sqrt(500), rtol=1e-12)
    assert np.allclose(mean, x.mean(axis=0))


# ---- dynamic ------------------------------------------------------------------------------
def ou_modes(rng, n, shape, length, dt, gamma, omega0, S0, both=False):
    """Real fields whose modes k (half of them; the rest their conjugates) are exact complex OU
    processes with F(k, t) = S0 e^{-γ|t|} e^{-iω0 t} (a wave along +k), or, with ``both``,
    S0 e^{-γ|t|} cos(ω0 t) (equal waves along ±k)."""
    N = math.prod(shape)
    dV = cell_volume(shape, length)
    var = N * S0 / dV                                               # E|Â|^2
    r = math.exp(-gamma * dt)

    def ou(freq, v):
        a = np.empty((n,) + shape, dtype=complex)
        xi = (rng.normal(size=(n,) + shape) + 1j * rng.normal(size=(n,) + shape)) / math.sqrt(2)
        a[0] = math.sqrt(v) * xi[0]
        step = r * np.exp(-1j * freq * dt)
        for t in range(1, n):
            a[t] = step * a[t - 1] + math.sqrt(v * (1 - r * r)) * xi[t]
        return a

    A = ou(omega0, var / 2) + ou(-omega0, var / 2) if both else ou(omega0, var)
    m = np.meshgrid(*[np.rint(np.fft.fftfreq(s) * s).astype(int) for s in shape], indexing="ij")
    flat = np.ravel_multi_index(tuple(mm % s for mm, s in zip(m, shape)), shape)
    partner = np.ravel_multi_index(tuple((-mm) % s for mm, s in zip(m, shape)), shape)
    upper = flat < partner                                          # one of each ±k pair
    spec = np.zeros_like(A)
    Af = A.reshape(n, -1)
    sf = spec.reshape(n, -1)
    sf[:, flat[upper]] = Af[:, flat[upper]]
    sf[:, partner[upper]] = np.conj(Af[:, flat[upper]])
    axes = tuple(range(1, len(shape) + 1))
    return np.fft.ifftn(spec, axes=axes).real


def windowed_expectation(omega, dt, gamma, omega0, S0, w, both=False):
    """E of the estimator: Δt Σ_τ F(τΔt) e^{iωτΔt} Σ_j w_j w_{j+τ} / Σ w², F in closed form."""
    L = w.size
    tau = np.arange(-(L - 1), L)
    R = np.correlate(w, w, mode="full")
    env = S0 * np.exp(-gamma * np.abs(tau) * dt)
    F = env * (np.cos(omega0 * tau * dt) if both else np.exp(-1j * omega0 * tau * dt))
    return (dt * (F[None, :] * R[None, :] * np.exp(1j * np.outer(omega, tau * dt))).sum(axis=1)
            / np.sum(w * w)).real


def lorentzian(omega, gamma, omega0, S0, both=False):
    one = lambda w0: 2 * gamma * S0 / (gamma ** 2 + (omega - w0) ** 2)   # noqa: E731
    return 0.5 * (one(omega0) + one(-omega0)) if both else one(omega0)


def pooled_ok(z):
    spread = math.sqrt(np.var(z ** 2) / (z.size / 2))              # neighbouring ω correlated
    return abs(np.mean(z ** 2) - 1) < 3 * spread, (np.mean(z ** 2), spread)


@pytest.mark.parametrize("both", [False, True])
def test_ou_modes_give_the_windowed_lorentzian_and_integrate_to_S(rng, both):
    from scipy.signal import get_window
    shape, length, dt, gamma, omega0, S0 = (8, 6), (1.0, 1.0), 0.05, 1.0, 6.0, 0.3
    n, segment = 4096, 512
    a = ou_modes(rng, n, shape, length, dt, gamma, omega0, S0, both)
    ds = frames_dataset({"rho": a}, length, dt=dt)
    modes = [(1, 0), (-1, 0), (2, 1)]
    D = dynamic_structure(ds, "rho", k=modes, segment=segment)
    assert D.attrs["segments"] == 15 and D.S_rho_rho.dims == ("mode", "omega")
    omega = D.omega.values
    w = get_window("hann", segment)
    for i, (mx, my) in enumerate(modes):
        # mode -k carries the conjugate: its wave runs the other way, its peak is at -ω0
        sign = -1 if (mx, my) == (-1, 0) else 1
        expected = windowed_expectation(omega, dt, gamma, sign * omega0, S0, w, both)
        est, err = D.S_rho_rho.values[i], D.S_rho_rho_stderr.values[i]
        ok, info = pooled_ok((est - expected) / err)
        assert ok, (modes[i], info)
        # the window's smoothing of the (sampled) Lorentzian: within 3 % near its peaks
        peak = np.abs(np.abs(omega) - omega0) < 2 * gamma if both else np.abs(omega - sign * omega0) < 2 * gamma
        true = lorentzian(omega, gamma, sign * omega0, S0, both)
        assert np.max(np.abs(expected[peak] / true[peak] - 1)) < 0.03
        if not both:
            assert omega[np.argmax(expected)] == pytest.approx(sign * omega0, abs=0.25)
        # ∫ S dω/2π = S(k)
        integral, ierr = float(D.S_rho_rho_integral[i]), float(D.S_rho_rho_integral_stderr[i])
        assert abs(integral - S0) < 3 * ierr, (integral, S0, ierr)
        assert ierr < 0.1 * S0


def test_shells_of_a_dynamic_structure_factor_are_even_in_omega(rng):
    shape, length, dt = (8, 8), (1.0, 1.0), 0.05
    a = ou_modes(rng, 2048, shape, length, dt, 1.0, 6.0, 0.3)
    D = dynamic_structure(frames_dataset({"rho": a}, length, dt=dt), "rho", segment=256)
    S = D.S_rho_rho.values
    # ±k both in each shell, their waves opposite: S(k, ω) = S(k, -ω) exactly (ω = 0 ... ±)
    inner = S[:, 1:]
    assert np.allclose(inner, inner[:, ::-1], rtol=1e-12)
    static = static_structure(frames_dataset({"rho": a}, length, dt=dt), per_mode=False)
    z = (D.S_rho_rho_integral.values - static.S_rho_rho.values) / static.S_rho_rho_stderr.values
    assert within(z), z


def test_dynamic_refuses_non_uniform_frames_and_bad_modes(rng):
    a = rng.normal(size=(20, 8, 8))
    ds = frames_dataset({"rho": a}, (1.0, 1.0))
    t = ds.time.values.copy()
    t[5:] += 0.01
    with pytest.raises(ValueError, match="not uniformly spaced"):
        dynamic_structure(ds.assign_coords(time=t))
    for bad, match in (([(0, 0)],  "k = 0"), ([(4, 0)], "Nyquist"), ([(-4, 1)], "Nyquist"),
                       ([(5, 0)], "outside"), ([(1,)], "2 integers")):
        with pytest.raises(ValueError, match=match):
            dynamic_structure(ds, k=bad)
    with pytest.raises(ValueError, match="window='nope'"):
        dynamic_structure(ds, window="nope")
    with pytest.raises(ValueError, match="discard=5: beyond"):
        static_structure(ds, discard=5.0)
    with pytest.raises(ValueError, match="fields='p'"):
        static_structure(ds, fields=["rho", "p"])


# ---- the command --------------------------------------------------------------------------
SI = {"length": "m", "time": "s", "rho": "kg m-3", "vx": "m s-1", "T": "K"}


@pytest.fixture
def run_file(tmp_path, rng):
    shape = (12, 10)
    fields = {f: rng.normal(0.0, 1.0, (40,) + shape) for f in ("rho", "vx", "T")}
    path = tmp_path / "run.nc"
    frames_dataset(fields, (1.0, 1.0), units=SI).to_netcdf(path)
    return path


def test_the_command_writes_the_structure_factors_with_units_and_a_figure(tmp_path, run_file, capsys):
    from inthydro.cli import main
    out, fig = tmp_path / "S.nc", tmp_path / "S.png"
    assert main(["structure", str(run_file), "--discard", "1.0", "--out", str(out), "--plot",
                 str(fig), "--expected", "rho=0.0083333"]) == 0
    assert "30 frames" in capsys.readouterr().out
    with xr.open_dataset(out) as S:
        assert S.S_rho_rho.attrs["units"] == "kg2 m-4"          # (kg m-3)^2 m^2 in 2D
        assert S.S_rho_vx_imag_mode.attrs["units"] == "kg s-1"        # kg m-3 m s-1 m2
        assert S.S_T_T.attrs["units"] == "K2 m2" and S.k.attrs["units"] == "m-1"
        assert {"S_rho_vx_stderr", "S_vx_T_neff", "S_vx_T_imag_mode", "modes", "S_T_T_mode"} <= set(S.data_vars)
        assert S.attrs["frames"] == 30 and S.attrs["time_first"] == pytest.approx(1.0)
    assert fig.stat().st_size > 10_000
    dyn = tmp_path / "D.nc"
    assert main(["structure", str(run_file), "--dynamic", "--segment", "16", "--mode", "1,0",
                 "--out", str(dyn), "--plot", str(tmp_path / "D.png"), "--quiet"]) == 0
    with xr.open_dataset(dyn) as D:
        assert D.S_rho_rho.dims == ("mode", "omega")
        assert D.S_rho_rho.attrs["units"] == "kg2 m-4 s" and D.omega.attrs["units"] == "s-1"
    # never replaced without --overwrite
    assert main(["structure", str(run_file), "--out", str(out)]) == 2
    assert "file exists" in capsys.readouterr().err


@pytest.mark.parametrize("extra, message", [
    (["--fields", "rho,p"], "fields='p': not a field"),
    (["--discard", "10"], "discard=10: beyond the run's frames"),
    (["--dynamic", "--fields", "rho,vx"], "--dynamic takes one field"),
    (["--dynamic", "--errors", "window"], "errors='window': only without --dynamic"),
    (["--errors", "markov"], "errors='markov': fields=['rho', 'vx', 'T'] do not hold"),
])
def test_the_command_refuses_bad_input_in_one_line(tmp_path, run_file, capsys, extra, message):
    from inthydro.cli import main
    assert main(["structure", str(run_file), "--out", str(tmp_path / "S.nc"), *extra]) == 2
    err = capsys.readouterr().err
    assert message in err and err.count("\n") == 1, err


@pytest.mark.parametrize("extra, message", [
    (["--expected", "bogus=1", "--plot", "S.png"], "expected='bogus': not a field"),
    (["--expected", "rho=1e-4", "--fields", "vx", "--plot", "S.png"], "expected='rho': not a field"),
    (["--expected", "rho=1e-4"], "expected='rho=1e-4': lines on the figure, which needs --plot"),
    (["--expected", "rho=1e-4", "--dynamic", "--segment", "16", "--plot", "S.png"],
     "expected=rho: lines of S_AA are drawn on a static figure only"),
    (["--expected", "rho=-1", "--plot", "S.png"], "expected='rho=-1': rho must be a finite number > 0"),
])
def test_the_command_checks_every_option_before_it_writes(tmp_path, run_file, capsys, extra,
                                                          message):
    """A refused option leaves no output behind (which would block the corrected rerun)."""
    from inthydro.cli import main
    extra = [str(tmp_path / a) if a == "S.png" else a for a in extra]
    assert main(["structure", str(run_file), "--out", str(tmp_path / "S.nc"), *extra]) == 2
    errors = capsys.readouterr().err.splitlines()     # nothing computed, so no warning either
    assert len(errors) == 1 and message in errors[0], errors
    assert sorted(p.name for p in tmp_path.iterdir()) == ["run.nc"]


def test_the_command_refuses_non_uniform_frames_for_dynamic(tmp_path, run_file, capsys):
    from inthydro.cli import main
    with xr.open_dataset(run_file) as ds:
        t = ds.time.values.copy()
        t[10:] += 0.03
        ds.assign_coords(time=("time", t, ds.time.attrs)).to_netcdf(tmp_path / "uneven.nc")
    assert main(["structure", str(tmp_path / "uneven.nc"), "--dynamic",
                 "--out", str(tmp_path / "D.nc")]) == 2
    err = capsys.readouterr().err
    assert "not uniformly spaced" in err and err.count("\n") == 1


def test_the_thinned_series_keep_which_modes_are_their_own_conjugates(monkeypatch, rng):
    """Where the series would exceed the cap, each shell keeps an evenly spread, reweighted subset
    of its modes: a kept mode that is its own conjugate (the Nyquist modes, with
    include_nyquist) is still marked real, as in the full set (the flag was read from the
    reweighted weights and lost)."""
    import inthydro.fluctuations.structure as structure
    from inthydro.fluctuations.structure import Wavevectors, _series_modes
    from inthydro.io.frames import GridFrames

    ds = frames_dataset({"rho": rng.normal(size=(4, 8, 8))}, (1.0, 1.0))
    wv = Wavevectors(GridFrames(ds), include_nyquist=True)
    rows, _, _, real = _series_modes(wv, 1)
    assert real.any() and not real.all()
    monkeypatch.setattr(structure, "SERIES_VALUES", 3 * wv.shells.size)
    thin_rows, _, _, thin_real = _series_modes(wv, 1)
    assert thin_rows.size < rows.size and thin_real.any()
    full = dict(zip(rows.tolist(), real.tolist()))
    assert [full[r] for r in thin_rows.tolist()] == thin_real.tolist()
