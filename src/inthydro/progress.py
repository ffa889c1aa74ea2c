"""Progress of a run: a bar on a terminal, a bounded number of log lines otherwise, nothing if
quiet.

Each report shows the simulated time against ``t_end``, the last step size, steps per second of
wall time, the estimated time left (from the simulated-time rate so far) and the largest
relative drift of the conserved totals since the start.  The rate is measured from the end of
the first step, which is not a step like the others: the first run after an install compiles
the fused kernels in it (about a minute).  Until the rate is known the report says so
(``compiling kernels (once)``, or ``first step`` where numba's cache already holds them:
``inthydro run`` asks :func:`inthydro.models.fused.cached`) instead of a rate and an ETA.
"""
from __future__ import annotations

import math
import os
import sys
import time


def _clock(seconds):
    seconds = int(round(seconds))
    h, rest = divmod(seconds, 3600)
    m, s = divmod(rest, 60)
    return f"{h}:{m:02d}:{s:02d}" if h else f"{m:02d}:{s:02d}"


def process_age():
    """Seconds since this process started (Linux's ``/proc``, in its clock ticks of 10 ms),
    or None where that is not known."""
    try:
        with open("/proc/self/stat") as f:
            fields = f.read().rsplit(")", 1)[1].split()     # the name may hold spaces
        with open("/proc/uptime") as f:
            uptime = float(f.read().split()[0])
        return uptime - int(fields[19]) / os.sysconf("SC_CLK_TCK")      # field 22: starttime
    except (OSError, ValueError, IndexError, AttributeError):   # pragma: no cover - not Linux
        return None


#: what a report says while the rate is unknown (before the first step has completed): the
#: first run after an install compiles the kernels then, later runs only take their first step
WARMING = "compiling kernels (once)"
FIRST_STEP = "first step"


