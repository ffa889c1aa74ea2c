"""The random fluxes of :class:`~inthydro.fluctuations.noise.RandomFluxes` in one fused pass
(numba, compiled parallel and serial as :class:`~inthydro.models.fused.Kernel`), for constant
η, ζ, κ and the ideal gas (``T = u/(ρ c_v)``) or an isothermal fluid at T0 (:func:`applies`):
the configurations of the models' fused kernels (:mod:`inthydro.models.fused`) and the
isothermal ones of any equation of state.

One pass over the grid forms, from the state and the stage's noise ``w_A z_A + w_B z_B``, the
random stress by its independent components and the heat current per unit ``1/√Δt``
(docs/theory/fluctuations.md#fluctuations, the formulas of :meth:`RandomFluxes.fluxes
<inthydro.fluctuations.noise.RandomFluxes.fluxes>`, in the same order of operations, so the two
agree to round-off): no primitives, amplitudes, combined noise or ``(d, d, N)`` stress formed
apart.  The numpy path stays the reference and the one for every other configuration.  Blocks
of :data:`~inthydro.models.fused.BLOCK` points, one field at a time within a block, as in
:mod:`inthydro.models.fused`, which loads numba and sets its threads.
"""
from __future__ import annotations

import math

import numpy as np

from ..models import fused as _fused
from ..models.layout import symmetric_pairs

AVAILABLE = _fused.AVAILABLE
BLOCK = _fused.BLOCK


def applies(model):
    """Whether :func:`random_fluxes` applies to ``model``: numba installed, constant η, ζ, κ,
    and T the ideal gas's ``u/(ρ c_v)`` or an isothermal model's T0 (any equation of state: the
    noise does not see the pressure).  Pointwise, it runs on a process's block of a
    distributed grid as on the whole."""
    from ..fluid.eos import IdealGas

    return bool(AVAILABLE and model.transport.constant
                and (not model.energy or type(model.eos) is IdealGas))


def refuse(model):
    """The one-line ValueError of ``fused=True`` where :func:`applies` does not hold."""
    why = "numba is not installed" if not AVAILABLE else (
        "it needs constant transport and, with the energy equation, the ideal gas")
    return ValueError(f"fused=True: no fused random fluxes for {model!r}: {why}")


def diagonal_flags(d):
    """``1`` for the diagonal components of :func:`~inthydro.models.layout.symmetric_pairs`
    ``(d)``, else ``0`` (what :func:`random_fluxes` takes)."""
    return np.array([a == b for a, b in symmetric_pairs(d)[0]], dtype=np.bool_)


if AVAILABLE:
    from ..models.fused import prange

    @_fused.Kernel
    def random_fluxes(d, y, cv, T0, zA, zB, wA, wB, diagonal, o_heat, kT_per_T, eta, zeta1,
                      heat_per_T, stress, heat):
        """The random stress's independent components ``stress`` ``(d(d+1)/2, points)`` and
        heat current ``heat`` ``(d, points)`` (an array of no points: not formed) at state
        ``y`` ``(state, points)`` for the noise ``wA zA + wB zB`` (``zB`` of no points: ``wA
        zA``), rows ``0 …`` of the stress and ``o_heat …`` of the heat current.  T is
        ``(e − ½ j·v)/(ρ cv)``, or ``T0`` when ``cv <= 0``; with ``kT = kT_per_T T``, ``A =
        √(kT η)``, ``t = √2 Σ_a n_aa``: ``Σ_ab = A n_ab``, ``Σ_aa = √2 A n_aa + (√(kT ζ1)/√(2d)
        − A/d) t`` and ``Q_a = (heat_per_T T) n_a`` (``heat_per_T = √(2 k_B κ/ΔV)/√Δt``)."""
        n = y.shape[1]
        viscous, conducting, two = stress.shape[1] > 0, heat.shape[1] > 0, zB.shape[1] > 0
        root2, root2d = math.sqrt(2.0), math.sqrt(2.0 * d)
        for block in prange((n + BLOCK - 1) // BLOCK):
            p0, p1 = block * BLOCK, min(n, (block + 1) * BLOCK)
            nb = p1 - p0
            T = np.empty(nb)
            jv = np.zeros(nb)
            if cv > 0.0:
                for a in range(d):
                    y0 = y[1 + a, p0:p1]
                    y1 = y[0, p0:p1]
                    for pt in range(nb):
                        jv[pt] += y0[pt] * (y0[pt] / y1[pt])
            _fused.ideal_gas_T(T, y, jv, d, p0, p1, cv, T0)
            if viscous:
                shear = np.empty(nb)
                mixed = np.empty(nb)
                trace = np.zeros(nb)
                for pt in range(nb):
                    kT = kT_per_T * T[pt]
                    shear[pt] = math.sqrt(kT * eta)
                    mixed[pt] = math.sqrt(kT * zeta1) / root2d - shear[pt] / d
                for c in range(stress.shape[0]):
                    if diagonal[c]:
                        zA0 = zA[c, p0:p1]
                        zB0 = zB[c, p0:p1]
                        for pt in range(nb):
                            z = wA * zA0[pt] + wB * zB0[pt] if two else wA * zA0[pt]
                            trace[pt] += z
                for c in range(stress.shape[0]):
                    factor = root2 if diagonal[c] else 1.0
                    zA0 = zA[c, p0:p1]
                    zB0 = zB[c, p0:p1]
                    stress0 = stress[c, p0:p1]
                    for pt in range(nb):
                        z = wA * zA0[pt] + wB * zB0[pt] if two else wA * zA0[pt]
                        stress0[pt] = (factor * shear[pt]) * z
                    if diagonal[c]:
                        stress0 = stress[c, p0:p1]
                        for pt in range(nb):
                            stress0[pt] += mixed[pt] * (root2 * trace[pt])
            if conducting:
                for a in range(d):
                    zA0 = zA[o_heat + a, p0:p1]
                    zB0 = zB[o_heat + a, p0:p1]
                    heat0 = heat[a, p0:p1]
                    for pt in range(nb):
                        z = (wA * zA0[pt] + wB * zB0[pt] if two
                             else wA * zA0[pt])
                        heat0[pt] = (heat_per_T * T[pt]) * z