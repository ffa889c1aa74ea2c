"""Run a case file from start (or from a restart file) to finish: resolve, build, march from
output time to output time, write each frame as it completes.  What ``inthydro run`` calls.

Under ``mpirun`` every rank runs this same code on its block of the grid
(:mod:`inthydro.parallel`); rank 0 writes the one output file."""
from __future__ import annotations

import os
from pathlib import Path

import numpy as np

from ._checks import writable_path
from .cases import SCHEMA, build, load
from .cases.resources import check_disk
from .diagnostics import diagnostics
from .fluctuations.stream import restore, state_text
from .io import FrameWriter, read_restart
from .simulation import RunFailure

#: what a restart may change: the end time, the output's cadence and title, the FFT backend (the
#: same transforms, to round-off); everything else must match the file, the output's units too
#: (its variables carry them)
RESTART_MAY_CHANGE = {("time", "t_end"), ("model", "backend")} | {
    ("output", key) for key in ("every", "times", "diagnostics_every", "title")}


def check_restart_case(old, new):
    """Raise ValueError naming the first key in which ``new`` departs from the file's ``old``.
    A key the file does not record (written before the key existed) stands for its default."""
    for section in new:
        for key, value in new[section].items():
            if (section, key) in RESTART_MAY_CHANGE:
                continue
            default = SCHEMA.get(section, {}).get(key, (None,))[0]
            if isinstance(default, (bool, int, float, str)):
                before = old.get(section, {}).get(key, default)
            else:
                before = old.get(section, {}).get(key, "(absent)")
            if before != value:
                raise ValueError(f"{section}.{key}={value!r}: differs from the restart file's "
                                 f"{before!r} (a restart may change only time.t_end, model.backend and "
                                 "output.every, times, diagnostics_every, title)")


def _restart_from(restart, case, out):
    """The restart file's state and where the continued run goes: ``(info, out, append)``;
    refused before any work when the file cannot be continued as asked."""
    if case["model"]["form"] == "sph":
        raise ValueError(f"restart={os.fspath(restart)!r}: model.form='sph' cannot restart yet "
                         "(its state σ, j, ρ_SPH is not what a run's file holds)")
    info = read_restart(restart, state=False)     # the state after the build: each rank's block
    check_restart_case(info["case"], case)
    t_end = case["time"]["t_end"]
    if not t_end > info["time"]:
        raise ValueError(f"time.t_end={t_end!r}: not after the restart file's last frame at "
                         f"t={info['time']:.9g}; nothing to run")
    append = out is None or os.path.abspath(out) == os.path.abspath(restart)
    if append and not os.access(restart, os.W_OK):
        raise ValueError(f"restart={os.fspath(restart)!r}: not writable, and a restart appends to "
                         "it; give --out NEW.nc to continue into a new file")
    return info, Path(restart) if append else Path(out), append


def run_case(path, overrides=(), out=None, overwrite=False, restart=None, progress=None,
             history=None):
    """Run the case file ``path`` with ``--set`` style ``overrides`` and return ``(out, steps)``.

    Output goes to ``out`` (default: the case's name with ``.nc`` in the working directory).
    With ``restart`` (a file this function wrote), the run continues from that file's last
    frame: appended to it when ``out`` is None or the same file, else written to ``out``
    starting with the restart frame.  ``progress`` is an optional
    :class:`~inthydro.progress.Progress`.  Everything that can be checked before the run is:
    the case, the output's path and disk space, the restart file.

    On a non-physical state the last good state is written as a final frame, the file's
    ``status`` attribute says why, and :class:`~inthydro.simulation.RunFailure` is raised."""
    case, text = load(path, overrides)
    if restart is not None:
        info, out, append = _restart_from(restart, case, out)
    else:
        info, append = None, False
        out = Path(out) if out is not None else Path(Path(path).stem + ".nc")
    if not append:
        writable_path("out", out, overwrite)
    run = build(case)
    model, every = run.model, case["output"]["diagnostics_every"]
    noise = run.simulation.noise
    layout = run.grid.layout
    if info is not None:
        # this rank's block of the last frame, on any number of ranks; every rank has read
        # before rank 0 reopens the file to append
        y = read_restart(restart, block=layout.local_slice)["state"]
        layout.barrier()
        t, step = info["time"], info["step"]
        if noise is not None:       # continue the file's random stream
            if "random_state" not in info:
                raise ValueError(f"restart={os.fspath(restart)!r}: holds no state of the random "
                                 "stream to continue (not a fluctuating run's file)")
            restore(noise.rng, info["random_state"])
    else:
        y, t, step = run.state, run.times[0], 0
    targets = [target for target in run.times if target > t * (1 + 1e-12) + 1e-300]
    check_disk(case, out, len(targets) + (not append))
    # drift relative to ∫|ρ|, ∫|j| (all components together: one may vanish) and ∫|e|
    scale = model.totals(np.abs(y))
    scale[1:model.ndim + 1] = scale[1:model.ndim + 1].sum()
    scale[scale == 0] = 1.0
    totals0 = model.totals(y)

    def drift(y):
        """The largest relative drift of the conserved totals since this run began."""
        return float(np.max(np.abs(model.totals(y) - totals0) / scale))

    if append:
        writer = FrameWriter.append(out, model, case, text, history=history)
    else:
        writer = FrameWriter(out, model, case, text, overwrite=overwrite, history=history)
    if progress is not None:
        progress.start(t, step, run.times[-1])

    #: the random stream's state after the last good step (a failed step has drawn past it)
    stream = {"state": None if noise is None else state_text(noise.rng)}

    def frame(t, y, step):
        """A frame, with a diagnostics sample at its step (so also at t_end), and the state of
        the random stream after that step."""
        writer.sample(t, step, diagnostics(model, y))
        writer.write(t, y, step, random_state=stream["state"])

    with writer:
        if not append:
            frame(t, y, step)

        def on_step(y, t, step, h):
            if noise is not None:
                stream["state"] = state_text(noise.rng)
            if step % every == 0:
                writer.sample(t, step, diagnostics(model, y))
            if progress is not None:
                progress.update(t, step, h, drift(y))

        for target in targets:
            written = step
            try:
                y, step = run.simulation.advance(y, t, target, step, on_step=on_step)
            except RunFailure as failure:
                if failure.step != written:  # else the last good state is the last frame
                    frame(failure.time, failure.state, failure.step)
                raise
            t = target
            frame(t, y, step)
            if progress is not None:
                progress.update(t, step, run.simulation.dt_limit(y), drift(y), frame=True)
    if progress is not None:
        progress.close()
    return out, step
