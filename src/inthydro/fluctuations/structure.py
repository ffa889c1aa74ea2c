"""Static and dynamic structure factors of a run's frames
(docs/theory/fluctuations.md#structure-factors).

Static, per grid wavevector ``k`` and for every pair ``A, B`` of the fields::

    S_AB(k) = ΔV ⟨δÂ(k) δB̂(k)*⟩ / N,      Â(k) = Σ_x A(x) e^{-i k·x}   (the unnormalised DFT)

with ``N`` the number of cells, ``ΔV`` the cell volume and ``δA`` the field less its mean over the
frame (which only removes ``k = 0``; that mode is excluded).  White noise of variance ``σ²`` per
cell has ``S = ΔV σ²`` at every ``k`` (FHDeX's normalisation), the continuum's ``∫⟨δA(r) δB(0)⟩ dr``.
``⟨·⟩`` is the average over the frames at ``t ≥ t_first + discard``.

Shells: ``Δk = min_a 2π/L_a``; shell ``n ≥ 1`` holds the modes with
``(n − ½) Δk ≤ |k| < (n + ½) Δk`` and its coordinate ``k`` is the mean ``|k|`` of those modes
(``k_lower``, ``k_upper`` the bounds, ``modes`` their number; empty shells are left out).  Shells
beyond ``min_a π N_a/L_a`` are the box's corners: averages over fewer, anisotropic modes.  The
Nyquist modes of an even axis (``m_a = −N_a/2``) are reported per wavevector, flagged by
``nyquist``, and left out of the shells unless ``include_nyquist``: the models never evolve them
(docs/theory/laws.md#nyquist), so in a run they hold 0, not fluctuations.

Errors.  Successive frames are correlated (a frame spacing shorter than a mode's decay time), so
the frame-to-frame scatter alone underestimates the error of the mean.  A shell value is the
time mean of ``x_t = Σ_i w_i u_i(t)``, ``u_i = Re[ẑ_ia ẑ_ib*]`` the per-frame product of one of
the shell's distinct modes ``ẑ_i = Â(k_i)√(ΔV/N)``: ``k`` and ``−k`` give the same series, so
each pair is one mode of weight ``2/modes`` (``1/modes`` for a mode that is its own conjugate).
Homogeneous fluctuations make distinct modes uncorrelated and each ``ẑ`` circular (``⟨ẑ⟩ = 0``,
``⟨ẑ ẑ⟩ = 0``: a translation shifts its phase); for Gaussian ones (linear fluctuations,
equilibrium or not), Isserlis' theorem gives the series' autocovariance from the modes'
second moments alone (:func:`gaussian_modes_error`)::

    A(t) = Σ_i w_i² ½ Re[F_ab F_ba* + F_aa F_bb*](t),     F_ab(t) = ⟨ẑ_a(s + t) ẑ_b(s)*⟩,

(``|F_aa(t)|²`` for ``a = b``), each ``F`` estimated by ``Σ_s ẑ_a(s + t) ẑ_b(s)*/(n − t)`` with no
mean subtracted.  Its noise is second-order in the amplitudes, not fourth as that of the
autocovariance of ``|Â|²`` itself, whose exponential, heavy-tailed values made the error's
scatter 2 to 3 times Madras–Sokal's prediction (docs/results.md): here it is 3 to 4 times
smaller (tests/test_structure.py).  Sokal's window is the smallest ``W`` with ``W ≥ 10 τ(W)``
among ``2W + 1 ≤ n/2``; the long-run variance over it is ``σ²(W) = Σ_{|t| ≤ W} A(t) − ε B/(1 +
ε)``, ``ε = (2W + 1)/n``: each lag's product of estimates is high by their covariance ``B/(n −
t)``, ``B = Σ_t Σ_i w_i² ½ Re[F_ab F_ba* + |F_ab|²](t)`` (``σ²`` itself for ``a = b``); ``τ(W) =
σ²(W)/(2A(0))`` in frames.  The standard error is ``√(σ²/n)``, ``τ = σ²/(2A(0))`` and ``_neff =
n/(2τ)`` the effective number of independent frames.  The window is 10 τ, not Sokal's 5: a fluid's
``|Â|²`` decorrelates in two stages (the sound's oscillation, then the heat or shear mode's
decay), its exponential time is several times τ, and a window of 5 τ cuts off part of τ's tail.
The error is itself an estimate, with relative uncertainty ``u`` (``_u``) derived the same way:
``σ²`` is the frequency mean ``⟨q(S)⟩`` of ``q(S) = ½[Re S_ab² + S_aa S_bb]`` over each mode's
spectral matrix ``S(ω)`` (``F``'s transform), and its first-order expansion in the periodogram,
whose ordinates are independent with covariance ``S``, gives ``var σ̂² = (4/n) Σ_i w_i⁴ ⟨tr(M_i
S_i M_i S_i)⟩ (1 + ε/2)``, ``M = ¼[[S_bb, S_ab*], [S_ab, S_aa]]`` (``(4/n)⟨S⁴⟩`` for ``a = b``;
``ε/2`` the lag window's second-order term), ``S`` the window's estimate, its quartic mean's
noise bias divided out as a χ²'s ``(1 + ε)(1 + 2ε)(1 + 3ε)``; ``u = √(var σ̂²)/(2σ̂²)``
(in the tests 15 to 20 % below the error's measured scatter where ``ε ≤ 0.16``; 1.8 times
below it on the shipped case's slow shells at 56 to 170 τ, record
analysis/records/structure_errors_kB0.0001_t500_window.nc).  A shell quantity whose run is
shorter than ``MIN_RUN_TAU`` = 150 τ or whose ``u`` exceeds ``FLAG_U`` = 0.25 is flagged
(``*_flag`` = 1; 2 where no window closed, whose error is then underestimated) and the function
warns.

*Markov.*  Where the fields hold each mode's whole state (ρ, every velocity component and, with
the energy equation, T, of an integral or navier-stokes run: :func:`holds_state`), the per-mode
dynamics — linear, stepped or exact — make each mode's amplitudes a Markov chain from frame to
frame, ``ẑ(s + 1) = E ẑ(s) + noise``, so that ``F(t) = E^t C0`` with ``E = C1 C0⁻¹`` from the
lag-0 and lag-1 moments alone (:func:`markov_modes_error`, ``errors="markov"``, the default
there).  Then Isserlis' ``A(t)`` is known at every lag, and its sum in closed form over ``E``'s
eigenvalues: no window cuts off the slow heat or shear mode's tail, which the 10 τ window
misses (on the shipped case the windowed σ² read 2.2 to 4.5 % low on the density's shells,
docs/results.md; 14 % on tests/test_structure.py's two-stage modes).  The
plug-in is high by O(τ/n) (σ² is convex in the fitted E); a delete-one jackknife over
:data:`JACKKNIFE_BLOCKS` blocks of frames corrects it and gives ``u``.  ``_window`` is 0 there.

``u`` makes the z-scores ``(S − S_true)/stderr``
heavy-tailed, Student-like with ``ν = 1/(2u²)`` degrees of freedom and variance ``ν/(ν − 2) ≈
1 + 4u²``: docs/results.md measures the coverage on the shipped case.  The per-wavevector
errors use the frame-to-frame variance of each mode and the ``τ`` of its shell (an isotropic
fluid's modes decay at rates that depend on ``|k|`` only; an imaginary part takes the ``τ`` of its
real part).  Where the fluctuations are not Gaussian (strongly nonlinear) or the modes not
independent (inhomogeneous runs, a deterministic flow in the modes) the error leaves out their
fourth cumulants and covariances.

Dynamic (one field ``A``), per shell or per chosen mode, from a uniformly spaced time series::

    S_AA(k, ω) = ∫ dt e^{+iωt} F(k, t),     F(k, t) = ΔV ⟨δÂ(k, t) δÂ(k, 0)*⟩ / N,

so that ``∫ S_AA(k, ω) dω/2π = S_AA(k)``.  A wave ``δA ∝ cos(k·x − ω0 t)``, travelling along
``+k``, peaks at ``ω = +ω0`` at the mode ``k`` (and at ``−ω0`` at ``−k``): shells average both,
and are even in ω for isotropic fluctuations.  Estimated by Welch's method: segments of ``segment``
frames overlapping by half, each multiplied by the window ``w_j`` (scipy's names; ``hann`` by
default), ``S(ω_m) = ΔV |Δt Σ_j w_j δÂ_j e^{iω_m t_j}|² / (N Δt Σ_j w_j²)`` at
``ω_m = 2π m/(segment Δt)``, averaged over segments and the shell's modes.  By Parseval,
``Σ_m S(ω_m) Δω/2π`` is exactly the ``w²``-weighted mean of ``ΔV |δÂ_j|²/N`` (variable
``*_integral``).  The estimate is the spectrum convolved with the window's spectral kernel (width
``~ 4π/(segment Δt)`` for hann) and aliased at ``±π/Δt``.  Its standard error is the scatter over
segments, ``s/√K``, times ``√(1 + 2ρ₁(K − 1)/K)`` with ``ρ₁ = (Σ_j w_j w_{j+segment/2})²/(Σ_j w_j²)²``
(1/9 for hann) the correlation of half-overlapping periodograms of a process white on the
window's resolution (Welch 1967).
"""
from __future__ import annotations

