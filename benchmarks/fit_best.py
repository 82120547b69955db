"""Wall time of every family's fit and of ``identify.fit_best`` on recordings of
up to 50k samples, and of ``hystcomp.design`` on the simulated lightly damped
stages (the default excitation: 21 s at 20 kHz, 21 s at 10 kHz; nominal,
``robust=True``, and ``feedforward=True, damping=True`` with its retarget to
100 Hz), for this
checkout beside another build of hystcomp, in interleaved runs on the same
machine.

Run: ``OPENBLAS_NUM_THREADS=1 python benchmarks/fit_best.py [OTHER] [--rounds 3]``,
``OTHER`` a directory holding another build's ``hystcomp`` package (as for
``against.py``: ``git worktree add /tmp/base COMMIT``, ``maturin build --release``
there and unpack the wheel into ``OTHER``). Each round runs each build once, in
fresh processes, on the same recordings:

- ``aye2018``: the identification run of ``shared/data/aye2018`` (7927 samples
  after the first 100), when it is beside the checkout;
- ``50k``: 50 000 samples of a P-I stage under a decaying, beating sine, with
  0.1 % noise.

Every figure is the least wall time over the rounds (the fits are single
threaded with ``OPENBLAS_NUM_THREADS=1``). ``fit_best`` runs with each build's
defaults: five-fold blocked cross-validation here, one tail split in builds
before it; the per-family rows fit the whole record (``validation=0.25``) in both.
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

HERE = Path(__file__).resolve().parent
sys.path.insert(0, str(HERE))
import against as _against  # noqa: E402  (the fresh-process runner, beside this file)

SHARED = HERE.parent.parent / "shared"

MEASURE = r"""
import json, sys, time
import numpy as np
import hystcomp
from hystcomp import identify

def records(aye):
    out = {}
    if aye:
        m = np.loadtxt(aye)
        out["aye2018"] = (m[100:, 0], m[100:, 4])
    n = 50_000
    t = np.arange(n) / n
    beat = 0.6 + 0.4 * np.sin(2 * np.pi * 3 * t)
    u = 0.5 + 0.5 * np.exp(-1.5 * t) * np.sin(2 * np.pi * 40 * t) * beat
    H = hystcomp.PrandtlIshlinskii(
        [0.0, 0.1, 0.25, 0.4], [0.5, 0.3, 0.15, 0.08], k=1.0, g0=1.0, g1=-0.5, offset=2.0
    )
    out["50k"] = (u, H.simulate(u) + np.random.default_rng(0).normal(0.0, 1e-3, n))
    return out

def wall(f):
    t0 = time.perf_counter()
    f()
    return time.perf_counter() - t0

out = {}
data = records(sys.argv[1])
u, y = data["50k"]
for m in ("pi", "preisach", "bouc-wen", "duhem", "modified-pi"):  # imports, caches: untimed
    identify.fit(m, u[:3000], y[:3000], validation=0.25, check=False)
for name, (u, y) in data.items():
    for m in ("pi", "pi-free", "preisach", "bouc-wen", "duhem", "modified-pi"):
        out[f"{name} {m}"] = wall(lambda: identify.fit(m, u, y, validation=0.25, check=False))
    out[f"{name} fit_best"] = wall(lambda: identify.fit_best(u, y))
for name in ("lightly_damped_stage", "off_axis_stage"):
    stage = getattr(hystcomp.stages, name)()
    ex = hystcomp.excitation(stage.dt, *stage.input_range)
    y = stage.record(ex.u, seed=0)
    out[f"design {name}"] = wall(lambda: hystcomp.design(ex.u, y, stage.dt, 25.0))
    out[f"design {name} robust"] = wall(
        lambda: hystcomp.design(ex.u, y, stage.dt, 25.0, robust=True)
    )
    box = {}
    out[f"design {name} damping"] = wall(
        lambda: box.setdefault(
            "d", hystcomp.design(ex.u, y, stage.dt, 25.0, feedforward=True, damping=True)
        )
    )
    out[f"retarget {name} damping 100 Hz"] = wall(lambda: box["d"].retarget(100.0))
print(json.dumps(out))
"""


def measure(pythonpath: str | None, aye: str) -> dict[str, float]:
    return _against.measure(pythonpath, MEASURE, aye)


def main(argv: list[str] | None = None) -> int:
    p = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    p.add_argument("other", nargs="?", help="directory holding another build's hystcomp package")
    p.add_argument("--rounds", type=int, default=3, help="interleaved rounds (best kept)")
    args = p.parse_args(argv)
    aye = SHARED / "data" / "aye2018" / "Model_Vi_Do.dat"
    aye_arg = str(aye) if aye.is_file() else ""
    builds = {"this": None} | ({"other": args.other} if args.other else {})
    best: dict[str, dict[str, float]] = {b: {} for b in builds}
    for _ in range(max(1, args.rounds)):
        for b, path in builds.items():
            for k, v in measure(path, aye_arg).items():
                best[b][k] = min(v, best[b].get(k, float("inf")))
    head = f"| {'recording, fit':<32} | this (s) |"
    head += " other (s) | this / other |" if args.other else ""
    print(head)
    print("|" + "---|" * (4 if args.other else 2))
    for k, v in best["this"].items():
        row = f"| {k:<32} | {v:8.2f} |"
        if args.other:
            o = best["other"].get(k)
            row += f" {o:9.2f} | {v / o:12.2f} |" if o else " - | - |"
        print(row)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
