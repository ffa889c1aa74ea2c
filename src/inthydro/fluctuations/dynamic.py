"""The dynamic structure factor of the linearized fluctuating equations, exact and hydrodynamic,
and the expected value of its Welch estimate (docs/theory/fluctuations.md#structure-factors).

For the linear process ``dx = L x dt + noise`` of
:class:`~inthydro.fluctuations.modes.LinearFluctuations` (primitive amplitudes, the normalisation
``S_AB = ΔV ⟨δÂ δB̂*⟩ / N``) in its stationary state the time correlation of a mode is

    F(k, τ) = ΔV ⟨x(k, t + τ) x(k, t)†⟩ / N = e^{L τ} C   (τ ≥ 0),     F(k, −τ) = F(k, τ)†,

and with :func:`~inthydro.fluctuations.structure.dynamic_structure`'s sign,
``S(k, ω) = ∫ dτ e^{+iωτ} F(k, τ)``,

    S(k, ω) = −(L + iω)⁻¹ C + [−(L + iω)⁻¹ C]†

(a wave ``e^{i(k·x − ω0 t)}``, ``L = −iω0 − γ``, gives ``2γ/(γ² + (ω − ω0)²)``: the peak at
``+ω0``).  The density's spectrum is that of three modes of the longitudinal block
``(ρ, v_∥, T)`` of ``L(m)``, ``m = |m(k)|`` the model's effective wavenumber (``k f̂(k)`` for the
integral model): a real heat mode ``−a`` and a sound pair ``−b ± iω_B``, so that exactly

    F_ρρ(τ)/S_ρρ = A_c e^{−a|τ|} + A_B e^{−b|τ|} [cos ω_B τ + s sin ω_B|τ|],   A_c + A_B = 1,

with ``s = (a A_c + b A_B)/(ω_B A_B)`` (``F'(0) = 0``: the density has no noise of its own). The
Landau–Placzek (hydrodynamic) form is the same with ``a = D_T m²``, ``b = Γ m²``, ``ω_B = c_s m``,
the ratio of the central to the Brillouin intensity ``A_c/A_B = γ − 1`` and
``s = [Γ + (γ − 1) D_T] m / c_s``, ``D_T = κ/(ρ0 c_p)``, ``Γ = ½[(4η/3 + ζ)/ρ0 + (γ − 1) D_T]``
(Hansen & McDonald, *Theory of Simple Liquids*, §8.5; Boon & Yip, *Molecular Hydrodynamics*, §5.7);
the exact lines differ from it at relative order ``(Γ m / c_s)²``.  The viscous operator has the ⅔
trace in every d (docs/theory/fluctuations.md#fluctuations), so the longitudinal viscosity is
``4η/3 + ζ`` in 2D too.  :class:`RayleighBrillouin` holds either set of lines.
"""
from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
import xarray as xr

from ..models.linear import expm


def drift_at(modes, wavevectors):
    """``L`` of ``modes`` (a :class:`~inthydro.fluctuations.modes.LinearFluctuations`) at
    effective wavevectors ``wavevectors`` ``(d, ...)`` of one's choosing: ``(..., n, n)``
    (:meth:`~inthydro.fluctuations.modes.LinearFluctuations.drift`)."""
    return modes.drift(wavevectors)


def autocorrelation(drift, covariance, lags):
    """``F(τ) = e^{Lτ} C`` for ``τ ≥ 0`` and ``F(τ)† `` of ``|τ|`` for ``τ < 0`` at the times
    ``lags``: ``(len(lags), n, n)``, for one mode's drift ``(n, n)`` (module doc)."""
    L, C = np.asarray(drift), np.asarray(covariance)
    out = []
    for tau in np.atleast_1d(np.asarray(lags, dtype=float)):
        F = expm(L * abs(tau)) @ C
        out.append(F if tau >= 0 else np.conj(F.T))
    return np.array(out)


def spectrum(drift, covariance, omega):
    """The exact ``S(ω) = −(L + iω)⁻¹ C + h.c.`` of one mode, ``(len(omega), n, n)`` (module
    doc; the sign of :func:`~inthydro.fluctuations.structure.dynamic_structure`)."""
    L, C = np.asarray(drift), np.asarray(covariance)
    eye = np.eye(L.shape[-1])
    omega = np.atleast_1d(np.asarray(omega, dtype=float))
    M = -np.linalg.solve(L[None] + 1j * omega[:, None, None] * eye, np.broadcast_to(C, (omega.size,) + C.shape))
    return M + np.conj(np.swapaxes(M, -1, -2))


