"""The gradient interpolant I[A] = ∇(f*A) (Eq. 1): multiplier, Eq. 6, antisymmetry and the
lattice quadrature of Sec. III."""
import math

import numpy as np
import pytest

import inthydro
from inthydro import Grid, Interpolant

NAMES = [n for n in inthydro.kernels() if n != "spectral"]
SHAPES = {1: [(16,), (15,)], 2: [(12, 10), (9, 11)], 3: [(8, 6, 10), (7, 9, 5)]}


def band_limited(grid, rng, lead=()):
    """A random real field with no Nyquist content (so that its derivative is real)."""
    a = rng.standard_normal(lead + grid.shape)
    axes = tuple(range(-grid.ndim, 0))
    ahat = np.fft.fftn(a, axes=axes)
    for ax, n in zip(axes, grid.shape):
        if n % 2 == 0:
            idx = [slice(None)] * ahat.ndim
            idx[ax] = n // 2
            ahat[tuple(idx)] = 0
    return np.fft.ifftn(ahat, axes=axes).real


@pytest.mark.parametrize("d", [1, 2, 3])
@pytest.mark.parametrize("parity", [0, 1])
@pytest.mark.parametrize("name", ["exponential", "gaussian", "wendland-c4", "cubic-spline", "spectral"])
def test_continuum_grad_is_ik_fhat(d, parity, name, rng):
    """Independent reference: the full complex FFT with i k f̂(|k|) built here from np.fft.fftfreq."""
    shape = SHAPES[d][parity]
    grid = Grid(shape, tuple(1.0 + 0.5 * a for a in range(d)))
    ker = inthydro.kernel(name, 0.21)
    I = Interpolant(grid, ker)
    a = band_limited(grid, rng)
    ks = np.meshgrid(*[2 * np.pi * np.fft.fftfreq(n, L / n) for n, L in zip(shape, grid.length)],
                     indexing="ij")
    kmag = np.sqrt(sum(k * k for k in ks))
    ahat = np.fft.fftn(a)
    grad = I.grad(a)
    for ax in range(d):
        ref = np.fft.ifftn(1j * ks[ax] * ker.fhat(kmag, d) * ahat).real
        assert np.max(np.abs(grad[ax] - ref)) <= 1e-12 * np.max(np.abs(ref))
    v = band_limited(grid, rng, (d,))
    ref = sum(np.fft.ifftn(1j * ks[ax] * ker.fhat(kmag, d) * np.fft.fftn(v[ax])).real for ax in range(d))
    assert np.max(np.abs(I.div(v) - ref)) <= 1e-12 * np.max(np.abs(ref))


@pytest.mark.parametrize("d", [1, 2, 3])
@pytest.mark.parametrize("name", NAMES)
def test_eq6_remainder_tends_to_c2_with_order_two(d, name):
    """Eq. 6: for A = sin(k·x), (I[A] - ∇A) / (r0² ∇∇²A) → c2, the error falling as r0²."""
    L = 2 * math.pi
    grid = Grid((12,) * d, L)
    kvec = np.array([1, 2, 1][:d], float)
    k = np.linalg.norm(kvec)
    X = grid.mesh(sparse=False)
    phase = sum(kv * x for kv, x in zip(kvec, X))
    A = np.sin(phase)
    gradA = np.stack([kv * np.cos(phase) for kv in kvec])
    lap_grad = -k * k * gradA  # ∇∇²A
    ker0 = inthydro.kernel(name, 1.0)
    c2 = ker0.c2(d)
    base = 0.1 / k if ker0.support is None else 0.4 / k  # compact kernels: r0 is the support
    r0s = base * 0.5 ** np.arange(4)
    errors = []
    for r0 in r0s:
        I = Interpolant(grid, inthydro.kernel(name, r0))
        rem = I.grad(A) - gradA
        ratio = np.sum(rem * lap_grad) / (r0**2 * np.sum(lap_grad * lap_grad))  # least squares
        errors.append(abs(ratio - c2))
        assert ratio == pytest.approx(c2, rel=0.01)
    slope = np.polyfit(np.log(r0s), np.log(errors), 1)[0]
    assert slope == pytest.approx(2.0, abs=0.05)


