"""Sampling a run at arbitrary points: the Fourier series of each frame evaluated exactly, by
finufft and by the direct sum; frames picked or interpolated by time; bad points refused."""
import math
import re

import numpy as np
import pytest
import xarray as xr

from inthydro.particles.sampling import INTERPOLATIONS, direct_sum, fourier_series, nufft_sum, \
    phases, sample, GridFrames


def run_like(fields, lengths, times, origin=None):
    """A Dataset laid out as a run's file: fields ``name -> (time, *xyz shape)`` stored on
    ``(time, z, y, x)``, cell coordinates from ``origin``."""
    first = next(iter(fields.values()))
    shape = first.shape[1:]
    axes = ("x", "y", "z")[:len(shape)]
    origin = origin or [0.0] * len(shape)
    coords = {ax: origin[a] + np.arange(n) * lengths[a] / n for a, (ax, n) in enumerate(zip(axes, shape))}
    order = (0,) + tuple(range(len(shape), 0, -1))
    data = {name: (("time",) + axes[::-1], np.transpose(v, order)) for name, v in fields.items()}
    ds = xr.Dataset(data, coords={"time": np.asarray(times, float), **coords})
    for name in fields:
        ds[name].attrs = {"units": "1", "long_name": name}
    return ds


def band_limited(X, L, t=0.0):
    """A smooth field on few modes, and a second one: their closed forms at points X."""
    d = len(X)
    a = 1.0 + sum(np.sin(2 * np.pi * (a + 1) * X[a] / L[a] + 0.3 * a) for a in range(d))
    b = np.cos(2 * np.pi * 3 * X[0] / L[0]) * np.cos(2 * np.pi * X[-1] / L[-1] - 0.2)
    return a, b


@pytest.mark.parametrize("shape, npoints", [((64, 48), 100_000), ((24, 20, 16), 10_000)])
def test_finufft_and_the_direct_sum_agree_to_1e10_on_random_points(shape, npoints, rng):
    """10⁵ random points in 2D, 10⁴ in 3D, random (not band-limited) fields, even and odd axes,
    points inside and outside the box."""
    d = len(shape)
    values = rng.standard_normal((2,) + shape)
    coef = fourier_series(values)
    frames = type("F", (), {"ndim": d, "origin": [0.1] * d, "length": [1.0, 2.0, 0.5][:d]})
    points = rng.uniform(-1.0, 3.0, (npoints, d))
    theta = phases(points, frames)
    a, b = direct_sum(coef, theta), nufft_sum(coef, theta)
    assert np.abs(a - b).max() <= 1e-10 * np.abs(a).max()


@pytest.mark.parametrize("shape", [(12,), (16, 11), (10, 12, 9)])
def test_the_series_is_exact_for_band_limited_fields_and_passes_through_the_grid(shape, rng):
    d = len(shape)
    L = [1.0, 2.5, 0.7][:d]
    X = np.meshgrid(*[np.arange(n) * l / n for n, l in zip(shape, L)], indexing="ij")
    ds = run_like(dict(zip(("a", "b"), (v[None] for v in band_limited(X, L)))), L, [0.0])
    points = rng.uniform(-2.0, 2.0, (500, d))
    for method in ("direct", "finufft"):
        got = sample(ds, points, method=method)
        for name, exact in zip(("a", "b"), band_limited(points.T, L)):
            assert np.abs(got[name].values - exact).max() < 1e-12
    # random data: at the grid points, the grid values (the Nyquist split keeps it real)
    noise = rng.standard_normal((1,) + shape)
    ds = run_like({"n": noise}, L, [0.0], origin=[0.3] * d)
    grid_points = np.stack([x.ravel() + 0.3 for x in X], axis=1)
    got = sample(ds, grid_points + rng.integers(-2, 3, (1, d)) * np.array(L), method="direct")
    assert np.abs(got["n"].values - noise[0].ravel()).max() < 1e-12


def test_points_outside_the_box_are_wrapped_periodically(rng):
    L = [2.0, 3.0]
    X = np.meshgrid(np.arange(8) * 2.0 / 8, np.arange(9) * 3.0 / 9, indexing="ij")
    ds = run_like({"a": band_limited(X, L)[0][None]}, L, [0.0])
    p = rng.uniform(0, 2, (50, 2))
    shifted = p + np.array([[2.0 * 5, -3.0 * 7]])
    assert np.allclose(sample(ds, p)["a"], sample(ds, shifted)["a"], atol=1e-12, rtol=0)


def test_points_too_far_out_to_wrap_with_precision_are_refused_by_name(rng):
    """10^4 box lengths out a coordinate keeps 12 of its 16 digits, and the sample agrees with
    the point's image in the box to that precision; beyond, the point is refused, named."""
    L = [2.0, 3.0]
    X = np.meshgrid(np.arange(8) * 2.0 / 8, np.arange(9) * 3.0 / 9, indexing="ij")
    ds = run_like({"a": band_limited(X, L)[0][None]}, L, [0.0])
    p = rng.uniform(0, 2, (20, 2))
    far = p + np.array([[2.0 * 9999, 0.0]])
    assert np.allclose(sample(ds, p)["a"], sample(ds, far)["a"], atol=1e-10, rtol=0)
    for x, periods in ((1e300, "5e+299"), (2.0 * 10001 + 0.5, "1e+04")):
        bad = p.copy()
        bad[3, 0] = x
        message = (f"points: point 3 (x = {x:.6g}) lies {periods} box lengths from the box's "
                   "origin; wrapping it in would lose more than 4 of its 16 digits")
        with pytest.raises(ValueError, match="^" + re.escape(message)):
            sample(ds, bad)


