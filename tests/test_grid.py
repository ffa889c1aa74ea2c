import math

import numpy as np
import pytest

from inthydro import Grid


@pytest.mark.parametrize("shape,length", [((8,), 1.0), ((6, 7), (2.0, 3.0)), ((4, 5, 6), 2 * math.pi)])
def test_points_spacing_volume(shape, length):
    g = Grid(shape, length)
    L = (length,) * len(shape) if np.isscalar(length) else length
    assert g.ndim == len(shape)
    for x, n, l in zip(g.coords, shape, L):
        np.testing.assert_allclose(x, [i * l / n for i in range(n)], rtol=0, atol=1e-15)
    assert g.cell_volume == pytest.approx(math.prod(l / n for l, n in zip(L, shape)), rel=1e-15)
    assert g.cell_volume * g.size == pytest.approx(g.volume, rel=1e-14)
    assert g.spectral_shape == tuple(shape[:-1]) + (shape[-1] // 2 + 1,)


@pytest.mark.parametrize("n", [8, 9])
def test_wavenumbers_match_the_real_fft(n):
    g = Grid((n, n), (2.0, 3.0))
    a = np.random.default_rng(1).standard_normal(g.shape)
    # a single Fourier mode lands where the wavenumbers say it does
    kx, ky = g.wavenumbers
    i, j = 2, 3
    X, Y = g.mesh()
    mode = np.cos(kx[i] * X + ky[j] * Y)
    spec = np.abs(np.fft.rfftn(mode))
    assert spec[i, j] == pytest.approx(g.size / 2, rel=1e-12)
    assert g.kmag.shape == g.spectral_shape == np.fft.rfftn(a).shape
    kd = g.derivative_wavenumbers()
    if n % 2 == 0:
        assert kd[0][n // 2] == 0 and kd[1][-1] == 0 and g.wavenumbers[1][-1] != 0
    else:
        assert g.nyquist_index(0) is None and np.all(kd[0] == g.wavenumbers[0])


@pytest.mark.parametrize("args,key", [
    (((8, 8), (1.0,)), "length"), (((8, 8, 8, 8), 1.0), "shape"), (((1, 8), 1.0), "shape"),
    (((8,), -1.0), "length"), (((8,), float("nan")), "length"), (((8.5,), 1.0), "shape"),
])
def test_bad_grid_arguments_name_the_argument(args, key):
    with pytest.raises(ValueError, match=f"^{key}="):
        Grid(*args)
