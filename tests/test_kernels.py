"""Kernel library (Eqs. 1-6, 30-32): closed forms against independent quadrature, normalization,
moments, Eq. 6's c2, and the user-supplied profile."""
import math
import warnings

import numpy as np
import pytest
from scipy import integrate, special

import inthydro
from inthydro.smoothing import sphere_measure

NAMES = [n for n in inthydro.kernels() if n != "spectral"]
DIMS = (1, 2, 3)
R0 = 0.37  # not 1, so that the r0 scaling is exercised


def quad_pieces(func, ker, d):
    """∫_0^∞ func(r) dr in physical units, by adaptive quadrature on many pieces."""
    upper = ker.truncation(d) * ker.r0
    edges = np.linspace(0.0, upper, 49)
    total = 0.0
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", integrate.IntegrationWarning)
        for a, b in zip(edges[:-1], edges[1:]):
            total += integrate.quad(func, a, b, limit=400, epsabs=1e-16, epsrel=1e-14)[0]
    return total


def fhat_by_quadrature(ker, d, k):
    S = sphere_measure(d)
    if d == 1:
        g = lambda r: ker.f(r, 1) * np.cos(k * r)
    elif d == 2:
        g = lambda r: ker.f(r, 2) * special.j0(k * r) * r
    else:  # sin(kr)/(kr) r^2, regular at r = 0 even for the exponential kernel's 1/r^2
        g = lambda r: ker.f(r, 3) * r * r * np.sinc(k * r / np.pi)
    if ker.name == "exponential":  # f r^{d-1} = e^{-r/r0}/(S_d r0): integrate that regular form
        h = {1: lambda r: np.cos(k * r), 2: lambda r: special.j0(k * r),
             3: lambda r: np.sinc(k * r / np.pi)}[d]
        return quad_pieces(lambda r: np.exp(-r / ker.r0) / ker.r0 * h(r), ker, d)
    return S * quad_pieces(g, ker, d)


KAPPAS = np.concatenate([np.geomspace(1e-3, 5.5, 6), [5.99, 6.0, 6.01], np.geomspace(7.0, 60.0, 6)])


@pytest.mark.parametrize("name", NAMES)
@pytest.mark.parametrize("d", DIMS)
def test_fhat_against_independent_quadrature(name, d):
    ker = inthydro.kernel(name, R0)
    k = KAPPAS / R0
    ours = ker.fhat(k, d)
    ref = np.array([fhat_by_quadrature(ker, d, kk) for kk in k])
    assert np.max(np.abs(ours - ref)) <= 1e-12
    assert ker.fhat(0.0, d) == pytest.approx(1.0, abs=1e-15)


@pytest.mark.parametrize("name", NAMES)
@pytest.mark.parametrize("d", DIMS)
def test_normalized_and_first_moment_is_d(name, d):
    ker = inthydro.kernel(name, R0)
    S = sphere_measure(d)
    # f S_d r^{d-1} and W S_d r^{d-1} r^n (n >= 1) are regular for every kernel, the exponential
    # one (f, W ∝ r^{1-d}, r^{-d} at 0) included: QUADPACK never evaluates the end point r = 0
    norm = quad_pieces(lambda r: ker.f(r, d) * S * r ** (d - 1), ker, d)
    assert norm == pytest.approx(1.0, abs=1e-12)
    for n in (1, 2, 3, 4):
        mom = quad_pieces(lambda r: r**n * ker.W(r, d) * S * r ** (d - 1), ker, d) / R0 ** (n - 1)
        assert mom == pytest.approx(ker.moment(n, d), rel=1e-11)
    assert ker.moment(1, d) == pytest.approx(d, rel=1e-13)


@pytest.mark.parametrize("name", NAMES)
@pytest.mark.parametrize("d", DIMS)
def test_W_is_minus_df_dr(name, d):
    ker = inthydro.kernel(name, R0)
    r = np.linspace(0.05, 0.95, 19) * R0 * (3 if ker.support is None else 1)
    h = 1e-6 * R0
    fd = -(ker.f(r + h, d) - ker.f(r - h, d)) / (2 * h)
    np.testing.assert_allclose(ker.W(r, d), fd, rtol=1e-7, atol=1e-9 * np.abs(fd).max())


@pytest.mark.parametrize("name", NAMES)
@pytest.mark.parametrize("d", DIMS)
def test_c2_is_the_small_k_curvature_of_fhat(name, d):
    """Eq. 6: f̂ = 1 - c2 (k r0)^2 + O((k r0)^4), and c2 = <r^2>/(2 d r0^2) = σ^2/(2 r0^2)."""
    ker = inthydro.kernel(name, R0)
    kap = np.array([0.02, 0.01])
    est = (1 - ker.fhat(kap / R0, d)) / kap**2
    # Richardson on the O(κ^2) remainder
    c2 = (4 * est[1] - est[0]) / 3
    assert c2 == pytest.approx(ker.c2(d), rel=1e-6)
    assert ker.c2(d) == pytest.approx(ker.sigma(d) ** 2 / (2 * R0**2), rel=1e-13)


