import math
import os
import re
import subprocess
import sys
from pathlib import Path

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


def test_default_order_is_pyfftw_scipy_numpy(monkeypatch):
    """pyfftw, then scipy, then numpy: the order benchmarks/interpolant.py and the model steps
    measured (fft.py's docstring); a change of priorities must change this test too."""
    monkeypatch.delenv(fft.ENV_BACKEND, raising=False)
    order = [n for n in ("pyfftw", "scipy", "numpy") if n in fft.backends()]
    assert fft.backends() == order
    assert fft.make_transforms((8, 8)).name == order[0]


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


def _placed(values, offset=0, order="C"):
    """A copy of ``values`` in memory of our own choosing: ``offset`` bytes past a 64-byte
    boundary (0: aligned for any SIMD width; 8: aligned for float64 only), in C order, Fortran
    order ("F") or C order with the first axis reversed ("R", negative strides)."""
    values = np.asarray(values)
    raw = np.empty(values.nbytes + 128, dtype=np.uint8)
    start = (-raw.ctypes.data) % 64 + offset
    arr = raw[start:start + values.nbytes].view(values.dtype)
    arr = arr.reshape(values.shape[::-1]).T if order == "F" else arr.reshape(values.shape)
    if order == "R":
        arr = arr[::-1]
    arr[...] = values
    return arr


