"""Where one RK4 step's time goes, pass by pass, against the bound of benchmarks/step.py.

For the grids and models of benchmarks/step.py, one RK4 step is run with every pass of it timed
in place: the FFTW plans (forward and inverse, as the model runs them: ``_ChunkedPlan.execute``
and ``execute_into``), each fused kernel (``Kernel.on``'s callables, by the kernel's name), the
one-pass Nyquist removal, the stepper's ``y + c k`` passes (``axpy``), and what is left (numpy
work, Python, waits between passes: the step less the sum of the timed passes).  The same step
is timed without the timers, interleaved with the wrapped one, and with benchmarks/step.py's two
floors: the transforms alone (``floor``: each batch's plans run on their own) and the least
memory traffic of the pointwise work (``passes``).  ``bound = floor + passes``: no step that keeps
its transforms' batches in memory takes less.

Columns, ms per step (medians over the rounds): ``step`` (no timers), ``bound``, ``step/bound``;
then the timed passes: ``fft`` (in the step: it may take longer than ``floor``, its plans running
on fields the kernels have just written or will read), each kernel, ``nyq``, ``axpy``, ``rest``;
each kernel also as a multiple of its own least traffic (``x``: its time over the bytes of the
arrays it is handed at the bandwidth of the ``passes`` copy: near 1 a kernel is held by memory,
far above it by its arithmetic or its access pattern); ``own``, every timed pointwise pass (kernels, nyq, axpy) at its own least traffic, summed, and
``step/(floor+own)``, the step against the transforms and the passes as this code makes them, each
at the speed of memory; and ``excess``, what the step adds to its bound, split into the FFTs' share (``fft − floor``) and
the pointwise passes' (the kernels, nyq, axpy, rest, less ``passes``), each as a fraction of the
bound: the larger names the pass that keeps step/bound above the target of 1.15.
"""
import argparse
import math
import time
from collections import defaultdict

import numpy as np

import inthydro
from inthydro import fft as _fft
from inthydro.fluid import IdealGas, Transport
from inthydro.integrators import classic_rk4, explicit
from inthydro.models import fused
from step import build, floor_calls, pass_floor, transforms_of
from timing import Spread, interleaved, per_round, summed

#: the passes' timers: seconds by name, since the last reset
SPENT = defaultdict(float)
#: the bytes of the arrays each kernel was handed, by name, since the last reset: what it
#: reads and writes at most once each (an upper bound of its least traffic when it does not
#: touch every row of a batch)
BYTES = defaultdict(int)
#: how many timed passes are running (one inside another counts as the outer one's: the
#: Nyquist removal's own kernels are its time)
_DEPTH = [0]


def timed(name_of, function):
    """``function`` with its time added to ``SPENT[name_of(*args)]`` (unless it runs inside
    another timed pass)."""
    def wrapper(*args, **kwargs):
        _DEPTH[0] += 1
        t0 = time.perf_counter()
        try:
            return function(*args, **kwargs)
        finally:
            _DEPTH[0] -= 1
            if not _DEPTH[0]:
                name = name_of(*args)
                SPENT[name] += time.perf_counter() - t0
                BYTES[name] += sum(a.nbytes for a in args if isinstance(a, np.ndarray))
    return wrapper


