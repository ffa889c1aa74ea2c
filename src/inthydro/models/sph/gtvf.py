"""The generalized transport-velocity formulation of Zhang, Hu & Adams (2017) in the SPH limit,
as PySPH's ``GTVFScheme`` assembles it (``pysph.sph.wc.gtvf``; docs/theory/particles.md#gtvf).

State ``(σ, j, ρ)``: ρ is carried (its own continuity equation) and corrected once per PySPH
step.  With ``Σ_j m_j F_ij → ∫ σ' F dr'`` and ``Σ_j (m_j/ρ_j) F_ij → ∫ (σ'/ρ') F dr'``, the
interpolant ``I[X] = ∇(f * X)`` (``Σ_j m_j X_j ∇_i W_ij``) and ``Ĩ`` that of the kernel at
``h/2`` (multiplier ``i k f̂(|k|/2)``), every term of the scheme is:

* ``ContinuityEquationGTVF`` (ρ along the transport velocity ṽ):
  ``∂t ρ = −ṽ·∇ρ + ρ [ṽ·I[σ/ρ] − I·(σṽ/ρ)]``;
* ``CorrectDensity``, once per step (:meth:`GeneralizedTransportVelocity.correct`):
  ``ρ ← (f * σ) / min(1, f * (σ/ρ))`` — the larger of the summation density and its
  normalization by the carried density, a remap, not a rate: it is applied at every multiple of
  ``sph.density_correction`` (PySPH's dt), so that the limit holds PySPH's dt;
* ``MomentumEquationPressureGradient``: ``a = −(p/ρ²) I[σ] − I[σ p/ρ²]`` (the symmetric form)
  and the transport velocity's rate ``â = −(p_b/ρ²) Ĩ[σ]`` with ``p_b = min(10|p|, p_ref)``
  (``p_ref`` = ``sph.background_pressure``);
* ``MomentumEquationViscosity``: ``4ν/(ρ_i + ρ_j)``, PySPH's laminar viscosity (the model's
  lattice pair sum, :class:`~.pairs.PairSums`);
* ``MomentumEquationArtificialStress``, ``B = v (ṽ − v)ᵀ/ρ``: ``a_a += B_ab I_b[σ] + I_b[σ B_ab]``;

and ``GTVFStep`` moves the particles with ``ṽ = v + (dt/2) â``: ``τ = dt/2``
(``sph.shift_time``).  σ and j are carried by ṽ as in :mod:`.transport`.  Mass ``∫σ`` and
momentum ``∫j`` are conserved to round-off (every force a pair ``X I[Y] + I[X Y]``, the viscosity
an antisymmetric pair sum); ρ's total is not conserved (nor is it by PySPH).
"""
from __future__ import annotations

import numpy as np

from ..layout import dot

#: ``p_b = min(FACTOR |p|, p_ref)``: ``MomentumEquationPressureGradient``'s ``p0_i``
BACKGROUND_FACTOR = 10.0


