"""Time one RK4 step of the integral and navier-stokes models beside its FFT floor, and a
fluctuating step beside a deterministic one.

    python benchmarks/step.py [--repeat 5] [--backend NAME[,NAME...]] [--quick]

For 2D 256², 3D 64³ and 128³ (``--quick``: the first two), an ideal gas with constant η, ζ, κ,
the gaussian kernel in the continuum quadrature.  The FFT floor of a step is its transforms
alone: the batches one RHS evaluation transforms (recorded from one call; their fields must add
up to the model's own count, ``fft_count``), 4 times over, in the transforms' workspaces as the
models run theirs, with the same backend, the inverses without the 1/N scaling pass; the table gives it per single-field transform too.  Floor and step are timed interleaved, one of each
per round (see timing.py), and step/floor is formed round by round: the table gives its median
and [quartiles] over the rounds, the timings their medians.  step/floor says how much the
pointwise work and the stepper add on top of the transforms.  A warning follows for a ratio
whose quartiles lie far apart, or that fell below 1 in some round: a step does these
transforms and more, so a step faster than its floor means the machine was busy during it.
With several backends named, all their floors and steps of one grid and model are timed in
the same rounds, and a last column gives each step against the first backend's, round by
round.  The step is ``classic_rk4``'s into a buffer of the caller (``step(y, out)``): no
allocation per step.

``passes ms`` is the least memory traffic of a step's pointwise work (:func:`pass_floor`): each
field of every transform written once before it and read once after it, run alone as a copy of
that many fields; ``bound`` is ``(floor + passes)/floor`` per round, its median: no step that
keeps its transforms' batches in memory can come closer to its floor than that.

``B/pt`` is the peak memory of one model and its stepper per grid point: what numpy allocated
(tracemalloc, which sees numpy's and pyfftw's arrays but not FFTW's plans) from before the
transforms are made to the end of one RK4 step, over the points of the grid; ``256³ GB`` is that
times 256³ (3D grids) and whether it fits in 12 GB.  Measured before the timings, on objects
of its own.

The second table times, on the same grids and models (first backend), one step of ``rk3-stochastic``
(Donev et al. 2010: SSP-RK3's three stages, two noise samples per step, the random fluxes folded
into each stage's rhs: docs/theory/fluctuations.md#fluctuations) against one deterministic
``ssp-rk3`` step, interleaved, and gives fluctuating/deterministic per round (target ≤ 1.3): the
cost of the noise — its normals (``2 (d(d+1)/2 + d)`` per cell per step), its amplitudes and the
random fluxes' transforms (none more for the reference; ``d(d+1)/2 + d`` forward and 1 inverse
per stage for the integral model, whose I·Σ joins its viscous force's transform).  The normals are the default counter-based ones
(``fluctuations.generator = "philox"``); the same step with the chunked PCG64 streams of earlier
runs (``"pcg64"``) is timed in the same rounds, and ``pcg64/philox`` is its step over the
default's.
"""
import argparse
import math
import time
import tracemalloc

import numpy as np

import inthydro
from inthydro.models import fused  # noqa: F401  (sets numba's threads and layer: first)
from numba import njit, prange
from inthydro.fft import make_transforms
from inthydro.fluid import IdealGas, Transport
from inthydro.models.integral import IntegralModel
from inthydro.models.navier_stokes import NavierStokesModel
from inthydro.fluctuations.noise import RandomFluxes
from inthydro.integrators import Equation, classic_rk4, rk3_stochastic, ssp_rk3
from timing import Spread, interleaved, per_round, summed, warnings_for


