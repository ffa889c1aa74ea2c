"""The exact Ornstein–Uhlenbeck update of the linearized fluctuating equations and the equilibrium
start (docs/theory/fluctuations.md#fluctuations): static structure factors at every k of a 32² grid
for three kernels and two fluids and for the navier-stokes reference (with the exact update and with
the nonlinear stochastic RK3), the frames as exact samples of the linear process in time,
conservation, the frozen modes, the refusals, and the equilibrium start's statistics, seed and
restart.

Statistics.  Frames ``Δt_far = 40/λ_min`` apart (``λ_min`` the slowest decay rate of any evolved
mode, from :class:`~inthydro.fluctuations.modes.LinearFluctuations`) are independent: the exact
update's ``E = exp(L Δt)`` is then below ``e^{-40}`` on every mode, whatever Δt, which no
approximate stepper allows — the Gaussian kernel's modes near the grid's corners relax at
``ν (k f̂)² ~ 1e-7`` (``f̂ = e^{-(k r0)²/4} ~ 1e-5`` at ``|k| = 21``, ``r0 = 0.3``), and would take
1e8 time units.  Independent frames make every error exact: the scatter of the frames over
``√F``.  Each wavevector's auto term ``ΔV|δÂ|²/N`` is then ``S_eq`` times an exponential
variable (a complex Gaussian mode), so its mean over F frames is ``S_eq Gamma(F)/F`` exactly;
cross terms and shells are held to normal z-scores from their measured errors.

"Every k within 3σ" is family-wise (as in tests/test_structure.py): M values all inside the
two-sided bound that M independent ones pass with probability 0.9973 (4.6σ for 7680), plus their
pooled ``⟨z²⟩ = 1`` within 3 of its own sampling error — a 3σ test on each of thousands of values
would fail by chance, and a χ² alone would miss one bad mode among thousands.
"""
import math
from pathlib import Path

import numpy as np
import pytest
import xarray as xr
from scipy import stats

from inthydro import Grid, Interpolant, kernel
from inthydro.cli import main
from inthydro.fluctuations.equilibrium import equilibrium_sample
from inthydro.fluctuations.modes import LinearFluctuations
from inthydro.fluctuations.noise import RandomFluxes
from inthydro.fluctuations.stream import generator
from inthydro.fluctuations.structure import static_structure
from inthydro.fluid import IdealGas, Transport, VanDerWaals
from inthydro.models.integral import IntegralModel
from inthydro.models.navier_stokes import NavierStokesModel
from inthydro.simulation import Simulation
from inthydro.integrators import Equation

RHO0, T0 = 1.2, 0.9
#: k_B small enough that the fluctuations are small: δρ/ρ0 = √(S_ρρ/ΔV)/ρ0 ≈ 5e-3 on a 32²
#: grid of 2π, so the nonlinear map from (ρ, j, e) to (ρ, v, T) changes S by ~(δρ/ρ0)² ~ 3e-5,
#: far below the 7e-4 error of the all-k means
KB = 1e-6
TRANSPORT = Transport(0.5, 0.5, 0.5)
IDEAL = IdealGas(1.0, 1.4)
#: at ρ0 = 1.2, T0 = 0.9: c_T² = RT/(1−bρ)² − 2aρ = 0.4985 against the ideal gas's 0.9 (S_ρρ
#: 1.8 times the ideal one), adiabatic c² = 1.03 > 0: clearly non-ideal, and stable
VDW = VanDerWaals(1.0, 1.4, a=0.35, b=0.15)
FLUIDS = {"ideal": IDEAL, "vdw": VDW}
KERNELS = ("exponential", "gaussian", "wendland-c4")
R0 = 0.3
#: the probability with which a whole family of z-scores may fail by chance
FAMILY_P = 0.0027


def _model(name, eos, grid, isothermal=None):
    if name == "navier-stokes":
        return NavierStokesModel(grid, eos, TRANSPORT, isothermal=isothermal)
    return IntegralModel(Interpolant(grid, kernel(name, R0)), eos, TRANSPORT, isothermal=isothermal)


def _uniform(model):
    g = model.grid
    return model.conserved(np.full(g.shape, RHO0), np.zeros((g.ndim,) + g.shape), np.full(g.shape, T0))


def _primitives(model, y):
    rho, v, T = model.primitives(y)
    return np.concatenate([rho[None], v] + ([T[None]] if model.energy else []))


