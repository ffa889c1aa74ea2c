"""The transport-velocity forms of Adami, Hu & Adams (2013) in the SPH limit, as PySPH's
``TVFScheme`` assembles them (docs/theory/particles.md#pysph-schemes).

With particle volumes ``V_i = 1/Σ_j W_ij`` (in the limit ``m/ρ`` with the summation density
``ρ = f * σ``) every term of ``pysph.sph.wc.transport_velocity`` is
``(1/m_i) Σ_j (V_i² + V_j²) G_ij → ∫ σ' w G dr'``, ``w = 1/ρ² + 1/ρ'²``, and, as force densities,

* ``MomentumEquationPressureGradient``: ``−Σ_s ΔV σσ' w p̄ f'(s) ŝ`` with
  ``p̄ = (ρ' p + ρ p')/(ρ + ρ')`` — a lattice pair sum (:class:`~.pairs.PairSums`);
* its background pressure ``p_b``: ``â = −p_b [I[σ]/ρ² + I[σ/ρ²]]``, done by the same pair sum
  as the pressure (``(1/σ) Σ_s ΔV σσ' w f'(s) ŝ``), as PySPH sums both in one loop;
* ``MomentumEquationViscosity``: ``Σ_s ΔV σσ' w η̄ s f'(s)/(s² + η h²) (v − v')`` with
  ``η̄ = 2νρρ'/(ρ + ρ')`` — a lattice pair sum;
* ``MomentumEquationArtificialStress``, ``A = ρ v (ṽ − v)ᵀ``:
  ``(σ/2) Σ_b [A_ab I_b[σ]/ρ² + I_b[σA_ab]/ρ² + A_ab I_b[σ/ρ²] + I_b[σA_ab/ρ²]]``, interpolants;

and the particles move with the transport velocity ``ṽ = v + τ â``: ``TransportVelocityStep``
sets ``ṽ = v + (dt/2) â`` at PySPH's fixed dt, so that at fixed dt the limit has ``τ = dt/2``
(``sph.shift_time``) and the shift vanishes with dt.  σ and j are carried by ṽ:
``∂t σ = −∇·(σṽ)``, ``∂t j_b = −(v_b ∇·(σṽ) + σṽ_a ∂_a v_b) + σ a_b``.  The pair sums are
antisymmetric, the artificial stress a sum of pairs ``X I[Y] + I[X Y']``-like terms, each of whose
totals vanish: mass and momentum to round-off (``tests/test_sph_schemes.py``).

**EDAC** (Ramachandran & Puri 2019, PySPH's ``EDACScheme`` with a background pressure: its
``EDACTVFStep`` sets ``ṽ = v + dt â``, so ``τ = dt``): the pressure is a field of its own,

``∂t p = −ṽ·∇p + ρc² [v·I[σ/ρ] − I·(σv/ρ)] + (1/σ) Σ_s ΔV σσ' w η̄_e s f'(s)/(s² + η h²) (p − p')``

(``EDACEquation``: ``Σ_j (ρ_i/ρ_j) c² m_j v_ij·∇_i W_ij`` and its damping with
``η̄_e = 2ν_e ρρ'/(ρ + ρ')``, ν_e PySPH's ``edac_alpha h c/8``), and the momentum equation's
pressure less the average of the neighbours' (Basa, Quinlan & Lastiwka 2009,
``ComputeAveragePressure``): ``p̄_ij − p_avg,i`` adds ``σ p_avg (I[σ]/ρ² + I[σ/ρ²])``, with
``p_avg = (χ * σp)/(χ * σ)`` the mean over the kernel's support (χ its indicator, multiplier
:func:`~inthydro.convolutions.ball_symbol`).  That term is not a pair of the point's and its
neighbour's: EDAC's momentum is conserved only as its average pressure is uniform.
"""
from __future__ import annotations

import numpy as np

from ...convolutions import ball_symbol
from ..layout import dot
from .pairs import PairSums, PairTerm, laminar_weight