def welch_expectation(correlation, dt, segment, window="hann"):
    """The expected value of :func:`~inthydro.fluctuations.structure.dynamic_structure`'s
    estimate for a mode of time correlation ``correlation(τ)`` (a function of an array of lags,
    ``F(−τ) = F(τ)*``), frames ``dt`` apart, segments of ``segment`` frames and the window
    ``window``:

        E S(ω_m) = Δt Σ_{|τ|<segment} F(τΔt) R_w(τ) e^{iω_m τΔt} / Σ_j w_j²,
        R_w(τ) = Σ_j w_{j+τ} w_j,

    exact for a stationary process, window leakage and aliasing at ``±π/Δt`` included (so that
    fitting it leaves neither as a bias).  Returns ``(omega, expected)``, ω increasing as in
    ``dynamic_structure``."""
    from .structure import window_function
    w = window_function(window, segment)
    tau = np.arange(-(segment - 1), segment)
    G = np.asarray(correlation(tau * dt)) * np.correlate(w, w, mode="full")
    # e^{iω_m τΔt} with ω_m = 2π m/(segment Δt) is periodic in τ: fold the lags onto one period
    folded = np.zeros(segment, dtype=G.dtype)
    np.add.at(folded, tau % segment, G)
    expected = (np.fft.ifft(folded) * segment).real * dt / np.sum(w * w)
    omega = 2 * np.pi * np.fft.fftfreq(segment, dt)
    order = np.argsort(omega)
    return omega[order], expected[order]


@dataclass(frozen=True)
class RayleighBrillouin:
    """The density's lines (module doc): ``S`` the static ``S_ρρ``, ``thermal`` the central half
    width ``a``, ``frequency`` ``ω_B``, ``damping`` the Brillouin half width ``b``, ``ratio``
    ``A_c/A_B`` (Landau–Placzek: γ − 1), ``asymmetry`` ``s``."""
    S: float
    thermal: float
    frequency: float
    damping: float
    ratio: float
    asymmetry: float

    @classmethod
    def fitted(cls, S, thermal, frequency, damping, ratio):
        """The lines with ``s`` set by ``F'(0) = 0``, as every linear process of the models has."""
        s = (thermal * ratio + damping) / frequency
        return cls(S, thermal, frequency, damping, ratio, s)

    def correlation(self, tau):
        """``F_ρρ(τ)``, even and real."""
        t = np.abs(np.asarray(tau, dtype=float))
        Ac, AB = self.ratio / (1 + self.ratio), 1 / (1 + self.ratio)
        wt = self.frequency * t
        return self.S * (Ac * np.exp(-self.thermal * t)
                         + AB * np.exp(-self.damping * t) * (np.cos(wt) + self.asymmetry * np.sin(wt)))

    def spectrum(self, omega):
        """``S_ρρ(ω) = ∫ e^{iωτ} F_ρρ(τ) dτ``: the central Lorentzian, the two Brillouin ones and
        the asymmetric term, which integrates to zero."""
        w = np.asarray(omega, dtype=float)
        a, b, wB = self.thermal, self.damping, self.frequency
        Ac, AB = self.ratio / (1 + self.ratio), 1 / (1 + self.ratio)
        plus, minus = w + wB, w - wB
        central = 2 * a / (a * a + w * w) if a > 0 else 0.0 * w
        lines = b / (b * b + minus ** 2) + b / (b * b + plus ** 2)
        skew = plus / (b * b + plus ** 2) - minus / (b * b + minus ** 2)
        return self.S * (Ac * central + AB * (lines + self.asymmetry * skew))


def _thermodynamics(modes):
    """``(c_s, γ, D_T, Γ)`` of ``modes``' fluid at its ``(ρ0, T0)``."""
    rho0, T0 = modes.rho0, modes.T0
    nu = (4.0 * modes.eta / 3.0 + modes.zeta) / rho0
    if not modes.energy:
        return math.sqrt(modes.dP_drho), 1.0, 0.0, 0.5 * nu
    cs2 = modes.dP_drho + T0 * modes.dP_dT ** 2 / (rho0 * rho0 * modes.cv)
    gamma = cs2 / modes.dP_drho
    DT = modes.kappa / (rho0 * gamma * modes.cv)
    return math.sqrt(cs2), gamma, DT, 0.5 * (nu + (gamma - 1.0) * DT)