import math
import re
import warnings

import numpy as np
import xarray as xr

from .._checks import finite_number
from ..io.frames import GridFrames
from .names import ERROR_METHODS

#: the fields a structure factor uses by default, in this order, where the run has them
DEFAULT_FIELDS = ("rho", "vx", "vy", "vz", "T")
#: Sokal's window constant: the smallest W with W >= C tau(W) (module docstring: why 10)
SOKAL_C = 10.0
#: a shell quantity is flagged where its error's relative uncertainty (``_u``) is above this
FLAG_U = 0.25
#: a shell quantity is flagged where the run is shorter than this many of its estimated tau: below
#: it the error's measured scatter exceeded its u by 1.5 on the shipped case's slow shells, and
#: its z variance its 1 + 4u² (docs/results.md, structure_errors)
MIN_RUN_TAU = 150.0
#: at least this many frames after the transient
MIN_FRAMES = 4
#: frame spacings equal to within this fraction of the spacing count as uniform
UNIFORM_RTOL = 1e-6


# ---- statistics ---------------------------------------------------------------------------
def integrated_time(x, c=SOKAL_C, window=False):
    """Integrated autocorrelation time (in samples) of each column of ``x`` (``(n, m)``, real),
    ``τ = ½ + Σ_{t=1}^{W} ρ(t)`` over Sokal's window (smallest ``W ≥ c τ(W)``); returns ``(τ,
    closed)``, ``closed`` False where no window up to ``n − 1`` satisfies the condition.  With
    ``window=True``, ``(τ, closed, W)``."""
    x = np.asarray(x, dtype=float)
    n = x.shape[0]
    d = x - x.mean(axis=0)
    spec = np.fft.rfft(d, n=2 * n, axis=0)
    acov = np.fft.irfft(spec * np.conj(spec), n=2 * n, axis=0)[:n] / n
    c0 = acov[0]
    rho = acov[1:] / np.where(c0 > 0, c0, 1.0)
    tau = 0.5 + np.cumsum(rho, axis=0)                        # tau[W - 1] = tau(W)
    ok = np.arange(1, n)[:, None] >= c * tau
    closed = ok.any(axis=0)
    first = np.where(closed, ok.argmax(axis=0), n - 2)
    t = tau[first, np.arange(x.shape[1])]
    t = np.where(c0 > 0, t, 0.5)
    if window:
        return np.maximum(t, 1.0 / n), closed, np.where(c0 > 0, first + 1, 0)
    return np.maximum(t, 1.0 / n), closed


def error_uncertainty(window, n, m_eff=1.0):
    """The relative uncertainty ``√((2W + 1)/(2 n m_eff))`` of a standard error whose τ was
    summed over a window of ``W`` lags of ``n`` samples (τ's relative variance ``2(2W + 1)/n``,
    Madras & Sokal 1988, for a Gaussian series), averaged over ``m_eff`` independent series: the
    generic series' of :func:`mean_and_error` (the structure factors' own is
    :func:`gaussian_modes_error`'s)."""
    return np.sqrt((2.0 * np.asarray(window, dtype=float) + 1.0)
                   / (2.0 * n * np.asarray(m_eff, dtype=float)))


def flags(window, closed, n, m_eff=1.0):
    """0 where the error can be trusted, 1 where its relative uncertainty
    (:func:`error_uncertainty`) exceeds :data:`FLAG_U`, 2 where the window never closed."""
    out = np.where(error_uncertainty(window, n, m_eff) > FLAG_U, 1, 0)
    return np.where(closed, out, 2).astype(np.int8)


def independent_modes(group, weight, groups):
    """``m_eff = (Σ w²)²/Σ w⁴`` per group: the number of independent series a weighted average
    of ``group``'s members counts as (1.0 where a group has no weight)."""
    w2 = np.bincount(group, weights=weight ** 2, minlength=groups)
    w4 = np.bincount(group, weights=weight ** 4, minlength=groups)
    return w2 ** 2 / np.where(w4 > 0, w4, 1.0)


