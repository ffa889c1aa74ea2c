"""Progress reports: a bar on a terminal, log lines elsewhere, nothing when quiet."""
import io

from inthydro.progress import Progress


class Clock:
    def __init__(self):
        self.now = 100.0

    def __call__(self):
        return self.now


def _report(tty, quiet=False):
    stream, clock = io.StringIO(), Clock()
    p = Progress(stream=stream, quiet=quiet, tty=tty, interval=5.0, refresh=2.0, clock=clock)
    p.start(0.0, 0, 10.0)
    for step in range(1, 41):       # 40 steps of 0.1 in 4 s of wall time
        clock.now += 0.1
        p.update(0.1 * step, step, 0.1, 3e-16, frame=step % 20 == 0)
    p.close()
    return stream.getvalue()


def test_terminal_gets_one_redrawn_bar_with_rate_eta_and_drift():
    text = _report(tty=True)
    assert text.count("\n") == 1 and text.endswith("\n")
    last = text.rstrip("\n").split("\r")[-1]
    assert last.endswith("\x1b[K")   # a shorter line erases what a longer one left
    assert last.startswith("[############------------------]  40.0%")
    assert "t = 4/10" in last and "dt = 0.1" in last and "step 40" in last
    assert "10.0 steps/s" in last and "ETA 00:06" in last and "drift 3.0e-16" in last
    assert 1 < text.count("\r") <= 10   # throttled to 2 per second (+ frames), not 40


def test_log_lines_are_periodic_and_at_frames():
    lines = _report(tty=False).splitlines()
    assert all("\r" not in line for line in lines)
    assert [line.startswith("frame written: ") for line in lines] == [False, True, True]
    assert "step 40" in lines[-1] and "ETA 00:06" in lines[-1]


def test_quiet_prints_nothing():
    assert _report(tty=True, quiet=True) == "" and _report(tty=False, quiet=True) == ""
