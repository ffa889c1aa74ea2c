"""Strong scaling here and on paper: the measured points and the model of docs/performance.md (Scaling).

    python benchmarks/scaling.py [--quick]

One command (about 3 minutes here): it starts ``mpirun`` twice (1 and 2 ranks, one thread each,
``OMPI_MCA_mpi_yield_when_idle=1`` so that an oversubscribed rank waiting in MPI yields its
core), each rank running this file with ``--worker``, and prints

1. the seconds per RK4 step of the 2D and 3D Taylor–Green case (cases/) with both models on
   256², 64³ and 128³, on 1 and 2 ranks (the distributed code, mpi4py-fft, on both);
2. the FFT rate of one rank (flop/s, ``2.5 N log2 N`` per real transform of one field, the
   distributed transforms on one rank: the model's ``fft_rate`` here) and the pointwise work
   (the 1-rank step less its transforms, seconds per point);
3. an all-to-all between the 2 ranks at 8 B … 4 MB per message, fitted to ``α + m/β``;
4. the model (:mod:`inthydro.scaling`) with those parameters against the measured 2-rank steps,
   and the 1-rank step of the distributed code against the serial code's (pyfftw, the same
   case and fused kernels, in the same process, their steps taken in turn: the median ratio and
   its quartiles): the penalty of one rank;
5. the batch chunk sizes' cost per field (why chunks stop at 64 kB messages, inthydro.fft);
6. the predicted table for 8–4096 ranks at 512³–2048³ on :data:`inthydro.scaling.HDR_CLUSTER`
   (the pointwise work per point taken from here), as docs/performance.md quotes it.

The load average is printed first: timings taken on a loaded machine are noisy.
"""
import argparse
import json
import math
import os
import shutil
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path

HERE = Path(__file__).resolve().parent
CASES = HERE.parent / "cases"
CONFIGS = [("integral", (256, 256)), ("navier-stokes", (256, 256)), ("integral", (64, 64, 64)),
           ("navier-stokes", (64, 64, 64)), ("integral", (128, 128, 128)),
           ("navier-stokes", (128, 128, 128))]


def _case(model, shape, backend="mpi4py-fft"):
    from inthydro.cases import build, load
    case, _ = load(CASES / f"taylor_green_{len(shape)}d.toml",
                   [f"grid.shape={list(shape)}", f"model.equations='{model}'",
                    f"model.backend='{backend}'", "time.dt=1e-3"])
    return build(case)


def batches(model):
    """The fields of each batched transform of one tendency evaluation."""
    if hasattr(model, "_fwd"):
        return (model._fwd.size, model._inv.size)
    return (model._first.size, model._fluxes.size, model._deriv.size, model.state.size)


def _time_steps(run, steps, repeat):
    layout = run.grid.layout
    step = run.simulation._stepper(1e-3)
    y = step(run.state)
    rounds = []
    for _ in range(repeat):
        layout.barrier()
        t0 = time.perf_counter()
        for _ in range(steps):
            y = step(y)
        layout.barrier()
        rounds.append((time.perf_counter() - t0) / steps)
    return min(rounds)


def _interleaved_ratio(run, other, pairs):
    """The median and quartiles of ``step(run)/step(other)`` over ``pairs`` steps of each taken
    in turn (a noisy machine's drift falls on both)."""
    steps = [r.simulation._stepper(1e-3) for r in (run, other)]
    ys = [step(r.state) for step, r in zip(steps, (run, other))]
    ratios = []
    for _ in range(pairs):
        took = []
        for i, step in enumerate(steps):
            t0 = time.perf_counter()
            ys[i] = step(ys[i])
            took.append(time.perf_counter() - t0)
        ratios.append(took[0] / took[1])
    q1, median, q3 = statistics.quantiles(ratios, n=4)
    return median, q1, q3


def _time_transforms(T, layout, repeat):
    """Seconds of one forward + one inverse transform of one field."""
    import numpy as np
    a = np.random.default_rng(0).standard_normal(layout.local_shape)
    f = T.forward(a)
    best = math.inf
    for _ in range(repeat):
        layout.barrier()
        t0 = time.perf_counter()
        for _ in range(4):
            T.inverse(T.forward(a, out=f))
        layout.barrier()
        best = min(best, (time.perf_counter() - t0) / 4)
    return best


