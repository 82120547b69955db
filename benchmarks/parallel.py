"""Time-parallel P-I simulation: ``python benchmarks/parallel.py``.

Prints the throughput (samples per second, wall time) of ``simulate`` for
Shan & Leang's P-I model (n = 8) and its exact inverse over 1M samples, on 1
and 2 threads (``hystcomp.set_threads``), for two inputs:

- *large*: a 2 V sine of period 10^4 samples plus 20 mV of noise, so that
  every play sweeps its whole band within a block (the speculative shortcut
  applies);
- *small*: a 20 mV sine plus 0.5 mV of noise, below every play's threshold
  band, so that no block's trajectories from minus and plus infinity ever meet
  (the full three-pass composition runs).

Each figure is given as a ratio against two baselines measured in the same
run, on the same array length:

- the one-thread streaming baseline ``np.multiply(a, 2.0, out=b)`` (one read
  and one write of a double per sample);
- the serial recurrence, run as ``Stepper.simulate`` on chunks shorter than
  the time-parallel threshold (the per-call overhead of those calls, measured
  and printed, slightly lowers this baseline).

Where a C compiler and AVX2 are at hand, ``benchmarks/fp_issue.c`` is built
and run first: it measures how fast this CPU issues the n = 8 kernel's mix of
vector operations (52 per four samples), i.e. the most samples per second any
kernel of that arithmetic reaches on one thread, and each one-thread row is
also given as a fraction of that bound.

Every time is the best of ``--repeats`` runs. One-thread figures (the
baselines, the serial recurrence and ``simulate`` on one thread) are CPU time
of the calling thread, which does all their work, so that other jobs on a
shared machine do not count; two-thread figures are wall time (the second
thread's work must count), so they need an otherwise idle machine: run it
several times and keep the best.
Options: ``--samples N``, ``--repeats R``, ``--json PATH``.
"""

from __future__ import annotations

import argparse
import json
import os
import platform
import re
import shutil
import subprocess
import tempfile
import time
from collections.abc import Callable

import _timing
import numpy as np

import hystcomp
from hystcomp import _core
from hystcomp.io import atomic_write

PERIOD = 10_000
"""Samples per period of the input sine."""


def inputs(n: int) -> dict[str, np.ndarray]:
    """The two inputs of the module docstring (fixed random noise)."""
    rng = np.random.default_rng(17)
    s = np.sin(2 * np.pi * np.arange(n) / PERIOD)
    return {
        "large": 2.0 * s + 0.02 * rng.standard_normal(n),
        "small": 0.02 * s + 0.0005 * rng.standard_normal(n),
    }


def best(fn: Callable[[], object], repeats: int, clock=time.thread_time) -> float:
    """The shortest of ``repeats`` runs of ``fn`` (after one warm-up), in
    seconds of ``clock``."""
    return _timing.best_of(fn, repeats, clock, warmup=True)


def serial(op, u: np.ndarray, chunk: int) -> None:
    """The serial recurrence over ``u``: stepper blocks below the threshold."""
    st = op.stepper()
    for i in range(0, u.size, chunk):
        st.simulate(u[i : i + chunk])


def arithmetic_bound() -> float | None:
    """Samples per second of the n = 8 kernel's arithmetic alone on one thread,
    as ``benchmarks/fp_issue.c`` measures it (``None`` without a C compiler or
    AVX2)."""
    cc = shutil.which("cc") or shutil.which("gcc")
    if cc is None or _core.simd() == "portable":
        return None
    src = os.path.join(os.path.dirname(os.path.abspath(__file__)), "fp_issue.c")
    with tempfile.TemporaryDirectory() as tmp:
        exe = os.path.join(tmp, "fp_issue")
        subprocess.run([cc, "-O2", "-mavx2", src, "-o", exe], check=True)
        out = subprocess.run([exe], check=True, capture_output=True, text=True).stdout
    print(out.strip())
    m = re.search(r"at most (\d+) M samples/s", out)
    return float(m.group(1)) * 1e6 if m else None


