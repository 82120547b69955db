"""The MIMO identification on the simulated coupled stage: the NRMSE table of the
linear part, the Hammerstein and the LFR models at its three levels and the wall
time of ``identify.fit_mimo``.

Run: ``OPENBLAS_NUM_THREADS=1 python benchmarks/mimo_identify.py`` (``--quick`` for one
realisation per level). It records, per level of ``stages.COUPLED_LEVELS``, two
realisations of three orthogonal multisine experiments (four periods of 4096
samples, 16 384 samples at 6.4 kHz) for training and one more for test; fits one
linear model on the 18 training experiments of all levels and one per level; and
prints each model's NRMSE (RMSE over the std of each output, averaged over the
outputs, percent, after the first period) on every level's test realisation,
with the noise floor and the time each fit took; then one Hammerstein and one
LFR model on all the training experiments, scored likewise. Then the stage's own
nonlinearity, from noise-free FRFs at the lowest and the highest level (lines
0.39 Hz apart): each mode's resonance peak (of the summed magnitudes, smoothed
over five lines) and how much lower it is at the top level, and the rise of the
low-frequency gain (lines below 50 Hz).
"""

from __future__ import annotations

import argparse
import time

import numpy as np

from hystcomp.commissioning import mimo_multisine
from hystcomp.identify import fit_mimo
from hystcomp.stages import COUPLED_LEVELS, COUPLED_MODES, coupled_stage

PERIOD = 4096


def record(stage, level: float, realisations: int, seed: int) -> list:
    """``realisations`` x 3 experiments at ``level`` V rms, measured with noise."""
    ex = mimo_multisine(
        stage.dt, -100, 100, stage.inputs, realisations=realisations, periods=4,
        period=PERIOD, rms=level, seed=seed,
    )  # fmt: skip
    return [(u, stage.record(u, seed=1000 * seed + k)) for k, u in enumerate(ex.experiments)]


def nrmse(fit, experiments) -> float:
    """Mean over experiments and outputs of RMSE / std, percent, after one period."""
    out = []
    for u, y in experiments:
        r = (fit.predict(u) - y)[PERIOD:]
        out.append(np.mean(np.sqrt(np.mean(r**2, axis=0)) / np.std(y[PERIOD:], axis=0)))
    return 100 * float(np.mean(out))


def softening(stage) -> None:
    """Print each mode's peak at the lowest and highest level and the gain rise."""
    frfs = []
    for level in (COUPLED_LEVELS[0], COUPLED_LEVELS[-1]):
        ex = mimo_multisine(stage.dt, -100, 100, 3, realisations=1, periods=2, period=16384,
                            rms=level, seed=3)  # fmt: skip
        exps = [(u, stage.simulate(u)) for u in ex.experiments]
        frfs.append(fit_mimo(exps, stage.dt, order=2, refine=False, transient=0).frf)
    f = frfs[0].f
    low = [np.abs(F.G[f < 50]).mean(axis=0) for F in frfs]
    rise = 100 * (low[1] / low[0] - 1)
    print(f"low-frequency gain, top level over lowest: +{rise.min():.1f} to +{rise.max():.1f} %")
    print("mode Hz  peak at lowest  at top  lower by %")
    for f_n, *_ in COUPLED_MODES:
        band = (f > 0.97 * f_n) & (f < 1.03 * f_n)
        peaks = []
        for F in frfs:
            mag = np.convolve(np.abs(F.G[band]).sum(axis=(1, 2)), np.ones(5) / 5, mode="same")
            peaks.append(f[band][np.argmax(mag)])
        lower = 100 * (1 - peaks[1] / peaks[0])
        print(f"{f_n:7.0f}  {peaks[0]:14.2f}  {peaks[1]:6.2f}  {lower:10.2f}")


def main(argv=None) -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--quick", action="store_true", help="one training realisation a level")
    args = parser.parse_args(argv)
    stage = coupled_stage()
    reps = 1 if args.quick else 2
    train = {lv: record(stage, lv, reps, 10 + i) for i, lv in enumerate(COUPLED_LEVELS)}
    test = {lv: record(stage, lv, 1, 50 + i) for i, lv in enumerate(COUPLED_LEVELS)}
    every = [x for lv in COUPLED_LEVELS for x in train[lv]]
    start = time.perf_counter()
    one = fit_mimo(every, stage.dt, validation="lines" if args.quick else None)
    took = time.perf_counter() - start
    print(f"one linear model, {len(every)} experiments of {every[0][0].shape[0]} samples: ")
    print(f"order {one.order}, {took:.1f} s")
    print("level V rms  one model %  own model %  own order  own fit s  noise floor %")
    for lv in COUPLED_LEVELS:
        start = time.perf_counter()
        own = fit_mimo(train[lv], stage.dt, validation="lines" if args.quick else None)
        t_own = time.perf_counter() - start
        floor = float(np.mean(own.noise_nrmse))
        print(
            f"{lv:11.1f}  {nrmse(one, test[lv]):11.2f}  {nrmse(own, test[lv]):11.2f}  "
            f"{own.order:9d}  {t_own:9.1f}  {floor:13.3f}"
        )
    nonlinear(stage, every, test, args.quick)
    softening(coupled_stage(noise_rms=0.0))


def nonlinear(stage, every, test, quick: bool) -> None:
    """Print the Hammerstein and LFR models' NRMSE on every level's test
    realisation, each one model fitted on all the levels' training experiments,
    with its time and its rounds' training errors."""
    validation = "lines" if quick else None
    rows = {}
    for form in ("hammerstein", "lfr"):
        start = time.perf_counter()
        fit = fit_mimo(every, stage.dt, model=form, validation=validation)
        took = time.perf_counter() - start
        rows[form] = [nrmse(fit, test[lv]) for lv in COUPLED_LEVELS]
        rounds = " ".join(f"{r['nrmse']:.2f}" for r in fit.info["iterations"])
        print(
            f"{form}: one model, all levels, {took:.1f} s (nonlinear part "
            f"{fit.info['nonlinear_time_s']:.1f} s; training NRMSE % by round: {rounds})"
        )
    print("level V rms  hammerstein %  lfr %")
    for i, lv in enumerate(COUPLED_LEVELS):
        print(f"{lv:11.1f}  {rows['hammerstein'][i]:13.2f}  {rows['lfr'][i]:5.2f}")


if __name__ == "__main__":
    main()
