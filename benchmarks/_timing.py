"""Timing shared by the benchmark scripts (run from the checkout, not installed)."""

from __future__ import annotations

import time
from collections.abc import Callable


def best_of(f: Callable[[], object], repeat: int = 3, clock=time.perf_counter) -> float:
    """The shortest of ``repeat`` runs of ``f()``, in seconds of ``clock``
    (``time.perf_counter`` for wall time, ``time.process_time`` for this
    process's CPU time)."""
    times = []
    for _ in range(repeat):
        t0 = clock()
        f()
        times.append(clock() - t0)
    return min(times)
