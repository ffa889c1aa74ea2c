"""The finite-amplitude Gibbs values of one isothermal cell
(:func:`inthydro.fluctuations.gibbs.isothermal_cell`) against a separately written quadrature
over ρ and j together, and their linear limit."""
import math

import numpy as np
import pytest
from scipy.optimize import brentq

from inthydro.fluctuations.gibbs import isothermal_cell


def _joint(kB, dV, c, rho0=1.0):
    """``exp(−ΔV [c ρ ln ρ + j²/(2ρ)]/k_B + λ ρ)`` on a (ρ, j) grid, one velocity component
    integrated in the weight of the other (d = 2: ``∫ dj_y`` gives ``√ρ``): S_ρρ and S_vv from
    the moments of ρ and of ``v_x = j_x/ρ``."""
    a = c * dV / kB
    s = math.sqrt(rho0 / a)
    rho = np.linspace(max(rho0 - 12 * s, 0.02 * rho0), rho0 + 12 * s, 1201)[:, None]
    jmax = 12 * math.sqrt(kB * (rho0 + 12 * s) / dV)
    j = np.linspace(-jmax, jmax, 1601)[None, :]
    base = -dV * (c * rho * np.log(rho) + j * j / (2 * rho)) / kB + 0.5 * np.log(rho)

    def weights(lam):
        logw = base + lam * rho
        w = np.exp(logw - logw.max())
        return w / w.sum()

    lam0 = a * (1 + math.log(rho0))        # the stationary point of −a ρ ln ρ + λ ρ at ρ0
    lam = brentq(lambda x: float((weights(x) * rho).sum()) - rho0, lam0 - 50, lam0 + 50,
                 xtol=1e-13)
    w = weights(lam)
    var_rho = float((w * (rho - rho0) ** 2).sum())
    var_v = float((w * (j / rho) ** 2).sum())
    return var_rho * dV * c / (rho0 * kB), var_v * dV * rho0 / kB


@pytest.mark.parametrize("kB", [1e-4, 4e-4])
def test_isothermal_cell_matches_the_joint_quadrature(kB):
    dV = (2 * math.pi / 32) ** 2
    want = _joint(kB, dV, 1.0)
    got = isothermal_cell(kB, dV, 1.0)
    np.testing.assert_allclose(got, want, rtol=2e-6)


def test_the_linear_limit_and_the_documented_values():
    """k_B → 0: the linear values, the corrections ∝ k_B; at the shipped finite case's k_B (a
    5.0 % cell rms on 32² of 2π) 0.9960 and 1.0027, at four times it (10 %) 0.9841 and 1.0107
    (docs/theory/fluctuations.md#finite-amplitude, the case's comment)."""
    dV = (2 * math.pi / 32) ** 2
    small = np.array(isothermal_cell(1e-8, dV, 1.0)) - 1
    larger = np.array(isothermal_cell(1e-7, dV, 1.0)) - 1
    assert np.all(np.abs(small) < 1e-5)
    np.testing.assert_allclose(larger / small, 10, rtol=0.01)
    kB = 1.0275e-4
    assert isothermal_cell(kB, dV, 1.0) == pytest.approx((0.9960, 1.0027), abs=5e-5)
    assert isothermal_cell(4 * kB, dV, 1.0) == pytest.approx((0.9841, 1.0107), abs=5e-5)
