"""Print the identification figures of docs/identification.md.

    python -m hystcomp.identify [AYE2018_DIR]

Synthetic checks (Shan & Leang's P-I model) always; the real aye2018 recordings when
their folder is given, or found at ../shared/data/aye2018 (from the working
directory or the source tree) or in $HYSTCOMP_AYE2018.
"""

from __future__ import annotations

import os
import sys
import time
from pathlib import Path

import numpy as np
from scipy import signal

import hystcomp

from ..stages import SHAN_LEANG_PI, iterative_stage, repetitive_stage, shan_leang_hysteresis
from . import (
    errors,
    fit_bouc_wen,
    fit_duhem,
    fit_dynamics,
    fit_inverse_play,
    fit_modified_pi,
    fit_modified_pi_creep,
    fit_pi,
    fit_preisach,
    load_recording,
)

# the paper's parameters that the fit estimates (k is fixed at 1)
PAPER = {k: SHAN_LEANG_PI[k] for k in ("g0", "g1", "lam", "delta", "rho")}


def _triangle(t):
    return 2 / np.pi * np.arcsin(np.sin(2 * np.pi * t))


def _row(name, fit, extra=""):
    val = (
        f"{fit.val_e_max:7.3f} {fit.val_e_rms:7.3f}"
        if fit.val_e_max is not None
        else f"{'-':>7} {'-':>7}"
    )
    print(
        f"| {name:<38} | {fit.e_max:7.3f} {fit.e_rms:7.3f} | {val} "
        f"| {fit.delay:>5} | {fit.warmup:>6} | {extra}"
    )


def _test_row(name, fit, v):
    """A row validated on another recording ``v``, with its mean error and the
    errors without it."""
    m = fit.info["validation_mean_error"]
    w = fit.info["validation_warmup"]
    em, er = errors(fit.predict(v.u)[w:] - m, v.y[w:])
    _row(name, fit, f"mean error {m:+.3f}; without it {em:.3f} / {er:.3f}")


CREEP_ROW = "modified P-I n=8 m=3 + creep from rest"
"""The row of the modified P-I with creep (the stage rests at 0 V before each run)."""

# the differential models' fits, with their default options
_DIFFERENTIAL = (
    ("Bouc-Wen (invertible)", fit_bouc_wen),
    ("Duhem classical (invertible)", fit_duhem),
)


def _inverse_play_rows(r, validation):
    """Rows for the direct inverse-play fits of ``r``, each with the exact inverse
    of its forward P-I fit below it."""
    for form in ("exponential", "free"):
        fit = fit_inverse_play(r.u, r.y, n=8, form=form, validation=validation)
        ex = fit.info["comparison"]["exact_inverse"]
        _row(f"inverse-play {form} n=8 (direct)", fit)
        print(
            f"| {'  exact inverse of the P-I fit':<38} | {ex['e_max']:7.3f} {ex['e_rms']:7.3f} "
            f"| {ex['val_e_max']:7.3f} {ex['val_e_rms']:7.3f} |       |        |"
        )


def _header():
    print(f"| {'model':<38} | train e_max e_rms | valid e_max e_rms | delay | warmup | notes")
    print(f"|{'-' * 40}|{'-' * 19}|{'-' * 19}|{'-' * 7}|{'-' * 8}|------")