@njit(parallel=True, cache=True)
def copy_kernel(dst, src):
    """``dst[:] = src`` on numba's threads, in blocks (the models' fused kernels' memory
    pattern without their arithmetic)."""
    n, block = src.shape[0], 1 << 16
    for b in prange((n + block - 1) // block):
        p0, p1 = b * block, min(n, (b + 1) * block)
        d, s = dst[p0:p1], src[p0:p1]
        for i in range(p1 - p0):
            d[i] = s[i]


def transforms_of(rhs, transforms, y):
    """``(direction, batch shape)`` of every transform one ``rhs(y)`` performs, in order,
    recorded by wrapping the transforms' methods for that one call."""
    seen = []
    for direction in ("forward", "inverse"):
        def spy(arr, out=None, _run=getattr(transforms, direction), _dir=direction, **kw):
            seen.append((_dir, arr.shape[:arr.ndim - transforms.ndim]))
            return _run(arr, out, **kw)
        setattr(transforms, direction, spy)
    try:
        rhs(y)
    finally:
        del transforms.forward, transforms.inverse
    return seen


def floor_calls(transforms, batches, rng):
    """The step's transforms alone (see the module doc): ``batches`` (one RHS evaluation's,
    from :func:`transforms_of`) 4 times over, in the transforms' workspaces (the inverse ones
    in place with pyfftw), the inverses without their 1/N (``normalized=False``: the fused
    models fold it into their products; a scaling pass is pointwise work, not a transform)."""
    fwd = [transforms.workspace("forward", lead) for d, lead in batches if d == "forward"]
    inv = [transforms.workspace("inverse", lead) for d, lead in batches if d == "inverse"]
    spectra = []
    for src, _ in fwd:
        src[...] = rng.standard_normal(src.shape)
    for src, _ in inv:
        one = transforms.forward(rng.standard_normal(transforms.shape))
        spectra.append(np.broadcast_to(one, src.shape))

    def forwards():
        for _ in range(4):
            for src, dst in fwd:
                transforms.forward(src, out=dst)

    def inverses():  # an inverse destroys its input: refill it, untimed
        took = 0.0
        for _ in range(4):
            for (src, dst), spectrum in zip(inv, spectra):
                np.copyto(src, spectrum)
                t0 = time.perf_counter()
                transforms.inverse(src, out=dst, normalized=False)
                took += time.perf_counter() - t0
        return took

    return forwards, inverses


def pass_floor(shape, fields):
    """The least memory traffic of a step's pointwise work, run alone: every field a transform
    takes must be written before it and every field it gives read after it, so one right-hand
    side of ``fields`` single-field transforms moves at least ``2 · fields`` fields of the grid
    (a half spectrum holds as many bytes as a real field, give or take a plane); here as a
    parallel copy of ``fields`` float64 fields into as many others (numba, the models' threads),
    4 times over.  Whatever a step adds to its floor, it adds at least this: ``(floor +
    passes)/floor`` bounds step/floor from below for any scheme that keeps its transforms'
    batches in memory."""
    src = np.random.default_rng(1).standard_normal(fields * math.prod(shape))
    dst = np.empty_like(src)

    def passes():
        for _ in range(4):
            copy_kernel(dst, src)

    return passes


def build(name, grid, backend, eos, transport):
    """The transforms, the model (gaussian kernel, continuum quadrature for the integral one)."""
    transforms = make_transforms(grid.shape, backend)
    if name == "integral":
        interp = inthydro.Interpolant(grid, inthydro.kernel("gaussian", 0.1),
                                      transforms=transforms)
        return transforms, IntegralModel(interp, eos, transport)
    return transforms, NavierStokesModel(grid, eos, transport, transforms=transforms)


def peak_bytes_per_point(name, grid, backend, eos, transport, fields):
    """Peak bytes numpy allocated per grid point to build a model and take one RK4 step from
    the state ``fields(model)`` (see the module doc)."""
    tracemalloc.start()
    try:
        tracemalloc.reset_peak()
        _, model = build(name, grid, backend, eos, transport)
        y = fields(model)
        classic_rk4(model.rhs, 1e-4)(y)
        peak = tracemalloc.get_traced_memory()[1]
    finally:
        tracemalloc.stop()
    return peak / math.prod(grid.shape)


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--repeat", type=int, default=5, help="timed rounds (default 5)")
    ap.add_argument("--backend", default=None,
                    help="FFT backend, or several separated by commas, timed in the same rounds "
                         "(default: the registry's choice)")
    ap.add_argument("--quick", action="store_true", help="256² and 64³ only")
    args = ap.parse_args()
    backends = list(dict.fromkeys(args.backend.split(","))) if args.backend else [None]
    shapes = [(256, 256), (64, 64, 64)] + ([] if args.quick else [(128, 128, 128)])
    eos, transport = IdealGas(1.0, 5 / 3), Transport(0.01, 0.005, 0.02)
    vs = f"  step/{backends[0]} [q1-q3]" if len(backends) > 1 else ""
    print(f"{'grid':>11} {'model':>13} {'backend':>7} {'thr':>3} {'FFTs/step':>9} {'1 fwd ms':>8} "
          f"{'1 inv ms':>8} {'floor ms':>9} {'step ms':>9}  {'step/floor [q1-q3]':<18} "
          f"{'passes ms':>9} {'bound':>5} {'B/pt':>5} {'256³ GB':>9}{vs}")
    warnings, fluctuating = [], []
    for shape in shapes:
        d = len(shape)
        grid = inthydro.Grid(shape, 2 * np.pi)
        grid_name = "x".join(map(str, shape))
        X = grid.mesh(sparse=False)
        rho = 1.0 + 0.1 * np.sin(X[0]) * np.cos(X[1])
        v = np.stack([0.3 * np.sin(X[0]) * np.cos(X[1]) for _ in range(d)])
        T = 1.0 + 0.1 * np.cos(X[0] + X[1])
        for name in ("integral", "navier-stokes"):
            calls, rows = {}, []
            bpp = peak_bytes_per_point(name, grid, backends[0], eos, transport,
                                       lambda model: model.conserved(rho, v, T))
            fits = "-"
            if d == 3:
                need = bpp * 256 ** 3 / 1e9
                fits = f"{need:.1f} {'fits' if need <= 12 else 'no'}"
            for backend in backends:
                transforms, model = build(name, grid, backend, eos, transport)
                y = model.conserved(rho, v, T)
                step = classic_rk4(model.rhs, 1e-4)
                count = model.fft_count()
                batches = transforms_of(model.rhs, transforms, y)
                fields = {direction: sum(math.prod(lead) for d, lead in batches if d == direction)
                          for direction in ("forward", "inverse")}
                if fields != count:
                    raise RuntimeError(f"{name}: one RHS ran {fields} transforms, "
                                       f"fft_count() says {count}")
                key = transforms.name
                calls[f"{key} fwd"], calls[f"{key} inv"] = floor_calls(
                    transforms, batches, np.random.default_rng(0))
                calls[f"{key} step"] = lambda step=step, y=y, out=np.empty_like(y): step(y, out)
                calls[f"{key} passes"] = pass_floor(shape, count["forward"] + count["inverse"])
                rows.append((key, transforms.threads, 4 * count["forward"], 4 * count["inverse"]))
                if backend == backends[0]:
                    fluctuating.append((shape, name, model, y))
            t = interleaved(calls, args.repeat)
            first = rows[0][0]
            for key, threads, n_fwd, n_inv in rows:
                floor = summed(t[f"{key} fwd"], t[f"{key} inv"])
                ratio = per_round(t[f"{key} step"], floor)
                bound = per_round(summed(floor, t[f"{key} passes"]), floor)
                warnings += warnings_for(f"{grid_name} {name} ({key}) step/floor", ratio,
                                         at_least=1.0)
                against = ""
                if len(rows) > 1:
                    against = Spread.of(per_round(t[f"{key} step"], t[f"{first} step"])).text()
                print(f"{grid_name:>11} {name:>13} {key:>7} {threads:>3} {n_fwd + n_inv:>9} "
                      f"{1e3 * Spread.of(t[f'{key} fwd']).median / n_fwd:8.3f} "
                      f"{1e3 * Spread.of(t[f'{key} inv']).median / n_inv:8.3f} "
                      f"{1e3 * Spread.of(floor).median:9.2f} "
                      f"{1e3 * Spread.of(t[f'{key} step']).median:9.2f}  "
                      f"{Spread.of(ratio).text():<18} "
                      f"{1e3 * Spread.of(t[f'{key} passes']).median:9.2f} "
                      f"{Spread.of(bound).median:5.2f} {bpp:5.0f} {fits:>9}  "
                      f"{against}".rstrip(), flush=True)
    print()
    print(f"{'grid':>11} {'model':>13} {'backend':>7} {'ssp-rk3 ms':>10} {'rk3-stoch ms':>12}  "
          f"{'fluct/det [q1-q3] (target <= 1.3)':<34} pcg64/philox [q1-q3]")
    for shape, name, model, y in fluctuating:
        grid_name = "x".join(map(str, shape))
        steps = {"fluct": "philox", "fluct pcg64": "pcg64"}
        calls = {"det": lambda s=ssp_rk3(model.rhs, 1e-4), y=y: s(y)}
        for key, stream in steps.items():
            equation = Equation(model.rhs, RandomFluxes(model, 1e-6, generator=stream),
                                np.random.default_rng(0))
            calls[key] = lambda s=rk3_stochastic(equation, 1e-4), y=y: s(y)
        t = interleaved(calls, args.repeat)
        ratio = per_round(t["fluct"], t["det"])
        warnings += warnings_for(f"{grid_name} {name} fluctuating/deterministic", ratio,
                                 at_least=1.0)
        print(f"{grid_name:>11} {name:>13} {model.transforms.name:>7} "
              f"{1e3 * Spread.of(t['det']).median:10.2f} {1e3 * Spread.of(t['fluct']).median:12.2f}  "
              f"{Spread.of(ratio).text():<34} "
              f"{Spread.of(per_round(t['fluct pcg64'], t['fluct'])).text()}", flush=True)
    for line in warnings:
        print(line)
    print(f"{len(warnings)} warning(s); {args.repeat} interleaved rounds per (grid, model)")


if __name__ == "__main__":
    main()