def _simulation(model, dt, seed, stream="pcg64"):
    """The exact update of ``model`` at ``Δt = dt``, its normals by ``stream``: the chunked
    PCG64 streams, for which these tests' seeds were drawn — a test of the exact update's
    statistics, not of a generator's (tests/test_philox.py tests the default counter-based
    normals themselves; under them the reference's checks here failed 2 of 120 seeds, under
    PCG64 0 of 120, against about 1.6 % by design)."""
    equation = Equation(model.rhs, RandomFluxes(model, KB, generator=stream), generator(seed))
    return Simulation(model, "ornstein-uhlenbeck", dt=dt, noise=equation)


def _far_apart(modes):
    """``40/λ_min``: frames this far apart are independent (module docstring)."""
    rates = -np.linalg.eigvals(modes.drift()[modes.evolved]).real
    return 40.0 / rates.min(axis=-1).min()


def _ou_frames(model, frames, seed):
    """``frames`` independent frames of the primitive fields (``(F, n, *shape)``), each one
    exact-update step of ``Δt_far`` after the last, through :class:`Simulation`."""
    modes = LinearFluctuations(model, KB, RHO0, T0)
    dt = _far_apart(modes)
    sim = _simulation(model, dt, seed)
    y = _uniform(model)
    out = np.empty((frames, modes.size) + model.grid.shape)
    for i in range(frames):
        y, _ = sim.advance(y, 0.0, dt)
        out[i] = _primitives(model, y)
    return out, modes


def family_bound(m, p=FAMILY_P):
    """|z| that m independent standard normals all stay below with probability 1 − p."""
    return float(stats.norm.isf(0.5 * (1 - (1 - p) ** (1.0 / m))))


