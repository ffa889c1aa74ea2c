import os

import numpy as np
import pytest

# FFTW plans are measured once per shape and their wisdom cached; keep the test run's wisdom apart
# from the user's, and plan quickly: the tests check results, not speed.
os.environ.setdefault("INTHYDRO_FFTW_EFFORT", "FFTW_ESTIMATE")


@pytest.fixture(autouse=True)
def _private_cache(tmp_path_factory, monkeypatch):
    monkeypatch.setenv("XDG_CACHE_HOME", str(tmp_path_factory.getbasetemp() / "cache"))


@pytest.fixture
def rng():
    return np.random.default_rng(20261213)

