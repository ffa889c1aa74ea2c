"""The pure logic of benchmarks/timing.py: interleaving, per-round ratios, spread, warnings.
Nothing here is timed: the clock is replaced by one that advances by set amounts."""
import sys
from pathlib import Path

import pytest

sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "benchmarks"))
import timing  # noqa: E402


class FakeClock:
    """``perf_counter`` that advances only when a fake call says how long it took."""

    def __init__(self):
        self.now = 0.0
        self.log = []

    def __call__(self):
        return self.now

    def call(self, name, seconds):
        def run():
            self.log.append(name)
            self.now += seconds.pop(0)
        return run


def test_interleaved_rotates_and_drops_warmup(monkeypatch):
    clock = FakeClock()
    monkeypatch.setattr(timing.time, "perf_counter", clock)
    a = [9.0, 1.0, 2.0, 3.0]          # first value: the warm-up round
    b = [9.0, 10.0, 20.0, 30.0]
    t = timing.interleaved({"a": clock.call("a", a), "b": clock.call("b", b)}, repeat=3)
    assert t == {"a": [1.0, 2.0, 3.0], "b": [10.0, 20.0, 30.0]}
    assert clock.log == ["a", "b", "b", "a", "a", "b", "b", "a"]


def test_a_call_may_time_itself(monkeypatch):
    clock = FakeClock()
    monkeypatch.setattr(timing.time, "perf_counter", clock)
    setup = clock.call("setup", [5.0, 5.0, 5.0])

    def timed_part():
        setup()
        return 0.25

    assert timing.interleaved({"x": timed_part}, repeat=2) == {"x": [0.25, 0.25]}


def test_ratios_are_formed_round_by_round():
    assert timing.per_round([2.0, 6.0], [1.0, 2.0]) == [2.0, 3.0]
    assert timing.summed([1.0, 2.0], [0.5, 0.5]) == [1.5, 2.5]
    assert timing.summed([1.0, 2.0], [1.0, 1.0], weights=[1, 3]) == [4.0, 5.0]
    with pytest.raises(ValueError):
        timing.per_round([1.0], [1.0, 2.0])


def test_spread_is_median_and_quartiles():
    s = timing.Spread.of([3.0, 1.0, 2.0, 10.0, 4.0])
    assert (s.median, s.q1, s.q3, s.low, s.high, s.rounds) == (3.0, 2.0, 4.0, 1.0, 10.0, 5)
    assert s.relative == pytest.approx(2.0 / 3.0)       # one wild round does not widen it
    assert s.text() == "3.00 [2.00-4.00]"
    assert timing.Spread.of([0.0012, 0.001, 0.0011]).text(1e3, 3) == "1.100 [1.050-1.150]"
    one = timing.Spread.of([2.0])
    assert (one.median, one.q1, one.q3, one.relative) == (2.0, 2.0, 2.0, 0.0)


def test_warnings_flag_wide_quartiles_and_impossible_ratios():
    assert timing.warnings_for("x", [2.0, 2.1, 1.9, 5.0, 2.05], at_least=1.0) == []
    wide = timing.warnings_for("x", [1.0, 1.5, 2.0, 2.5, 3.0])   # quartiles span 50%
    assert len(wide) == 1 and "span 50%" in wide[0] and wide[0].startswith("WARNING x = 2.00")
    assert timing.warnings_for("x", [1.8, 1.9, 2.0, 2.1, 2.2], limit=0.2) == []   # 10%
    assert len(timing.warnings_for("x", [1.8, 1.9, 2.0, 2.1, 2.2], limit=0.05)) == 1
    low = timing.warnings_for("x", [0.9, 1.05, 1.1, 1.1, 1.1], at_least=1.0)
    assert len(low) == 1 and "in 1 of 5 rounds" in low[0] and "lowest 0.90" in low[0]
    both = timing.warnings_for("x", [0.3, 0.4, 2.0, 2.1, 2.2], at_least=1.0)
    assert len(both) == 2