def independent_modes_error(u, group, weight, groups, c=SOKAL_C):
    """Standard error of ``x_g(t) = Σ_{i ∈ g} w_i u_i(t)``, a weighted average of independent
    series (the columns of ``u``, ``(n, m)``; ``group`` ``(m,)`` in ``0..groups-1``, ``weight`` the
    ``w_i``), from their own autocovariances only (module docstring, *Errors*).

    Per group ``A(t) = Σ_i w_i² Ĉ_ii(t)``, ``Ĉ_ii(t) = Σ_s δu_i(s) δu_i(s+t)/(n − t)`` about each
    column's mean (by FFT, zero-padded); Sokal's window on ``ρ(t) = A(t)/A(0)``: the smallest ``W``
    with ``2W + 1 ≤ n/2`` and ``W ≥ c τ(W)``, ``τ(W) = ½ + Σ_{t=1}^{W} ρ(t)`` (not closed where
    none; then ``W`` = the largest searched).  The long-run variance ``σ² = [A(0) + 2 Σ_{t=1}^{W}
    A(t)] / (1 − (2W + 1)/n)`` (each lag's estimate is low by ``σ²/n``, the variance of the mean
    subtracted), the error ``√(σ²/n)``, ``C(0) = A(0) + σ²/n`` and ``τ = σ²/(2 C(0))``.  Returns
    ``(error, τ, closed, W, m_eff)`` per group, ``m_eff = (Σ w²)²/Σ w⁴`` the number of independent
    series that τ's estimate averages."""
    u = np.asarray(u, dtype=float)
    n = u.shape[0]
    group = np.asarray(group)
    weight = np.asarray(weight, dtype=float)
    d = u - u.mean(axis=0)
    spec = np.fft.rfft(d, n=2 * n, axis=0)
    raw = np.fft.irfft(spec.real ** 2 + spec.imag ** 2, n=2 * n, axis=0)[:n]
    one_hot = np.zeros((u.shape[1], groups))
    one_hot[np.arange(u.shape[1]), group] = weight ** 2
    A = (raw @ one_hot) / (n - np.arange(n))[:, None]                   # (n, groups)
    m_eff = independent_modes(group, weight, groups)
    a0 = A[0]
    live = a0 > 0
    top = max(1, (n // 2 - 1) // 2)                                   # 2W + 1 <= n/2
    rho = A[1:top + 1] / np.where(live, a0, 1.0)
    tau_w = 0.5 + np.cumsum(rho, axis=0)                              # tau_w[W - 1] = tau(W)
    ok = np.arange(1, top + 1)[:, None] >= c * tau_w
    closed = ok.any(axis=0) | ~live
    W = np.where(ok.any(axis=0), ok.argmax(axis=0) + 1, top)
    W = np.where(live, W, 0)
    partial = a0 + 2 * a0 * (np.take_along_axis(tau_w, np.maximum(W - 1, 0)[None], axis=0)[0] - 0.5)
    partial = np.where(W > 0, partial, a0)
    sigma2 = np.maximum(partial, 0.0) / (1.0 - (2.0 * W + 1.0) / n)
    err = np.sqrt(sigma2 / n)
    c0 = a0 + sigma2 / n
    tau = np.where(live, sigma2 / (2 * np.where(live, c0, 1.0)), 0.5)
    return err, np.maximum(tau, 1.0 / n), closed, W, m_eff


def gaussian_modes_error(z, pairs, group, weight, groups, c=SOKAL_C, real=None):
    """Standard errors of the shells' static structure factors from the modes' complex
    amplitudes, for Gaussian circular fluctuations (module docstring, *Errors*): the
    ``(error, τ, closed, W, m_eff, u)`` of each pair's ``x_g(t) = Σ_{i ∈ g} w_i Re[z_ia(t)
    z_ib(t)*]`` per group ``g``.

    ``z``: ``(n, fields, m)`` complex, the distinct modes' amplitudes (``⟨z⟩ = 0``); ``pairs``:
    ``(a, b)`` field indices; ``group`` ``(m,)`` in ``0..groups-1``; ``weight`` the ``w_i``.
    By Isserlis' theorem the series' autocovariance is ``A(t) = Σ_i w_i² ½ Re[F_ab F_ba* + F_aa
    F_bb*](t)``, ``F_ab(t) = ⟨z_a(s + t) z_b(s)*⟩`` estimated by ``Σ_s z_a(s + t) z_b(s)*/(n − t)``
    (by FFT) with no mean subtracted.  Sokal's window on ``A(t)/A(0)`` (smallest ``W ≥ c τ(W)``,
    ``2W + 1 ≤ n/2``).  Each lag's product of estimates is high by ``B/(n − t)``, ``B = Σ_t Σ_i
    w_i² ½ Re[F_ab F_ba* + |F_ab|²](t)`` (``= σ²`` for ``a = b``), so ``σ² = Σ_{|t| ≤ W} A(t) −
    ε B̂/(1 + ε)``, ``ε = (2W + 1)/n``, the error ``√(σ²/n)`` and ``τ = σ²/(2 A(0))``.  ``u``, the
    error's relative uncertainty: ``σ̂² ≈ ⟨q(Ŝ)⟩`` over frequency, ``q(S) = ½[Re S_ab² + S_aa
    S_bb]`` of each mode's spectral matrix (``F``'s transform over the window), whose
    linearisation in the periodogram gives ``var σ̂² = (4/n) Σ_i w_i⁴ ⟨tr(M_i S_i M_i S_i)⟩``,
    ``M = ¼[[S_bb, S_ab*], [S_ab, S_aa]]``; ``u = √(var σ̂²)/(2σ̂²)`` (``(4/n)⟨S⁴⟩`` for ``a =
    b``).  ``m_eff = (Σ w²)²/Σ w⁴`` per group.  ``real`` ``(m,)``: the modes that are their own
    conjugates (real amplitudes, not circular: their products' autocovariance is twice
    Isserlis' circular one)."""
    z = np.asarray(z, dtype=complex)
    n = z.shape[0]
    group = np.asarray(group)
    weight = np.asarray(weight, dtype=float)
    spec = np.fft.fft(z, n=2 * n, axis=0)
    top = max(1, (n // 2 - 1) // 2)                                    # 2W + 1 <= n/2
    scale = 1.0 / (n - np.arange(top + 1))

    def correlation(a, b):                   # F_ab(t), t = 0 … top
        return np.fft.ifft(spec[:, a] * np.conj(spec[:, b]), axis=0)[:top + 1] * scale[:, None]

    auto = {a: correlation(a, a) for a in sorted({f for p in pairs for f in p})}
    m_eff = independent_modes(group, weight, groups)
    shape = (len(pairs), groups)
    err, tau, u = np.zeros(shape), np.full(shape, 0.5), np.zeros(shape)
    closed, W = np.ones(shape, dtype=bool), np.zeros(shape, dtype=int)
    one_hot = np.zeros((z.shape[2], groups))
    one_hot[np.arange(z.shape[2]), group] = weight ** 2 * (1.0 if real is None
                                                            else np.where(real, 2.0, 1.0))
    for p, (a, b) in enumerate(pairs):
        faa, fbb = auto[a], auto[b]
        fab, fba = (faa, faa) if a == b else (correlation(a, b), correlation(b, a))
        A = (0.5 * (fab * np.conj(fba) + faa * np.conj(fbb)).real) @ one_hot       # (n, groups)
        # Σ over lags of both signs of |F_ab|²: |F_ab(−t)| = |F_ba(t)|
        B = (0.5 * (fab * np.conj(fba)).real
             + 0.25 * (np.abs(fab) ** 2 + np.abs(fba) ** 2)) @ one_hot
        a0 = A[0]
        live = a0 > 0
        lags = np.arange(1, top + 1)[:, None]
        eps = (2.0 * lags + 1.0) / n
        raw = a0 + 2.0 * np.cumsum(A[1:top + 1], axis=0)               # [W - 1]: |t| <= W
        bias = B[0] + 2.0 * np.cumsum(B[1:top + 1], axis=0)
        sigma2_w = np.maximum(raw - eps * bias / (1.0 + eps), 0.0)
        tau_w = sigma2_w / (2.0 * np.where(live, a0, 1.0))             # tau(W), corrected
        ok = lags >= c * tau_w
        closed[p] = ok.any(axis=0) | ~live
        W[p] = np.where(live, np.where(ok.any(axis=0), ok.argmax(axis=0) + 1, top), 0)
        for g in np.flatnonzero(live):
            w = W[p, g]
            sigma2 = sigma2_w[w - 1, g]
            err[p, g] = math.sqrt(sigma2 / n)
            tau[p, g] = sigma2 / (2.0 * a0[g]) if sigma2 > 0 else 0.5
            members = np.flatnonzero(group == g)
            size = 4 * w + 4                                       # exact for quartic means
            S = {}
            for key, f in (("ab", fab), ("aa", faa), ("bb", fbb)):
                lagged = np.zeros((size, members.size), dtype=complex)
                lagged[:w + 1] = f[:w + 1, members]
                if w:
                    lagged[-w:] = np.conj(f[1:w + 1, members])[::-1] if key != "ab" else \
                        np.conj(fba[1:w + 1, members])[::-1]
                S[key] = np.fft.fft(lagged, axis=0)               # S_xy(ω) on a grid of `size`
            sab, saa, sbb = S["ab"], S["aa"].real, S["bb"].real
            # tr(MSMS), M = ¼[[S_bb, S_ab*], [S_ab, S_aa]], S = [[S_aa, S_ab], [S_ab*, S_bb]]
            m11, m12 = sbb * saa + np.conj(sab) * np.conj(sab), sbb * sab + np.conj(sab) * sbb
            m21, m22 = sab * saa + saa * np.conj(sab), sab * sab + saa * sbb
            trace = (m11 * m11 + m12 * m21 + m21 * m12 + m22 * m22).real / 16.0
            e = (2.0 * w + 1.0) / n                         # Ŝ's relative variance
            var = 4.0 / n * (trace.mean(axis=0) * weight[members] ** 4).sum() \
                * (1 + e / 2) / ((1 + e) * (1 + 2 * e) * (1 + 3 * e))
            u[p, g] = math.sqrt(max(var, 0.0)) / (2.0 * sigma2) if sigma2 > 0 else np.inf
    return err, np.maximum(tau, 1.0 / n), closed, W, m_eff, u


#: the blocks of the delete-one jackknife of :func:`markov_modes_error`'s error (its ``u``)
JACKKNIFE_BLOCKS = 20


def _markov_sums(pairs, group, weight, groups, real, C0, C1):
    """σ² per pair and group and A(0), from each mode's ``C0 = ⟨z z†⟩`` and ``C1 = ⟨z(s + 1)
    z(s)†⟩`` (``(m, f, f)``): ``F(t) = E^t C0``, ``E = C1 C0⁻¹`` (module docstring, *Markov*),
    ``Σ_{t ≥ 1}`` in closed form over ``E``'s eigenvalues.  None where some ``|λ| ≥ 1``, or where
    a field fluctuates in some modes and not in others (no mode's whole state is then known)."""
    diag = np.einsum("mii->mi", C0).real > 0                           # (m, f)
    # modes without any fluctuation (a Nyquist mode the model removes) add nothing; fields
    # without fluctuations in every other mode (an isothermal run's T) are left out of the fit
    moving = np.flatnonzero(diag.any(axis=1))
    if not moving.size:
        return np.zeros((len(pairs), groups)), np.zeros((len(pairs), groups))
    diag = diag[moving]
    if (diag.any(axis=0) & ~diag.all(axis=0)).any():
        return None
    live = np.flatnonzero(diag.all(axis=0))
    where = {k: j for j, k in enumerate(live)}
    group = np.asarray(group)[moving]
    weight = np.asarray(weight, dtype=float)[moving]
    real = None if real is None else np.asarray(real)[moving]
    c0 = C0[moving][:, live][:, :, live]
    E = C1[moving][:, live][:, :, live] @ np.linalg.inv(c0)
    lam, V = np.linalg.eig(E)
    if not np.all(np.abs(lam) < 1.0 - 1e-12):
        return None
    G = V[:, :, :, None] * np.linalg.solve(V, c0)[:, None, :, :]     # F(t) = Σ_k λ_k^t G_k
    G = np.moveaxis(G, 2, 1)                                          # (m, k, x, y)
    r = lam[:, :, None] * np.conj(lam)[:, None, :]
    geo = r / (1.0 - r)                                               # Σ_{t ≥ 1} r^t
    w2 = weight ** 2 * (1.0 if real is None else np.where(real, 2.0, 1.0))
    sigma2 = np.zeros((len(pairs), groups))
    a0 = np.zeros((len(pairs), groups))
    for p, (a, b) in enumerate(pairs):
        if a not in where or b not in where:
            continue
        ia, ib = where[a], where[b]
        zero = 0.5 * (c0[:, ia, ib] * np.conj(c0[:, ib, ia])
                      + c0[:, ia, ia] * np.conj(c0[:, ib, ib])).real
        tail = 0.5 * (np.einsum("mk,ml,mkl->m", G[:, :, ia, ib], np.conj(G[:, :, ib, ia]), geo)
                      + np.einsum("mk,ml,mkl->m", G[:, :, ia, ia], np.conj(G[:, :, ib, ib]),
                                  geo)).real
        sigma2[p] = np.bincount(group, weights=w2 * (zero + 2.0 * tail), minlength=groups)
        a0[p] = np.bincount(group, weights=w2 * zero, minlength=groups)
    return sigma2, a0


def markov_modes_error(z, pairs, group, weight, groups, real=None, blocks=JACKKNIFE_BLOCKS):
    """The errors of :func:`gaussian_modes_error` for modes whose amplitudes ``z`` ``(n,
    fields, m)`` hold the whole state of each mode (every field the dynamics has), so that each
    mode is a Markov chain from frame to frame: linear per-mode dynamics, stepped or exact, give
    ``z(s + 1) = E z(s) + noise`` (module docstring, *Markov*).  ``F(t) = E^t C0`` with ``C0``,
    ``C1`` the amplitudes' lag-0 and lag-1 second moments and ``E = C1 C0⁻¹``, so that Isserlis'
    ``A(t)`` is known at every lag, its tail included, from two moments that hold every frame:
    no window truncates the slow heat or shear mode's tail, and the noise of lags ≥ 2 is not
    summed.  ``u``: the delete-one jackknife over ``blocks`` contiguous blocks of frames.
    Returns ``(error, τ, closed, W, m_eff, u)`` as :func:`gaussian_modes_error` does (``W`` =
    0: no window), or None where the fit is not stationary (some ``|λ| ≥ 1``) or a field
    fluctuates in some modes only (:func:`_markov_sums`): the caller then takes the window's."""
    z = np.asarray(z, dtype=complex)
    n, f, m = z.shape
    group = np.asarray(group)
    weight = np.asarray(weight, dtype=float)
    blocks = max(2, min(int(blocks), n // 2))
    edges = np.linspace(0, n, blocks + 1).astype(int)
    # per block: Σ z z† over its frames, Σ z(s + 1) z(s)† over its pairs (s, s + 1) with s in it
    s0 = np.empty((blocks, m, f, f), dtype=complex)
    s1 = np.empty((blocks, m, f, f), dtype=complex)
    count1 = np.empty(blocks)
    for j, (lo, hi) in enumerate(zip(edges[:-1], edges[1:])):
        x = z[lo:hi]
        s0[j] = np.einsum("sam,sbm->mab", x, np.conj(x))
        top = min(hi, n - 1)
        s1[j] = np.einsum("sam,sbm->mab", z[lo + 1:top + 1], np.conj(z[lo:top]))
        count1[j] = top - lo
    frames0 = np.diff(edges).astype(float)

    def estimate(leave=None):
        use = np.ones(blocks, dtype=bool)
        if leave is not None:
            use[leave] = False
        C0 = s0[use].sum(axis=0) / frames0[use].sum()
        C1 = s1[use].sum(axis=0) / count1[use].sum()
        return _markov_sums(pairs, group, weight, groups, real, C0, C1)

    whole = estimate()
    if whole is None:
        return None
    sigma2, a0 = whole
    parts = [estimate(j) for j in range(blocks)]
    if any(p is None for p in parts):
        return None
    jack = np.array([p[0] for p in parts])                        # (blocks, pairs, groups)
    var = (blocks - 1) / blocks * ((jack - jack.mean(axis=0)) ** 2).sum(axis=0)
    # the jackknife's bias correction: σ² is a convex function of the fitted E (its geometric
    # sums), high by O(τ/n) on the plug-in, which the blocks' estimates measure
    sigma2 = blocks * sigma2 - (blocks - 1) * jack.mean(axis=0)
    positive = sigma2 > 0
    safe = np.where(positive, sigma2, 1.0)
    err = np.sqrt(np.maximum(sigma2, 0.0) / n)
    tau = np.where(positive & (a0 > 0), sigma2 / (2.0 * np.where(a0 > 0, a0, 1.0)), 0.5)
    # a series that fluctuates but whose corrected σ² is not positive has no error to trust
    u = np.where(positive, np.sqrt(var) / (2.0 * safe), np.where(a0 > 0, np.inf, 0.0))
    m_eff = independent_modes(group, weight, groups)
    shape = sigma2.shape
    return (err, np.maximum(tau, 1.0 / n), np.ones(shape, dtype=bool), np.zeros(shape, dtype=int),
            m_eff, u)


def mean_and_error(x, tau=None, window=False):
    """``(mean, standard error, τ, closed)`` of the columns of ``x`` (``(n, m)``): the error of a
    correlated series, by :func:`independent_modes_error` (one column each), or with a given
    ``tau`` ``√(2τ C(0)/(n − 2τ))`` (see the module's docstring); with ``window`` (and ``tau``
    None) also Sokal's window ``W``, last."""
    x = np.asarray(x, dtype=float)
    n = x.shape[0]
    if tau is None:
        m = x.shape[1]
        err, tau, closed, W, _ = independent_modes_error(x, np.arange(m), np.ones(m), m)
        if window:
            return x.mean(axis=0), err, tau, closed, W
        return x.mean(axis=0), err, tau, closed
    closed = np.ones(x.shape[1], dtype=bool)
    W = None
    c0 = x.var(axis=0)
    denom = n - 2.0 * tau
    err = np.sqrt(np.where(denom > 0, 2.0 * tau * c0 / np.where(denom > 0, denom, 1.0), np.nan))
    if window:
        return x.mean(axis=0), err, tau, closed, W
    return x.mean(axis=0), err, tau, closed


# ---- units --------------------------------------------------------------------------------
_TOKEN = re.compile(r"^([A-Za-z]+)(-?\d+)?$")


def product_units(*factors):
    """UDUNITS product of ``(units, power)`` factors, exponents collected (``("kg m-3", 2),
    ("m", 2)`` → ``kg2 m-4``); ``1`` when dimensionless; a plain concatenation when a factor is
    not a product of ``symbol[exponent]`` tokens."""
    powers, plain = {}, []
    for units, power in factors:
        units = str(units).strip()
        if units in ("", "1"):
            continue
        tokens = units.split()
        if all(_TOKEN.match(t) for t in tokens):
            for t in tokens:
                sym, exp = _TOKEN.match(t).groups()
                powers[sym] = powers.get(sym, 0) + power * int(exp or 1)
        else:
            plain.append(f"({units})^{power}" if power != 1 else f"({units})")
    parts = [sym if p == 1 else f"{sym}{p}" for sym, p in powers.items() if p != 0]
    return " ".join(parts + plain) or "1"


def _field_units(frames, name):
    return frames.ds[name].attrs.get("units", "1")


def _length_units(frames):
    return frames.ds[frames.axes[0]].attrs.get("units", "1")


def _time_units(frames):
    return frames.ds["time"].attrs.get("units", "1")


# ---- the grid's wavevectors ---------------------------------------------------------------
class Wavevectors:
    """The modes of a run's grid in FFT order (``(x, y, z)`` axes): integer labels ``m_a``
    (``−N_a/2`` for an even axis's Nyquist), wavenumbers, ``|k|``, the Nyquist mask and the
    shell of each mode (0: not in any shell)."""

    def __init__(self, frames, include_nyquist=False):
        self.shape = frames.shape
        self.length = frames.length
        self.m = [np.rint(np.fft.fftfreq(n) * n).astype(int) for n in self.shape]
        mesh = np.meshgrid(*self.m, indexing="ij")
        self.labels = mesh
        self.k = [2.0 * np.pi * m / L for m, L in zip(mesh, self.length)]
        self.kmag = np.sqrt(sum(k ** 2 for k in self.k))
        self.nyquist = np.zeros(self.shape, dtype=bool)
        for m, n in zip(mesh, self.shape):
            if n % 2 == 0:
                self.nyquist |= m == -(n // 2)
        self.dk = min(2.0 * np.pi / L for L in self.length)
        index = np.rint(self.kmag / self.dk).astype(int)
        use = index > 0
        if not include_nyquist:
            use &= ~self.nyquist
        self.shell = np.where(use, index, 0)
        counts = np.bincount(self.shell.ravel())
        counts[0] = 0
        self.shells = np.flatnonzero(counts)                  # shell numbers that hold modes
        self.counts = counts[self.shells]
        sums = np.bincount(self.shell.ravel(), weights=self.kmag.ravel())
        self.kshell = sums[self.shells] / self.counts
        self.isotropic_kmax = min(np.pi * n / L for n, L in zip(self.shape, self.length))
        self._average = None

    def distinct(self):
        """The shells' distinct series: one mode of each pair ``±k`` (``|Â(−k)|² = |Â(k)|²``, and
        every real part of ``Â(−k) B̂(−k)*`` equals that at ``k``): ``(rows, column, weight)``,
        the flat indices of those modes, their shell's column and their weight in the shell's
        average (2/modes, or 1/modes for a mode that is its own conjugate)."""
        s = self.shell.ravel()
        index = np.indices(self.shape).reshape(len(self.shape), -1)
        conj = np.ravel_multi_index(tuple((-i) % n for i, n in zip(index, self.shape)), self.shape)
        flat = np.arange(s.size)
        keep = (s > 0) & (flat <= conj)
        rows = flat[keep]
        column = np.searchsorted(self.shells, s[rows])
        weight = np.where(conj[rows] == rows, 1.0, 2.0) / self.counts[column]
        return rows, column, weight

    def shell_mean(self, values):
        """Average of ``values`` (``(..., *shape)``, real) over each shell's modes:
        ``(..., nshells)``."""
        from scipy.sparse import csr_matrix
        if self._average is None:
            s = self.shell.ravel()
            rows = np.flatnonzero(s > 0)
            column = np.searchsorted(self.shells, s[rows])
            weight = 1.0 / self.counts[column]
            self._average = csr_matrix((weight, (rows, column)), shape=(s.size, self.shells.size))
        lead = values.shape[:values.ndim - len(self.shape)]
        flat = values.reshape((math.prod(lead), -1))
        return np.asarray(self._average.T @ flat.T).T.reshape(lead + (self.shells.size,))


# ---- reading the frames -------------------------------------------------------------------
def _fields(frames, fields):
    if fields is None:
        names = [f for f in DEFAULT_FIELDS if f in frames.names]
        if not names:
            raise ValueError(f"fields: the run has none of {', '.join(DEFAULT_FIELDS)} (fields: "
                             f"{', '.join(frames.names)})")
        return names
    if isinstance(fields, str):
        fields = [fields]
    names = list(fields)
    if not names:
        raise ValueError("fields=[]: name at least one field")
    for name in names:
        frames.check_field(name, "fields")
    if len(set(names)) != len(names):
        raise ValueError(f"fields={names!r}: a field is repeated")
    return names


def _frames_after(frames, discard):
    discard = finite_number("discard", discard, at_least=0.0)
    t = frames.times
    span = float(t[-1] - t[0])
    if discard > span * (1 + 1e-12):
        raise ValueError(f"discard={discard:g}: beyond the run's frames (t = {t[0]:.9g} to "
                         f"{t[-1]:.9g}, a span of {span:.9g})")
    tol = 1e-9 * max(abs(t[0]), span, 1.0)
    index = np.flatnonzero(t >= t[0] + discard - tol)
    if index.size < MIN_FRAMES:
        raise ValueError(f"discard={discard:g}: leaves {index.size} frame(s) of the run's "
                         f"{t.size}; at least {MIN_FRAMES} are needed")
    return index


#: frames read and transformed together: at most this many grid values per field
BLOCK_VALUES = 1 << 21


def _spectra(frames, names, index):
    """Yield ``(position, δÂ)`` for blocks of the frames ``index``: ``δÂ`` is ``(nblock, nfields,
    *shape)`` complex, each field less its mean over the frame, in ``(x, y, z)`` FFT order."""
    block = max(1, BLOCK_VALUES // math.prod(frames.shape))
    axes = tuple(range(2, 2 + frames.ndim))
    for start in range(0, index.size, block):
        chosen = index[start:start + block]
        values = np.stack([np.asarray(frames.ds[name].isel(time=chosen)
                                      .transpose("time", *frames.axes).values, dtype=np.float64)
                           for name in names], axis=1)
        values -= values.mean(axis=axes, keepdims=True)
        yield start, np.fft.fftn(values, axes=axes)


# ---- static -------------------------------------------------------------------------------
#: the per-mode series kept for the errors' τ: at most this many values (256 MiB of float64;
#: a complex amplitude, its padded transform and their temporaries count 8 values)
SERIES_VALUES = 1 << 25


def _series_modes(wv, length):
    """The distinct modes whose series (``length`` values each) estimate the shells' τ
    (:meth:`Wavevectors.distinct`): all of them, or where they would hold more than
    :data:`SERIES_VALUES` values an evenly spread subset of each shell, reweighted so that each
    shell's ``Σ w²`` is kept; with each kept mode's flag of being its own conjugate (its weight
    ``1/modes`` before any reweighting: a real amplitude)."""
    rows, column, weight = wv.distinct()
    real = np.isclose(weight * wv.counts[column], 1.0)              # weight 1/modes: k = −k
    cap = max(1, SERIES_VALUES // (length * wv.shells.size))
    if rows.size * length <= SERIES_VALUES:
        return rows, column, weight, real
    keep = []
    for j in range(wv.shells.size):
        members = np.flatnonzero(column == j)
        keep.append(members[np.unique(np.linspace(0, members.size - 1, min(cap, members.size))
                                      .round().astype(int))])
    keep = np.concatenate(keep)
    full = np.bincount(column, weights=weight ** 2, minlength=wv.shells.size)
    part = np.bincount(column[keep], weights=weight[keep] ** 2, minlength=wv.shells.size)
    scale = np.sqrt(full / np.where(part > 0, part, 1.0))
    return rows[keep], column[keep], weight[keep] * scale[column[keep]], real[keep]


def holds_state(frames, names):
    """Whether ``names`` are every field of the run's state (ρ, each velocity component, and T
    with the energy equation) of a model whose state that is (``integral``, ``navier-stokes``;
    the SPH forms have σ besides), by the frames' case attributes: what makes each mode a
    Markov chain from frame to frame (:func:`markov_modes_error`).  False where the frames do
    not say which model made them."""
    attrs = frames.ds.attrs
    if attrs.get("model_equations") not in ("integral", "navier-stokes") or "model_energy" not in attrs:
        return False
    state = {"rho", *(f"v{ax}" for ax in frames.axes)} | ({"T"} if int(attrs["model_energy"]) else set())
    return state <= set(names)


def static_structure(source, fields=None, discard=0.0, *, include_nyquist=False, per_mode=True,
                     errors="auto"):
    """The static structure factors ``S_AB(k)`` of a run's frames (module docstring;
    docs/theory/fluctuations.md#structure-factors), as an xarray Dataset.

    ``source``: a run's netCDF file or its Dataset (fields on ``(time, [z,] [y,] x)``).
    ``fields``: the fields (default: those of rho, vx, vy, vz, T the run has); every pair
    ``A ≤ B`` in that order gives ``S_A_B`` (its real part) and, for ``A ≠ B`` and per
    wavevector only, ``S_A_B_imag_mode``: ``S_AB(−k) = S_AB(k)*`` makes the imaginary part odd in
    ``k``, so that its shell average is 0 identically (it is not reported there).
    ``discard``: the transient, a time: frames before ``t_first + discard`` are left out.
    ``errors``: how the shells' errors are estimated (module docstring, *Errors*): ``window``
    (:func:`gaussian_modes_error`: each lag's correlation estimated, summed over Sokal's
    window), ``markov`` (:func:`markov_modes_error`: every lag from the lag-0 and lag-1
    moments of each mode's whole state; needs ``fields`` to hold it, :func:`holds_state`), or
    ``auto`` (``markov`` where the fields hold the state, else ``window``); the Dataset's
    ``errors`` attribute names the one used.

    On the shells (dimension ``k``): each quantity with ``_stderr`` (standard error, from the
    frames' scatter and their integrated autocorrelation time), ``_tau`` (that time, in frames),
    ``_neff`` (the effective number of independent frames), ``_window`` (Sokal's window W),
    ``_u`` (the error's relative uncertainty) and ``_flag`` (0 trusted, 1 the error uncertain by more than :data:`FLAG_U`, 2 the window never
    closed; module docstring); ``modes``, ``k_lower``,
    ``k_upper``.  Per wavevector (``per_mode``; dimensions ``k_z, k_y, k_x`` of the run's axes,
    centred on k = 0): ``*_mode`` and ``*_mode_stderr``, ``nyquist`` and ``shell``.  Units from
    the file's: ``[A][B][length]^d``."""
    if errors not in ERROR_METHODS:
        raise ValueError(f"errors={errors!r}: must be one of {', '.join(ERROR_METHODS)}")
    frames = GridFrames(source)
    names = _fields(frames, fields)
    full = holds_state(frames, names)
    if errors == "markov" and not full:
        raise ValueError(f"errors='markov': fields={names!r} do not hold the run's whole state "
                         "(rho, every velocity component and T with the energy equation, of an "
                         "integral or navier-stokes run): its modes are not Markov chains; use "
                         "errors='window'")
    method = "markov" if errors == "markov" or (errors == "auto" and full) else "window"
    index = _frames_after(frames, discard)
    wv = Wavevectors(frames, include_nyquist)
    if wv.shells.size == 0:
        raise ValueError(f"grid shape {frames.shape}: has no mode with k != 0 outside the Nyquist "
                         "modes")
    norm = frames.cell_volume / math.prod(frames.shape)
    pairs = [(a, b) for i, a in enumerate(names) for b in names[i:]]
    parts = [(a, b, "real") for a, b in pairs] + [(a, b, "imag") for a, b in pairs if a != b]
    n = index.size
    series = np.empty((n, len(pairs), wv.shells.size))
    total = np.zeros((len(parts),) + frames.shape)
    square = np.zeros_like(total)
    where = {name: i for i, name in enumerate(names)}
    # complex amplitudes (2 values each), their zero-padded transforms (4) and a pair's two
    # correlation temporaries (measured: 2.2 times the cap when these counted 4)
    rows, column, weight, real = _series_modes(wv, 8 * n * len(names))
    amplitudes = np.empty((n, len(names), rows.size), dtype=complex)
    for start, spec in _spectra(frames, names, index):
        values = np.empty((spec.shape[0], len(parts)) + frames.shape)
        for p, (a, b, part) in enumerate(parts):
            prod = spec[:, where[a]] * np.conj(spec[:, where[b]]) * norm
            values[:, p] = prod.real if part == "real" else prod.imag
        series[start:start + spec.shape[0]] = wv.shell_mean(values[:, :len(pairs)])
        amplitudes[start:start + spec.shape[0]] = spec.reshape(
            spec.shape[0], len(names), -1)[:, :, rows] * math.sqrt(norm)
        if per_mode:
            total += values.sum(axis=0)
            square += (values ** 2).sum(axis=0)
    shape = (len(pairs), wv.shells.size)
    mean = series.mean(axis=0)
    args = (amplitudes, [(where[a], where[b]) for a, b in pairs], column, weight, wv.shells.size)
    found = markov_modes_error(*args, real=real) if method == "markov" else None
    if found is None:                   # the window's estimate, or the fit was not stationary
        method = "window"
        found = gaussian_modes_error(*args, real=real)
    err, tau, closed, window, m_eff, u = found
    flag = np.where(closed, np.where((u > FLAG_U) | (n < MIN_RUN_TAU * tau), 1, 0), 2).astype(np.int8)
    if not closed.all():
        warnings.warn(f"static_structure: {n} frames are too few for the correlation time of "
                      f"{int((~closed).sum())} shell value(s) (Sokal's window never closed): "
                      "their errors are underestimated; use a longer run", stacklevel=2)
    if (flag == 1).any():
        short = sorted({float(wv.kshell[j]) for j in np.nonzero(flag == 1)[1]})
        warnings.warn(f"static_structure: {int((flag == 1).sum())} shell value(s) (|k| = "
                      + ", ".join(f"{k:.3g}" for k in short) + f"): the run is shorter than "
                      f"{MIN_RUN_TAU:g} of their correlation times, or their errors are uncertain "
                      f"by more than {100 * FLAG_U:.0f} % (flag 1); use a longer run", stacklevel=2)
    d = frames.ndim
    lunits = _length_units(frames)
    kunits = product_units((lunits, -1))
    out = xr.Dataset(coords={"k": ("k", wv.kshell, {"long_name": "mean |k| of the shell's modes",
                                                     "units": kunits})})
    out["k_lower"] = ("k", (wv.shells - 0.5) * wv.dk, {"long_name": "shell's lower bound of |k|",
                                                        "units": kunits})
    out["k_upper"] = ("k", (wv.shells + 0.5) * wv.dk, {"long_name": "shell's upper bound of |k|",
                                                        "units": kunits})
    out["modes"] = ("k", wv.counts, {"long_name": "grid wavevectors in the shell", "units": "1"})
    out["independent_modes"] = ("k", m_eff, {
        "long_name": "independent series the errors' tau averages, (sum w^2)^2 / sum w^4 over "
                     "the shell's distinct modes (one per pair +-k)", "units": "1"})
    mode_dims = tuple(f"k_{ax}" for ax in reversed(frames.axes))
    order = tuple(reversed(range(d)))

    def on_modes(values):                      # (x, y, z) FFT order -> (k_z, k_y, k_x), centred
        return np.fft.fftshift(values).transpose(order)

    if per_mode:
        for a, ax in enumerate(frames.axes):
            out.coords[f"k_{ax}"] = (f"k_{ax}", np.fft.fftshift(2 * np.pi * wv.m[a] / frames.length[a]),
                                     {"long_name": f"wavenumber along {ax}", "units": kunits})
        out["nyquist"] = (mode_dims, on_modes(wv.nyquist).astype(np.int8),
                          {"long_name": "1 on the Nyquist modes of an even axis", "units": "1"})
        out["shell"] = (mode_dims, on_modes(wv.shell),
                        {"long_name": "shell number (k ~ shell * dk; 0: in no shell)", "units": "1"})
        shell_tau = np.zeros((len(pairs), wv.shells.max() + 1))
        shell_tau[:, wv.shells] = tau
    for p, (a, b, part) in enumerate(parts):
        name = f"S_{a}_{b}" + ("_imag" if part == "imag" else "")
        units = product_units((_field_units(frames, a), 1), (_field_units(frames, b), 1),
                              (lunits, d))
        what = f"{'imaginary' if part == 'imag' else 'real'} part of S_{a}{b}" if a != b else f"S_{a}{a}"
        q = pairs.index((a, b))                 # the real part's shell: its tau serves both
        if part == "real":
            out[name] = ("k", mean[q], {"long_name": f"static structure factor: {what}",
                                        "units": units})
            out[f"{name}_stderr"] = ("k", err[q], {"long_name": f"standard error of {name}",
                                                  "units": units})
            out[f"{name}_tau"] = ("k", tau[q], {"long_name": f"integrated autocorrelation time "
                                                           f"of {name} in frames", "units": "1"})
            out[f"{name}_neff"] = ("k", n / (2 * tau[q]), {"long_name": "effective number of "
                                                                        "independent frames",
                                                           "units": "1"})
            out[f"{name}_window"] = ("k", window[q], {"long_name": f"Sokal's window of {name}_tau "
                                                                  "in frames", "units": "1"})
            out[f"{name}_u"] = ("k", u[q], {"long_name": f"relative uncertainty of {name}_stderr",
                                           "units": "1"})
            out[f"{name}_flag"] = ("k", flag[q], {
                "long_name": f"0: trusted; 1: the run is shorter than {MIN_RUN_TAU:g} {name}_tau "
                             f"or {name}_u exceeds {FLAG_U:g}; 2: the window never closed",
                "units": "1"})
        if per_mode:
            m = total[p] / n
            c0 = np.maximum(square[p] / n - m ** 2, 0.0)
            tm = np.where(wv.shell > 0, shell_tau[q][wv.shell], 0.5)
            denom = n - 2 * tm
            e = np.sqrt(np.where(denom > 0, 2 * tm * c0 / np.where(denom > 0, denom, 1), np.nan))
            out[f"{name}_mode"] = (mode_dims, on_modes(m), {"long_name": f"{what} per wavevector",
                                                           "units": units})
            out[f"{name}_mode_stderr"] = (mode_dims, on_modes(e),
                                          {"long_name": f"standard error of {name}_mode "
                                                        "(its shell's tau)", "units": units})
    t = frames.times[index]
    out.attrs.update(fields=" ".join(names), frames=int(n), time_first=float(t[0]),
                     time_last=float(t[-1]), discard=float(discard), cell_volume=frames.cell_volume,
                     cells=int(math.prod(frames.shape)), dk=wv.dk, isotropic_kmax=wv.isotropic_kmax,
                     include_nyquist=int(bool(include_nyquist)), kind="static", errors=method,
                     convention="S_AB(k) = dV <dA(k) dB(k)*> / N, A(k) = sum_x A(x) exp(-i k.x); "
                                "shells (n - 1/2) dk <= |k| < (n + 1/2) dk; docs/theory/fluctuations.md#structure-factors")
    return out


# ---- dynamic ------------------------------------------------------------------------------
def _modes(k, frames):
    """The chosen modes as FFT indices ``(nmodes, d)``, checked."""
    d = frames.ndim
    out = []
    for item in k:
        m = tuple(np.atleast_1d(item).tolist())
        if len(m) != d or not all(isinstance(v, (int, np.integer)) for v in m):
            raise ValueError(f"k={item!r}: a mode is {d} integers (m_x, ...) for a {d}D run")
        if all(v == 0 for v in m):
            raise ValueError(f"k={item!r}: the k = 0 mode has no fluctuation (the mean)")
        for v, n, ax in zip(m, frames.shape, frames.axes):
            low, high = -((n - 1) // 2), (n - 1) // 2
            if n % 2 == 0 and abs(v) == n // 2:
                raise ValueError(f"k={item!r}: m_{ax}={v} is the Nyquist mode of N_{ax}={n}, "
                                 "which no model evolves (docs/theory/laws.md#nyquist)")
            if not low <= v <= high:
                raise ValueError(f"k={item!r}: m_{ax}={v} outside {low}..{high} for N_{ax}={n}")
        out.append(m)
    if not out:
        raise ValueError("k=[]: name at least one mode")
    return out


def _uniform_spacing(frames, index):
    t = frames.times[index]
    step = np.diff(t)
    dt = float((t[-1] - t[0]) / (t.size - 1))
    if not (dt > 0 and np.all(np.abs(step - dt) <= UNIFORM_RTOL * dt)):
        raise ValueError(f"time: the frames are not uniformly spaced (spacings {step.min():.9g} to "
                         f"{step.max():.9g}); the dynamic structure factor needs uniform frames "
                         "(write them with [output] every)")
    return dt


def window_function(window, length):
    """scipy's window ``window`` of ``length`` samples, or ``ValueError`` naming it."""
    from scipy.signal import get_window
    try:
        w = get_window(window, length)
    except (ValueError, TypeError) as exc:
        raise ValueError(f"window={window!r}: not a window scipy.signal.get_window knows "
                         f"({str(exc).splitlines()[0] if str(exc) else type(exc).__name__})") from None
    return np.asarray(w, dtype=float)


def dynamic_structure(source, field="rho", k=None, window="hann", *, segment=None, discard=0.0,
                      include_nyquist=False):
    """The dynamic structure factor ``S_AA(k, ω)`` of one field (module docstring;
    docs/theory/fluctuations.md#structure-factors), as an xarray Dataset on ``(k, omega)`` (shells)
    or ``(mode, omega)``.

    ``k``: None for the |k| shells (as :func:`static_structure`), or a list of modes by their
    integer labels ``(m_x[, m_y[, m_z]])``, ``k_a = 2π m_a/L_a``.  ``window``: scipy's window name
    (``hann``, ``boxcar``, ...).  ``segment``: frames per Welch segment (default a quarter of the
    frames, giving 7 half-overlapping segments); the frames after ``discard`` must be uniformly
    spaced.  Holds ``S_A_A`` (units ``[A]²[length]^d[time]``), ``S_A_A_stderr``, and
    ``S_A_A_integral`` = ``Σ_ω S Δω/2π``, which equals the static ``S_AA(k)`` (a ``w²``-weighted mean
    over the frames)."""
    frames = GridFrames(source)
    (name,) = _fields(frames, [field] if isinstance(field, str) else field)
    index = _frames_after(frames, discard)
    dt = _uniform_spacing(frames, index)
    n = index.size
    if segment is None:
        segment = max(n // 4, MIN_FRAMES)
    if isinstance(segment, bool) or not isinstance(segment, (int, np.integer)) or \
            not MIN_FRAMES <= segment <= n:
        raise ValueError(f"segment={segment!r}: must be an integer from {MIN_FRAMES} to the "
                         f"{n} frames after the transient")
    segment = int(segment)
    w = window_function(window, segment)
    hop = max(segment // 2, 1)
    starts = list(range(0, n - segment + 1, hop))
    wv = Wavevectors(frames, include_nyquist)
    norm = frames.cell_volume / math.prod(frames.shape)
    if k is None:
        if wv.shells.size == 0:
            raise ValueError(f"grid shape {frames.shape}: has no mode with k != 0")
        select = None
    else:
        chosen = _modes(k, frames)
        select = tuple(np.array([m[a] % frames.shape[a] for m in chosen]) for a in range(frames.ndim))
    sum_w2 = float(np.sum(w ** 2))
    periodograms = []
    for s in starts:
        part = index[s:s + segment]
        a = np.concatenate([spec[:, 0] if select is None else spec[(slice(None), 0) + select]
                            for _, spec in _spectra(frames, [name], part)])   # (segment, ...)
        x = np.fft.ifft(w.reshape((-1,) + (1,) * (a.ndim - 1)) * a, axis=0) * segment * dt
        p = np.abs(x) ** 2 * norm / (dt * sum_w2)
        periodograms.append(p if select is not None else wv.shell_mean(p))
    P = np.stack(periodograms)                                             # (K, segment, m)
    K = P.shape[0]
    mean = P.mean(axis=0)
    overlap = float(np.sum(w[:segment - hop] * w[hop:]) / sum_w2) ** 2 if K > 1 else 0.0
    domega = 2 * np.pi / (segment * dt)
    per_segment = P.sum(axis=1) * domega / (2 * np.pi)                    # (K, m)
    if K > 1:
        inflate = math.sqrt(1 + 2 * overlap * (K - 1) / K)
        err = P.std(axis=0, ddof=1) / math.sqrt(K) * inflate
        integral_err = per_segment.std(axis=0, ddof=1) / math.sqrt(K) * inflate
    else:
        err = np.full_like(mean, np.nan)
        integral_err = np.full(mean.shape[1:], np.nan)
    omega = 2 * np.pi * np.fft.fftfreq(segment, dt)
    order = np.argsort(omega)
    integral = per_segment.mean(axis=0)
    d = frames.ndim
    lunits, tunits = _length_units(frames), _time_units(frames)
    units = product_units((_field_units(frames, name), 2), (lunits, d), (tunits, 1))
    sunits = product_units((_field_units(frames, name), 2), (lunits, d))
    kunits = product_units((lunits, -1))
    dim = "k" if select is None else "mode"
    out = xr.Dataset(coords={"omega": ("omega", omega[order],
                                       {"long_name": "angular frequency (S ~ integral of "
                                                     "exp(+i omega t) F(k, t) dt)",
                                        "units": product_units((tunits, -1))})})
    if select is None:
        out.coords["k"] = ("k", wv.kshell, {"long_name": "mean |k| of the shell's modes",
                                            "units": kunits})
        out["modes"] = ("k", wv.counts, {"long_name": "grid wavevectors in the shell", "units": "1"})
    else:
        out.coords["mode"] = ("mode", np.arange(len(chosen)))
        for a, ax in enumerate(frames.axes):
            out[f"m_{ax}"] = ("mode", [m[a] for m in chosen], {"long_name": f"mode label along "
                                                                            f"{ax}", "units": "1"})
            out[f"k_{ax}"] = ("mode", [2 * np.pi * m[a] / frames.length[a] for m in chosen],
                              {"long_name": f"wavenumber along {ax}", "units": kunits})
        kk = np.sqrt(sum((2 * np.pi * np.array([m[a] for m in chosen]) / frames.length[a]) ** 2
                         for a in range(d)))
        out.coords["kmag"] = ("mode", kk, {"long_name": "|k|", "units": kunits})
    key = f"S_{name}_{name}"
    out[key] = ((dim, "omega"), mean[order].T, {"long_name": f"dynamic structure factor S_{name}"
                                                             f"{name}(k, omega)", "units": units})
    out[f"{key}_stderr"] = ((dim, "omega"), err[order].T, {"long_name": f"standard error of {key}",
                                                           "units": units})
    out[f"{key}_integral"] = (dim, integral, {"long_name": f"sum over omega of {key} domega/2pi "
                                                           "(the static S)", "units": sunits})
    out[f"{key}_integral_stderr"] = (dim, integral_err, {"long_name": f"standard error of "
                                                                      f"{key}_integral",
                                                         "units": sunits})
    t = frames.times[index]
    out.attrs.update(field=name, frames=int(n), time_first=float(t[0]), time_last=float(t[-1]),
                     discard=float(discard), frame_spacing=dt, window=str(window),
                     segment=segment, segments=K, segment_overlap=segment - hop,
                     overlap_correlation=overlap, kind="dynamic",
                     include_nyquist=int(bool(include_nyquist)),
                     convention="S(k, w) = int exp(+i w t) F(k, t) dt, F(k, t) = dV <dA(k, t) "
                                "dA(k, 0)*> / N; int S dw/2pi = S(k); docs/theory/fluctuations.md#structure-factors")
    return out
