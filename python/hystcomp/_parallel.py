"""Independent pieces of work side by side on threads: fits and scans whose time
is spent in the core (which releases the GIL) and in numpy's large array
operations."""

from __future__ import annotations

from concurrent.futures import ThreadPoolExecutor

from . import _core


def side_by_side(fn, items) -> list:
    """``[fn(x) for x in items]`` on up to ``hystcomp.get_threads()`` threads, in
    order and with the same results: one thread (in order, on this one) in a
    sweep's workers, which set ``HYSTCOMP_THREADS=1``. The first error raises,
    as one after another would, once the pieces already running have ended;
    the others are not started."""
    items = list(items)
    n = min(_core.get_threads(), len(items))
    if n <= 1:
        return [fn(x) for x in items]
    pool = ThreadPoolExecutor(n)
    try:
        return list(pool.map(fn, items))
    finally:  # an error or an interrupt: what has not started does not start
        pool.shutdown(wait=True, cancel_futures=True)