def _independent(grid):
    """The half spectrum's modes, one of each ±k pair, without k = 0 and the Nyquist modes:
    a boolean mask of ``grid.spectral_shape`` and their ``|k|``."""
    k = np.stack(np.meshgrid(*[2 * np.pi * np.fft.fftfreq(n, L / n) for n, L in
                               zip(grid.shape[:-1], grid.length[:-1])],
                             2 * np.pi * np.fft.rfftfreq(grid.shape[-1], grid.length[-1] / grid.shape[-1]),
                             indexing="ij"))
    labels = np.meshgrid(*[np.rint(np.fft.fftfreq(n) * n) for n in grid.shape[:-1]],
                         np.arange(grid.shape[-1] // 2 + 1), indexing="ij")
    keep = np.ones(grid.spectral_shape, bool)
    for m, n in zip(labels, grid.shape):
        if n % 2 == 0:
            keep &= np.abs(m) != n // 2
    last = labels[-1]
    # on the plane k_last = 0 the modes come in ±k pairs: keep those whose first nonzero label
    # is > 0
    lead = np.zeros(grid.spectral_shape)
    for m in labels[:-1]:
        lead = np.where(lead != 0, lead, m)
    keep &= (last > 0) | (lead > 0)
    return keep, np.sqrt(np.sum(k * k, axis=0))[keep]


class ModeStatistics:
    """Per-wavevector, per-shell and all-k statistics of independent frames of primitive fields,
    each pair's ``ΔV δÂ δB̂*/N`` divided by ``√(C_AA C_BB)`` (so that the autos are 1 and the
    cross terms 0 in equilibrium): real parts of every pair ``A ≤ B``, imaginary parts of
    ``A < B``."""

    def __init__(self, frames, modes, block=250):
        grid = modes.model.grid
        self.names = modes.variables
        keep, self.kmag = _independent(grid)
        C = np.diag(modes.covariance)
        n = len(self.names)
        self.pairs = [(a, b) for a in range(n) for b in range(a, n)]
        self.parts = [(a, b, "real") for a, b in self.pairs] + [(a, b, "imag") for a, b in self.pairs if a != b]
        self.auto = np.array([a == b for a, b, _ in self.parts])
        shells = np.rint(self.kmag / min(2 * np.pi / L for L in grid.length)).astype(int)
        self.shells = np.unique(shells)
        shell_of = np.searchsorted(self.shells, shells)
        x = self.kmag / self.kmag.max()
        slope_weights = (x - x.mean()) / np.sum((x - x.mean()) ** 2)
        F = frames.shape[0]
        self.frames = F
        total = np.zeros((len(self.parts), keep.sum()))
        square = np.zeros_like(total)
        self.shell_series = np.empty((F, len(self.parts), self.shells.size))
        self.mean_series = np.empty((F, len(self.parts)))
        self.slope_series = np.empty((F, len(self.parts)))
        counts = np.bincount(shell_of)
        norm = grid.cell_volume / grid.size
        axes = tuple(range(2, frames.ndim))
        for start in range(0, F, block):
            chunk = frames[start:start + block]
            X = np.fft.rfftn(chunk - chunk.mean(axis=axes, keepdims=True), axes=axes)[..., keep]
            V = np.empty((chunk.shape[0], len(self.parts), X.shape[-1]))
            for p, (a, b, part) in enumerate(self.parts):
                prod = X[:, a] * np.conj(X[:, b]) * norm / math.sqrt(C[a] * C[b])
                V[:, p] = prod.real if part == "real" else prod.imag
            total += V.sum(axis=0)
            square += (V ** 2).sum(axis=0)
            sl = slice(start, start + chunk.shape[0])
            for s in range(self.shells.size):
                self.shell_series[sl, :, s] = V[..., shell_of == s].mean(axis=-1)
            self.mean_series[sl] = V.mean(axis=-1)
            self.slope_series[sl] = V @ slope_weights
        self.mode_mean = total / F
        self.mode_error = np.sqrt(np.maximum(square / F - self.mode_mean ** 2, 0) / (F - 1))
        self.shell_counts = counts

    @staticmethod
    def _mean_error(series):
        return series.mean(axis=0), series.std(axis=0, ddof=1) / math.sqrt(series.shape[0])

    def expected(self):
        return self.auto.astype(float)

    def check_modes(self):
        """Every wavevector's value inside the family-wise bound: the autos by their exact Gamma
        law, the cross terms by normal z-scores; and the pooled ⟨z²⟩ = 1."""
        F = self.frames
        auto = self.mode_mean[self.auto]
        p_auto = 2 * np.minimum(stats.gamma.cdf(auto * F, F), stats.gamma.sf(auto * F, F))
        z_cross = self.mode_mean[~self.auto] / self.mode_error[~self.auto]
        p_cross = 2 * stats.norm.sf(np.abs(z_cross))
        m = p_auto.size + p_cross.size
        floor = 1 - (1 - FAMILY_P) ** (1.0 / m)
        worst = min(p_auto.min(), p_cross.min())
        assert worst > floor, (worst, floor, self._worst())
        z = np.concatenate([((auto - 1) * math.sqrt(F)).ravel(), z_cross.ravel()])
        spread = math.sqrt(np.var(z ** 2) / z.size)
        assert abs(np.mean(z ** 2) - 1) < 3 * spread, (np.mean(z ** 2), spread)
        return m

    def _worst(self):
        z = (self.mode_mean - self.expected()[:, None]) / self.mode_error
        p, i = np.unravel_index(np.argmax(np.abs(z)), z.shape)
        return self.parts[p], float(self.kmag[i]), float(z[p, i])

    def check_shells(self):
        mean, err = self._mean_error(self.shell_series)
        # the imaginary parts' shell average is 0 only because one of each ±k pair is kept
        z = (mean - self.expected()[:, None]) / err
        assert np.all(np.abs(z) < family_bound(z.size)), np.abs(z).max()

    def all_k(self):
        """The all-k mean of each part and its error."""
        return self._mean_error(self.mean_series)

    def slopes(self):
        """The straight-line fit ``a + b |k|/k_max`` over the modes: ``b`` per part and its error
        (the fit is linear in the data, so fitting each frame and averaging is the fit of the
        mean, and the frames' scatter is its error)."""
        return self._mean_error(self.slope_series)

    def pooled_auto_slope(self):
        return self._mean_error(self.slope_series[:, self.auto].mean(axis=1))


def _check_static(stats_, level=2e-3):
    """The static structure factors at their equilibrium values at every k (module doc), their
    all-k means (16 parts: 4 autos, 6 cross terms' real and imaginary parts) within the
    family-wise bound (3.8σ for 16) of them with σ below ``level`` (≪ 1 %), cross terms 0; the
    fitted change of S from k = 0 to k_max 0 within the family-wise bound for each part and
    within 1 % pooled over the fields, where 3σ < 1 %: the test resolves a 1 % tilt.  (Each part
    at 3σ alone, two families of 16 would fail 8 % of realizations by chance: measured over 120
    seeds of the reference, 12.5 % with the counter-based normals, 5.8 % with the chunked
    PCG64 ones.)"""
    stats_.check_modes()
    stats_.check_shells()
    mean, err = stats_.all_k()
    expected = stats_.expected()
    assert np.all(np.abs(mean - expected) < family_bound(mean.size) * err), (mean - expected) / err
    assert np.all(err[stats_.auto] < level), err[stats_.auto]
    b, berr = stats_.slopes()
    assert np.all(np.abs(b) < family_bound(b.size) * berr), b / berr
    pooled, perr = stats_.pooled_auto_slope()
    assert 3 * perr < 0.01, perr
    assert abs(pooled) < 3 * perr, (pooled, perr)
    return mean[stats_.auto], b[stats_.auto], pooled, perr


STATIC = [(name, fluid) for fluid in FLUIDS for name in KERNELS] + [("navier-stokes", "vdw")]


@pytest.mark.parametrize("name, fluid", STATIC)
def test_static_structure_factors_are_the_thermodynamic_values_at_every_k(name, fluid):
    """32², continuum quadrature (or the reference), 1500 independent frames of the exact
    update: ``S_ρρ = ρ0 k_B T0/c_T²``, ``S_vv = k_B T0/ρ0`` per component,
    ``S_TT = k_B T0²/(ρ0 c_v)``, cross terms 0, at each of the 480 independent wavevectors and
    on every shell (module doc); flat: the all-k mean within 3σ ≈ 0.2 % of the value, each
    field's fitted change from k = 0 to k_max consistent with 0, the four fields' pooled
    change consistent with 0 and resolved to 3σ < 1 %."""
    grid = Grid((32, 32))
    model = _model(name, FLUIDS[fluid], grid)
    frames, modes = _ou_frames(model, 1500, seed=100 + STATIC.index((name, fluid)))
    C = np.diag(modes.covariance)
    cT2 = FLUIDS[fluid].dP_drho(RHO0, T0)
    np.testing.assert_allclose(C, [RHO0 * KB * T0 / cT2, KB * T0 / RHO0, KB * T0 / RHO0,
                                   KB * T0 ** 2 / (RHO0 * FLUIDS[fluid].cv)], rtol=1e-14)
    if fluid == "vdw":                                   # clearly non-ideal (docs/theory/fluctuations.md#fluctuations)
        assert C[0] / (RHO0 * KB * T0 / IDEAL.dP_drho(RHO0, T0)) == pytest.approx(1.8, abs=0.05)
    if name == "gaussian":                               # the nearly undamped corners
        assert 1e-8 < 40.0 / _far_apart(modes) < 1e-6
    statistics = ModeStatistics(frames, modes)
    assert statistics.kmag.size == 480
    _check_static(statistics)


def _exponential(L, h):
    """``exp(L h)`` per mode from the eigenvectors of L: another algorithm than the Padé
    approximant of :func:`scipy.linalg.expm` that the update uses."""
    w, V = np.linalg.eig(L)
    np.testing.assert_allclose((V * w[..., None, :]) @ np.linalg.inv(V), L, atol=1e-12 * np.abs(L).max())
    return (V * np.exp(w * h)[..., None, :]) @ np.linalg.inv(V)


def test_consecutive_frames_are_the_linear_process_sampled_exactly():
    """Gaussian kernel, van der Waals, 16²: 1000 independent pairs of frames ``(x_a, x_b)``,
    ``x_a`` one step of ``Δt_far`` after the previous pair (so independent of it), ``x_b`` one step
    of ``h = 1`` after ``x_a``, at which ``E = exp(L h)`` has spectral radius 0.7 to 0.93 on
    every mode.  At every wavevector, ``⟨x_b x_a†⟩ = E C`` (all 16 complex entries) and
    ``⟨x_b x_b†⟩ = C``: the frames are the linear process sampled exactly in time, and the
    statistics after a step whose E is far from 0 are still the equilibrium ones (the
    increment's covariance is ``C − E C E†``).  E here is from the eigenvectors of the drift
    (tests/test_modes.py holds L to the model's own rhs), not from the update's expm."""
    grid = Grid((16, 16))
    model = _model("gaussian", VDW, grid)
    modes = LinearFluctuations(model, KB, RHO0, T0)
    far, h, pairs = _far_apart(modes), 1.0, 1000
    equation = Equation(model.rhs, RandomFluxes(model, KB), generator(5))
    sim_far = Simulation(model, "ornstein-uhlenbeck", dt=far, noise=equation)
    sim_h = Simulation(model, "ornstein-uhlenbeck", dt=h, noise=equation)
    y = _uniform(model)
    a = np.empty((pairs, modes.size) + grid.shape)
    b = np.empty_like(a)
    for i in range(pairs):
        y, _ = sim_far.advance(y, 0.0, far)
        a[i] = _primitives(model, y)
        y, _ = sim_h.advance(y, 0.0, h)
        b[i] = _primitives(model, y)
    keep, _ = _independent(grid)
    L = modes.drift()[keep]
    E = _exponential(L, h)
    radius = np.abs(np.linalg.eigvals(E)).max(axis=-1)
    assert radius.min() > 0.7 and radius.max() < 0.95
    C = np.diag(modes.covariance)
    scale = np.sqrt(np.outer(C, C))
    expected = E @ modes.covariance / scale                                  # (M, n, n)
    axes = (2, 3)
    Xa = np.fft.rfftn(a - a.mean(axis=axes, keepdims=True), axes=axes)[..., keep]
    Xb = np.fft.rfftn(b - b.mean(axis=axes, keepdims=True), axes=axes)[..., keep]
    lag = np.einsum("fim,fjm->fmij", Xb, np.conj(Xa)) * grid.cell_volume / grid.size / scale
    mean = lag.mean(axis=0)
    z = np.concatenate([((mean.real - expected.real) / (lag.real.std(axis=0, ddof=1) / math.sqrt(pairs))).ravel(),
                        ((mean.imag - expected.imag) / (lag.imag.std(axis=0, ddof=1) / math.sqrt(pairs))).ravel()])
    assert np.all(np.abs(z) < family_bound(z.size)), np.abs(z).max()
    spread = math.sqrt(np.var(z ** 2) / z.size)
    assert abs(np.mean(z ** 2) - 1) < 3 * spread, (np.mean(z ** 2), spread)
    # E C is resolved, not just bounded: frames without memory (E = 0) would fail on most of
    # the diagonal
    diagonal = np.diagonal(mean.real, axis1=-2, axis2=-1)
    error = np.diagonal(lag.real.std(axis=0, ddof=1), axis1=-2, axis2=-1) / math.sqrt(pairs)
    assert np.mean(np.abs(diagonal / error) > family_bound(z.size)) > 0.5
    static = ModeStatistics(b, modes)
    static.check_modes()
    static.check_shells()
    mean, err = static.all_k()
    assert np.all(np.abs(mean - static.expected()) < 3 * err)


RK3_CASE = """[grid]
shape = [16, 16]
[model]
equations = "navier-stokes"
[fluid]
eos = "van-der-waals"
gas_constant = 1.0
gamma = 1.4
a = 0.35
b = 0.15
viscosity = 0.1
bulk_viscosity = 0.1
conductivity = 0.3
[initial]
type = "uniform"
density = 1.2
temperature = 0.9
[time]
t_end = {t_end}
dt = {dt}
integrator = "{integrator}"
[output]
every = {every}
[fluctuations]
enabled = true
boltzmann = 1e-6
seed = {seed}
start = "{start}"
"""


def _case(tmp_path, name="case", t_end=1.0, dt=0.01, every=0.25, integrator="rk3-stochastic",
          seed=3, start="equilibrium"):
    path = tmp_path / f"{name}.toml"
    path.write_text(RK3_CASE.format(t_end=t_end, dt=dt, every=every, integrator=integrator,
                                    seed=seed, start=start))
    return str(path)


def _bands(S, name, value):
    """``S_name / value`` (value 1 for a cross term) averaged over all shells, over those inside
    ``|k| < π N/L`` and over the box's corners, each weighted by its modes, with errors from the
    shells' (independent) errors: ``[(mean, error)] * 3``."""
    inner = S.k.values < np.pi * 16 / (2 * np.pi)
    out = []
    for use in (np.ones_like(inner), inner, ~inner):
        w = S.modes.values * use / np.sum(S.modes.values * use)
        out.append((float(np.sum(w * S[f"S_{name}"].values)) / value,
                    float(np.sqrt(np.sum((w * S[f"S_{name}_stderr"].values) ** 2))) / value))
    return out


def test_the_nonlinear_reference_with_rk3_gives_the_same_static_values(tmp_path, recwarn):
    """The navier-stokes reference, van der Waals, 16², the nonlinear equations with the
    stochastic RK3 (``inthydro run``, ``fluctuations.start = "equilibrium"``), 50 time units
    (2.4 decay times of the slowest mode, ~100 of the typical one) at ``dt = 0.04`` and 0.02
    (``max rate × dt`` = 0.54 and 0.27), analysed by ``static_structure``.  At both steps the
    four autos (``/S_eq``) and six cross terms (``/√(S_AA S_BB)``) averaged over every shell,
    over the isotropic shells ``|k| < 8`` and over the corners, are at 1 and 0 within the family
    bound (3.8σ for 30 values; σ ≈ 1 % on all k), and the two steps' all-k means agree within
    3σ: RK3's Δt bias (the discrete Lyapunov solution: 0.04 % of S on average and 0.6 % at the
    corners at dt = 0.04, eight times less at 0.02) is below the statistical error.  Single
    shells are not held to 3σ here: with ~50 independent samples of the slowest modes the
    integrated-time errors of single shells have a Student-like tail (⟨z²⟩ = 1.3 to 1.5 over
    four seeds, as tests/test_structure.py notes for short runs); sums over shells do not."""
    cT2 = VDW.dP_drho(RHO0, T0)
    scale = {"rho": RHO0 * KB * T0 / cT2, "vx": KB * T0 / RHO0, "vy": KB * T0 / RHO0,
             "T": KB * T0 ** 2 / (RHO0 * VDW.cv)}
    names = list(scale)
    pairs = [(a, b) for i, a in enumerate(names) for b in names[i:]]
    means = []
    for dt, seed in ((0.04, 3), (0.02, 4)):        # two seeds: independent runs
        out = tmp_path / f"rk3_{dt}.nc"
        assert main(["run", _case(tmp_path, f"rk3_{dt}", t_end=50.0, dt=dt, every=0.5, seed=seed),
                     "--quiet",
                     "--out", str(out)]) == 0
        S = static_structure(out)
        z, per = [], {}
        for a, b in pairs:
            bands = _bands(S, f"{a}_{b}", math.sqrt(scale[a] * scale[b]))
            target = 1.0 if a == b else 0.0
            z += [(m - target) / e for m, e in bands]
            per[a, b] = bands[0]
            assert bands[0][1] < 0.015, (dt, a, b, bands[0])
        z = np.array(z)
        assert np.all(np.abs(z) < family_bound(z.size)), (dt, z)
        means.append(per)
    for pair in pairs:
        (m1, e1), (m2, e2) = means[0][pair], means[1][pair]
        assert abs(m1 - m2) < family_bound(len(pairs)) * math.hypot(e1, e2), (pair, m1, m2)
    assert not [w for w in recwarn if "Sokal" in str(w.message)]


def _fluctuating(model, seed=1):
    """A uniform state at rest plus an equilibrium sample (larger k_B: visible fluctuations)."""
    return equilibrium_sample(model, _uniform(model), 1e-3, generator(seed))


@pytest.mark.parametrize("name, fluid", [("exponential", "vdw"), ("navier-stokes", "ideal")])
def test_the_update_conserves_the_totals_and_leaves_the_frozen_modes(name, fluid):
    """Twenty steps of h = 1 from a fluctuating state: the box totals of ρ, j and e (the update
    keeps every field's k = 0 amplitude) move by round-off only; a Nyquist checkerboard put into
    the state (a mode the models never evolve) is carried unchanged; the state does change."""
    grid = Grid((16, 16))
    model = _model(name, FLUIDS[fluid], grid)
    y0 = _fluctuating(model)
    x, yy = np.meshgrid(np.arange(16), np.arange(16), indexing="ij")
    board = 1e-4 * (-1.0) ** x
    y0[1] += board                                     # momentum on the x Nyquist mode
    sim = _simulation(model, 1.0, seed=2)
    with pytest.warns(UserWarning, match="far from its uniform mean"):   # k_B = 1e-3 on 16²
        y, steps = sim.advance(y0, 0.0, 20.0)
    assert steps == 20
    scale = model.totals(np.abs(y0))
    assert np.all(np.abs(model.totals(y) - model.totals(y0)) <= 1e-14 * scale.max())
    nyquist = lambda f: np.mean(f * (-1.0) ** x)        # noqa: E731
    assert nyquist(y0[1]) == pytest.approx(1e-4, rel=1e-12)
    for c in range(y.shape[0]):
        assert abs(nyquist(y[c]) - nyquist(y0[c])) <= 1e-14 * np.abs(y0[c]).max(), c
    assert np.abs(y[1] - y0[1]).max() > 1e-3 * np.abs(y0[1]).max()     # the update did act


def test_a_mean_flow_is_refused_and_an_isothermal_model_works():
    """The update linearizes about a fluid at rest: a mean velocity is refused with a one-line
    error naming the integrator.  An isothermal model (state (ρ, j), three fields): the static
    S_ρρ = ρ0 k_B T0/c_T² and S_vv = k_B T0/ρ0 at every wavevector of a 16² grid (400
    independent frames, the criteria of the static test), totals conserved."""
    grid = Grid((16, 16))
    model = _model("gaussian", VDW, grid)
    y = _uniform(model)
    y[1] += 1e-3 * RHO0
    with pytest.raises(ValueError, match=r"^integrator='ornstein-uhlenbeck': the mean velocity "
                                         r"\[0\.001 0\.   \] is not 0") as info:
        _simulation(model, 1.0, seed=0).advance(y, 0.0, 1.0)
    assert "\n" not in str(info.value)
    iso = _model("wendland-c4", VDW, grid, isothermal=T0)
    frames, modes = _ou_frames(iso, 400, seed=9)
    assert frames.shape[1] == 3 and modes.variables == ("rho", "vx", "vy")
    static = ModeStatistics(frames, modes)
    static.check_modes()
    static.check_shells()
    mean, err = static.all_k()
    assert np.all(np.abs(mean - static.expected()) < 3 * err), (mean, err)


def test_the_equilibrium_start_has_covariance_C_at_every_k_and_keeps_the_totals():
    """``equilibrium_sample`` (van der Waals, Wendland C4, 16²), 1000 draws: at every wavevector
    and on every shell the primitive fields' S is C (the criteria of the static test); the totals
    of ρ and j are the initial state's to round-off."""
    grid = Grid((16, 16))
    model = _model("wendland-c4", VDW, grid)
    modes = LinearFluctuations(model, KB, RHO0, T0)
    rng = generator(21)
    y0 = _uniform(model)
    frames = np.empty((1000, modes.size) + grid.shape)
    totals = model.totals(y0)
    for i in range(frames.shape[0]):
        y = equilibrium_sample(model, y0, KB, rng)
        frames[i] = _primitives(model, y)
        if i < 5:
            drift = np.abs(model.totals(y) - totals)[:3]
            assert np.all(drift <= 1e-14 * model.totals(np.abs(y))[:3].max()), drift
    static = ModeStatistics(frames, modes)
    static.check_modes()
    static.check_shells()
    mean, err = static.all_k()
    assert np.all(np.abs(mean - static.expected()) < 3 * err), (mean, err)


def _fields(path):
    with xr.open_dataset(path) as ds:
        return {n: ds[n].values for n in ("rho", "vx", "vy", "T", "e")}, list(ds.random_state.values)


def test_equilibrium_start_with_the_exact_update_is_reproducible_and_restarts_exactly(tmp_path, capsys):
    """``fluctuations.start = "equilibrium"`` with ``time.integrator = "ornstein-uhlenbeck"``:
    the same seed gives the same run bit for bit, another seed another run; the first frame
    already fluctuates; a run stopped at t = 1 and restarted to 2 equals the uninterrupted one
    to 1e-15 of ρ0, e0, T0 and the sound speed (not bit for bit: the restart's update is built
    about its own state's mean); a bad ``start`` is refused with exit status 2 and one line naming the key."""
    kw = dict(t_end=2.0, dt=0.25, every=0.5, integrator="ornstein-uhlenbeck")
    case = _case(tmp_path, "ou", **kw)
    other = _case(tmp_path, "ou8", seed=8, **kw)
    for out, path in (("a.nc", case), ("b.nc", case), ("c.nc", other)):
        assert main(["run", path, "--quiet", "--out", str(tmp_path / out)]) == 0
    (a, sa), (b, sb), (c, _) = (_fields(tmp_path / f) for f in ("a.nc", "b.nc", "c.nc"))
    for name in a:
        np.testing.assert_array_equal(a[name], b[name])
    assert sa == sb and len(set(sa)) == len(sa)
    assert np.abs(a["vx"][0]).max() > 0                       # the start is a sample
    assert np.abs(a["vx"][-1] - c["vx"][-1]).max() > 1e-4
    part = tmp_path / "part.nc"
    assert main(["run", case, "--quiet", "--out", str(part), "--set", "time.t_end=1.0"]) == 0
    assert main(["run", case, "--quiet", "--restart", str(part)]) == 0
    d, sd = _fields(part)
    assert sd == sa
    # the restart linearizes about its own state's mean, the first run's to round-off: the
    # difference is the round-off of the O(1) state (velocities on the scale of the sound speed)
    c = float(VDW.sound_speed(RHO0, T0))
    for name in a:
        scale = c if name in ("vx", "vy") else np.abs(a[name]).max()
        assert np.abs(a[name] - d[name]).max() <= 1e-15 * scale, name
    capsys.readouterr()
    assert main(["run", case, "--quiet", "--set", "fluctuations.start=thermal"]) == 2
    err = capsys.readouterr().err.strip()
    assert err.startswith("inthydro: error: fluctuations.start='thermal'") and "\n" not in err, err


def test_the_exact_update_warns_far_from_uniform_and_the_equilibrium_start_is_checked(tmp_path, capsys):
    """A state far from its uniform mean (a Kelvin–Helmholtz shear layer at Mach ~0.8) runs under
    the exact update with a one-line warning that the nonlinear terms are dropped; a small
    perturbation runs without one; an equilibrium start whose sample is non-physical (k_B far too
    large for the cell) is refused before anything is written, naming k_B."""
    from inthydro.cli import main

    case = Path(__file__).resolve().parent.parent / "cases" / "equilibrium_fluctuations_2d.toml"
    out = tmp_path / "kh.nc"
    assert main(["run", str(case), "--quiet", "--out", str(out), "--set", "time.t_end=1.0",
                 "--set", "initial.type=kelvin_helmholtz"]) == 0
    err = capsys.readouterr().err
    assert "integrator='ornstein-uhlenbeck': the state is far from its uniform mean" in err
    assert main(["run", str(case), "--quiet", "--out", str(tmp_path / "eq.nc"),
                 "--set", "time.t_end=1.0"]) == 0
    assert "far from its uniform mean" not in capsys.readouterr().err
    bad = tmp_path / "bad.nc"
    assert main(["run", str(case), "--quiet", "--out", str(bad),
                 "--set", "fluctuations.boltzmann=1.0"]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "fluctuations.boltzmann=1.0: the equilibrium start is non-physical" in err[0]
    assert not bad.exists()


def test_structure_warns_on_a_failed_run_and_refuses_nyquist_modes(tmp_path, capsys):
    """`inthydro structure` of a run that failed says so; a Nyquist mode (either sign) is refused."""
    import netCDF4
    from inthydro.cli import main

    case = Path(__file__).resolve().parent.parent / "cases" / "equilibrium_fluctuations_2d.toml"
    run = tmp_path / "run.nc"
    assert main(["run", str(case), "--quiet", "--out", str(run), "--set", "time.t_end=5.0"]) == 0
    for label in ("6,0", "-6,0", "1,-6"):
        assert main(["structure", str(run), "--dynamic", f"--mode={label}", "--out",
                     str(tmp_path / "d.nc"), "--overwrite", "--quiet"]) == 2
        assert "is the Nyquist mode of N_" in capsys.readouterr().err
    assert main(["structure", str(run), "--out", str(tmp_path / "s.nc"), "--quiet"]) == 0
    assert "status" not in capsys.readouterr().err
    with netCDF4.Dataset(run, "a") as ds:
        ds.setncattr("status", "failed: t=4, step 8: non-physical state")
    assert main(["structure", str(run), "--out", str(tmp_path / "s2.nc"), "--quiet"]) == 0
    assert "the run's status is 'failed: t=4" in capsys.readouterr().err