def _alltoall(comm, repeat=5):
    """(message bytes, seconds) of Alltoall on ``comm``, 8 B to 4 MB per message."""
    import numpy as np
    P, out = comm.Get_size(), []
    for m in [8 << (2 * k) for k in range(10)]:
        send = np.ones(P * m // 8)
        recv = np.empty_like(send)
        reps = max(3, min(200, (1 << 22) // m))
        best = math.inf
        for _ in range(repeat):
            comm.Barrier()
            t0 = time.perf_counter()
            for _ in range(reps):
                comm.Alltoall(send, recv)
            best = min(best, (time.perf_counter() - t0) / reps)
        out.append((m, comm.allreduce(best, op=__import__("mpi4py").MPI.MAX)))
    return out


def _chunks(shape, repeat=3):
    """Seconds per field of forward + inverse of 16 fields in chunks of 1, 2, 4, 16."""
    import numpy as np
    from inthydro.fft import MPIFFTTransforms
    from inthydro.parallel import MPILayout
    layout = MPILayout(shape, threads=1, effort=os.environ.get("INTHYDRO_FFTW_EFFORT"))
    T = MPIFFTTransforms(shape, layout=layout)
    a = np.random.default_rng(0).standard_normal((16,) + layout.local_shape)
    out = {}
    for per in (1, 2, 4, 16):
        T.MIN_MESSAGE_BYTES = per * T.message_bytes
        T.inverse(T.forward(a))
        best = math.inf
        for _ in range(repeat):
            layout.barrier()
            t0 = time.perf_counter()
            T.inverse(T.forward(a))
            layout.barrier()
            best = min(best, (time.perf_counter() - t0) / 16)
        out[per] = best
    return out


def worker(path, quick):
    """One rank's measurements, written by rank 0 to ``path`` as JSON."""
    from inthydro.fft import MPIFFTTransforms
    results = {"steps": {}, "transforms": {}, "batches": {}, "exchanges": {}, "serial": {},
               "ratio": {}}
    layout = None
    for model, shape in CONFIGS[:4] if quick else CONFIGS:
        run = _case(model, shape)
        layout = run.grid.layout
        big = math.prod(shape) >= 128**3
        key = f"{model} {'x'.join(map(str, shape))}"
        T = run.model.transforms
        T.reset_counts()
        results["steps"][key] = _time_steps(run, 1 if big else 3, 2 if big else 3)
        assert isinstance(T, MPIFFTTransforms)
        results["batches"][key] = batches(run.model)
        results["exchanges"][key] = T.exchanges / (T.counts["forward"] + T.counts["inverse"]) \
            * 4 * sum(batches(run.model))                           # per step
        results["transforms"][key] = _time_transforms(T, layout, 2 if big else 4)
        if layout.size == 1:        # the serial code (pyfftw), the same steps, for the ratio
            serial = _case(model, shape, "pyfftw")
            results["serial"][key] = _time_steps(serial, 1 if big else 3, 2 if big else 3)
            results["ratio"][key] = _interleaved_ratio(run, serial, 6 if big else 15)
    if layout.size > 1:
        results["alltoall"] = _alltoall(layout.comm)
        results["chunks"] = {"256x256": _chunks((256, 256)), "64x64x64": _chunks((64, 64, 64))}
    if layout.is_root:
        Path(path).write_text(json.dumps(results))


def fit_alpha_beta(points, ranks):
    """``t = (P - 1)(α + m/β)`` from (message bytes, seconds): α the fastest of the three
    shortest messages, β from the longest (a least-squares line is at the mercy of one noisy
    point on a loaded machine)."""
    alpha = min(t for _, t in points[:3]) / (ranks - 1)
    m, t = points[-1]
    return alpha, m / max(t / (ranks - 1) - alpha, 1e-12)


def _launch(ranks, path, quick):
    env = dict(os.environ, INTHYDRO_THREADS="1", OMPI_MCA_mpi_yield_when_idle="1")
    root = ["--allow-run-as-root"] if hasattr(os, "geteuid") and os.geteuid() == 0 else []
    cmd = [shutil.which("mpirun"), *root, "--oversubscribe", "-n", str(ranks), sys.executable,
           __file__, "--worker", path] + (["--quick"] if quick else [])
    subprocess.run(cmd, env=env, check=True)
    return json.loads(Path(path).read_text())


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--worker", metavar="OUT")
    ap.add_argument("--quick", action="store_true", help="2D and 64³ only")
    args = ap.parse_args()
    if args.worker:
        worker(args.worker, args.quick)
        return 0
    from inthydro import scaling
    print(f"load average {os.getloadavg()[0]:.2f} on {os.cpu_count()} cores; "
          f"{time.strftime('%Y-%m-%d %H:%M')}", flush=True)
    with tempfile.TemporaryDirectory() as tmp:
        one = _launch(1, os.path.join(tmp, "1.json"), args.quick)
        two = _launch(2, os.path.join(tmp, "2.json"), args.quick)
    alpha, beta = fit_alpha_beta(two["alltoall"], 2)
    print("\nall-to-all between 2 ranks (seconds per call, per message bytes):")
    for m, t in two["alltoall"]:
        print(f"  {m:>9d} B  {t * 1e6:10.2f} µs")
    print(f"  fit: alpha = {alpha * 1e6:.2f} µs, beta = {beta / 1e9:.2f} GB/s")

    print("\nper step on 1 rank: FFT rate, pointwise work")
    pointwise, rate_of = {}, {}
    for key, step in one["steps"].items():
        model, grid = key.split()
        points = math.prod(int(n) for n in grid.split("x"))
        pair = one["transforms"][key]
        n_fft = 4 * sum(one["batches"][key])
        rate_of[key] = rate = 2 * 2.5 * points * math.log2(points) / pair
        pointwise[key] = max(step - n_fft * pair / 2, 0.0) / points
        print(f"  {key:26s} {step:8.4f} s/step, {n_fft} transforms at {rate / 1e9:.2f} Gflop/s "
              f"({n_fft * pair / 2:.4f} s), pointwise {pointwise[key] * 1e9:.1f} ns/point")

    print("\nmeasured and modelled seconds per RK4 step (model: this machine's FFT rate per "
          "grid, pointwise, alpha, beta):")
    print(f"  {'case':26s} {'1 rank':>9s} {'2 ranks':>9s} {'model 2':>9s} {'exch/step':>9s} "
          f"{'1/field':>7s} {'1/batch':>7s} {'serial':>9s} {'1r/serial':>9s}  (quartiles)")
    for key, step in one["steps"].items():
        model, grid = key.split()
        shape = tuple(int(n) for n in grid.split("x"))
        here = scaling.Machine("here", rate_of[key], alpha, beta)
        spec = shape if len(shape) == 3 else shape + (1,)
        t2 = scaling.step_time(spec, 2, "slab", one["batches"][key], pointwise[key], here)
        was, batched = 4 * sum(one["batches"][key]), 4 * len(one["batches"][key])
        serial = one["serial"][key]
        ratio, q1, q3 = one["ratio"][key]
        print(f"  {key:26s} {step:9.4f} {two['steps'][key]:9.4f} {t2['total']:9.4f} "
              f"{round(two['exchanges'][key]):9d} {was:7d} {batched:7d} {serial:9.4f} "
              f"{ratio:9.2f}  ({q1:.2f}-{q3:.2f})")

    print("\nforward + inverse of 16 fields on 2 ranks, µs per field, by fields per chunk:")
    for grid, by in two["chunks"].items():
        print(f"  {grid:10s} " + "  ".join(f"{k:>2s}: {v * 1e6:7.0f}" for k, v in by.items()))

    rate = statistics.median(rate_of.values())
    print(f"\nFFT rate of one rank here: median {rate / 1e9:.2f} Gflop/s")
    grid = "64x64x64" if args.quick else "128x128x128"
    models = {m: (tuple(one["batches"][f"{m} {grid}"]), pointwise[f"{m} {grid}"])
              for m in ("integral", "navier-stokes")}
    print(f"\npredicted seconds per RK4 step on {scaling.HDR_CLUSTER.name} "
          f"(fft_rate {scaling.HDR_CLUSTER.fft_rate / 1e9:g} Gflop/s, alpha "
          f"{scaling.HDR_CLUSTER.alpha * 1e6:g} µs, beta {scaling.HDR_CLUSTER.beta / 1e6:.0f} "
          f"MB/s per rank), pointwise work per point as measured here at {grid}:")
    for m, (b, p) in models.items():
        print(f"  {m}: batches {b}, pointwise {p * 1e9:.1f} ns/point")
    for line in scaling.prediction_table(models, (512, 1024, 2048), (8, 64, 512, 4096),
                                         scaling.HDR_CLUSTER):
        print("  " + line)
    return 0


if __name__ == "__main__":
    sys.exit(main())
