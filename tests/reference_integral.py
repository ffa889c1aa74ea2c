"""A separately written reference for the integral right-hand side (tests only).

This is the first, direct form of Eqs. 10–12 — one interpolant call per gradient, the stress
formed on the grid and transformed again, no shared transforms — kept to check the FFT-sharing
``inthydro.models.integral.IntegralModel`` term by term.

Every term ``∫ dr' W ê_a [X(r') Y(r) + X(r) Y(r')]`` is evaluated as ``-(Y I_a[X] + X I_a[Y])``
with the interpolant ``I`` of Eq. 1; on the grid each such pair sums to zero exactly (``I`` is
antisymmetric), so total mass, momentum and energy are conserved to round-off for any r0, any
kernel and any smooth η(ρ, T), ζ(ρ, T), κ(ρ, T).  Like the package's model it returns the
tendency without the grid's Nyquist modes, here removed by zeroing them in the spectrum.
"""
from __future__ import annotations

import numpy as np

from inthydro.models.base import FluidModel
from inthydro.models.state import StateLayout


class DirectIntegralModel(FluidModel):
    """Right-hand side ``d/dt (ρ, j, e)`` of Eqs. 10–12 for a state of shape ``(d+2, *grid.shape)``,
    or ``d/dt (ρ, j)`` when ``isothermal`` (the state conversions are the package's; the
    right-hand side is written apart)."""

    def __init__(self, interpolant, eos, transport, isothermal=None):
        self.interp = interpolant
        self.grid = interpolant.grid
        self._state = StateLayout(self.grid.ndim, isothermal)
        self.eos, self.transport = self._state.fluid(eos, transport)

    def rhs(self, y):
        """Eqs. 10–12 (pressure kernel Eq. 13, viscous stress Eq. 16, heat current Eq. 18)."""
        I, d = self.interp, self.ndim
        rho, v, T = self.primitives(y)
        j = y[1:d + 1]
        e = y[d + 1] if self.energy else 0.0 * rho
        grad = I.grad
        Dv = np.stack([grad(v[b]) for b in range(d)], axis=1)        # Dv[a, b] = I_a[v_b]
        theta = np.trace(Dv)                                           # θ = I_n[v_n]
        sigma = Dv + Dv.transpose(1, 0, *range(2, d + 2))
        for a in range(d):
            sigma[a, a] -= (2.0 / 3.0) * theta
        tr = self.transport
        eta, zeta, kappa = (np.broadcast_to(c, rho.shape) for c in
                            (tr.eta(rho, T), tr.zeta(rho, T), tr.kappa(rho, T)))

        out = np.empty_like(y)
        # Eq. 10
        out[0] = -(np.sum(v * grad(rho), axis=0) + rho * theta)
        # Eq. 11: convection, pressure, viscous stress
        div_sigma = I.div_tensor(sigma)                                # Σ_a I_a[σ_ab]
        grad_eta, grad_zeta, grad_theta = grad(eta), grad(zeta), grad(theta)
        for b in range(d):
            out[1 + b] = -(np.sum(v * grad(j[b]), axis=0) + j[b] * theta)
            out[1 + b] += eta * div_sigma[b] + np.sum(sigma[:, b] * grad_eta, axis=0) \
                + zeta * grad_theta[b] + theta * grad_zeta[b]
        de = -(np.sum(v * grad(e), axis=0) + e * theta)
        for term in self.eos.pressure_terms:
            g, h = term.g(rho), None if term.h is None else term.h(T)
            grad_g = grad(g)
            if h is None:  # h ≡ 1: I[1] = 0
                out[1:d + 1] -= grad_g
                de -= I.div(g * v)
            else:
                grad_h = grad(h)
                out[1:d + 1] -= g * grad_h + h * grad_g
                de -= np.sum(g * v * grad_h, axis=0) + h * I.div(g * v)
        # Eq. 12: viscous work and heat current
        de += np.sum(eta * v * div_sigma, axis=0)
        for b in range(d):
            de += np.sum(sigma[:, b] * grad(eta * v[b]), axis=0)
        de += np.sum(zeta * v * grad_theta, axis=0) + theta * I.div(zeta * v)
        G = grad(T)
        de += kappa * I.div(G) + np.sum(G * grad(kappa), axis=0)
        if self.energy:
            out[d + 1] = de
        spectrum = I.forward(out)
        self.grid.remove_nyquist_modes(spectrum)
        return I.inverse(spectrum)