def pressure_pair(here, there):
    """``σσ' (1/ρ² + 1/ρ'²) (ρ' p + ρ p')/(ρ + ρ')``: Adami's averaged pressure, weighed."""
    r1, r2 = here["rho"], there["rho"]
    return (here["sigma"] * there["sigma"] * (1.0 / (r1 * r1) + 1.0 / (r2 * r2))
            * (r2 * here["p"] + r1 * there["p"]) / (r1 + r2))


def volume_pair(here, there):
    """``σσ' (1/ρ² + 1/ρ'²)``: the weight of the background pressure (and of EDAC's average)."""
    r1, r2 = here["rho"], there["rho"]
    return here["sigma"] * there["sigma"] * (1.0 / (r1 * r1) + 1.0 / (r2 * r2))


def viscous_pair(here, there):
    """``σσ' (1/ρ² + 1/ρ'²) ρρ'/(2(ρ + ρ'))``: Adami's ``η̄_ij = 2η_iη_j/(η_i + η_j)``,
    ``η = νρ``, weighed (the weight's ``4ν`` makes it ``w η̄``)."""
    r1, r2 = here["rho"], there["rho"]
    return (here["sigma"] * there["sigma"] * (r1 * r1 + r2 * r2)
            / (2.0 * r1 * r2 * (r1 + r2)))