def test_closed_values_from_the_paper_and_literature():
    for d in DIMS:
        assert inthydro.kernel("exponential", 2.0).c2(d) == pytest.approx(1 / d, rel=1e-14)
        assert inthydro.kernel("gaussian", 2.0).c2(d) == pytest.approx(0.25, rel=1e-14)
    # 1D B-splines are box functions convolved: f̂ = sinc^4(κ/4), sinc^5(κ/5), sinc^6(κ/6) with r0
    # the support, and c2 = ⟨x²⟩/2 = n h²/24 for n boxes of width h = 2 r0/n: 1/24, 1/30, 1/36
    kap = np.linspace(0.0, 40.0, 401)
    sinc = lambda x: np.sinc(x / np.pi)
    np.testing.assert_allclose(inthydro.kernel("cubic-spline", 1.0).fhat(kap, 1), sinc(kap / 4) ** 4,
                               atol=1e-14)
    np.testing.assert_allclose(inthydro.kernel("quartic-spline", 1.0).fhat(kap, 1),
                               sinc(kap / 5) ** 5, atol=1e-14)
    for name, n in (("cubic-spline", 4), ("quartic-spline", 5), ("quintic-spline", 6)):
        assert inthydro.kernel(name, 0.7).c2(1) == pytest.approx(1 / (6 * n), rel=1e-13), name
    np.testing.assert_allclose(inthydro.kernel("quintic-spline", 1.0).fhat(kap, 1),
                               sinc(kap / 6) ** 6, atol=1e-14)
    # Lucy (1977): (1 + 3q)(1 - q)^3 normalized by 5/4, 5/π, 105/(16π) (the constants of LAMMPS's
    # SPH package); ⟨q²⟩ = 1/7, 5/28, 1/4 by Beta integrals, so c2 = 1/21, 5/112, 1/24; in 1D it is
    # Wendland's ψ_{1,1}, the 1D wendland-c2
    lucy = inthydro.kernel("lucy", R0)
    for d, norm, c2 in ((1, 5 / 4, 1 / 21), (2, 5 / math.pi, 5 / 112), (3, 105 / (16 * math.pi), 1 / 24)):
        q = np.array([0.0, 0.2, 0.55, 0.9, 1.0, 1.3])
        exact = np.where(q < 1, norm * (1 + 3 * q) * (1 - q) ** 3, 0.0) / R0**d
        np.testing.assert_allclose(lucy.f(q * R0, d), exact, rtol=1e-14, atol=0)
        assert lucy.c2(d) == pytest.approx(c2, rel=1e-14)
    np.testing.assert_allclose(inthydro.kernel("lucy", 1.0).fhat(kap, 1),
                               inthydro.kernel("wendland-c2", 1.0).fhat(kap, 1), atol=1e-15)
    # Wendland's dimension walk: ψ_{1,k+1} is the 'montée' of ψ_{3,k}, so their 1D and 3D
    # transforms coincide: C4 in 1D ≡ C2 in 3D and C6 in 1D ≡ C4 in 3D
    for lo, hi in (("wendland-c4", "wendland-c2"), ("wendland-c6", "wendland-c4")):
        np.testing.assert_allclose(inthydro.kernel(lo, 1.0).fhat(kap, 1),
                                   inthydro.kernel(hi, 1.0).fhat(kap, 3), atol=1e-14)


def test_zeros_and_negative_lobes():
    cubic = inthydro.kernel("cubic-spline", 1.0)
    zero, tol, lobe = cubic.fhat_zero(1)
    assert abs(zero - 4 * math.pi) <= tol and tol < 1e-2 and lobe is None  # sinc^4 touches 0
    zero, tol, lobe = cubic.fhat_zero(3)
    assert cubic.fhat(zero, 3) == pytest.approx(0.0, abs=1e-12) and lobe[1] < 0
    for name in ("gaussian", "exponential", "wendland-c2", "wendland-c4", "wendland-c6"):
        for d in DIMS:  # positive definite: f̂ > 0
            assert inthydro.kernel(name, 1.0).fhat_zero(d) == (None, None, None), (name, d)
    # Lucy's kernel is ψ_{1,1}: positive definite in 1D only; in 2D and 3D f̂ changes sign
    lucy = inthydro.kernel("lucy", 1.0)
    assert lucy.fhat_zero(1) == (None, None, None)
    for d in (2, 3):
        zero, tol, lobe = lucy.fhat_zero(d)
        # a simple zero: fixed to the band where |f̂| < 1e-14, a few 1e-11 wide at its slope
        assert lucy.fhat(zero, d) == pytest.approx(0.0, abs=1e-12) and 1e-12 <= tol < 1e-10 and lobe[1] < 0
        assert lucy.fhat(zero - 0.05, d) > 0 > lucy.fhat(zero + 0.05, d)
        assert f"{zero:.{2 if d == 2 else 3}f}" == {2: "15.79", 3: "9.558"}[d]   # docs/theory/interpolant.md#kernels


