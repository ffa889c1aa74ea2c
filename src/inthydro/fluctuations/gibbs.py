"""The finite-amplitude equilibrium of one cell of an isothermal fluid: the Gibbs measure
``exp(−H/k_B T0)`` on ``(ρ, j)`` that the Hamiltonian form keeps stationary
(:mod:`inthydro.models.integral.hamiltonian`, docs/theory/fluctuations.md#finite-amplitude).

With ``H = Σ ΔV [c ρ ln ρ + |j|²/(2ρ)]`` (``P = c ρ + const``) the cells are independent (apart
from the fixed totals, which touch only k = 0) and the structure factors are flat, each the
cell variance times ΔV.  Integrating j out leaves the density of one cell's ρ,

    p(ρ) ∝ ρ^{d/2} exp(−a (ρ ln ρ − ρ) + λ ρ),      a = c ΔV/(k_B T0),

with λ fixing ``⟨ρ⟩ = ρ0``; then ``S_ρρ = ΔV var ρ`` and ``S_vv = k_B T0 ⟨1/ρ⟩`` per component
(``v = j/ρ`` is normal given ρ with variance ``k_B T0/(ρ ΔV)``).  As ``a → ∞`` (k_B → 0) they
tend to the linear values ``ρ0 k_B T0/c`` and ``k_B T0/ρ0``
(docs/theory/fluctuations.md#structure-factors); the relative corrections are of the order of
the cell variance ``(δρ/ρ0)² ≈ 1/(a ρ0)``.
"""
from __future__ import annotations

import numpy as np
from scipy.optimize import brentq

from .._checks import finite_number


def isothermal_cell(boltzmann, cell_volume, c, T0=1.0, rho0=1.0, ndim=2, points=4001):
    """``(S_ρρ/S_ρρ^lin, S_vv/S_vv^lin)`` of the Gibbs measure of the module doc, by quadrature
    over ±14 standard deviations of ρ (``points`` nodes)."""
    kB = finite_number("boltzmann", boltzmann, above=0)
    a = c * finite_number("cell_volume", cell_volume, above=0) / (kB * T0)
    sigma = np.sqrt(rho0 / a)
    rho = np.linspace(max(rho0 - 14 * sigma, 1e-3 * rho0), rho0 + 14 * sigma, points)
    base = 0.5 * ndim * np.log(rho) - a * (rho * np.log(rho) - rho)

    def moments(lam):
        logp = base + lam * rho
        w = np.exp(logp - logp.max())
        w /= w.sum()
        return w

    lam0 = a * np.log(rho0)                     # the stationary point without the ρ^{d/2}
    lam = brentq(lambda x: float(moments(x) @ rho) - rho0, lam0 - 10 * np.sqrt(a),
                 lam0 + 10 * np.sqrt(a), xtol=1e-14)
    w = moments(lam)
    var = float(w @ (rho - rho0) ** 2)
    inverse = float(w @ (1.0 / rho))
    return var * a / rho0, inverse * rho0