def landau_placzek(modes, m):
    """The hydrodynamic lines at effective wavenumber ``m``: ``ω_B = c_s m``, ``b = Γ m²``,
    ``a = D_T m²``, ratio ``γ − 1`` (module doc).  Isothermal: the sound pair alone, at ``c_T``."""
    cs, gamma, DT, Gamma = _thermodynamics(modes)
    m = float(m)
    S = float(modes.covariance[0, 0])
    return RayleighBrillouin.fitted(S, DT * m * m, cs * m, Gamma * m * m, gamma - 1.0)


def longitudinal_drift(modes, m):
    """The block ``(ρ, v_x, T)`` of ``L`` at the wavevector ``m`` along x (``(ρ, v_x)`` when
    isothermal): ``(n_l, n_l)``; the transverse velocities decouple from it."""
    d = modes.model.ndim
    vec = np.zeros((d,))
    vec[0] = float(m)
    L = drift_at(modes, vec)
    keep = [0, 1] + ([d + 1] if modes.energy else [])
    return L[np.ix_(keep, keep)], modes.covariance[np.ix_(keep, keep)]


def exact_lines(modes, m):
    """The lines of the linear process itself at effective wavenumber ``m``, from the eigenvalues
    and eigenvectors of its longitudinal drift: ``F_ρρ(τ) = Σ_j V_0j e^{λ_j τ} (V⁻¹C)_j0``.
    Refuses an overdamped sound pair (no Brillouin line)."""
    L, C = longitudinal_drift(modes, m)
    lam, V = np.linalg.eig(L)
    weights = V[0] * np.linalg.solve(V, C)[:, 0]
    pair = np.nonzero(lam.imag > 1e-12 * np.abs(lam).max())[0]
    if pair.size != 1:
        raise ValueError(f"m={m!r}: the sound modes are overdamped (eigenvalues "
                         f"{np.array2string(lam, precision=4)}): no Brillouin line")
    j = int(pair[0])
    S = float(C[0, 0])
    cB = weights[j]
    AB = 2 * cB.real
    if modes.energy:
        heat = int(np.argmin(np.abs(lam.imag)))       # real; the sound pair's is ±ω_B
        a, Ac = -float(lam[heat].real), float(weights[heat].real)
    else:
        a, Ac = 0.0, 0.0
    return RayleighBrillouin(S, a, float(lam[j].imag), -float(lam[j].real), Ac / AB,
                             float(-2 * cB.imag / AB))


#: the parameters :func:`fit_lines` fits, in its order
FITTED = ("S", "thermal", "frequency", "damping", "ratio")


def fit_lines(estimate, dt, segment, guess, window="hann"):
    """The lines (:class:`RayleighBrillouin`, ``s`` from ``F'(0) = 0``) whose *expected Welch
    estimate* (:func:`welch_expectation`) fits ``estimate``, a density spectrum on
    ``dynamic_structure``'s ω grid, by least squares weighted by the model's own level (the
    periodogram's standard deviation is its mean): the window's leakage and the aliasing are in
    the model, not a bias.  ``guess``: lines to start from.  Returns the fitted lines."""
    from scipy.optimize import least_squares
    estimate = np.asarray(estimate, dtype=float)
    start = np.array([getattr(guess, name) for name in FITTED], dtype=float)
    if start[-1] == 0:
        raise ValueError("guess.ratio=0: fit_lines fits a central line; give a ratio > 0")

    def expected(p):
        return welch_expectation(RayleighBrillouin.fitted(*p).correlation, dt, segment, window)[1]

    p = start
    for _ in range(2):                     # the weights from the fit before
        level = expected(p)
        p = least_squares(lambda q: (estimate - expected(q)) / level, p, x_scale=np.abs(start)).x
    return RayleighBrillouin.fitted(*p)