def test_a_zero_of_high_odd_order_is_fixed_only_to_its_round_off_band():
    """sinc⁵(κ/5) changes sign at 5π through a fifth-order zero, so |f̂| < 1e-14 over
    |κ − 5π| < 5π (1e-14)^{1/5} = 0.0249: fhat_zero reports that band's centre and half-width
    (it reported a sign change of round-off 0.009 from 5π as fixed to 1e-12), the same whatever
    the search range, and the lobe beyond it."""
    from inthydro.smoothing.base import Kernel

    class Sinc5(Kernel):
        name = "sinc5"

        def _fhat(self, kappa, d):
            x = np.asarray(kappa, dtype=float) / 5.0
            # round-off of a closed form's cancellations, as a piecewise kernel's f̂ carries
            return np.sinc(x / np.pi) ** 5 + 1e-16 * np.cos(37.0 * x)

    width = 5 * math.pi * 1e-14 ** 0.2
    near, far = Sinc5(1.0).fhat_zero(1, 30.0), Sinc5(1.0).fhat_zero(1, 100.0)
    assert near == far
    assert near.zero == pytest.approx(5 * math.pi, abs=1e-3 * width)
    assert near.tolerance == pytest.approx(width, rel=2e-2)
    assert near.lobe[1] < 0 and 5 * math.pi < near.lobe[0] < 10 * math.pi


def test_spectral_kernel_is_the_exact_gradient_limit():
    s = inthydro.kernel("spectral", 1.0)
    assert np.all(s.fhat(np.linspace(0, 1e4, 11), 2) == 1.0)
    assert s.c2(3) == 0.0 and s.moment(1, 2) == 2
    with pytest.raises(ValueError, match="spectral"):
        s.W(0.5, 1)


def test_user_profile_reproduces_library_kernels():
    gauss = inthydro.kernel(lambda q: np.exp(-q * q), 0.5)
    ref = inthydro.kernel("gaussian", 0.5)
    wend = inthydro.kernel(lambda q: (1 - q) ** 4 * (1 + 4 * q), 0.5, support=1.0,
                           derivative=lambda q: -20 * q * (1 - q) ** 3)
    wref = inthydro.kernel("wendland-c2", 0.5)
    r = np.linspace(0.01, 0.45, 12)
    k = np.geomspace(0.1, 80.0, 15)
    for d in DIMS:
        np.testing.assert_allclose(gauss.f(r, d), ref.f(r, d), rtol=1e-11)
        np.testing.assert_allclose(gauss.W(r, d), ref.W(r, d), rtol=1e-8)
        np.testing.assert_allclose(gauss.fhat(k, d), ref.fhat(k, d), rtol=0, atol=1e-12)
        assert gauss.c2(d) == pytest.approx(0.25, rel=1e-11)
        if d > 1:  # the 2D/3D Wendland function
            np.testing.assert_allclose(wend.W(r, d), wref.W(r, d), rtol=1e-12)
            np.testing.assert_allclose(wend.fhat(k, d), wref.fhat(k, d), rtol=0, atol=1e-12)
            assert wend.c2(d) == pytest.approx(wref.c2(d), rel=1e-11)


@pytest.mark.parametrize("call,key", [
    (lambda: inthydro.kernel("gaussian", 0.0), "r0"),
    (lambda: inthydro.kernel("gaussian", -1), "r0"),
    (lambda: inthydro.kernel("gausian", 1.0), "name"),
    (lambda: inthydro.kernel("gaussian", 1.0).f(1.0, 4), "ndim"),
    (lambda: inthydro.kernel(lambda q: np.ones_like(q), 1.0), "profile"),
])
def test_bad_arguments_name_the_argument(call, key):
    with pytest.raises(ValueError, match=f"^{key}="):
        call()


def test_a_misspelt_kernel_gets_the_closest_name():
    with pytest.raises(ValueError, match=r"^name='gausian': unknown kernel \(did you mean 'gaussian'\?\)"):
        inthydro.kernel("gausian", 1.0)