def decaying_wave(x, t, nu=0.02, k=2 * np.pi):
    return np.exp(-nu * k * k * t) * np.sin(k * x + 0.4)


@pytest.mark.parametrize("name", list(INTERPOLATIONS))
def test_interpolation_between_frames_has_its_stated_order(name):
    """Frames of a decaying wave at spacing Δ and Δ/2; sampled halfway between frames; the error
    against the closed form falls as Δ^order."""
    x = np.arange(16) / 16
    points = np.array([[0.13], [0.61], [0.97]])
    errors = []
    for n in (20, 40):
        times = np.linspace(0.0, 1.0, n + 1)
        ds = run_like({"a": np.stack([decaying_wave(x, t) for t in times])}, [1.0], times)
        t = 0.5 + 0.5 / n + 0.37 / n          # between frames, not at a midpoint
        got = sample(ds, points, time=t, interpolate=name)["a"].values
        errors.append(np.abs(got - decaying_wave(points[:, 0], t)).max())
    order = math.log2(errors[0] / errors[1])
    assert abs(order - INTERPOLATIONS[name][1]) < 0.3, (errors, order)


def test_time_must_be_a_frame_unless_interpolated():
    x = np.arange(8) / 8
    times = [0.0, 0.1, 0.2, 0.30000000000000004]
    ds = run_like({"a": np.stack([decaying_wave(x, t) for t in times])}, [1.0], times)
    p = np.array([[0.2]])
    assert sample(ds, p, time=0.3).attrs["frames"] == [3]       # within 1e-9 of the frame
    with pytest.raises(ValueError, match=r"^time: not given, and the points record none; the run "
                                         r"has 4 frames, t = 0 to 0.3 \(give --time\)$"):
        sample(ds, p)                                           # never silently the last frame
    snapshot = xr.Dataset({"x": ("particle", [0.2])}, attrs={"time": 0.1})
    assert sample(ds, snapshot).attrs["frames"] == [1]           # the snapshot's own time
    with pytest.raises(ValueError, match=r"^time=0.15: no frame at that time \(frames at 0.1 and 0.2\)"):
        sample(ds, p, time=0.15)
    with pytest.raises(ValueError, match=r"^time=0.5: outside the run's frames, t = 0 to 0.3$"):
        sample(ds, p, time=0.5, interpolate="linear")
    with pytest.raises(ValueError, match="^interpolate='cubc': must be one of linear, cubic.*cubic"):
        sample(ds, p, time=0.15, interpolate="cubc")


def test_bad_points_are_named(rng):
    L = [1.0, 1.0]
    ds = run_like({"a": rng.standard_normal((1, 8, 8))}, L, [0.0])
    with pytest.raises(ValueError, match=r"^points: 2 position\(s\) not finite, the first at particle 1$"):
        sample(ds, np.array([[0, 0], [np.nan, 0], [0, np.inf]]))
    with pytest.raises(ValueError, match=r"^points: shape \(3, 3\), expected \(npoints, 2\) for a 2D run$"):
        sample(ds, np.zeros((3, 3)))
    with pytest.raises(ValueError, match="^points: no y column"):
        sample(ds, xr.Dataset({"x": ("particle", [0.0])}))
    with pytest.raises(ValueError, match=r"^points: 3D positions \(x, y, z\) for a 2D run$"):
        sample(ds, {"x": [0.0], "y": [0.0], "z": [0.0]})
    with pytest.raises(ValueError, match="^variable='rh': not a field of the run"):
        sample(ds, np.zeros((1, 2)), variables=["rh"])


def test_a_run_file_sampled_at_its_own_grid_is_its_frame(tmp_path):
    from inthydro.driver import run_case
    case = tmp_path / "tg.toml"
    case.write_text('[grid]\nshape = [16, 12]\nlength = [1.0, 0.75]\n[kernel]\nr0 = 0.05\n'
                    '[initial]\ntype = "taylor_green"\n[time]\nt_end = 0.1\ndt = 0.01\n'
                    '[output]\ntimes = [0.03, 0.07]\n')
    out, _ = run_case(case, out=tmp_path / "tg.nc")
    frames = GridFrames(out)
    assert list(frames.times) == [0.0, 0.03, 0.07, 0.1]          # exactly the listed times
    assert frames.length == [1.0, 0.75]
    X = np.meshgrid(*[np.arange(n) * L / n for n, L in zip((16, 12), (1.0, 0.75))], indexing="ij")
    got = sample(out, np.stack([x.ravel() for x in X], axis=1), time=0.07)
    assert np.abs(got["vx"].values - frames.field("vx", 2).ravel()).max() < 1e-13
    assert got["vx"].attrs["units"] == "1" and got.attrs["time"] == 0.07