def test_spectral_kernel_gives_the_exact_gradient(rng):
    grid = Grid((10, 12), 2 * math.pi)
    X, Y = grid.mesh()
    A = np.sin(2 * X + 3 * Y) + np.cos(X)
    G = Interpolant(grid, inthydro.kernel("spectral", 1.0)).grad(A)
    np.testing.assert_allclose(G[0], 2 * np.cos(2 * X + 3 * Y) - np.sin(X), atol=1e-13)
    np.testing.assert_allclose(G[1], 3 * np.cos(2 * X + 3 * Y) + 0 * X, atol=1e-13)


def lattice_options():
    return [("continuum", "volume"), ("lattice", "volume"), ("lattice", "eq29")]


@pytest.mark.parametrize("d", [1, 2, 3])
@pytest.mark.parametrize("parity", [0, 1])
@pytest.mark.parametrize("quadrature,weight", lattice_options())
@pytest.mark.parametrize("name", ["exponential", "cubic-spline", "wendland-c2"])
def test_antisymmetry(d, parity, quadrature, weight, name, rng):
    """Σ u I_a[w] = -Σ w I_a[u], the discrete form of the pair identity's conservation."""
    grid = Grid(SHAPES[d][parity], 1.0)
    I = Interpolant(grid, inthydro.kernel(name, 0.3), quadrature, weight=weight)
    u, w = rng.standard_normal((2,) + grid.shape)  # full spectrum, Nyquist included
    gu, gw = I.grad(u), I.grad(w)
    for a in range(d):
        s1, s2 = np.sum(u * gw[a]), np.sum(w * gu[a])
        scale = np.sqrt(np.sum(u * u) * np.sum(gw[a] ** 2))
        assert abs(s1 + s2) <= 1e-13 * scale
    # and the lattice operator is the sum of Sec. III, pair by pair
    if quadrature == "lattice" and parity == 1 and d == 2:
        K = I.lattice_kernel()
        i = (3, 4)
        direct = sum(K[0][(i[0] - j0) % grid.shape[0], (i[1] - j1) % grid.shape[1]] * w[j0, j1]
                     for j0 in range(grid.shape[0]) for j1 in range(grid.shape[1]))
        assert gw[0][i] == pytest.approx(direct, rel=1e-12, abs=1e-12 * np.abs(gw).max())


def lattice_error(name, d, N, r0, L=2 * math.pi):
    """Max relative error of the lattice multiplier against the continuum on modes |k| <= 3."""
    grid = Grid((N,) * d, L)
    ker = inthydro.kernel(name, r0)
    lat = Interpolant(grid, ker, "lattice", backend="numpy").multiplier
    con = Interpolant(grid, ker, "continuum", backend="numpy").multiplier
    low = (grid.kmag <= 3.01) & (grid.kmag > 0)
    return np.max(np.abs(lat - con)[:, low]) / np.max(np.abs(con)[:, low])


# Measured order of the lattice quadrature in Δx/r0 (r0 = L/8, so that the support and the
# splines' knots fall on grid points).  Theory (Poisson summation): a radial f with a
# non-analytic term |x|^α at the origin has f̂ ~ k^{-(α+d)}, and the aliases of i k f̂ then give an
# error (Δx/r0)^{α+d}.  Exponential: f ~ r^{1-d}, so α + d = 1 in 2D and 3D (W ∝ r^{-d}) and
# 2 in 1D (|x|).  Cubic spline and Wendland C2 have |x|^3, C4 |x|^5, C6 |x|^7, quintic |x|^5.
LATTICE_ORDERS = {
    (1, "exponential"): 2, (1, "cubic-spline"): 4, (1, "quintic-spline"): 6,
    (1, "wendland-c2"): 4, (1, "wendland-c4"): 6, (1, "wendland-c6"): 8,
    (2, "exponential"): 1, (2, "wendland-c2"): 5, (2, "wendland-c4"): 7, (2, "wendland-c6"): 9,
}


@pytest.mark.parametrize("d,name", sorted(LATTICE_ORDERS))
def test_lattice_converges_to_continuum_at_the_predicted_order(d, name):
    Ns = [48, 96, 192, 384] if d == 1 else [24, 48, 96]
    r0 = 2 * math.pi / 8
    errs = [lattice_error(name, d, N, r0) for N in Ns]
    slope = -np.polyfit(np.log(Ns), np.log(errs), 1)[0]
    tol = 0.1 if name == "exponential" else 0.35
    assert slope == pytest.approx(LATTICE_ORDERS[d, name], abs=tol), errs