def fit_blocks(blocks, dt, segment, guess, window="hann"):
    """Fit the mean of ``blocks`` (``(B, ω)``: Welch estimates of B disjoint stretches of a run,
    each longer than its correlation time) with :func:`fit_lines`, and the error of each fitted
    parameter by the jackknife over the blocks, ``σ² = (B−1)/B Σ_i (θ_(i) − θ̄)²`` with ``θ_(i)``
    the fit without block i (Efron & Tibshirani, *An Introduction to the Bootstrap*, §11.2).
    Returns ``(lines, errors)``, errors a dict by :data:`FITTED` name."""
    blocks = np.asarray(blocks, dtype=float)
    B = blocks.shape[0]
    if B < 3:
        raise ValueError(f"blocks: {B} of them; the jackknife needs at least 3")
    full = fit_lines(blocks.mean(axis=0), dt, segment, guess, window)
    theta = np.array([[getattr(fit_lines(np.delete(blocks, i, axis=0).mean(axis=0), dt, segment,
                                         full, window), name) for name in FITTED]
                      for i in range(B)])
    err = np.sqrt((B - 1) / B * ((theta - theta.mean(axis=0)) ** 2).sum(axis=0))
    return full, dict(zip(FITTED, err))


def fit_mode_groups(frames, groups, blocks, segment, guesses, field="rho", window="hann"):
    """The density lines of groups of modes of one |k| (``{key: [(m_x, m_y, …), …]}``, one of
    each ±k pair: independent modes), from the uniformly spaced ``frames`` (a run's Dataset):
    the frames are cut into ``blocks`` disjoint stretches, each one's Welch estimate
    (``dynamic_structure`` with ``segment`` frames) is averaged over a group's modes, and the
    blocks are fitted by :func:`fit_blocks` starting from ``guesses[key]``.  Returns
    ``{key: (lines, errors, omega, mean estimate)}``."""
    from .structure import dynamic_structure
    n = frames.sizes["time"]
    dt = float(frames.time[1] - frames.time[0])
    chosen = [mode for group in groups.values() for mode in group]
    size = n // blocks
    S = [dynamic_structure(frames.isel(time=slice(b * size, (b + 1) * size)), field, k=chosen,
                           segment=segment, window=window) for b in range(blocks)]
    omega = S[0].omega.values
    values = np.array([D[f"S_{field}_{field}"].values for D in S])      # (blocks, modes, ω)
    out, start = {}, 0
    for key, group in groups.items():
        per_block = values[:, start:start + len(group)].mean(axis=1)
        start += len(group)
        lines, errors = fit_blocks(per_block, dt, segment, guesses[key], window)
        out[key] = (lines, errors, omega, per_block.mean(axis=0))
    return out


def record(run, fields=("rho",)):
    """March a built case (:func:`inthydro.cases.build`) through its frame times in memory and
    return its frames as a run-like Dataset of the primitive ``fields`` (``rho``, ``vx``, …,
    ``T``), for analyses that need many frames (a file costs milliseconds per frame)."""
    model, grid = run.model, run.grid
    axes = grid.axes
    names = ("rho", *(f"v{ax}" for ax in axes), "T")
    for name in fields:
        if name not in names:
            raise ValueError(f"fields={name!r}: not one of {', '.join(names)}")
    where = [names.index(name) for name in fields]
    frames = np.empty((len(run.times), len(fields)) + grid.shape)

    def keep(i, y):
        rho, v, T = model.primitives(y)
        values = (rho, *v, T)
        for c, w in enumerate(where):
            frames[i, c] = values[w]

    y, t, step = run.state, run.times[0], 0
    keep(0, y)
    for i, target in enumerate(run.times[1:], start=1):
        y, step = run.simulation.advance(y, t, target, step)
        t = target
        keep(i, y)
    order = (0,) + tuple(reversed(range(1, grid.ndim + 1)))
    coords = {ax: (ax, np.arange(n) * L / n, {"units": "1"})
              for ax, n, L in zip(axes, grid.shape, grid.length)}
    coords["time"] = ("time", np.array(run.times, dtype=float), {"units": "1"})
    data = {name: (("time",) + tuple(reversed(axes)), np.transpose(frames[:, c], order),
                   {"units": "1"}) for c, name in enumerate(fields)}
    # the case's model, as a run's file records it: what tells static_structure that the
    # fields hold the state (its Markov errors)
    attrs = {"model_equations": run.case["model"]["equations"],
             "model_energy": int(bool(run.case["model"]["energy"]))}
    return xr.Dataset(data, coords=coords, attrs=attrs)