def main(argv: list[str] | None = None) -> dict:
    """Run the benchmark and print its table; returns the numbers.

    Parameters
    ----------
    argv : list of str, optional
        Command-line arguments (``--samples``, ``--repeats``, ``--json``).

    Returns
    -------
    dict
        The measured rates (samples/s) and ratios.
    """
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--samples", type=int, default=1_000_000)
    ap.add_argument("--repeats", type=int, default=20)
    ap.add_argument("--json", type=str, default=None)
    args = ap.parse_args(argv)
    n, reps = args.samples, args.repeats

    a = np.random.default_rng(0).standard_normal(n)
    b = np.empty_like(a)
    stream = n / best(lambda: np.multiply(a, 2.0, out=b), reps)
    chunk = _core.BLOCKED_MIN - 1
    one = np.zeros(1)
    pi = hystcomp.PrandtlIshlinskii.exponential(**hystcomp.stages.SHAN_LEANG_PI)
    st = pi.stepper()
    call = best(lambda: st.simulate(one), reps * 50)
    before = hystcomp.get_threads()
    print(
        f"{platform.processor() or platform.machine()}, {os.cpu_count()} cores, "
        f"SIMD {_core.simd()}; {n} samples; best of {reps}\n"
        f"streaming np.multiply: {stream / 1e6:.0f} M samples/s; "
        f"serial baseline: Stepper.simulate on {chunk}-sample chunks "
        f"({call * 1e6:.2f} us a call)"
    )
    bound = arithmetic_bound()
    rows = []
    models = {"P-I n=8": pi, "P-I inverse n=8": pi.inverse()}
    for name, op in models.items():
        for kind, u in inputs(n).items():
            x = u if op is pi else pi.simulate(u)
            ser = n / best(lambda op=op, x=x: serial(op, x, chunk), max(3, reps // 4))
            for threads in (1, 2):
                hystcomp.set_threads(threads)
                clock = time.thread_time if threads == 1 else time.perf_counter
                rate = n / best(lambda op=op, x=x: op.simulate(x), reps, clock)
                rows.append(
                    dict(
                        model=name,
                        input=kind,
                        threads=threads,
                        rate=rate,
                        vs_stream=rate / stream,
                        vs_serial=rate / ser,
                        serial=ser,
                    )
                )
    hystcomp.set_threads(before)
    print(f"load average {os.getloadavg()[0]:.1f} (1 thread: CPU time; 2 threads: wall time)")
    head = f"{'model':<16} {'input':<6} {'thr':>3} {'M/s':>7} {'/stream':>8} {'/serial':>8}"
    print(head + (f" {'/bound':>7}" if bound else ""))
    for r in rows:
        of_bound = f" {r['rate'] / (bound * r['threads']):>7.2f}" if bound else ""
        print(
            f"{r['model']:<16} {r['input']:<6} {r['threads']:>3} {r['rate'] / 1e6:>7.0f} "
            f"{r['vs_stream']:>8.2f} {r['vs_serial']:>8.2f}{of_bound}"
        )
    if bound:
        print(
            f"arithmetic bound: {bound / 1e6:.0f} M samples/s a thread "
            f"({bound / stream:.2f} of streaming; /bound divides by threads x bound)"
        )
    ser_rates = {(r["model"], r["input"]): r["serial"] for r in rows}
    for (m, k), s in ser_rates.items():
        print(f"serial {m}, {k}: {s / 1e6:.0f} M samples/s ({s / stream:.2f} of streaming)")
    out = dict(stream=stream, call_seconds=call, simd=_core.simd(), bound=bound, rows=rows)
    if args.json:
        atomic_write(args.json, json.dumps(out, indent=1) + "\n")
    return out


if __name__ == "__main__":
    main()
