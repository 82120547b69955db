"""``Design.learn`` on the true simulated stages: the recommended design
(``feedforward=True, damping=True``, PID+RC+FF) at 25 Hz and retargeted to
100 Hz, its feedforward learnt in trials on the true stage (its Bouc-Wen H,
creep and modes, not the design's identified model), up to the model's band
(the default) and up to the Nyquist frequency. Beside the design's controller
(nominal, and its worst with every mode moved to the vertices of
``benchmarks/damping.py``): the learnt controller on the stage it learnt on,
the same controller once the modes have moved (the worst vertex: the stage
drifts after commissioning), and the worst of learning again on each moved
stage.

Run: ``OPENBLAS_NUM_THREADS=1 python benchmarks/learn.py [--stages NAME ...]
[--seed 1] [--trials 6]``.

Each trial runs the controller from rest over the design's scan with fresh
sensor noise (5 nm lightly damped, 3 nm off-axis), stepped in the core; e_max is
over the last period, percent of the scan range; a learnt figure is the kept
controller played once more (``confirmed_e_max``). ``slew x`` is the largest
command step over the last period with the learnt controller over that with
the design's (noise-free, on the same stage): what the learnt harmonics ask of
the amplifier.
"""

from __future__ import annotations

import argparse
import sys
import time
from pathlib import Path

import numpy as np

import hystcomp

sys.path.insert(0, str(Path(__file__).resolve().parent))
from damping import STAGES, VERTICES, moved, recommended, table_head, true_e_max  # noqa: E402  (the stages and vertices, beside this file)


def trial_on(stage, seed: int = 7):
    """A trial callback on ``stage``: the controller and the true plant stepped
    in the core, fresh sensor noise each trial, the measured output."""
    plant = hystcomp.Cascade(stage.H, stage.linear)
    rng = np.random.default_rng(seed)

    def trial(controller, reference):
        res = controller.simulate(
            plant, reference, rng.normal(0.0, stage.noise_rms, reference.size)
        )
        return res.y + res.noise

    return trial


def command_slew(controller, stage, d) -> float:
    """The largest command step over the last period of ``d``'s scan."""
    u = controller.simulate(hystcomp.Cascade(stage.H, stage.linear), d.reference).u
    return float(np.abs(np.diff(u[-d.settings["period"] - 1 :])).max())


def run(names, seed: int, trials: int) -> None:
    table_head(
        "| stage | scan Hz | band | design: nominal % | design: modes moved % | "
        "learnt: nominal % | learnt, then modes moved % | learnt on the moved stage % | "
        "harmonics learnt | slew x | e_max by trial (nominal) % | s |"
    )
    for name in names:
        stage, d = recommended(name, seed)
        for hz, di in ((25, d), (100, d.retarget(100.0))):
            r, N = di.reference, di.settings["period"]
            stages = [moved(stage, kf, kd) for kf, kd in VERTICES]
            design_worst = max(true_e_max(s, di.controller, r, N) for s in stages)
            for band, band_hz in (("model's", None), ("Nyquist", 0.5 / di.controller.dt)):
                t0 = time.perf_counter()
                L = di.learn(trial_on(stage), trials=trials, band_hz=band_hz)
                wall = time.perf_counter() - t0
                drift = max(true_e_max(s, L.controller, r, N) for s in stages)
                there = max(
                    di.learn(trial_on(s), trials=trials, band_hz=band_hz).confirmed_e_max
                    for s in stages
                )
                slew = command_slew(L.controller, stage, di) / command_slew(
                    di.controller, stage, di
                )
                by_trial = ", ".join(f"{e:.3g}" for e in L.e_max)
                print(
                    f"| {name} | {hz} | {band} ({L.band_harmonics}) | {L.e_max[0]:.3f} | "
                    f"{design_worst:.3f} | {L.confirmed_e_max:.3f} | {drift:.3f} | {there:.3f} | "
                    f"{L.frequency_hz.size} | {slew:.2f} | {by_trial} | {wall:.1f} |",
                    flush=True,
                )


def main(argv=None) -> None:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--stages", nargs="+", choices=sorted(STAGES), default=sorted(STAGES))
    p.add_argument("--seed", type=int, default=1, help="the recording's noise seed")
    p.add_argument("--trials", type=int, default=6, help="learning trials after the probe")
    args = p.parse_args(argv)
    run(args.stages, args.seed, args.trials)


if __name__ == "__main__":
    main()