class GeneralizedTransportVelocity:
    """The forms of the module doc for ``model`` (an :class:`~.model.SPHModel` with
    ``density = "gtvf"``): ``background_pressure`` p_ref, ``shift_time`` τ; the viscosity is the
    model's laminar pair sum."""

    #: the viscous rate is the model's own (its laminar pair sum), none here
    nu = 0.0

    def __init__(self, model, kernel, background_pressure, shift_time):
        self.model = model
        self.pref, self.tau = float(background_pressure), float(shift_time)
        g = model.grid
        #: whether the particles are shifted (and the artificial stress is on)
        self.shifted = bool(self.pref and self.tau)
        mask = g.dealias_mask if model.dealias else 1.0
        ks = g.spectral_broadcast(g.derivative_wavenumbers())
        half = kernel.fhat(0.5 * g.kmag, g.ndim) * mask
        #: ``Ĩ``'s multiplier ``i k f̂(|k|/2)``: the kernel at h/2 (``f_{h/2}(r) = 2^d f(2r)``)
        self.half_multiplier = 1j * np.stack([k * half for k in ks])

    def rhs(self, y):
        """``d/dt (σ, j, ρ)`` of the module doc, projected on the model's modes."""
        return self._evaluate(y)[0]

    def terms(self, y):
        """The scheme's terms at ``y``: ``{"force": σ a, "flux": σ ṽ, "density_rate": ρ's rate
        less its advection}`` (for the tests against PySPH's per-particle formulas)."""
        return self._evaluate(y)[1]

    def _shift(self, sigma, rho, p, sigma_hat):
        """``ṽ − v = τ â`` from σ̂."""
        I_half = self.model.interp.inverse(self.half_multiplier * sigma_hat[None])
        pb = np.minimum(BACKGROUND_FACTOR * np.abs(p), self.pref)
        return (-self.tau) * (pb / (rho * rho)) * I_half

    def _evaluate(self, y):
        m = self.model
        d, I, C = m.ndim, m.interp, m.conv
        sigma, j, rho = y[0], y[1:d + 1], y[d + 1]
        v = j / sigma
        p = m.eos.pressure(rho, m.state.temperature)
        s_hat = I.forward(sigma[None])[0]
        G, M = C.gradient, I.multiplier
        if self.shifted:
            du = self._shift(sigma, rho, p, s_hat)
            flux = j + sigma * du
            B = v[:, None] * du[None, :] / rho                 # B_ab = v_a (ṽ_b − v_b)/ρ
        else:
            flux = j
        carried = flux / sigma                                 # ṽ
        fields = [flux, v, (sigma * p / rho**2)[None], (sigma / rho)[None], flux / rho,
                  rho[None]]
        if self.shifted:
            fields.append((sigma * B).reshape((d * d,) + sigma.shape))
        hat = I.forward(np.concatenate(fields))
        n = 2 * d
        back = [dot(G, hat[:d])[None],                                          # ∇·(σṽ)
                (G[:, None] * hat[None, d:n]).reshape((d * d,) + hat.shape[1:]),  # ∂_a v_b
                M * s_hat[None], M * hat[n], M * hat[n + 1],           # I[σ], I[σp/ρ²], I[σ/ρ]
                dot(M, hat[n + 2:n + 2 + d])[None], G * hat[n + 2 + d]]  # I·(σṽ/ρ), ∇ρ
        n += 3 + d
        if self.shifted:
            Bh = hat[n:n + d * d].reshape((d, d) + hat.shape[1:])
            back.append(np.einsum("b...,ab...->a...", M, Bh))         # I_b[σ B_ab]
        got = I.inverse(np.concatenate(back))
        div, Dv = got[0], got[1:1 + d * d].reshape((d, d) + sigma.shape)
        k = 1 + d * d
        I_sigma, I_p, I_z = (got[k + i * d:k + (i + 1) * d] for i in range(3))
        k += 3 * d
        div_z, grad_rho = got[k], got[k + 1:k + 1 + d]
        k += 1 + d
        acc = -(p / rho**2) * I_sigma - I_p
        if self.shifted:
            acc += np.einsum("ab...,b...->a...", B, I_sigma) + got[k:k + d]
        force = sigma * acc
        pairs = m.pair_sums(sigma, rho, v)
        if pairs is not None:
            force += pairs["viscous"]
        rate = rho * (dot(carried, I_z) - div_z)
        out = np.empty_like(y)
        out[0] = -div
        for b in range(d):
            out[1 + b] = -(v[b] * div + dot(flux, Dv[:, b])) + force[b]
        out[d + 1] = -dot(carried, grad_rho) + rate
        return m.project(out), {"force": force, "flux": flux, "density_rate": rate}

    def correct(self, y):
        """``CorrectDensity``: ``y`` with ``ρ = (f * σ)/min(1, f * (σ/ρ))`` (f the code's value
        kernel), σ and j as they are."""
        m = self.model
        d, I = m.ndim, m.interp
        sigma, rho = y[0], y[m.ndim + 1]
        smoothed = I.inverse(m.conv.smoothing * I.forward(np.stack([sigma, sigma / rho])))
        out = y.copy()
        out[d + 1] = smoothed[0] / np.minimum(1.0, smoothed[1])
        return out

    def speed(self, y):
        """The largest ``|ṽ − v|`` (over every rank's block)."""
        if not self.shifted:
            return 0.0
        m = self.model
        d = m.ndim
        rho = y[d + 1]
        du = self._shift(y[0], rho, m.eos.pressure(rho, m.state.temperature),
                         m.interp.forward(y[:1])[0])
        local = float(np.max(np.sqrt(np.sum(du * du, axis=0))))
        return float(m.grid.layout.max(local))
