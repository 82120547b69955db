"""Identification benchmark: ``fit_pi`` on 100,000 samples. Targets:
exponential form under 3 s, free form under 1 s.

Run: ``OPENBLAS_NUM_THREADS=1 python benchmarks/identify.py``. Prints a table:
CPU time of the process (``time.process_time``: every thread of this process,
none of the others sharing the machine; best of 3) for each fit with the delay
scan (0..5) and with the delay given, and the ratio against a baseline measured
in the same run: one simulation of the fitted model over the same record
(``PrandtlIshlinskii.simulate``), so the fit's cost shows in model evaluations.
A second table times the exponential form in the same run as it is, searching
over ``lam`` instead of the centre weight (``search="lam"``), and without both
of its speed-ups ("before": ``jacobian="differences"``, full cost rows and
forward differences through the core instead of the reduced least-squares
problem from the core's one-pass Jacobian, and ``search="lam"``), and gives the
speed-up of this over "before" and the largest relative difference of the
fitted parameters.
"""

from __future__ import annotations

import time

import _timing
import numpy as np

import hystcomp
from hystcomp.identify import fit_pi

N = 100_000
TARGET = {"exponential": 3.0, "free": 1.0}


def best_of(f, repeat=3):
    return _timing.best_of(f, repeat, clock=time.process_time)


def main() -> None:
    H = hystcomp.PrandtlIshlinskii.exponential(**hystcomp.models.SHAN_LEANG_PI)
    t = np.arange(N) / 10_000  # 10 s at 10 kHz
    u = 2 * np.sin(2 * np.pi * t)
    y = H.simulate(u)
    y = y + 0.001 * np.ptp(y) * np.random.default_rng(3).standard_normal(N)
    base = best_of(lambda: H.simulate(u), repeat=20)
    print(f"fit_pi on {N:,} samples (1 Hz sine, 0.1 % noise); baseline: one simulation")
    print(f"of the n = 8 model over the record, {base * 1e3:.2f} ms")
    print()
    print(f"| {'fit':<28} | {'CPU s':>7} | {'target s':>8} | {'x baseline':>10} |")
    print(f"|{'-' * 30}|{'-' * 9}|{'-' * 10}|{'-' * 12}|")
    for form in ("exponential", "free"):
        for delay, label in (("auto", "delay scan 0..5"), (0, "delay given")):
            s = best_of(lambda form=form, delay=delay: fit_pi(u, y, form=form, delay=delay))
            name = f"{form}, {label}"
            print(f"| {name:<28} | {s:7.3f} | {TARGET[form]:8.1f} | {s / base:10.0f} |")
    print()
    # the fit as it is, with one of its two speed-ups taken out, and with both
    # taken out (full rows, finite differences, the search over lam)
    variants = {
        "this": {},
        "over lam": {"search": "lam"},
        "before": {"jacobian": "differences", "search": "lam"},
    }
    head = ("exponential form", "this s", "over lam s", "before s", "speed-up", "param. rel. diff.")
    print(f"| {head[0]:<28} | " + " | ".join(f"{h:>10}" for h in head[1:5]) + f" | {head[5]:>17} |")
    print(f"|{'-' * 30}|" + "|".join("-" * 12 for _ in range(4)) + f"|{'-' * 19}|")
    for delay, label in (("auto", "delay scan 0..5"), (0, "delay given")):
        fits = {}
        times = {}
        for name, how in variants.items():
            times[name] = best_of(
                lambda d=delay, k=name, how=how, out=fits: out.update(
                    {k: fit_pi(u, y, delay=d, **how)}
                )
            )
        a, b = fits["this"].info["params"], fits["before"].info["params"]
        diff = max(abs(a[k] - b[k]) / max(abs(b[k]), 1e-300) for k in ("g0", "lam", "delta", "rho"))
        t, m, f = times["this"], times["over lam"], times["before"]
        print(f"| {label:<28} | {t:10.3f} | {m:10.3f} | {f:10.3f} | {f / t:9.2f}x | {diff:17.1e} |")


if __name__ == "__main__":
    main()
