"""Run a case file from start to finish: resolve, build, march from output time to output time,
write each frame as it completes.  What ``inthydro run`` calls."""
from __future__ import annotations

from pathlib import Path

from .cases import build, load
from .io import FrameWriter
from .simulation import RunFailure


def run_case(path, overrides=(), out=None, overwrite=False, log=None):
    """Run the case file ``path`` with ``--set`` style ``overrides``; write ``out`` (default: the
    case's name with ``.nc``, in the working directory).  Returns ``(out, steps)``.

    On a non-physical state the last good state is written as a final frame, the file's
    ``status`` attribute says why, and :class:`~inthydro.simulation.RunFailure` is raised."""
    case, text = load(path, overrides)
    run = build(case)
    out = Path(out) if out is not None else Path(Path(path).stem + ".nc")
    y, t, step = run.state, run.times[0], 0
    with FrameWriter(out, run.model, case, text, overwrite=overwrite) as writer:
        writer.write(t, y)
        for target in run.times[1:]:
            written = step
            try:
                y, step = run.simulation.advance(y, t, target, step)
            except RunFailure as failure:
                if failure.step != written:  # else the last good state is the last frame
                    writer.write(failure.time, failure.state)
                raise
            t = target
            writer.write(t, y)
            if log is not None:
                log(f"t = {t:.6g}: frame {writer.frames - 1} written, step {step}")
    return out, step
