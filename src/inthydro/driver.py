"""Run a case file from start (or from a restart file) to finish: resolve, build, march from
output time to output time, write each frame as it completes.  What ``inthydro run`` calls.

Under ``mpirun`` every rank runs this same code on its block of the grid
(:mod:`inthydro.parallel`); rank 0 writes the one output file."""
from __future__ import annotations

import os
import tomllib
from pathlib import Path

import numpy as np

from ._checks import require_extension, writable_path
from .cases import SCHEMA, build, load, parse_set
from .cases.build import CFL
from .cases.schema import EXCLUSIVE, MODEL_SECTIONS, upgrade
from .models.catalog import model_spec
from .cases.resources import check_disk
from .diagnostics import diagnostics
from .fluctuations.stream import restore, state_text
from .io import FrameWriter, read_restart
from .simulation import RunFailure

#: what a restart may change: the end time, the output's cadence and title, the FFT backend (the
#: same transforms, to round-off); everything else must match the file, the output's units too
#: (its variables carry them), and continues from it where the restart does not say otherwise
#: (:func:`check_restart_case`)
RESTART_MAY_CHANGE = {("time", "t_end"), ("model", "backend")} | {
    ("output", key) for key in ("every", "times", "diagnostics_every", "title")}


_MAY_CHANGE = ("a restart may change only time.t_end, model.backend and output.every, times, "
               "diagnostics_every, title")

#: what a key holds when a case does not give it
_ABSENT = object()


def _groups():
    """Every ``(section, keys)`` a restart compares, in the schema's order: a key alone, or with
    its exclusive partner (time.dt and cfl, kernel.r0 and h), which stand or fall together."""
    seen = set()
    for section, keys in SCHEMA.items():
        for key in keys:
            if (section, key) in RESTART_MAY_CHANGE or (section, key) in seen:
                continue
            partner = EXCLUSIVE.get((section, key))
            group = (key,) if partner is None else (key, partner)
            seen.update((section, k) for k in group)
            yield section, group


def _used(case, section, key):
    """The value a run of the resolved ``case`` uses for a key: ``time.cfl`` as the build fills
    it in when the case gives neither dt nor cfl; a key a restart file does not record (written
    before the key existed) stands for its default, an optional key for its absence."""
    entries = case.get(section, {})
    if key in entries:
        return entries[key]
    if (section, key) == ("time", "cfl") and "dt" not in entries:
        return CFL
    default = SCHEMA.get(section, {}).get(key, (None,))[0]
    return default if isinstance(default, (bool, int, float, str)) else _ABSENT


def _raw(raw, section, key):
    entries = raw.get(section, {}) if isinstance(raw, dict) else {}
    return entries.get(key, _ABSENT) if isinstance(entries, dict) else _ABSENT


def check_restart_case(old, new, given=(), file_text=None, recorded_text=None):
    """The case a restart runs: ``new`` (its case file and ``--set``) with what the restart file's
    ``old`` case ran with where ``new`` differs only by the first run's ``--set``.

    A key (with its exclusive partner) that a restart may not change and whose value differs
    from ``old`` is taken from ``old`` when this restart does not set it (``given``: the
    ``(section, key)`` of each ``--set``) and the case file (``file_text``) says of it what it
    said when the restart file was written (``recorded_text``, the file's ``case_file``): that
    difference is an override the first run was given, which a restart need not repeat.
    Otherwise ValueError names the first such key.  So every key but those a restart may change
    is the file's: the returned case is ``old`` with ``new``'s values of those."""
    file_raw = recorded_raw = None
    old = upgrade(old)    # a file written before the keys moved records them where they were
    if file_text is not None and recorded_text:
        try:
            file_raw, recorded_raw = tomllib.loads(file_text), upgrade(tomllib.loads(recorded_text))
        except tomllib.TOMLDecodeError:
            file_raw = recorded_raw = None
    given, run = set(given), {section: dict(entries) for section, entries in new.items()}
    for section, group in _groups():
        if section in MODEL_SECTIONS and section not in old and section not in new:
            continue                           # a model's section neither run reads
        now = {key: _used(new, section, key) for key in group}
        before = {key: _used(old, section, key) for key in group}
        # a key the case leaves to its partner (kernel.r0 derived from h, time.dt under a cfl)
        differ = [key for key in group if now[key] != before[key] and not (
            now[key] is _ABSENT and any(now[k] is not _ABSENT for k in group if k != key))]
        for key in group:                      # the file's, as it records them
            if before[key] is _ABSENT:
                run.setdefault(section, {}).pop(key, None)
            else:
                run.setdefault(section, {})[key] = before[key]
        if not differ:
            continue
        set_now = any((section, key) in given for key in group)
        as_recorded = recorded_raw is not None and all(
            _raw(file_raw, section, key) == _raw(recorded_raw, section, key) for key in group)
        if as_recorded and not set_now:        # the first run's --set: continue with it
            continue
        why = _MAY_CHANGE if set_now or recorded_raw is None else (
            "the case file says otherwise than when the restart file was written; " + _MAY_CHANGE)
        key = next((k for k in differ if now[k] is not _ABSENT), differ[0])
        if now[key] is _ABSENT:
            raise ValueError(f"{section}.{key}: the restart file's run has {section}.{key}="
                             f"{before[key]!r}, this case none ({why})")
        if before[key] is not _ABSENT:
            raise ValueError(f"{section}.{key}={now[key]!r}: differs from the restart file's "
                             f"{before[key]!r} ({why})")
        other = next((k for k in group if k != key and before[k] is not _ABSENT), None)
        has = "none" if other is None else f"{section}.{other}={before[other]!r} instead"
        raise ValueError(f"{section}.{key}={now[key]!r}: the restart file's run has {has} ({why})")
    for section in MODEL_SECTIONS:    # a model's section goes with the model: the file's
        if section not in old:
            run.pop(section, None)
    return run


