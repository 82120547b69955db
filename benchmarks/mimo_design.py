"""The multi-axis design on the simulated coupled stage, measured on the stage
itself: the decoupled design against three single-axis designs of the same
recordings, at 25 and 100 Hz.

Run: ``OPENBLAS_NUM_THREADS=1 python benchmarks/mimo_design.py``. It records
two realisations of three orthogonal multisine experiments at 11 V rms (three
periods of 4096 samples at 6.4 kHz), fits the Hammerstein model and the LFR
(the check), then per scan frequency designs four controllers with
:func:`hystcomp.commissioning.design_mimo`: decoupled or not (``decouple``), and
the feedforward learnt on the fitted model only or on the stage (``stage=``,
ten rounds of playing the command and reading the sensors). Each deployed
controller then runs in closed loop around the stage, stepped sample by sample
with its sensor noise, for at least 20 periods and 0.5 s; the table gives the
e_max of the last period (the worst axis, percent of its span), the design's
own figure for it and the design's wall time.
"""

from __future__ import annotations

import math
import time

import numpy as np

from hystcomp.commissioning import design_mimo, mimo_multisine, run_mimo_scan
from hystcomp.identify import fit_mimo
from hystcomp.stages import coupled_stage


def on_true_stage(design, stage) -> float:
    """e_max (%) of the last period of ``design``'s controller around ``stage``."""
    N = design.settings["period"]
    reps = max(20, math.ceil(0.5 / (N * stage.dt)))
    r = np.tile(design.reference, (reps, 1))
    noise = np.random.default_rng(77).normal(0.0, stage.noise_rms, r.shape)
    y, _ = run_mimo_scan(design.controller, stage.stepper(), r, noise=noise)
    e = (r - y)[-N:]
    return float(np.max(100 * np.abs(e).max(axis=0) / np.ptp(r[-N:], axis=0)))


def main() -> None:
    stage = coupled_stage()
    ex = mimo_multisine(stage.dt, -100, 100, 3, realisations=2, periods=3, rms=11.0, seed=5)
    exps = [(u, stage.record(u, seed=k)) for k, u in enumerate(ex.experiments)]
    t = time.perf_counter()
    fit = fit_mimo(exps, stage.dt, model="hammerstein", feedthrough=False)
    t_fit = time.perf_counter() - t
    t = time.perf_counter()
    lfr = fit_mimo(exps, stage.dt, model="lfr", feedthrough=False)
    t_lfr = time.perf_counter() - t
    print(f"Hammerstein fit {t_fit:.1f} s, LFR (the check) {t_lfr:.1f} s")
    seeds = iter(range(10**6))

    def on_stage(u):
        return stage.record(u, seed=next(seeds))

    print("scan Hz | design | feedforward learnt on | e_max % on the stage | design's figure % | s")
    for f in (25.0, 100.0):
        for decouple in (True, False):
            for where, st in (("model", None), ("stage", on_stage)):
                t = time.perf_counter()
                d = design_mimo(exps, f, fit=fit, check=lfr, decouple=decouple, stage=st)
                wall = time.perf_counter() - t
                row = d.table[-1]
                label = "decoupled" if decouple else "3 single-axis"
                print(
                    f"{f:5.0f} | {label} | {where} | {on_true_stage(d, stage):.3f} | "
                    f"{row['e_max']:.3f} ({row['controller']}, {row['source']}) | {wall:.1f}"
                )


if __name__ == "__main__":
    main()
