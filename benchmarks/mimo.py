"""Multi-input model benchmark: a 3-input, 3-output Hammerstein model (three
P-I actuators of 10 plays each, then a 20-state linear part). Target: one
sample well under a microsecond in the core.

Run: ``python benchmarks/mimo.py`` (``--quick`` for a short check that it runs).
Prints two tables. The core's: ns a sample of ``step_vec`` and of the block
form, and their ratio against a baseline measured in the same run, the same
three P-I steps and the same dense products written as plain loops (``cargo
run --release -p hystcomp --example mimo_throughput``, which it runs). Python's:
``Hammerstein.simulate`` on an ``(n, 3)`` array, ns a sample (best of 3 wall
times), against the same run's baseline of its parts simulated one after the
other (each actuator's ``simulate``, then the linear part's).
"""

from __future__ import annotations

import argparse
import subprocess
import sys
from pathlib import Path

import _timing
import numpy as np

import hystcomp
from hystcomp.models import Hammerstein, StateSpace

REPO = Path(__file__).resolve().parents[1]


def model(seed: int = 0) -> Hammerstein:
    """The benchmark's model: a random stable 20-state linear part."""
    rng = np.random.default_rng(seed)
    a = rng.standard_normal((20, 20))
    a *= 0.95 / max(abs(np.linalg.eigvals(a)))
    b, c, d = rng.standard_normal((20, 3)), rng.standard_normal((3, 20)), np.zeros((3, 3))
    r = 0.1 * np.arange(10)
    actuators = [hystcomp.PrandtlIshlinskii(r, 0.3 / (1.0 + r + i), k=0.8) for i in range(3)]
    return Hammerstein(actuators, StateSpace(a, b, c, d, 1e-4))


def core_table(quick: bool) -> str:
    cmd = ["cargo", "run", "--release", "-q", "-p", "hystcomp", "--example", "mimo_throughput"]
    out = subprocess.run(
        cmd + (["--", "--quick"] if quick else []),
        cwd=REPO,
        check=True,
        capture_output=True,
        text=True,
    )
    return out.stdout.strip()


def python_table(quick: bool) -> str:
    h = model()
    n = 20_000 if quick else 1_000_000
    t = np.arange(n) * 1e-4
    u = np.column_stack([2 * np.sin(2 * np.pi * (1 + i) * t) for i in range(3)])

    def parts():
        v = np.column_stack([act.simulate(u[:, i]) for i, act in enumerate(h.actuators)])
        return h.linear.simulate(v)

    np.testing.assert_allclose(h.simulate(u), parts(), atol=1e-9)
    repeat = 1 if quick else 3
    whole = _timing.best_of(lambda: h.simulate(u), repeat) * 1e9 / n
    base = _timing.best_of(parts, repeat) * 1e9 / n
    return "\n".join(
        [
            "| Python, (n, 3) arrays | ns/sample | x baseline |",
            "| --- | ---: | ---: |",
            f"| Hammerstein.simulate | {whole:.1f} | {whole / base:.2f} |",
            f"| baseline: 3 actuators' simulate, then the linear part's | {base:.1f} | 1.00 |",
            f"({n} samples, best of {repeat})",
        ]
    )


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--quick", action="store_true", help="short runs: check that it works")
    args = ap.parse_args(argv)
    print(core_table(args.quick))
    print()
    print(python_table(args.quick))
    return 0


if __name__ == "__main__":
    sys.exit(main())
