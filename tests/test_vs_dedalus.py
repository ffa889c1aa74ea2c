"""benchmarks/vs_dedalus.py without Dedalus: its inthydro half runs, and the pieces the
comparison rests on hold (Fourier resampling exact for band-limited fields, the Pareto front
and its log–log interpolation on points whose answer is known)."""
import math
import sys
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "benchmarks"))
import vs_dedalus  # noqa: E402


def band_limited(N):
    x = 2 * np.pi * np.arange(N) / N
    X, Y = np.meshgrid(x, x, indexing="ij")
    return np.stack([1 + 0.3 * np.sin(X) * np.cos(2 * Y), np.cos(3 * X + Y)])


def test_resample_is_exact_for_band_limited_fields():
    for N, M in ((16, 24), (24, 16), (32, 12)):
        assert np.max(np.abs(vs_dedalus.resample(band_limited(N), M) - band_limited(M))) < 1e-13
    assert vs_dedalus.error(band_limited(12), band_limited(32)) < 1e-13


def test_front_and_interpolation():
    points = [(1.0, 1e-2, "a"), (2.0, 1e-3, "b"), (3.0, 1e-2, "c"), (4.0, 1e-5, "d")]
    front = vs_dedalus.pareto(points)
    assert [label for _, _, label in front] == ["a", "b", "d"]
    assert math.isclose(vs_dedalus.wall_at(front, 1e-4), math.sqrt(2.0 * 4.0))  # log-midpoint
    assert vs_dedalus.wall_at(front, 1e-6) is None


def test_inthydro_half_runs_without_dedalus(capsys, monkeypatch):
    # smaller than --quick, to stay within a few seconds: reference 32², checked against 24²
    monkeypatch.setitem(vs_dedalus.REFERENCE, True, ((32, 200), (24, 100)))
    monkeypatch.setitem(vs_dedalus.INTHYDRO, True, ((12, 24), (0.9,)))
    monkeypatch.setitem(vs_dedalus.EXPONENTIAL, True, {"etdrk4": (0.9,)})
    vs_dedalus.main(["--quick", "--no-dedalus"])
    out = capsys.readouterr().out
    assert out.startswith("Dedalus: not asked for")
    assert "dedalus " not in out and "Dedalus/inthydro" not in out
    rows = [line.split() for line in out.splitlines() if line.lstrip().startswith("inthydro ")]
    assert [(int(r[1]), r[4:7]) for r in rows] == [(12, ["ETDRK4", "cfl", "0.9"]),
                                                  (12, ["RK4", "cfl", "0.9"]),
                                                  (24, ["ETDRK4", "cfl", "0.9"]),
                                                  (24, ["RK4", "cfl", "0.9"])]
    errors = {(int(r[1]), r[4]): float(r[7]) for r in rows}
    # spectral convergence: 24² is orders of magnitude more accurate than 12²
    assert errors[24, "RK4"] < 1e-6 < 1e-4 < errors[12, "RK4"]
    # ETDRK4, the linear part exact, steps at its advective CFL: far fewer steps than RK4's
    # acoustic one, on 12² within 5 % of RK4's error (the grid's), on 24² below 1e-6
    steps = {(int(r[1]), r[4]): int(r[2]) for r in rows}
    assert all(3 * steps[N, "ETDRK4"] < steps[N, "RK4"] for N in (12, 24))
    assert abs(errors[12, "ETDRK4"] / errors[12, "RK4"] - 1) < 0.05
    assert errors[24, "ETDRK4"] < 1e-6
    assert float(out.split("steps: ")[1].split()[0]) < 1e-6     # the reference's own check