def test_lattice_gaussian_converges_spectrally_and_splines_in_2d():
    r0 = 2 * math.pi / 8
    assert lattice_error("gaussian", 2, 16, r0) < 1e-9      # r0/Δx = 2
    assert lattice_error("gaussian", 2, 32, r0) < 1e-14     # r0/Δx = 4: round-off
    # B-splines in 2D: knots on circles cut the lattice irregularly; still at least third order
    for name in ("cubic-spline", "quintic-spline"):
        errs = [lattice_error(name, 2, N, r0) for N in (32, 64, 128)]
        assert errs[0] > errs[1] > errs[2]
        assert -np.polyfit(np.log([32, 64, 128]), np.log(errs), 1)[0] > 3.0


def test_eq29_weight_is_the_papers_and_is_not_a_consistent_lattice_quadrature():
    """Eq. 29 replaces ΔV W by S_d r^{d-1} ΔV^{1/d} W; on a full lattice that counts every point
    of a shell as a whole shell, so the first moment is not d (see docs)."""
    grid = Grid((64, 64), 2 * math.pi)
    ker = inthydro.kernel("wendland-c2", 0.5)
    plain = Interpolant(grid, ker, "lattice").lattice_kernel()
    eq29 = Interpolant(grid, ker, "lattice", weight="eq29").lattice_kernel()
    X, Y = np.meshgrid(*[np.fft.fftfreq(64) * 2 * math.pi] * 2, indexing="ij")
    r = np.hypot(X, Y)
    inside = (r > 0) & (r < 0.5)
    norm = lambda K: np.sqrt(K[0] ** 2 + K[1] ** 2)[inside]
    np.testing.assert_allclose(norm(eq29) / norm(plain),
                               2 * math.pi * r[inside] * grid.cell_volume ** 0.5 / grid.cell_volume,
                               rtol=1e-12)
    # lattice first moment Σ_j w(r_j) r_j (M_1 of Eq. 2): d for ΔV W, far from it for Eq. 29
    first = lambda K: np.sum(-(K[0] * X + K[1] * Y))
    assert first(plain) == pytest.approx(2.0, rel=1e-3)
    assert abs(first(eq29) / 2.0 - 1) > 0.5


@pytest.mark.parametrize("d", [1, 2, 3])
def test_fft_count_per_operation(d, rng):
    grid = Grid(SHAPES[d][0], 1.0)
    I = Interpolant(grid, inthydro.kernel("gaussian", 0.2))
    t = I.transforms
    a = rng.standard_normal(grid.shape)
    before = dict(t.counts)
    I.grad(a)
    assert (t.counts["forward"] - before["forward"], t.counts["inverse"] - before["inverse"]) == (1, d)
    before = dict(t.counts)
    I.div(np.stack([a] * d))
    assert (t.counts["forward"] - before["forward"], t.counts["inverse"] - before["inverse"]) == (d, 1)
    before = dict(t.counts)
    T = rng.standard_normal((d, d) + grid.shape)
    out = I.div_tensor(T)
    assert (t.counts["forward"] - before["forward"], t.counts["inverse"] - before["inverse"]) == (d * d, d)
    for i in range(d):
        np.testing.assert_allclose(out[i], I.div(T[i]), atol=1e-13)


def test_bad_arguments_name_the_argument():
    grid = Grid((8, 8), 1.0)
    ker = inthydro.kernel("gaussian", 0.1)
    with pytest.raises(ValueError, match="^quadrature="):
        Interpolant(grid, ker, "trapezoid")
    with pytest.raises(ValueError, match="^weight="):
        Interpolant(grid, ker, "continuum", weight="eq29")
    with pytest.raises(ValueError, match="^quadrature='lattice'"):
        Interpolant(grid, inthydro.kernel("spectral", 1.0), "lattice")
    with pytest.raises(ValueError, match="^a: shape"):
        Interpolant(grid, ker).grad(np.zeros((8, 9)))
    with pytest.raises(ValueError, match="^kernel="):
        Interpolant(grid, "gaussian")
