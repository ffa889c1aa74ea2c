import math

import numpy as np
import pytest

from inthydro import fft


@pytest.mark.parametrize("shape", [(16,), (9, 12), (6, 7, 8)])
def test_backends_agree_and_invert(shape, rng):
    names = fft.backends()
    assert "scipy" in names and "numpy" in names
    a = rng.standard_normal((2,) + shape)
    results = {}
    for name in names:
        t = fft.make_transforms(shape, name)
        ahat = t.forward(a)
        back = t.inverse(ahat)
        copy = ahat.copy()
        t.inverse(ahat)
        assert np.array_equal(ahat, copy), f"{name}: inverse modified its input"
        np.testing.assert_allclose(back, a, rtol=0, atol=1e-13)
        results[name] = ahat
        assert t.counts == {"forward": 2, "inverse": 4}
    ref = np.fft.rfftn(a, axes=tuple(range(-len(shape), 0)))
    for name, ahat in results.items():
        assert np.max(np.abs(ahat - ref)) <= 1e-12 * np.max(np.abs(ref)), name


def test_out_argument_and_plan_reuse(rng):
    if "pyfftw" not in fft.backends():
        pytest.skip("pyfftw not installed")
    t = fft.make_transforms((8, 8), "pyfftw")
    a = rng.standard_normal((8, 8))
    out = np.empty((8, 5), complex)
    res = t.forward(a, out=out)
    assert res is out
    np.testing.assert_allclose(out, np.fft.rfftn(a), atol=1e-13)
    t.forward(a)
    assert len(t._plans) == 1  # one plan per batch shape, reused


def test_selection_by_environment(monkeypatch):
    monkeypatch.setenv(fft.ENV_BACKEND, "numpy")
    assert fft.make_transforms((4,)).name == "numpy"
    monkeypatch.setenv(fft.ENV_BACKEND, "nope")
    with pytest.raises(ValueError, match=fft.ENV_BACKEND):
        fft.make_transforms((4,))
    with pytest.raises(ValueError, match="^backend='nope'"):
        fft.make_transforms((4,), backend="nope")


def test_wisdom_is_kept_on_disk(tmp_path, monkeypatch):
    if "pyfftw" not in fft.backends():
        pytest.skip("pyfftw not installed")
    monkeypatch.setenv("XDG_CACHE_HOME", str(tmp_path))
    fft.make_transforms((10, 6), "pyfftw").forward(np.zeros((10, 6)))
    assert fft.wisdom_path() == tmp_path / "inthydro" / "fftw-wisdom.pickle"
    assert fft.wisdom_path().stat().st_size > 0


@pytest.mark.parametrize("name", fft.backends())
def test_sequences_of_odd_inputs_stay_correct(name, rng):
    """Views, zero-stride broadcasts and repeated calls must not leave a plan pointing at a
    caller's (or a freed temporary) array."""
    t = fft.make_transforms((16, 12), name)
    y = rng.standard_normal((3, 16, 12))
    inputs = [y[1], np.broadcast_to(0.3, (16, 12)), y[2], y[1][:, :], y[0]]
    for a in inputs:
        np.testing.assert_allclose(t.forward(a), np.fft.rfftn(a), atol=1e-12)
        ahat = np.fft.rfftn(a)
        np.testing.assert_allclose(t.inverse(ahat), a, atol=1e-13)


@pytest.mark.parametrize("name", fft.backends())
@pytest.mark.parametrize("shape", [(16,), (9, 12), (6, 7, 8)])
def test_workspace_transforms_match_plain_ones(name, shape, rng, monkeypatch):
    """The zero-copy path: fill the workspace, transform it into its own output, and get what a
    plain transform of a copy gives; repeated, with other batch shapes in between."""
    if name == "pyfftw":  # several plans per batch: chunks of two fields
        monkeypatch.setattr(fft.PyfftwTransforms, "CHUNK_BYTES", 2 * 8 * math.prod(shape))
    tr = fft.make_transforms(shape, name)
    ref = fft.make_transforms(shape, "numpy")
    src, dst = tr.workspace("forward", (5,))
    isrc, idst = tr.workspace("inverse", (2, 3))
    assert tr.workspace("forward", (5,))[0] is src
    for _ in range(3):
        a = rng.standard_normal((5,) + shape)
        src[...] = a
        got = tr.forward(src, out=dst)
        assert got is dst and np.allclose(dst, ref.forward(a), rtol=0, atol=1e-12)
        tr.forward(rng.standard_normal((2,) + shape))          # another batch shape between
        spec = ref.forward(rng.standard_normal((2, 3) + shape))
        isrc[...] = spec
        back = tr.inverse(isrc, out=idst)
        assert back is idst and np.allclose(idst, ref.inverse(spec), rtol=0, atol=1e-12)
    assert tr.counts == {"forward": 3 * (5 + 2), "inverse": 3 * 6}
