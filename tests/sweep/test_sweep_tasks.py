"""Tasks for the sweep tests (tests/sweep/test_sweep.py, tests/sweep/test_sweep_dask.py),
in a module of their own that imports little, so that worker processes start
fast. It holds no tests."""

from __future__ import annotations

import os
import time

import numpy as np


def square(x, seed, label="a"):
    """x^2, a draw from the case's seed, a bool, a string and a missing value."""
    if x == 13:
        raise ValueError("thirteen is refused")
    r = np.random.default_rng(seed).normal()
    return {"y": x * x, "r": r, "big": x > 2, "tag": f"{label}{x}", "none": None}


def gated(x, gate, seed):
    """Blocks from x >= 2 until the file ``gate`` exists (a sweep to interrupt)."""
    t0 = time.monotonic()
    while x >= 2 and not os.path.exists(gate) and time.monotonic() - t0 < 60:
        time.sleep(0.02)
    return {"y": float(x) ** 0.5}


def die_once(x, mark, seed):
    """Ends its worker process the first time case x == 3 runs (marks ``mark``)."""
    if x == 3:
        try:
            os.close(os.open(mark, os.O_CREAT | os.O_EXCL | os.O_WRONLY))
        except FileExistsError:
            pass
        else:
            os._exit(1)
    return {"y": x + 0.5}


def die_always(x, seed):
    """Ends its worker process every time case x == 2 runs."""
    if x == 2:
        os._exit(1)
    return {"y": x + 0.25}


def thread_environ(k, seed):
    """The thread settings a worker process runs with."""
    e = os.environ
    return {
        "openblas": e.get("OPENBLAS_NUM_THREADS"),
        "omp": e.get("OMP_NUM_THREADS"),
        "hystcomp": e.get("HYSTCOMP_THREADS"),
    }


def raises(x, kind, seed):
    """Raises SystemExit or KeyboardInterrupt itself when x == 1."""
    if x == 1:
        raise SystemExit(3) if kind == "exit" else KeyboardInterrupt("from the task")
    return {"y": x}


def huge(x, seed):
    """An integer metric beyond 64 bits when x == 1."""
    return {"n": 2**63 if x == 1 else x}


def sleeper(k, folder, seed):
    """Writes its process id to ``folder/k.pid``, then sleeps (a sweep to kill)."""
    with open(os.path.join(folder, f"{k}.pid"), "w") as fh:
        fh.write(str(os.getpid()))
    time.sleep(120)
    return {"k": k}
