"""Timing shared by the benchmark scripts: interleaved rounds, per-round ratios, their spread.

A ratio of two timings taken minutes apart on a shared machine says as much about the load
in between as about the code.  So every quantity of a ratio is timed in the same loop, one
call of each per round (``a, b, a, b, ...``), the ratio is formed round by round, and what is
reported is its median with its range over the rounds, and a warning when that range is wide
or a round gave a ratio that cannot be (the machine was busy during one side of it).
"""
import statistics
import time
from dataclasses import dataclass

#: a ratio whose range over the rounds, (max - min) / median, exceeds this is flagged
SPREAD_LIMIT = 0.25


def interleaved(calls, repeat, warmup=1):
    """Time each of ``calls`` (name -> zero-argument callable) once per round, ``repeat``
    rounds after ``warmup`` untimed ones (plans, caches, first-touch allocations); the order is
    rotated by one every round, so no call always follows the same one.  Returns name -> list
    of ``repeat`` durations in seconds, indexed by round."""
    names = list(calls)
    times = {name: [] for name in names}
    for r in range(warmup + repeat):
        k = r % len(names)
        for name in names[k:] + names[:k]:
            t0 = time.perf_counter()
            calls[name]()
            dt = time.perf_counter() - t0
            if r >= warmup:
                times[name].append(dt)
    return times


def per_round(num, den):
    """``num[i] / den[i]`` for every round ``i``: durations (or sums of them) of one round."""
    if len(num) != len(den):
        raise ValueError(f"{len(num)} rounds against {len(den)}")
    return [n / d for n, d in zip(num, den)]


def summed(*series, weights=None):
    """Round by round, ``Σ_j weights[j] * series[j][i]`` (weights default to 1)."""
    weights = weights or [1] * len(series)
    return [sum(w * s[i] for w, s in zip(weights, series)) for i in range(len(series[0]))]


@dataclass(frozen=True)
class Spread:
    """Median and range of one quantity over the rounds."""
    median: float
    low: float
    high: float
    rounds: int

    @classmethod
    def of(cls, values):
        values = list(values)
        if not values:
            raise ValueError("no rounds")
        return cls(statistics.median(values), min(values), max(values), len(values))

    @property
    def relative(self):
        """``(max - min) / median``: the width of the range against the median."""
        return (self.high - self.low) / self.median

    def text(self, scale=1.0, digits=2):
        """``median [min-max]``, each times ``scale``."""
        m, lo, hi = (f"{scale * v:.{digits}f}" for v in (self.median, self.low, self.high))
        return f"{m} [{lo}-{hi}]"


def warnings_for(label, ratios, at_least=None, limit=SPREAD_LIMIT):
    """Warning lines for one ratio measured round by round: its range is wider than ``limit``
    of its median, or a round fell below ``at_least`` (a value the ratio cannot go under: a
    step cannot run faster than the transforms it performs)."""
    s = Spread.of(ratios)
    out = []
    if at_least is not None and s.low < at_least:
        below = sum(r < at_least for r in ratios)
        out.append(f"WARNING {label}: {below} of {s.rounds} rounds gave a ratio below "
                   f"{at_least:g} (lowest {s.low:.2f}), which cannot be: the machine was busy "
                   f"during part of those rounds; do not quote that median")
    if s.relative > limit:
        out.append(f"WARNING {label}: ratio {s.text()} over {s.rounds} rounds, range "
                   f"{100 * s.relative:.0f}% of the median (limit {100 * limit:.0f}%): a loaded "
                   f"machine; rerun, or raise --repeat")
    return out