def synthetic() -> None:
    H = shan_leang_hysteresis()
    fs = 1000
    t = np.arange(0, 9, 1 / fs)
    u = np.where(t < 7, 2.0, 2.0 * (9 - t) / 2) * _triangle(t)
    y = H.simulate(u)
    fit = fit_pi(u, y, n=8, offset=False, warmup=0, delay=0)
    print("Shan & Leang IV-B parameters from noise-free data (k fixed at 1):")
    for k, v in PAPER.items():
        print(f"  {k:<6} true {v:+.6f}  fitted {fit.info['params'][k]:+.6f}")
    print()
    print("Synthetic: Shan & Leang model, 1 Hz triangle 0..2 V at 1 kHz, 10 s, 0.1 % rms noise,")
    print("last 30 % validation; and the same record starting mid-loop with a 2-sample lag:")
    _header()
    t = np.arange(0, 10, 1e-3)
    u = 1.0 + _triangle(t)
    rng = np.random.default_rng(3)
    y = H.simulate(u)
    y = y + 0.001 * np.ptp(y) * rng.standard_normal(y.size)
    y_lag = np.concatenate([np.full(2, y[0]), y[:-2]])
    for form, n in (("exponential", 8), ("free", 8), ("free", 16)):
        _row(f"P-I {form} n={n}", fit_pi(u, y, n=n, form=form, validation=0.3))
        _row(
            "  mid-loop start + 2-sample lag",
            fit_pi(u[1300:], y_lag[1300:], n=n, form=form, validation=0.3),
        )
    print()
    stages()
    print()
    print("G(z) = (0.1 z^-1 + 0.05 z^-2) / (1 - 1.5 z^-1 + 0.7 z^-2), white-noise input,")
    print("6000 samples, output noise 2 % of the output's std:")
    num, den = [0.0, 0.1, 0.05], [1.0, -1.5, 0.7]
    rng2 = np.random.default_rng(0)
    uu = rng2.standard_normal(6000)
    yy = signal.lfilter(num, den, uu)
    yy = yy + 0.02 * np.std(yy) * rng2.standard_normal(yy.size)
    for method in ("arx", "oe"):
        f = fit_dynamics(uu, yy, dt=1e-4, order=2, method=method, validation=0.3)
        b = ", ".join(f"{x:+.4f}" for x in f.info["num"][1:])
        a = ", ".join(f"{x:+.4f}" for x in f.info["den"][1:])
        print(f"  {method:<3}  b = [{b}]  a = [{a}]  val e_rms {f.val_e_rms:.3f} %")
    print()
    print("Speed, 100,000 samples (sine, 0.1 % noise, delay scan 0..5 included):")
    t = np.arange(100_000) / 10_000
    u = 2 * np.sin(2 * np.pi * t)
    y = H.simulate(u)
    y = y + 0.001 * np.ptp(y) * rng.standard_normal(y.size)
    for form in ("exponential", "free"):
        t0 = time.perf_counter()
        fit_pi(u, y, form=form)
        print(f"  fit_pi form={form:<12} {time.perf_counter() - t0:6.2f} s")


def stages() -> None:
    st = repetitive_stage()
    t = np.arange(0, 6, st.dt)
    u = 2.0 * _triangle(t)
    y0 = st.simulate(u)
    y = st.record(u, seed=1, noise_rms=0.001 * np.ptp(y0))
    print("Built-in stage of Shan & Leang (P-I, then an 800 Hz flexure and one sample of")
    print("computation delay, 10 kHz): 1 Hz triangle +-2 V, 6 s, 0.1 % rms noise, last 30 %")
    print("validation (inverse-play: % of the input range):")
    _header()
    _row("P-I exponential n=8", fit_pi(u, y, validation=0.3))
    _row("P-I free n=16", fit_pi(u, y, n=16, form="free", validation=0.3))
    inv = fit_inverse_play(u, y, validation=0.3)
    d, nv = inv.info["alignment_delay"], inv.info["validation_samples"]
    em, er = errors(inv.predict(y0[d:])[-nv:], u[: u.size - d][-nv:])
    _row("inverse-play exponential n=8", inv, f"from the noise-free output: {em:.3f} / {er:.3f}")
    H = fit_pi(u, y, validation=0.3).model
    rng = np.random.default_rng(5)
    ur = np.repeat(rng.uniform(-2, 2, 4000), 5)
    yr = st.record(ur, seed=2, noise_rms=0.01)
    G = fit_dynamics(H.simulate(ur), yr, st.dt, order=(2, 2), nk=2, method="oe").model
    ts = np.arange(0, 0.1, st.dt)
    us = 1.5 * np.sin(2 * np.pi * 100 * ts)
    em, er = errors(hystcomp.Cascade(H, G).simulate(us), st.simulate(us))
    print("  cascade H then G (G by output error from random steps), 100 Hz sine 1.5 V:")
    print(f"  e_max {em:.3f} %, e_rms {er:.3f} %")
    print()
    Hp = iterative_stage(noise_rms=0).hysteresis
    k = np.arange(25 * 160)
    u = 5 * (1 - k / k.size) * np.sin(2 * np.pi * k / 160)
    y = Hp.simulate(u)
    y = y + 0.001 * np.ptp(y) * np.random.default_rng(0).standard_normal(y.size)
    t = np.arange(4000) / 2000
    u2 = 3.5 * np.sin(2 * np.pi * 1.3 * t) + 1.0 * np.sin(2 * np.pi * 3.1 * t)
    print("Built-in Preisach stage of Leang & Devasia (L = 100, +-5 V): decaying sinusoid, 0.1 %")
    print("noise; validation on a noise-free two-tone record:")
    _header()
    for levels in (16, 20):
        fit = fit_preisach(u, y, levels=levels, u_min=-5, u_max=5, validation=(u2, Hp.simulate(u2)))
        _row(f"Preisach cell L={levels}", fit)