def install_timers():
    """Wrap the passes of a step (module doc) so that each call adds its time to :data:`SPENT`;
    returns a function that removes the timers."""
    def direction(plan, *_):
        return "fft fwd" if plan.input_array.dtype.kind == "f" else "fft inv"

    originals = [(_fft._ChunkedPlan, "execute"), (_fft._ChunkedPlan, "execute_into"),
                 (fused._Deferred, "__call__"), (fused.NyquistRemover, "__call__"),
                 (explicit, "axpy")]
    saved = [(owner, name, getattr(owner, name)) for owner, name in originals]
    names = [direction, direction, lambda d, *_: d.kernel.__name__, lambda *_: "nyq",
             lambda *_: "axpy"]
    for (owner, name, function), name_of in zip(saved, names):
        setattr(owner, name, timed(name_of, function))

    def remove():
        for owner, name, function in saved:
            setattr(owner, name, function)
    return remove


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--repeat", type=int, default=7, help="timed rounds (default 7)")
    ap.add_argument("--quick", action="store_true", help="256² and 64³ only")
    args = ap.parse_args()
    shapes = [(256, 256), (64, 64, 64)] + ([] if args.quick else [(128, 128, 128)])
    eos, transport = IdealGas(1.0, 5 / 3), Transport(0.01, 0.005, 0.02)
    rows = []
    for shape in shapes:
        d = len(shape)
        grid = inthydro.Grid(shape, 2 * np.pi)
        X = grid.mesh(sparse=False)
        rho = 1.0 + 0.1 * np.sin(X[0]) * np.cos(X[1])
        v = np.stack([0.3 * np.sin(X[0]) * np.cos(X[1]) for _ in range(d)])
        T = 1.0 + 0.1 * np.cos(X[0] + X[1])
        for name in ("integral", "navier-stokes"):
            transforms, model = build(name, grid, None, eos, transport)
            y = model.conserved(rho, v, T)
            count = model.fft_count()
            batches = transforms_of(model.rhs, transforms, y)
            fwd, inv = floor_calls(transforms, batches, np.random.default_rng(0))
            passes = pass_floor(shape, count["forward"] + count["inverse"])
            step = classic_rk4(model.rhs, 1e-4)
            out = np.empty_like(y)
            profile = []

            def profiled(step=step, y=y, out=out, profile=profile):
                SPENT.clear()
                BYTES.clear()
                remove = install_timers()
                try:
                    t0 = time.perf_counter()
                    step(y, out)
                    total = time.perf_counter() - t0
                finally:
                    remove()
                profile.append((total, dict(SPENT), dict(BYTES)))

            t = interleaved({"step": lambda: step(y, out), "fwd": fwd, "inv": inv,
                             "passes": passes, "profiled": profiled}, args.repeat)
            floor = summed(t["fwd"], t["inv"])
            bound = summed(floor, t["passes"])
            profile = profile[-args.repeat:]
            kernels = sorted({k for _, spent, _ in profile for k in spent
                              if not k.startswith("fft") and k not in ("nyq", "axpy")})
            per = {key: Spread.of([spent.get(key, 0.0) for _, spent, _ in profile]).median
                   for key in ["fft fwd", "fft inv", "nyq", "axpy", *kernels]}
            rest = Spread.of([total - sum(spent.values()) for total, spent, _ in profile]).median
            # the copy's bandwidth: 2 (read, write) x fields x points x 8 bytes, 4 times
            moved = 4 * 2 * (count["forward"] + count["inverse"]) * math.prod(shape) * 8
            bandwidth = moved / Spread.of(t["passes"]).median
            traffic = {k: per[k] / (profile[-1][2][k] / bandwidth) for k in kernels}
            # every timed pointwise pass at its own least traffic (the kernels, nyq, axpy)
            own = sum(v for k, v in profile[-1][2].items() if not k.startswith("fft")) / bandwidth
            fft_in_step = per["fft fwd"] + per["fft inv"]
            pointwise = sum(per[k] for k in kernels) + per["nyq"] + per["axpy"] + rest
            b, fl, ps = (Spread.of(x).median for x in (bound, floor, t["passes"]))
            rows.append(("x".join(map(str, shape)), name, Spread.of(t["step"]).median, b,
                         Spread.of(per_round(t["step"], bound)).text(), fft_in_step, fl,
                         {k: (per[k], traffic[k]) for k in kernels}, per["nyq"], per["axpy"], rest,
                         (fft_in_step - fl) / b, (pointwise - ps) / b, ps, own,
                         Spread.of(t["step"]).median / (fl + own)))
    print(f"{'grid':>11} {'model':>13} {'step ms':>8} {'bound ms':>8}  {'step/bound [q1-q3]':<18} "
          f"{'fft ms':>7} {'floor ms':>8} {'nyq ms':>6} {'axpy ms':>7} {'rest ms':>7} "
          f"{'passes ms':>9} {'own ms':>7} {'step/(floor+own)':>16}  excess/bound: {'fft':>5} "
          f"{'pointwise':>9}  kernels ms (x traffic)")
    for (grid_name, name, s, b, ratio, f, fl, kernels, nyq, axpy, rest, x_fft, x_point,
         ps, own, own_ratio) in rows:
        named = " ".join(f"{k}={1e3 * v:.2f} ({x:.1f}x)" for k, (v, x) in kernels.items())
        print(f"{grid_name:>11} {name:>13} {1e3 * s:8.2f} {1e3 * b:8.2f}  {ratio:<18} "
              f"{1e3 * f:7.2f} {1e3 * fl:8.2f} {1e3 * nyq:6.2f} {1e3 * axpy:7.2f} "
              f"{1e3 * rest:7.2f} {1e3 * ps:9.2f} {1e3 * own:7.2f} {own_ratio:16.2f}  {'':>13} "
              f"{x_fft:5.2f} {x_point:9.2f}  {named}",
              flush=True)
    print(f"{args.repeat} interleaved rounds per (grid, model); target step/bound <= 1.15")


if __name__ == "__main__":
    main()
