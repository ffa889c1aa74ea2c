"""The Nyquist modes of an even grid (docs/theory/laws.md#nyquist): no odd derivative sees them, so
the models remove them from the initial state and from every tendency."""
import math

import numpy as np
import pytest

import inthydro
from inthydro.cases import build, resolve
from inthydro.fluid import IdealGas, Transport, VanDerWaals
from inthydro.models.integral import IntegralModel
from inthydro.models.navier_stokes import NavierStokesModel


def _nyquist_content(grid, a):
    """Largest |entry| of the numpy spectrum of ``a`` on a mode with |m_a| = N_a/2."""
    axes = tuple(range(a.ndim - grid.ndim, a.ndim))
    spec = np.fft.fftn(a, axes=axes)
    worst = 0.0
    for axis, n in enumerate(grid.shape):
        if n % 2 == 0:
            index = [slice(None)] * a.ndim
            index[a.ndim - grid.ndim + axis] = n // 2
            worst = max(worst, float(np.abs(spec[tuple(index)]).max()))
    return worst


@pytest.mark.parametrize("shape", [(16,), (9,), (8, 9), (6, 7, 8), (5, 7)])
def test_removal_in_physical_space_is_zeroing_the_modes(shape, rng):
    grid = inthydro.Grid(shape, 1.0)
    a = rng.standard_normal((3,) + shape)
    axes = tuple(range(1, len(shape) + 1))
    spec = np.fft.fftn(a, axes=axes)
    for axis, n in enumerate(shape):
        if n % 2 == 0:
            index = [slice(None)] * a.ndim
            index[1 + axis] = n // 2
            spec[tuple(index)] = 0.0
    want = np.fft.ifftn(spec, axes=axes).real
    got = grid.remove_nyquist(a.copy())
    np.testing.assert_allclose(got, want, rtol=0, atol=1e-14)
    np.testing.assert_allclose(got.sum(axis=axes), a.sum(axis=axes), rtol=1e-13)   # totals kept
    half = np.fft.rfftn(a, axes=axes)
    grid.remove_nyquist_modes(half)
    np.testing.assert_allclose(np.fft.irfftn(half, s=shape, axes=axes), want, rtol=0, atol=1e-14)
    if all(n % 2 for n in shape):
        np.testing.assert_array_equal(got, a)    # odd N: no Nyquist mode


def _models(grid, quadrature="continuum"):
    eos, tr = VanDerWaals(1.0, 1.4, a=0.3, b=0.2), Transport(0.05, 0.02, 0.2, 0.7)
    interp = inthydro.Interpolant(grid, inthydro.kernel("gaussian", 0.5), quadrature)
    return {"integral": IntegralModel(interp, eos, tr),
            "navier-stokes": NavierStokesModel(grid, eos, tr, transforms=interp.transforms)}


def test_the_grid_scale_mode_is_invisible_to_every_derivative():
    """T = 1 + 0.1 cos 8x on N = 16 with κ = 0.2: every gradient of it is 0 on the grid, so
    heat conduction cannot damp it; the models start without it instead."""
    grid = inthydro.Grid((16,), 2 * math.pi)
    (X,) = grid.mesh()
    for quadrature in ("continuum", "lattice"):
        for name, model in _models(grid, quadrature).items():
            assert np.abs(model.gradient(np.cos(8 * X))).max() < 1e-15, (name, quadrature)
            y = model.conserved(np.ones(16), np.zeros((1, 16)), 1.0 + 0.1 * np.cos(8 * X))
            T = model.primitives(model.project(y))[2]
            np.testing.assert_allclose(T, np.full(16, T.mean()), rtol=0, atol=1e-15)


@pytest.mark.parametrize("shape", [(16,), (12, 10), (8, 6, 7)])
@pytest.mark.parametrize("quadrature", ["continuum", "lattice"])
def test_tendencies_have_no_nyquist_modes(shape, quadrature, rng):
    grid = inthydro.Grid(shape, (2 * math.pi, 5.0, 4.0)[:len(shape)])
    for name, model in _models(grid, quadrature).items():
        rho = 1.0 + 0.1 * rng.standard_normal(shape)
        v = 0.3 * rng.standard_normal((grid.ndim,) + shape)
        T = 1.0 + 0.05 * rng.standard_normal(shape)
        dy = model.rhs(model.conserved(rho, v, T))
        scale = np.abs(np.fft.fftn(dy, axes=tuple(range(1, dy.ndim)))).max()
        assert _nyquist_content(grid, dy) <= 1e-13 * scale, name


@pytest.mark.parametrize("equations", ["integral", "navier-stokes"])
def test_a_nonlinear_run_never_grows_a_nyquist_mode(equations):
    """Kelvin-Helmholtz on 32², not dealiased: its products fill the whole band, yet the state
    keeps no Nyquist content, and the totals are conserved."""
    case = resolve({"grid": {"shape": [32, 32], "length": [1.0]},
                    "kernel": {"name": "gaussian", "r0": 0.05}, "model": {"equations": equations},
                    "fluid": {"viscosity": 1e-3, "conductivity": 1e-3},
                    "initial": {"type": "kelvin_helmholtz", "amplitude": 0.1, "thickness": 0.05,
                                "velocity": 0.5, "pressure": 1.0},
                    "time": {"t_end": 0.3, "dt": 2e-3}})
    run = build(case)
    scale = np.abs(np.fft.fftn(run.state, axes=(1, 2))).max()
    assert _nyquist_content(run.grid, run.state) <= 1e-15 * scale
    y, steps = run.simulation.advance(run.state, 0.0, 0.3)
    assert steps == 150 and _nyquist_content(run.grid, y) <= 1e-13 * scale
    assert _nyquist_content(run.grid, run.model.rhs(y)) <= 1e-13 * scale
    drift = np.abs(run.model.totals(y) - run.model.totals(run.state))
    assert np.all(drift <= 1e-12 * np.abs(y).reshape(4, -1).sum(axis=1) * run.grid.cell_volume)
