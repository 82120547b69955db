"""The Preisach and closed-loop rows of ``suite.py`` for this checkout beside
another build of hystcomp, in interleaved runs on the same machine.

Run: ``OPENBLAS_NUM_THREADS=1 python benchmarks/against.py OTHER [--rounds 3]``,
where ``OTHER`` is a directory holding another build's ``hystcomp`` package
(for example main's: ``git worktree add /tmp/main main``, build it with
``maturin build --release`` and unpack the wheel into ``OTHER``). Each round
runs both builds once, one after the other, in fresh processes with the same
inputs and models as ``suite.py`` (1M samples; the loop on 200 000); every
figure is the best over rounds of the best of 7 repeats, in CPU time of the
thread. Prints one table: throughput of each build (samples/s; ns per sample for
the loop) and the ratio this / other.
"""

from __future__ import annotations

import argparse
import json
import os
import subprocess
import sys
from pathlib import Path

HERE = Path(__file__).resolve().parent

MEASURE = r"""
import json, sys
sys.path.insert(0, sys.argv[1])
import suite
u = suite._input(1_000_000)
n = u.size
rate = lambda f, m=n: m / suite._best_time(f, 7)
out = {}
for L in (50, 100, 400, 1000):
    cell = suite.preisach_model(L, "cell")
    out[f"Preisach L={L} cell"] = rate(lambda: cell.simulate(u))
    if L == 100:
        v = 0.9 * cell.simulate(u)
        inv = cell.inverse()
        out["Preisach inverse L=100 cell"] = rate(lambda: inv.simulate(v))
loop = suite._loop_cases(200_000, 1000, False)[1]
out["loop ns"] = suite._best_time(lambda: loop.run(loop.input), 7) / loop.input.size * 1e9
print(json.dumps(out))
"""


def measure(pythonpath: str | None, script: str = MEASURE, arg: str = str(HERE)) -> dict:
    """Run ``script`` (``arg`` its one argument) in a fresh process with the
    build in ``pythonpath`` first on the path; the JSON its last line prints."""
    env = dict(os.environ)
    if pythonpath:
        env["PYTHONPATH"] = pythonpath
    res = subprocess.run(
        [sys.executable, "-c", script, arg],
        env=env,
        capture_output=True,
        text=True,
        check=True,
    )
    return json.loads(res.stdout.strip().splitlines()[-1])


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("other", help="directory holding the other build's hystcomp package")
    ap.add_argument(
        "--this", default=None, help="this build's package directory (default: installed)"
    )
    ap.add_argument("--rounds", type=int, default=3)
    args = ap.parse_args(argv)
    best: dict[str, dict[str, float]] = {"this": {}, "other": {}}
    for _ in range(args.rounds):
        for who, path in (("other", args.other), ("this", args.this)):
            for k, v in measure(path).items():
                old = best[who].get(k)
                if old is None or (v < old if k == "loop ns" else v > old):
                    best[who][k] = v
    print(f"| {'measure':<44} | {'this':>10} | {'other':>10} | {'this / other':>12} |")
    print(f"|{'-' * 46}|{'-' * 12}|{'-' * 12}|{'-' * 14}|")
    for k, a in best["this"].items():
        b = best["other"][k]
        if k == "loop ns":
            row = ("loop PID + RC + H^-1 + (H, G order 3), ns", f"{a:.1f}", f"{b:.1f}", b / a)
        else:
            row = (k + ", M samples/s", f"{a / 1e6:.1f}", f"{b / 1e6:.1f}", a / b)
        print(f"| {row[0]:<44} | {row[1]:>10} | {row[2]:>10} | {row[3]:11.2f}x |")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
