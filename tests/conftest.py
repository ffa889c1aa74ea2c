import itertools
import os

import numpy as np
import pytest

# FFTW plans are measured once per shape and their wisdom cached; keep the test run's wisdom apart
# from the user's, and plan quickly: the tests check results, not speed.
os.environ.setdefault("INTHYDRO_FFTW_EFFORT", "FFTW_ESTIMATE")
# Tests read a run's file while a subprocess writes it, as ncview would; HDF5 refuses that with
# its file locking on, and reads the setting once, at its first call: so before any test.
# (inthydro.cli.main sets the same for itself.)
os.environ.setdefault("HDF5_USE_FILE_LOCKING", "FALSE")


@pytest.fixture(autouse=True)
def _private_cache(tmp_path_factory, monkeypatch):
    monkeypatch.setenv("XDG_CACHE_HOME", str(tmp_path_factory.getbasetemp() / "cache"))


@pytest.fixture
def rng():
    return np.random.default_rng(20261213)



def pytest_sessionstart(session):
    """Compile the fused kernels (inthydro.models.fused, numba, cached on disk) once, before any
    test: the first tests start several CLI runs at once (tests/test_analysis.py), which would
    otherwise each compile them, cold, at the same time (~1 min of CPU each)."""
    from inthydro.fluctuations.noise import RandomFluxes
    from inthydro.fluid import IdealGas, Transport
    from inthydro.grid import Grid
    from inthydro.interpolant import Interpolant
    from inthydro.models import fused
    from inthydro.models.integral import IntegralModel
    from inthydro.models.navier_stokes import NavierStokesModel
    from inthydro.smoothing import kernel

    if not fused.AVAILABLE:
        return
    # a small grid takes the serial compilations, one of 2 PARALLEL_POINTS the parallel ones
    # (where numba has two threads)
    for grid, isothermal in itertools.product((Grid((8, 6)), Grid((128, 64))), (None, 1.0)):
        models = (IntegralModel(Interpolant(grid, kernel("gaussian", 1.0)), IdealGas(1.0, 1.4),
                                Transport(0.1, 0.1, 0.1), isothermal=isothermal),
                  NavierStokesModel(grid, IdealGas(1.0, 1.4), Transport(0.1, 0.1, 0.1),
                                    isothermal=isothermal))
        for model in models:
            y = np.ones((model.state.size,) + grid.shape)
            if model.energy:
                y[-1] = 3.0
            model.rhs(y)
            stress = np.zeros((grid.ndim, grid.ndim) + grid.shape)       # the random fluxes'
            model.rhs(y, random=(stress, np.zeros((grid.ndim,) + grid.shape)
                                 if model.energy else None))
            fluxes = RandomFluxes(model, 1.0)                  # the fused random fluxes
            z = fluxes.sample(np.random.default_rng(0))
            fluxes.packed(y, z)
            fluxes.packed(y, (z, z), weights=(1.0, 0.5))
    for points in (48, 128 * 64):                  # classic_rk4's y + c k (fused.axpy)
        a = np.ones(points)
        fused.axpy(a, a, 1.0, a)
    # the exponential steppers' per-mode products (inthydro.exponential), serial and parallel
    from inthydro.exponential import ModeOperator, _ChangeOfBasis

    for shape, threads in (((4, 3), 1), ((128, 64), 2)):
        z = np.ones((4,) + shape, dtype=complex)
        tmp = np.empty(shape, dtype=complex)
        ModeOperator(np.ones((3, 3) + shape, dtype=complex), np.ones(shape, dtype=complex),
                     threads).apply(z, np.empty_like(z), tmp)
        _ChangeOfBasis(np.ones(shape + (4, 4)), threads)(z, np.empty_like(z), tmp)
