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


def test_ratios_are_formed_round_by_round():
    assert timing.per_round([2.0, 6.0], [1.0, 2.0]) == [2.0, 3.0]
    assert timing.summed([1.0, 2.0], [0.5, 0.5]) == [1.5, 2.5]
    assert timing.summed([1.0, 2.0], [1.0, 1.0], weights=[1, 3]) == [4.0, 5.0]
    with pytest.raises(ValueError):
        timing.per_round([1.0], [1.0, 2.0])


def test_spread_is_median_and_range():
    s = timing.Spread.of([3.0, 1.0, 2.0, 10.0])
    assert (s.median, s.low, s.high, s.rounds) == (2.5, 1.0, 10.0, 4)
    assert s.relative == pytest.approx(9.0 / 2.5)
    assert s.text() == "2.50 [1.00-10.00]"
    assert timing.Spread.of([0.0012, 0.001, 0.0011]).text(1e3, 3) == "1.100 [1.000-1.200]"


def test_warnings_flag_wide_ranges_and_impossible_ratios():
    assert timing.warnings_for("x", [2.0, 2.1, 1.9], at_least=1.0) == []
    wide = timing.warnings_for("x", [1.5, 2.0, 2.5])            # range 50% of the median
    assert len(wide) == 1 and "range 50%" in wide[0] and wide[0].startswith("WARNING x")
    assert timing.warnings_for("x", [1.8, 2.0, 2.2], limit=0.25) == []   # 20%
    low = timing.warnings_for("x", [0.9, 1.05, 1.1], at_least=1.0)
    assert len(low) == 1 and "1 of 3 rounds" in low[0] and "0.90" in low[0]
    both = timing.warnings_for("x", [0.3, 2.0, 2.1], at_least=1.0)
    assert len(both) == 2
