"""Timing shared by the benchmark scripts."""
import time


def best_of(fn, repeat):
    """The shortest of ``repeat`` timed calls of ``fn``, after one untimed warm-up call (plans,
    caches, first-touch allocations)."""
    fn()
    times = []
    for _ in range(repeat):
        t0 = time.perf_counter()
        fn()
        times.append(time.perf_counter() - t0)
    return min(times)
