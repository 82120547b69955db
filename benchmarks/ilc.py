"""Iterative-control benchmark: 100 iterations on a 10,000-sample
trajectory on the built-in Preisach stage (L = 100), every trial's
initialisation included. Target: under 0.5 s.

Run: ``python benchmarks/ilc.py``. Prints a table: wall time of the ILC run,
samples simulated per second, and the ratio against a baseline measured in the
same run (the same number of samples through ``Preisach.simulate`` alone, one
call per trial, initialisation replayed) so that the ILC's own overhead shows.
"""

from __future__ import annotations

import _timing
import numpy as np

import hystcomp as hc
from hystcomp import stages, studies


def best_of(f, repeat=5):
    return _timing.best_of(f, repeat)


def main() -> None:
    stage = stages.iterative_stage(seed=0)
    v_d = studies.desired_trajectories()["sine"]
    iterations = 100
    ctl = hc.IterativeControl(studies._iterative.RHO)

    def ilc():
        s = stages.iterative_stage(seed=0)
        ctl.run(s, v_d, iterations, progress=False)

    init = stage.initialization
    H = stage.hysteresis
    u = np.concatenate([init, np.linspace(0, 4, v_d.size)])

    def baseline():
        for _ in range(iterations + 1):
            H.simulate(u)

    t_ilc = best_of(ilc)
    t_base = best_of(baseline)
    trials = iterations + 1
    samples = trials * (v_d.size + init.size)
    print("| case | trials | samples/trial | time [s] | Msamples/s | ratio to baseline |")
    print("|---|---|---|---|---|---|")
    print(
        f"| Preisach.simulate, init replayed (baseline) | {trials} | {v_d.size + init.size} "
        f"| {t_base:.3f} | {samples / t_base / 1e6:.1f} | 1.00 |"
    )
    print(
        f"| IterativeControl.run on iterative_stage (noise, true error) | {trials} | "
        f"{v_d.size} (+ cached init) | {t_ilc:.3f} | {trials * v_d.size / t_ilc / 1e6:.1f} "
        f"| {t_ilc / t_base:.2f} |"
    )
    print(f"\ntarget: 100 iterations in < 0.5 s -> {'met' if t_ilc < 0.5 else 'NOT met'}")


if __name__ == "__main__":
    main()
