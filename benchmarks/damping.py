"""The damping filters of ``hystcomp.design(..., damping=True)`` on the true
simulated lightly damped stages, with the modes moved: each loop the design
tried (without filters and behind each notch, all tuned for the moved modes)
and the nominal design, deployed as PID+RC+H^-1 and as PID+RC+FF, at 25 Hz and
retargeted to 100 Hz.

Run: ``OPENBLAS_NUM_THREADS=1 python benchmarks/damping.py [--stages NAME ...]``;
with ``--seeds 1 2 3 ...``, only the recommended design (``feedforward=True,
damping=True``, PID+RC+FF) from a recording with each noise seed, its kept loop
at 25 Hz and retargeted to 100 Hz, one row a seed: what another recording of the
same stage gives.

Each controller is run on the true stage (its Bouc-Wen H, creep and modes, not
the design's identified model), rebuilt with every mode at 0.8 and 1.2 times
its frequency and 0.5 and 2 times its damping, from rest with the design's
scan and 5 nm (lightly damped) / 3 nm (off-axis) sensor noise; e_max over the
last period, percent of the scan range. ``worst`` is the largest over the four
vertices, ``x nominal`` that over the true nominal. The design's own prediction
(``pred``) is beside it. Wall times are of ``design`` (or ``retarget``) once,
with the load average printed: they are only comparable on a quiet machine.
"""

from __future__ import annotations

import argparse
import math
import os
import time

import numpy as np

import hystcomp
from hystcomp.stages import lightly_damped_stage, off_axis_stage

STAGES = {"lightly_damped": lightly_damped_stage, "off_axis": off_axis_stage}
VERTICES = ((0.8, 0.5), (0.8, 2.0), (1.2, 0.5), (1.2, 2.0))


def moved(stage, kf: float, kd: float):
    """The true stage with its modes moved."""
    modes = tuple((f * kf, z * kd, g) for f, z, g in stage.modes)
    return type(stage)(**{**stage.__dict__, "modes": modes})


def table_head(head: str) -> None:
    """Print a markdown table's head row and rule."""
    print(head)
    print("|" + "---|" * (head.count("|") - 1))


def recommended(name: str, seed: int):
    """``(stage, design)``: the stage named and the recommended design
    (``feedforward=True, damping=True``) from its recording with ``seed``."""
    stage = STAGES[name]()
    ex = hystcomp.excitation(stage.dt, *stage.input_range)
    y = stage.record(ex.u, seed=seed)
    return stage, hystcomp.design(ex.u, y, stage.dt, 25.0, feedforward=True, damping=True)


def true_e_max(stage, controller, r, period: int, seed: int = 7) -> float:
    """e_max of ``controller`` on the true ``stage`` (H, then creep and modes as
    one linear block), deployed with preview, with its sensor noise."""
    plant = hystcomp.Cascade(stage.H, stage.linear)
    noise = np.random.default_rng(seed).normal(0.0, stage.noise_rms, r.size)
    try:
        with np.errstate(all="ignore"):
            res = controller.simulate(plant, r, noise, preview=True, period=period)
    except hystcomp.DivergenceError:
        return math.inf
    e = res.e[-period:]
    return 100 * float(np.abs(e).max()) / float(np.ptp(r)) if np.all(np.isfinite(e)) else math.inf


def rows_of(stage, d, design_name: str, wall: float) -> list[dict]:
    """One row per loop of the design ``d`` (the deployed one for a design
    without damping rows)."""
    r, N = d.reference, d.settings["period"]
    loops = d.damping or [
        dict(filters="none", kept=True, controller=d.controller, e_max=d.predicted["e_max"])
    ]
    if not d.damping:
        rows = d.robustness()
        loops[0]["worst_e_max"] = max(x["e_max"] for x in rows)
    out = []
    for loop in loops:
        c = loop["controller"]
        if c is None:
            continue
        nominal = true_e_max(stage, c, r, N)
        worst = max(true_e_max(moved(stage, kf, kd), c, r, N) for kf, kd in VERTICES)
        out.append(
            dict(
                design=design_name,
                filters=loop["filters"],
                kept=loop["kept"],
                pred=loop["e_max"],
                pred_worst=loop["worst_e_max"],
                nominal=nominal,
                worst=worst,
                wall=wall,
            )
        )
    return out


def run(names) -> None:
    print(f"load average {os.getloadavg()[0]:.2f} on {os.cpu_count()} cores")
    head = (
        "| stage | deployed | scan Hz | design | filters | kept | pred nominal % | "
        "pred worst % | true nominal % | true worst % | x nominal | design s |"
    )
    print(head)
    print("|" + "---|" * (head.count("|") - 1))
    for name in names:
        stage = STAGES[name]()
        ex = hystcomp.excitation(stage.dt, *stage.input_range)
        y = stage.record(ex.u, seed=1)
        for ff in (False, True):
            for design_name, kw in (("nominal", {}), ("damping=True", {"damping": True})):
                t0 = time.perf_counter()
                d = hystcomp.design(ex.u, y, stage.dt, 25.0, feedforward=ff, **kw)
                wall = time.perf_counter() - t0
                t0 = time.perf_counter()
                d100 = d.retarget(100.0)
                wall100 = time.perf_counter() - t0
                for hz, di, w in ((25, d, wall), (100, d100, wall100)):
                    for row in rows_of(stage, di, design_name, w):
                        ratio = row["worst"] / row["nominal"]
                        print(
                            f"| {name} | {di.name} | {hz} | {row['design']} | {row['filters']} | "
                            f"{'yes' if row['kept'] else ''} | {row['pred']:.3f} | "
                            f"{row['pred_worst']:.4g} | {row['nominal']:.3f} | "
                            f"{row['worst']:.4g} | {ratio:.3g} | {row['wall']:.1f} |",
                            flush=True,
                        )


def run_seeds(names, seeds) -> None:
    table_head(
        "| stage | seed | H | 25 Hz pred % | 25 Hz true % | 25 Hz true worst % | "
        "100 Hz pred % | 100 Hz true % | 100 Hz true worst % |"
    )
    for name in names:
        for seed in seeds:
            stage, d = recommended(name, seed)
            row = f"| {name} | {seed} | {d.H_method} |"
            for di in (d, d.retarget(100.0)):
                r, N = di.reference, di.settings["period"]
                c = di.controller
                worst = max(true_e_max(moved(stage, kf, kd), c, r, N) for kf, kd in VERTICES)
                row += f" {di.predicted['e_max']:.3f} | {true_e_max(stage, c, r, N):.3f} |"
                row += f" {worst:.3f} |"
            print(row, flush=True)


def main(argv=None) -> None:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--stages", nargs="+", choices=sorted(STAGES), default=sorted(STAGES))
    p.add_argument("--seeds", nargs="+", type=int, help="the recommended design on each seed")
    args = p.parse_args(argv)
    if args.seeds:
        run_seeds(args.stages, args.seeds)
    else:
        run(args.stages)


if __name__ == "__main__":
    main()
