"""Timing helper shared by the benchmark scripts (run as ``python benchmarks/bench_x.py``)."""

from __future__ import annotations

import time
from collections.abc import Callable


def timings(fn: Callable[[], object], repeat: int = 5) -> list[float]:
    """Wall times [s] of ``repeat`` calls of ``fn``, sorted."""
    out = []
    for _ in range(repeat):
        t0 = time.perf_counter()
        fn()
        out.append(time.perf_counter() - t0)
    return sorted(out)


def best_of(fn: Callable[[], object], repeat: int = 5) -> float:
    """Best wall time [s] of ``repeat`` calls (the least disturbed by other load)."""
    return timings(fn, repeat)[0]


def best_and_median(fn: Callable[[], object], repeat: int = 20) -> tuple[float, float]:
    """(best, median) wall time [s] of ``repeat`` calls."""
    t = timings(fn, repeat)
    return t[0], t[len(t) // 2]
