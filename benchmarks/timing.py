"""Timing shared by the benchmark scripts: interleaved rounds, per-round ratios, their spread.

A ratio of two timings taken minutes apart on a shared machine says as much about the load
in between as about the code.  So every quantity of a ratio is timed in the same loop, one
call of each per round (``a, b, a, b, ...``), the ratio is formed round by round, and what is
reported is its median with its quartiles over the rounds, and a warning when they lie far
apart or a round gave a ratio that cannot be (the machine was busy during one side of it).
"""
import statistics
import time
from dataclasses import dataclass

#: a ratio whose quartiles over the rounds span more than this fraction of its median is flagged
SPREAD_LIMIT = 0.2


def interleaved(calls, repeat, warmup=1):
    """Time each of ``calls`` (name -> zero-argument callable) once per round, ``repeat``
    rounds after ``warmup`` untimed ones (plans, caches, first-touch allocations); the order is
    rotated by one every round, so no call always follows the same one.  A call that returns a
    float has timed itself (to leave out its set-up): that is its duration.  Returns name ->
    list of ``repeat`` durations in seconds, indexed by round."""
    names = list(calls)
    times = {name: [] for name in names}
    for r in range(warmup + repeat):
        k = r % len(names)
        for name in names[k:] + names[:k]:
            t0 = time.perf_counter()
            own = calls[name]()
            dt = own if isinstance(own, float) else time.perf_counter() - t0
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
    """Median, quartiles and extremes of one quantity over the rounds."""
    median: float
    q1: float
    q3: float
    low: float
    high: float
    rounds: int

    @classmethod
    def of(cls, values):
        values = sorted(values)
        if not values:
            raise ValueError("no rounds")
        q1, _, q3 = statistics.quantiles(values, n=4, method="inclusive") \
            if len(values) > 1 else values * 3
        return cls(statistics.median(values), q1, q3, values[0], values[-1], len(values))

    @property
    def relative(self):
        """``(q3 - q1) / median``: the width of the middle half of the rounds against the
        median (quartiles: one disturbed round among several does not move it much)."""
        return (self.q3 - self.q1) / self.median

    def text(self, scale=1.0, digits=2):
        """``median [q1-q3]``, each times ``scale``."""
        m, lo, hi = (f"{scale * v:.{digits}f}" for v in (self.median, self.q1, self.q3))
        return f"{m} [{lo}-{hi}]"


def warnings_for(label, ratios, at_least=None, limit=SPREAD_LIMIT):
    """Warning lines for one ratio measured round by round: its quartiles span more than
    ``limit`` of its median, or a round fell below ``at_least`` (a value the ratio cannot go
    under: a step cannot run faster than the transforms it performs)."""
    s = Spread.of(ratios)
    out = []
    if at_least is not None and s.low < at_least:
        below = sum(r < at_least for r in ratios)
        out.append(f"WARNING {label} = {s.text()}: below {at_least:g} in {below} of {s.rounds} "
                   f"rounds (lowest {s.low:.2f}), which cannot be: the machine was busy")
    if s.relative > limit:
        out.append(f"WARNING {label} = {s.text()}: quartiles span {100 * s.relative:.0f}% of the "
                   f"median (limit {100 * limit:.0f}%): the machine was busy; rerun or raise "
                   f"--repeat")
    return out