def check_call_sequence(t, rng):
    """Forward and inverse transforms of ``t`` called in turn with arrays of other strides,
    alignments and owners (aligned, misaligned, Fortran order, negative strides; fresh results
    and caller's ``out``), checking after every call that the result equals numpy.fft's and that
    no array an earlier call read or returned has changed.  Handing the plan the caller's arrays
    (commit 153f4e1: ``plan(a, out)``) rebinds it to them, and a later call whose array the plan
    cannot take as it is is copied into that earlier caller's array."""
    shape, spec = t.shape, t.spectral_shape
    axes = tuple(range(-len(shape), 0))
    kept = []  # (array the caller holds, the values it must still hold)

    def keep(arr):
        kept.append((arr, arr.copy()))

    def check(step):
        for k, (arr, values) in enumerate(kept):
            assert np.array_equal(arr, values), f"call {step}: array {k} of an earlier call changed"

    def forward(x, step, **placing):
        a = _placed(x, **placing)
        want = np.fft.rfftn(x, axes=axes)
        keep(a)
        got = t.forward(a)
        np.testing.assert_allclose(got, want, rtol=0, atol=1e-12, err_msg=f"forward, call {step}")
        keep(got)
        check(step)

    def forward_into(x, step, **placing):
        a = _placed(x)
        out = _placed(np.zeros(x.shape[:-1] + (x.shape[-1] // 2 + 1,), complex), **placing)
        keep(a)
        got = t.forward(a, out=out)
        assert got is out
        np.testing.assert_allclose(out, np.fft.rfftn(x, axes=axes), rtol=0, atol=1e-12,
                                   err_msg=f"forward into out, call {step}")
        keep(out)
        check(step)

    def inverse(x, step, out_placing=None, **placing):
        h = _placed(np.fft.rfftn(x, axes=axes), **placing)
        keep(h)
        if out_placing is None:
            got = t.inverse(h)
        else:
            out = _placed(np.zeros(x.shape), **out_placing)
            got = t.inverse(h, out=out)
            assert got is out
        np.testing.assert_allclose(got, x, rtol=0, atol=1e-13, err_msg=f"inverse, call {step}")
        keep(got)
        check(step)

    field = lambda lead=(): rng.standard_normal(lead + shape)  # noqa: E731
    calls = [
        lambda s: forward(field(), s),                          # aligned: a plan could take it
        lambda s: forward(field(), s, order="F"),               # other strides: copied somewhere
        lambda s: forward(field(), s, offset=8),                # other alignment
        lambda s: forward(field(), s),
        lambda s: forward_into(field(), s, offset=8),           # misaligned out
        lambda s: forward_into(field(), s, order="F"),          # out of other strides
        lambda s: forward_into(field(), s),
        lambda s: forward(field(), s),
        lambda s: inverse(field(), s),
        lambda s: inverse(field(), s, out_placing={"offset": 8}),
        lambda s: inverse(field(), s, order="F"),
        lambda s: inverse(field(), s, out_placing={"order": "F"}),
        lambda s: inverse(field(), s, out_placing={}),
        lambda s: inverse(field(), s, offset=8),
        lambda s: inverse(field(), s),
        lambda s: forward(field((2,)), s),                      # a batch: another plan
        lambda s: forward(field((2,)), s, order="R"),           # negative strides
        lambda s: forward(field((3,)), s),
        lambda s: inverse(field((3,)), s),
        lambda s: inverse(field((3,)), s, out_placing={"offset": 8}),
        lambda s: forward_into(field((3,)), s),
        lambda s: forward(field(), s),
    ]
    for step, call in enumerate(calls):
        call(step)


@pytest.mark.parametrize("name,chunked", [(n, False) for n in fft.backends()]
                         + [("pyfftw", True)] * ("pyfftw" in fft.backends()))
@pytest.mark.parametrize("shape", [(16,), (16, 12), (6, 7, 8)])
def test_calls_never_overwrite_earlier_callers_arrays(name, chunked, shape, rng, monkeypatch):
    if chunked:  # a batch of three fields runs as a plan of two and a plan of one
        monkeypatch.setattr(fft.PyfftwTransforms, "CHUNK_BYTES", 2 * 8 * math.prod(shape))
    check_call_sequence(fft.make_transforms(shape, name), rng)


def _libgomp_spin_count(extra_env):
    """In a fresh process that imports inthydro.fft and lists the backends: libgomp's own
    report of its spin count (``OMP_DISPLAY_ENV=VERBOSE``; None if pyfftw's FFTW does not run
    on libgomp) and the ``OMP_WAIT_POLICY`` left in that process's environment."""
    env = {k: v for k, v in os.environ.items() if k != "OMP_WAIT_POLICY"}
    env.update(OMP_DISPLAY_ENV="VERBOSE", PYTHONPATH=str(Path(fft.__file__).parents[1]), **extra_env)
    code = "import os; from inthydro import fft; fft.backends(); print(os.environ.get('OMP_WAIT_POLICY'))"
    run = subprocess.run([sys.executable, "-c", code], env=env, capture_output=True, text=True,
                         check=True)
    spin = re.search(r"GOMP_SPINCOUNT = '(\d+)'", run.stderr)
    return (int(spin.group(1)) if spin else None), run.stdout.strip()


def test_pyfftw_threads_sleep_between_transforms():
    """Spinning OpenMP threads took the cores from numpy's work between transforms (a 1024²
    grad 2.5x slower with threads=2): inthydro loads pyfftw with OMP_WAIT_POLICY=PASSIVE unless
    the user chose a policy, and leaves the environment as it found it."""
    if "pyfftw" not in fft.backends():
        pytest.skip("pyfftw not installed")
    spin, left = _libgomp_spin_count({})
    if spin is None:
        pytest.skip("pyfftw's FFTW does not run on libgomp here")
    assert (spin, left) == (0, "None")
    spin, left = _libgomp_spin_count({"OMP_WAIT_POLICY": "ACTIVE"})
    assert spin > 0 and left == "ACTIVE"


def test_threads_follow_the_grid_size_unless_set(monkeypatch):
    """One thread per POINTS_PER_THREAD points of the grid, at least one, at most the cores
    (benchmarks/threads.py measured a second thread as a loss up to 128², a gain from 192² and
    32³); $INTHYDRO_THREADS overrides the rule, and the transforms take it by default."""
    monkeypatch.delenv(fft.ENV_THREADS, raising=False)
    monkeypatch.setattr(fft, "available_cores", lambda: 8)
    per = fft.POINTS_PER_THREAD
    assert [fft.threads_for(n) for n in (1, 32 ** 2, 128 ** 2, 2 * per - 1, 2 * per)] \
        == [1, 1, 1, 1, 2]
    assert [fft.threads_for(n) for n in (256 ** 2, 64 ** 3, 512 ** 2)] == [4, 8, 8]
    assert fft.make_transforms((128, 128), "numpy").threads == 1
    assert fft.make_transforms((64, 64, 64), "numpy").threads == 8
    assert fft.make_transforms((64, 64, 64), "numpy", threads=3).threads == 3
    monkeypatch.setenv(fft.ENV_THREADS, "3")
    assert fft.threads_for(32 ** 2) == fft.threads_for(512 ** 2) == 3


def test_pyfftw_leaves_scipy_fftpack_to_whoever_imports_it():
    """pyfftw's package imports its scipy.fftpack interface when scipy is there (0.13 s of
    start-up): inthydro loads it without, and scipy.fftpack imports as usual after."""
    if "pyfftw" not in fft.backends():
        pytest.skip("pyfftw not installed")
    code = ("import sys\nfrom inthydro import fft\npyfftw = fft._import_pyfftw()\n"
            "print('scipy.fftpack' in sys.modules, hasattr(pyfftw.interfaces, 'scipy_fftpack'))\n"
            "import scipy.fftpack\nprint(scipy.fftpack.fft([1.0, 0.0])[1].real)")
    run = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True,
                         check=True)
    assert run.stdout.split() == ["False", "False", "1.0"]
