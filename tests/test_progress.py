"""Progress reports: a bar on a terminal, a bounded log elsewhere, nothing when quiet."""
import io
import re

from inthydro.progress import Progress, process_age


class Clock:
    def __init__(self):
        self.now = 100.0

    def __call__(self):
        return self.now


def _report(tty, quiet=False):
    stream, clock = io.StringIO(), Clock()
    p = Progress(stream=stream, quiet=quiet, tty=tty, refresh=2.0, clock=clock)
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
    assert 1 < text.count("\r") <= 11   # throttled to 2 per second (+ frames, the start), not 40


def _run(stream, steps=400, compile_s=60.0, step_s=0.05, stop=None, **kw):
    """What run_case reports of a run of ``steps`` steps, a frame after each (400 frames, as a
    user's first run): each step, then its frame at the same (t, step); the first step takes
    ``compile_s`` (numba compiling the kernels), the others ``step_s``."""
    clock = Clock()
    p = Progress(stream=stream, clock=clock, **kw)
    p.start(0.0, 0, 0.01 * steps)
    for step in range(1, (stop or steps) + 1):
        clock.now += compile_s if step == 1 else step_s
        t = 0.01 * step
        p.update(t, step, 0.01, 1e-15)
        p.update(t, step, 0.01, 1e-15, frame=True)
    p.close()
    return stream.getvalue()


def test_without_a_terminal_a_long_run_writes_a_bounded_log_and_no_line_twice():
    """No terminal (a log file, a pipe: ``isatty()`` false): a 400-frame run wrote 400 lines and
    its first twice.  Now at most 21: one each twentieth of the run, none twice, the last at
    t_end; the first with a rate measured after the compiling first step."""
    stream = io.StringIO()
    lines = _run(stream).splitlines()
    assert not stream.isatty() and 2 <= len(lines) <= 21, lines
    assert len(set(lines)) == len(lines)
    steps = [int(re.search(r"step (\d+)", line).group(1)) for line in lines]
    assert steps == sorted(set(steps))                      # no state reported twice
    assert lines[-1].startswith("frame written: t = 4/4  dt = 0.01  step 400  20.0 steps/s  "
                                "ETA 00:00"), lines[-1]
    assert all(line.startswith("frame written: ") for line in lines)   # each step ends a frame
    assert "20.0 steps/s" in lines[0] and "compiling" not in lines[0], lines[0]
    times = [float(re.search(r"t = ([\d.e-]+)/", line).group(1)) for line in lines]
    gaps = [b - a for a, b in zip(times[1:], times[2:])]
    assert all(0.19 < g < 0.21 for g in gaps), times        # evenly spaced: a twentieth of 4


def test_without_a_terminal_a_stopped_run_ends_its_log_with_its_last_state():
    """Interrupted (close() before t_end): the last state reported is the log's last line."""
    lines = _run(io.StringIO(), stop=97).splitlines()
    assert "step 97 " in lines[-1] and len(set(lines)) == len(lines) <= 21


def test_a_terminal_says_compiling_until_the_first_step_is_done_then_the_real_rate():
    """The first run after an install compiles the fused kernels in its first step (a minute):
    the bar said '0.0 steps/s  ETA 23:03'; it says 'compiling kernels (once)' from the start
    until a rate is known, and the rate and ETA leave the first step out."""
    stream = io.StringIO()
    p = Progress(stream=stream, tty=True, clock=Clock())
    p.start(0.0, 0, 4.0)
    assert stream.getvalue() == ("\r[------------------------------]   0.0%  t = 0/4  step 0  "
                                 "compiling kernels (once)\x1b[K")
    text = _run(io.StringIO(), tty=True)
    draws = text.rstrip("\n").split("\r")[1:]
    assert "compiling kernels (once)" in draws[0] and "steps/s" not in draws[0]
    assert all("compiling" not in d and "20.0 steps/s" in d for d in draws[3:]), draws[:5]
    assert "ETA 00:00" in draws[-1] and "step 400" in draws[-1]


def test_quiet_prints_nothing():
    assert _report(tty=True, quiet=True) == "" and _report(tty=False, quiet=True) == ""
    assert _run(io.StringIO(), quiet=True) == ""


def test_the_summary_says_start_up_first_step_and_the_rest():
    """``timings``: the first frame's age of the process (from /proc), the first step (numba's
    load) and the other steps apart, from the run's own clock."""
    clock = Clock()
    p = Progress(stream=io.StringIO(), tty=False, clock=clock)
    assert p.timings() == ""
    p.start(0.0, 0, 1.0)
    before = process_age()
    p.ready()
    after = process_age()
    clock.now += 0.75
    p.update(0.1, 1, 0.1, 0.0)
    for step in range(2, 11):
        clock.now += 0.01
        p.update(0.1 * step, step, 0.1, 0.0)
    text = p.timings()
    assert re.fullmatch(r"first frame \d+\.\d\d s after the start, first step 0\.75 s, "
                        r"9 more steps 0\.09 s", text), text
    age = float(text.split()[2])
    # this process's age when the first frame was ready (printed to 0.01 s), however long the
    # test session has run
    assert before - 0.005 <= age <= after + 0.005, (before, age, after)


def test_process_age_is_this_process_s():
    import subprocess
    import sys
    run = subprocess.run([sys.executable, "-c", "import time; time.sleep(0.3)\n"
                          "from inthydro.progress import process_age; print(process_age())"],
                         capture_output=True, text=True, check=True)
    assert 0.3 <= float(run.stdout) < 5.0