class Progress:
    """Reports on ``stream`` (default stderr).

    ``tty`` (default: ``stream.isatty()``) draws one bar, from the start of the run, redrawn at
    most ``refresh`` times a second.  Otherwise (a log file, a pipe) a run of any length writes
    at most ``lines + 1`` lines: the first report whose rate is known and one each time the
    simulated time passes another ``1/lines`` of the run (a frame's ``frame written:`` when a
    frame ends that step), and the last report at :meth:`close` if it was not written — no
    state twice.  ``warming``: what a report says while the rate is unknown.  ``quiet``
    silences everything."""

    def __init__(self, stream=None, quiet=False, tty=None, lines=20, refresh=5.0,
                 clock=time.monotonic, warming=WARMING):
        self.stream = stream if stream is not None else sys.stderr
        self.quiet = quiet
        self.tty = self.stream.isatty() if tty is None else tty
        self.t_start = self.t_end = 0.0
        self.lines, self.refresh = lines, refresh
        self.clock = clock
        self.warming = warming
        self._ref = None            # (t, step, wall) at the end of the first step reported
        self._last = -float("inf")
        self._drawn = False
        self._mark = -1             # the last 1/lines of the run a log line was written for
        self._written = None        # (t, step) of the last log line
        self._pending = None        # ((t, step), text): a log line held until the next report
        self._latest = None         # (key, frame, t, step, dt, drift, now): the last report
        #: (process age, clock) when the first frame was written; the clock after the first
        #: step and at the last report (:meth:`timings`)
        self._ready = self._first = None
        self._end = None

    def start(self, t, step, t_end):
        """The run (or its restarted part) goes from time ``t``, after ``step`` steps, to
        ``t_end``; on a terminal the bar is drawn at once (the first step may take a minute)."""
        self.t_start, self.t_end = t, t_end
        self._ref = None
        if self.tty and not self.quiet:
            self._draw(t, f"t = {t:.6g}/{t_end:.6g}  step {step}  {self.warming}")

    def ready(self):
        """The first frame is written: what follows is stepping (:meth:`timings`)."""
        self._ready = (process_age(), self.clock())

    def timings(self):
        """What the run took, as the summary says it: ``first frame 0.42 s after the start,
        first step 0.61 s, 99 more steps 1.20 s`` — the start-up (imports, plans, the initial
        state and its frame), the first step (which loads the kernels: numba and its cache)
        and the rest; "" before :meth:`ready`."""
        if self._ready is None:
            return ""
        age, ready = self._ready
        parts = [] if age is None else [f"first frame {age:.2f} s after the start"]
        if self._first is not None:
            step, at = self._first
            parts.append(f"first step {at - ready:.2f} s")
            end_step, end = self._end
            if end_step > step:
                more = end_step - step
                parts.append(f"{more} more step{'' if more == 1 else 's'} {end - at:.2f} s")
        return ", ".join(parts)

    def _stepped(self, step, now):
        if self._first is None:
            self._first = (step, now)
        self._end = (step, now)

    def _done(self, t):
        if not self.t_end > self.t_start:
            return 1.0
        return min(1.0, max(0.0, (t - self.t_start) / (self.t_end - self.t_start)))

    def _rate(self, t, step, now):
        """``(steps per second, seconds left)`` since the first step reported, or None while
        unknown; the first report sets the reference."""
        if self._ref is None:
            self._ref = (t, step, now)
            return None
        t0, step0, wall0 = self._ref
        wall = now - wall0
        if not (step > step0 and wall > 0):
            return None
        eta = wall * max(0.0, self.t_end - t) / (t - t0) if t > t0 else float("nan")
        return (step - step0) / wall, eta

    def line(self, t, step, dt, drift, now=None):
        """The report's text (without bar)."""
        now = self.clock() if now is None else now
        rate = self._rate(t, step, now)
        if rate is None:
            speed = self.warming
        else:
            eta = _clock(rate[1]) if math.isfinite(rate[1]) else "--:--"
            speed = f"{rate[0]:.1f} steps/s  ETA {eta}"
        return (f"t = {t:.6g}/{self.t_end:.6g}  dt = {dt:.3g}  step {step}  {speed}  "
                f"drift {drift:.1e}")

    def _draw(self, t, text):
        done = self._done(t)
        bar = "#" * int(30 * done) + "-" * (30 - int(30 * done))
        # ESC[K clears what a longer line drawn before left at the end
        self.stream.write(f"\r[{bar}] {100 * done:5.1f}%  {text}\x1b[K")
        self.stream.flush()
        self._drawn = True

    def _write(self, key, text):
        self.stream.write(text + "\n")
        self.stream.flush()
        self._written, self._pending = key, None

    def update(self, t, step, dt, drift, frame=False):
        """Report the state after a step (``frame``: a frame was just written)."""
        if self.quiet:
            return
        now = self.clock()
        self._stepped(step, now)
        if self.tty:
            if frame or now - self._last >= 1.0 / self.refresh:
                self._draw(t, self.line(t, step, dt, drift, now))
                self._last = now
            elif self._ref is None:
                self._ref = (t, step, now)      # the first report: the rate's reference
            return
        key = (t, step)
        self._latest = (key, frame, t, step, dt, drift, now)
        if self._pending is not None:
            if self._pending[0] == key and frame:   # the step's frame follows: say so, once
                self._write(key, "frame written: " + self.line(t, step, dt, drift, now))
                return
            self._write(*self._pending)
        if self._ref is None:
            self._ref = (t, step, now)          # the first report: the rate's reference
        mark = math.floor(self.lines * self._done(t))
        if key == self._written or mark <= self._mark:
            return
        if self._ref[1] < step or mark >= self.lines:   # the rate known, or the end
            self._mark = mark
            if frame:
                self._write(key, "frame written: " + self.line(t, step, dt, drift, now))
            else:                               # a frame may follow at the same step
                self._pending = (key, self.line(t, step, dt, drift, now))

    def close(self):
        """End the report: the bar's line, or the last log line if it was not written."""
        if self.quiet:
            return
        if self.tty:
            if self._drawn:
                self.stream.write("\n")
                self.stream.flush()
                self._drawn = False
            return
        if self._pending is not None:
            self._write(*self._pending)
        if self._latest is not None and self._latest[0] != self._written:
            key, frame, t, step, dt, drift, now = self._latest
            prefix = "frame written: " if frame else ""
            self._write(key, prefix + self.line(t, step, dt, drift, now))
