"""Progress of a run: a bar on a terminal, plain periodic log lines otherwise, nothing if quiet.

Each report shows the simulated time against ``t_end``, the last step size, steps per second of
wall time, the estimated time left (from the simulated-time rate so far) and the largest
relative drift of the conserved totals since the start.
"""
from __future__ import annotations

import sys
import time


def _clock(seconds):
    seconds = int(round(seconds))
    h, rest = divmod(seconds, 3600)
    m, s = divmod(rest, 60)
    return f"{h}:{m:02d}:{s:02d}" if h else f"{m:02d}:{s:02d}"


class Progress:
    """Reports on ``stream`` (default stderr).

    ``tty`` (default: ``stream.isatty()``) draws one bar redrawn at most ``refresh`` times a
    second; otherwise a line is written every ``interval`` seconds and at each frame.
    ``quiet`` silences everything."""

    def __init__(self, stream=None, quiet=False, tty=None, interval=10.0, refresh=5.0,
                 clock=time.monotonic):
        self.stream = stream if stream is not None else sys.stderr
        self.quiet = quiet
        self.tty = self.stream.isatty() if tty is None else tty
        self.t_start = self.t_end = 0.0
        self.interval, self.refresh = interval, refresh
        self.clock = clock
        self.wall0 = clock()
        self.steps0 = None
        self._last = -float("inf")
        self._drawn = False

    def start(self, t, step, t_end):
        """The run (or its restarted part) goes from time ``t``, after ``step`` steps, to ``t_end``."""
        self.t_start, self.t_end = t, t_end
        self.steps0, self.wall0 = step, self.clock()

    def line(self, t, step, dt, drift):
        """The report's text (without bar)."""
        wall = self.clock() - self.wall0
        if self.steps0 is None:
            self.steps0 = step
        rate = (step - self.steps0) / wall if wall > 0 else 0.0
        done = (t - self.t_start) / (self.t_end - self.t_start) if self.t_end > self.t_start else 1.0
        eta = wall * (1.0 - done) / done if done > 0 else float("nan")
        eta_s = _clock(eta) if eta == eta else "--:--"
        return (f"t = {t:.6g}/{self.t_end:.6g}  dt = {dt:.3g}  step {step}  {rate:.1f} steps/s  "
                f"ETA {eta_s}  drift {drift:.1e}")

    def update(self, t, step, dt, drift, frame=False):
        """Report the state after a step (``frame``: a frame was just written)."""
        if self.quiet:
            return
        now = self.clock()
        if self.tty:
            if frame or now - self._last >= 1.0 / self.refresh:
                done = min(1.0, max(0.0, (t - self.t_start) / (self.t_end - self.t_start))) \
                    if self.t_end > self.t_start else 1.0
                bar = "#" * int(30 * done) + "-" * (30 - int(30 * done))
                # ESC[K clears what a longer line drawn before left at the end
                self.stream.write(f"\r[{bar}] {100 * done:5.1f}%  {self.line(t, step, dt, drift)}"
                                  "\x1b[K")
                self.stream.flush()
                self._drawn = True
                self._last = now
        elif frame or now - self._last >= self.interval:
            self.stream.write(("frame written: " if frame else "") + self.line(t, step, dt, drift) + "\n")
            self.stream.flush()
            self._last = now

    def close(self):
        if self._drawn and not self.quiet:
            self.stream.write("\n")
            self.stream.flush()
