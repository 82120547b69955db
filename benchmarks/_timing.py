"""Timing shared by the benchmark scripts (run from the checkout, not installed)."""

from __future__ import annotations

import time
from collections.abc import Callable


def best_of(
    f: Callable[[], object], repeat: int = 3, clock=time.perf_counter, warmup: bool = False
) -> float:
    """The shortest of ``repeat`` runs of ``f()``, in seconds of ``clock``
    (``time.perf_counter`` for wall time, ``time.process_time`` for this
    process's CPU time, ``time.thread_time`` for the calling thread's): the
    least-disturbed run, as ``timeit`` advises. ``warmup`` runs ``f`` once
    first, untimed (caches, lazy set-up, numba's compilation)."""
    if warmup:
        f()
    times = []
    for _ in range(repeat):
        t0 = clock()
        f()
        times.append(clock() - t0)
    return min(times)


def machine() -> dict:
    """What the numbers are measured on, for the benchmarks' JSON and the docs
    page: the CPU's model name, the logical CPUs, the system, the date (UTC)
    and the versions of hystcomp, Python and the alternatives (None where not
    installed)."""
    import datetime
    import os
    import platform
    from importlib import metadata
    from pathlib import Path

    cpu = platform.processor() or platform.machine()
    try:
        for line in Path("/proc/cpuinfo").read_text().splitlines():
            if line.startswith("model name"):
                cpu = line.split(":", 1)[1].strip()
                break
    except OSError:
        pass

    def version(dist: str) -> str | None:
        try:
            return metadata.version(dist)
        except metadata.PackageNotFoundError:
            return None

    import hystcomp  # deferred: the timing helpers above need no build of hystcomp

    return {
        "cpu": cpu,
        "cores": os.cpu_count(),
        "system": f"{platform.system()} {platform.machine()}",
        "date": datetime.datetime.now(datetime.UTC).date().isoformat(),
        "versions": {
            "hystcomp": hystcomp.__version__,
            "python": platform.python_version(),
            "numpy": version("numpy"),
            "numba": version("numba"),
            "python-control": version("control"),
        },
    }