def _find_data(arg: str | None) -> Path | None:
    cands = []
    if arg:
        cands.append(Path(arg))
    if os.environ.get("HYSTCOMP_AYE2018"):
        cands.append(Path(os.environ["HYSTCOMP_AYE2018"]))
    here = Path(__file__).resolve()
    cands += [
        Path.cwd().parent / "shared/data/aye2018",
        here.parents[3].parent / "shared/data/aye2018",
    ]
    for c in cands:
        if (c / "Model_Vi_Do.dat").is_file():
            return c
    return None


def real(folder: Path) -> None:
    r = load_recording(folder / "Model_Vi_Do.dat", u=0, y=4, dt=1 / 200)
    v = load_recording(folder / "Test_Vi_Do_Di.dat", u=0, y=4, dt=1 / 200)
    print(f"aye2018 Model_Vi_Do.dat ({len(r)} samples, 200 Hz): first half fit, second half")
    print("validation; errors in % of the output range (inverse-play: of the input range):")
    _header()
    for form in ("exponential", "free"):
        for n in (8, 16):
            for det in (None, "linear"):
                fit = fit_pi(r.u, r.y, n=n, form=form, validation=0.5, detrend=det)
                _row(f"P-I {form} n={n}" + (" detrend" if det else ""), fit)
    for n, m in ((8, 3), (16, 3), (8, 6)):
        _row(f"modified P-I n={n} m={m}", fit_modified_pi(r.u, r.y, n=n, m=m, validation=0.5))
    _row(CREEP_ROW, fit_modified_pi_creep(r.u, r.y, r.dt, validation=0.5))
    _inverse_play_rows(r, 0.5)
    if hasattr(hystcomp, "Preisach"):
        for levels, smooth in ((8, 0.0), (16, 0.0), (16, 1e-3), (24, 1e-3)):
            fit = fit_preisach(r.u, r.y, levels=levels, validation=0.5, smooth=smooth)
            _row(f"Preisach cell L={levels} smooth={smooth:g}", fit)
    else:
        print("| Preisach: not in this build of hystcomp")
    for name, fitter in _DIFFERENTIAL:
        _row(name, fitter(r.u, r.y, validation=0.5))
    print()
    print(f"Fit on all of Model_Vi_Do.dat, validated on Test_Vi_Do_Di.dat ({len(v)} samples):")
    _header()
    for form in ("exponential", "free"):
        _test_row(f"P-I {form} n=8", fit_pi(r.u, r.y, n=8, form=form, validation=(v.u, v.y)), v)
    fit = fit_modified_pi(r.u, r.y, n=8, m=3, validation=(v.u, v.y))
    _test_row("modified P-I n=8 m=3", fit, v)
    _test_row(CREEP_ROW, fit_modified_pi_creep(r.u, r.y, r.dt, validation=(v.u, v.y)), v)
    _inverse_play_rows(r, (v.u, v.y))
    if hasattr(hystcomp, "Preisach"):
        _test_row("Preisach cell L=16", fit_preisach(r.u, r.y, levels=16, validation=(v.u, v.y)), v)
    for name, fitter in _DIFFERENTIAL:
        _test_row(name, fitter(r.u, r.y, validation=(v.u, v.y)), v)


def main(argv: list[str] | None = None) -> int:
    argv = sys.argv[1:] if argv is None else argv
    synthetic()
    print()
    folder = _find_data(argv[0] if argv else None)
    if folder is None:
        print("aye2018 recordings not found; pass their folder as the argument")
        return 0
    real(folder)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