class TransportVelocity:
    """The forms of the module doc for ``model`` (an :class:`~.model.SPHModel` with summation
    density): ``nu`` the kinematic viscosity of ``MomentumEquationViscosity`` (0: none), ``h``
    the code's smoothing length, ``background_pressure`` p_b and ``shift_time`` τ."""

    def __init__(self, model, kernel, nu, h, background_pressure, shift_time, edac=None):
        self.model = model
        self.nu, self.pb, self.tau = float(nu), float(background_pressure), float(shift_time)
        self.edac = edac
        d = model.grid.ndim
        #: whether the particles are shifted (and the artificial stress is on)
        self.shifted = bool(self.pb and self.tau)
        average = edac is not None and edac.get("average", True)
        # −f' = W: the pressure, and beside it in the same sum (so that a uniform pressure less
        # its average cancels to round-off) ``−σ (I[σ]/ρ² + I[σ/ρ²])``, the background's weight
        terms = [PairTerm("pressure", "pressure", lambda r: kernel.W(r, d))]
        if self.shifted or average:
            terms.append(PairTerm("volume", "volume", lambda r: kernel.W(r, d)))
        if self.nu:
            terms.append(PairTerm("viscous", "viscous", laminar_weight(kernel, d, h, self.nu),
                                  "v"))
        if edac is not None:
            terms.append(PairTerm("damping", "viscous",
                                  laminar_weight(kernel, d, h, float(edac["viscosity"])), "q"))
            if average:
                g = model.grid
                R = kernel.truncation(d) * kernel.r0
                #: the support ball's multiplier χ̂ (``ComputeAveragePressure``'s neighbours)
                self.ball = ball_symbol(R, g.kmag, d)
        self.pairs = PairSums(model.grid, kernel, terms, "sph.pressure='adami'")

    def rhs(self, y):
        """``d/dt (σ, j[, p])`` of the module doc (summation density), projected on the model's
        modes."""
        return self._evaluate(y)[0]

    def terms(self, y):
        """The scheme's terms at ``y``: ``{"force": σ a, "flux": σ ṽ[, "pressure_rate": the EDAC
        rate less its advection]}`` (for the tests against PySPH's per-particle formulas)."""
        return self._evaluate(y)[1]

    def _evaluate(self, y):
        m = self.model
        d, I, C = m.ndim, m.interp, m.conv
        sigma, j = y[0], y[1:d + 1]
        v = j / sigma
        rho = m.density(y)
        edac = self.edac is not None
        p = y[d + 1] if edac else m.eos.pressure(rho, m.state.temperature)
        sums = self._sums(sigma, rho, p, v)
        force = sums["pressure"] + sums["viscous"] if self.nu else sums["pressure"]
        flux = j
        if edac and self.edac.get("average", True):
            T = I.transforms
            ratio = T.inverse(self.ball * T.forward(np.stack([sigma * p, sigma])))
            force = force - (ratio[0] / ratio[1]) * sums["volume"]
        if self.shifted:
            # ṽ − v = τ â, â = p_b Σ/σ with Σ = −σ(I[σ]/ρ² + I[σ/ρ²]) by the pair sum
            du = (self.tau * self.pb) * (sums["volume"] / sigma)
            flux = j + sigma * du
            A = rho * v[:, None] * du[None, :]                  # A_ab = ρ v_a (ṽ_b − v_b)
            X = np.concatenate([(sigma * A).reshape((d * d,) + sigma.shape),
                                (sigma * A / rho**2).reshape((d * d,) + sigma.shape)])
        fields = [flux, v] + ([X, sigma[None], (sigma / rho**2)[None]] if self.shifted else [])
        if edac:
            fields += [p[None], (sigma / rho)[None], sigma * v / rho]
        hat = I.forward(np.concatenate(fields))
        G, M = C.gradient, I.multiplier
        back = [dot(G, hat[:d])[None],                                          # ∇·(σṽ)
                (G[:, None] * hat[None, d:2 * d]).reshape((d * d,) + hat.shape[1:])]
        n = 2 * d
        if self.shifted:
            Xh = hat[n:n + 2 * d * d].reshape((2, d, d) + hat.shape[1:])
            back += [np.einsum("b...,kab...->ka...", M, Xh).reshape((2 * d,) + hat.shape[1:]),
                     M * hat[n + 2 * d * d], M * hat[n + 2 * d * d + 1]]     # I[σ], I[σ/ρ²]
            n += 2 * d * d + 2
        if edac:                           # ∇p, I[σ/ρ], I·(σv/ρ)
            back += [G * hat[n], M * hat[n + 1], dot(M, hat[n + 2:n + 2 + d])[None]]
        got = I.inverse(np.concatenate(back))
        div, Dv = got[0], got[1:1 + d * d].reshape((d, d) + sigma.shape)
        k = 1 + d * d
        if self.shifted:
            IA, IA_w, I_sigma, I_w = (got[k + i * d:k + (i + 1) * d] for i in range(4))
            k += 4 * d
            # each pair X I[Y] + Y I[X] of one interpolant: its total vanishes
            stress = 0.5 * sigma * (IA / rho**2 + IA_w + np.einsum("ab...,b...->a...", A,
                                                                   I_sigma / rho**2 + I_w))
            force = force + stress
        out = np.empty_like(y)
        out[0] = -div
        for b in range(d):
            out[1 + b] = -(v[b] * div + dot(flux, Dv[:, b])) + force[b]
        terms = {"force": force, "flux": flux}
        if edac:
            grad_p, I_z, div_I = got[k:k + d], got[k + d:k + 2 * d], got[k + 2 * d]
            c2 = self.edac["sound_speed"] ** 2
            rate = rho * c2 * (dot(v, I_z) - div_I) + sums["damping"][0] / sigma
            out[d + 1] = -dot(flux, grad_p) / sigma + rate
            terms["pressure_rate"] = rate
        return m.project(out), terms

    def speed(self, y):
        """The largest ``|ṽ − v|`` (over every rank's block)."""
        if not self.shifted:
            return 0.0
        m = self.model
        rho = m.density(y)
        d = m.ndim
        p = y[d + 1] if self.edac is not None else m.eos.pressure(rho, m.state.temperature)
        volume = self._sums(y[0], rho, p, y[1:d + 1] / y[0], ("volume",))["volume"]
        a_hat = self.pb * volume / y[0]
        local = float(np.max(np.sqrt(np.sum(a_hat * a_hat, axis=0))))
        return self.tau * float(m.grid.layout.max(local))

    def _sums(self, sigma, rho, p, v, only=None):
        """The pair sums at σ, ρ, p, v (:class:`~.pairs.PairSums`; ``only`` those terms)."""
        operands = {"v": v, "q": p[None]} if self.edac is not None else {"v": v}
        return self.pairs.sums({"sigma": sigma, "rho": rho, "p": p},
                               {"pressure": pressure_pair, "volume": volume_pair,
                                "viscous": viscous_pair}, operands, only)