def _restart_from(restart, case, out, given, text):
    """The case the restart runs (:func:`check_restart_case`), the restart file's state and
    where the continued run goes: ``(case, info, out, append)``; refused before any work when
    the file cannot be continued as asked."""
    def refuse_unrestartable(case):
        name = case["model"]["equations"]
        if not model_spec(name).restartable:
            raise ValueError(f"restart={os.fspath(restart)!r}: model.equations={name!r} cannot "
                             "restart yet (its state is not the fields a run's file holds)")

    refuse_unrestartable(case)
    info = read_restart(restart, state=False)     # the state after the build: each rank's block
    case = check_restart_case(info["case"], case, given, text, info["case_file"])
    refuse_unrestartable(case)                    # the file's run, continued with its --set
    t_end = case["time"]["t_end"]
    if not t_end > info["time"]:
        raise ValueError(f"time.t_end={t_end!r}: not after the restart file's last frame at "
                         f"t={info['time']:.9g}; nothing to run")
    append = out is None or os.path.abspath(out) == os.path.abspath(restart)
    if append and not os.access(restart, os.W_OK):
        raise ValueError(f"restart={os.fspath(restart)!r}: not writable, and a restart appends to "
                         "it; give --out NEW.nc to continue into a new file")
    return case, info, Path(restart) if append else Path(out), append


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
    overrides = [parse_set(o) if isinstance(o, str) else o for o in overrides]
    case, text = load(path, overrides)
    if restart is not None:
        given = {(section, key) for section, key, _ in overrides}
        case, info, out, append = _restart_from(restart, case, out, given, text)
    else:
        info, append = None, False
        out = Path(out) if out is not None else Path(Path(path).stem + ".nc")
    if not append:
        writable_path("out", out, overwrite)
        require_extension("out", out, (".nc",), "a run's file (netCDF)")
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
    # drift relative to ∫|ρ|, ∫|j| (all components together: one may vanish) and ∫|e|, of the
    # conserved totals only (an SPH limit's state also holds ρ_SPH or EDAC's p, which are not)
    conserved = model.ndim + 1 + bool(model.energy)
    scale = model.totals(np.abs(y))[:conserved]
    scale[1:model.ndim + 1] = scale[1:model.ndim + 1].sum()
    scale[scale == 0] = 1.0
    totals0 = model.totals(y)[:conserved]

    def drift(y):
        """The largest relative drift of the conserved totals since this run began."""
        return float(np.max(np.abs(model.totals(y)[:conserved] - totals0) / scale))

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
        if progress is not None:
            progress.ready()

        taken = {"h": run.simulation.dt_limit(y)}     # the last step's size, for the log

        def on_step(y, t, step, h):
            if noise is not None:
                stream["state"] = state_text(noise.rng)
            if step % every == 0:
                writer.sample(t, step, diagnostics(model, y))
            taken["h"] = h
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
                progress.update(t, step, taken["h"], drift(y), frame=True)
    if progress is not None:
        progress.close()
    return out, step
