"""``hystcomp demo``: both papers' studies end to end on the built-in stages,
written as a report (report.html and report.md with PNG figures) that puts this
run's numbers beside the papers'."""

from __future__ import annotations

import sys
import time
from pathlib import Path

import numpy as np

from . import __version__, identify, studies
from ._report import Report
from ._signals import triangle
from .control import CONTROLLERS, Cascade
from .stages import SHAN_LEANG_PI, repetitive_stage
from .studies import TABLE_I

PAPER_ILC = {"e_max": 0.22, "e_rms": 0.08, "iterations": 70}
"""Leang & Devasia section VI: after 70 iterations, e_max 0.22 %, e_rms 0.08 % of range."""


VALIDATION_AMPLITUDE_V = 1.6
"""The input amplitude of the cascade's validation scans, volts: about +-4 um, Shan
& Leang's validation range."""


class _Progress:
    """One line per step on stderr, with its time (silent when ``quiet``)."""

    def __init__(self, steps: int, quiet: bool):
        self.steps, self.quiet, self.k = steps, quiet, 0
        self.t0 = self.t = time.perf_counter()

    def __call__(self, what: str) -> None:
        now = time.perf_counter()
        if self.k and not self.quiet:
            print(f"  done in {now - self.t:.1f} s", file=sys.stderr)
        self.k += 1
        self.t = now
        if not self.quiet and what:
            print(f"[{self.k}/{self.steps}] {what} ...", file=sys.stderr, flush=True)

    def total(self) -> float:
        return time.perf_counter() - self.t0


def decaying_triangle(
    dt: float, cycles: int = 7, decay: int = 2, amplitude: float = 2.0, frequency: float = 1.0
) -> np.ndarray:
    """Shan & Leang section IV-B's excitation: a 1 Hz triangle of 2 V amplitude for
    seven cycles, then decreasing to zero over two cycles (starting at 0)."""
    n = int(round((cycles + decay) / (frequency * dt)))
    t = np.arange(n) * dt
    tri = (2 / np.pi) * np.arcsin(np.sin(2 * np.pi * frequency * t))
    env = np.clip((cycles + decay - frequency * t) / decay, 0.0, 1.0)
    return amplitude * tri * env


def _plt():
    import matplotlib  # deferred: matplotlib is optional

    matplotlib.use("Agg", force=True)
    import matplotlib.pyplot as plt  # deferred: after choosing the backend

    return plt


def _identify(report: Report, quick: bool, seed: int) -> dict:
    """Identify H (P-I, Shan & Leang IV-B) and G from simulated recordings; validate
    the cascade at 1, 10, 25 Hz triangles and a 100 Hz sine (Fig. 7)."""
    plt = _plt()
    stage = repetitive_stage(noise_rms=0.005)
    fit_h, fit_g, rec = _fit_cascade(stage, quick, seed)
    _report_hysteresis_fit(report, plt, fit_h, rec, stage.dt)
    rows = _validate_cascade(report, plt, stage, Cascade(fit_h.model, fit_g.model), seed)
    lin_err = _compensated_hysteresis(report, plt, stage, fit_h.model)
    return {"fit_h": fit_h, "fit_g": fit_g, "validation": rows, "compensated": lin_err}


def _fit_cascade(stage, quick: bool, seed: int):
    """The P-I fit of H and the ARX fit of G from the stage's simulated recordings;
    the hysteresis recording ``(u, y, K, dec)``: input, output, G's static gain and
    the decimation of the fit."""
    dt = stage.dt
    # Hysteresis: the slow decaying triangle, recorded at 10 kHz and fitted at 1 kHz
    # (G is flat there). The static gain of G is divided out so that the fitted
    # parameters read in the paper's units.
    dec = 10
    u_id = decaying_triangle(dt)
    y_id = stage.record(u_id, seed=seed)
    K = float(stage.G.dcgain())
    fit_h = identify.fit_pi(
        u_id[::dec], y_id[::dec] / K, n=8, form="exponential", offset=False, delay=0, warmup=0
    )
    H = fit_h.model
    # Dynamics: a random multisine-like excitation around mid-range, through the
    # fitted H (so G is identified for the cascade of Fig. 2(a)).
    rng = np.random.default_rng(seed + 1)
    n_dyn = 4000 if quick else 20000
    u_dyn = np.clip(np.cumsum(rng.normal(0, 0.05, n_dyn)), -1.8, 1.8)
    u_dyn = u_dyn + 0.3 * rng.standard_normal(n_dyn)
    y_dyn = stage.record(u_dyn, seed=seed + 2)
    fit_g = identify.fit_dynamics(H.simulate(u_dyn), y_dyn, dt, order=(3, 3), method="arx")
    return fit_h, fit_g, (u_id, y_id, K, dec)


def _report_hysteresis_fit(report: Report, plt, fit_h, rec, dt: float) -> None:
    """The identification's text, the fitted parameters beside the paper's and
    Fig. 6 (recorded against modelled loops)."""
    u_id, y_id, K, dec = rec
    p = fit_h.info.get("params", {})
    paper = {k: SHAN_LEANG_PI[k] for k in ("g0", "g1", "lam", "delta", "rho", "k")}
    report.heading("1. Identification of the P-I model and the cascade (Shan & Leang, IV-B)")
    report.paragraph(
        "A simulated recording of the repetitive-control stage (Shan & Leang's P-I model, a chosen "
        "800 Hz flexure, 0.005 um rms sensor noise) under the paper's excitation — a 1 Hz "
        "triangle of 2 V amplitude for seven cycles, then decreasing to zero over two — is "
        "fitted by nonlinear least squares (scipy.optimize.least_squares, k = 1 fixed as in "
        f"the paper). Fit error: e_max {fit_h.e_max:.2f} %, e_rms {fit_h.e_rms:.2f} % of range "
        "(the paper: e_max below 2.5 %). G is then fitted (ARX, order 3) from a random "
        "excitation through the fitted H."
    )
    report.table(
        ["parameter", "this run", "Shan & Leang"],
        [[k, f"{float(p[k]):.4g}" if k in p else "", f"{v:.4g}"] for k, v in paper.items()],
        caption="Fitted exponential P-I parameters beside the paper's",
    )
    # Fig. 6: recorded vs model loops.
    fig, ax = plt.subplots(1, 2, figsize=(10, 3.6))
    t = np.arange(u_id.size) * dt
    pred = fit_h.predict(u_id[::dec]) * K
    ax[0].plot(t[::dec], y_id[::dec], lw=0.8, label="recorded")
    ax[0].plot(t[::dec], pred, "--", lw=0.8, label="P-I model")
    ax[0].set(xlabel="time (s)", ylabel="displacement (um)", title="decaying triangle")
    ax[0].legend()
    ax[1].plot(u_id[::dec], y_id[::dec], lw=0.6, label="recorded")
    ax[1].plot(u_id[::dec], pred, "--", lw=0.6, label="P-I model")
    ax[1].set(xlabel="input (V)", ylabel="displacement (um)", title="hysteresis loops")
    ax[1].legend()
    report.figure(
        fig, "fig6_hysteresis_loops", "Recorded vs P-I model hysteresis (Shan & Leang Fig. 6)"
    )


def _validate_cascade(report: Report, plt, stage, model, seed: int) -> list:
    """Fig. 7: the cascade model against the stage at 1, 10, 25 Hz triangles and a
    100 Hz sine; the table's rows."""
    dt = stage.dt
    rows, curves = [], []
    cases = [("triangle", 1.0), ("triangle", 10.0), ("triangle", 25.0), ("sine", 100.0)]
    amp_v = VALIDATION_AMPLITUDE_V
    for shape, f in cases:
        periods = 2 if f < 5 else 5
        if shape == "triangle":
            u = triangle(f, amp_v, dt, periods)
        else:
            tt = np.arange(int(round(periods / (f * dt)))) * dt
            u = amp_v * np.sin(2 * np.pi * f * tt)
        y = stage.record(u, seed=seed + 3)
        ym = model.simulate(u)
        last = slice(u.size - int(round(1 / (f * dt))), u.size)
        span = np.ptp(y[last])
        rows.append(
            [
                f"{f:g} Hz {shape}",
                100 * np.abs(y - ym)[last].max() / span,
                "< 2" if shape == "triangle" else "< 2.5",
            ]
        )
        curves.append((f"{f:g} Hz {shape}", np.arange(u.size) * dt, y, ym))
    report.table(
        ["scan", "e_max (% of range, last period)", "Shan & Leang Fig. 7"],
        rows,
        caption="Cascade model H + G against the (simulated) measurement",
    )
    fig, axs = plt.subplots(2, 4, figsize=(13, 5), sharex="col")
    for j, (name, tt, y, ym) in enumerate(curves):
        axs[0, j].plot(tt, y, lw=0.8, label="measured")
        axs[0, j].plot(tt, ym, "--", lw=0.8, label="model")
        axs[0, j].set_title(name)
        axs[1, j].plot(tt, 100 * (y - ym) / np.ptp(y), lw=0.6)
        axs[1, j].set_xlabel("time (s)")
    axs[0, 0].set_ylabel("displacement (um)")
    axs[1, 0].set_ylabel("error (% of range)")
    axs[0, 0].legend()
    report.figure(
        fig,
        "fig7_cascade_validation",
        "Cascade model validation at 1, 10, 25 Hz triangles and a 100 Hz sine "
        "(Shan & Leang Fig. 7)",
    )

    return rows


def _compensated_hysteresis(report: Report, plt, stage, H) -> float:
    """Fig. 8: the exact inverse of the fitted H and the hysteresis it leaves; the
    residual nonlinearity, percent of range."""
    amp_v = VALIDATION_AMPLITUDE_V
    Hinv = H.inverse()
    u_slow = triangle(1.0, amp_v, 1e-3, 2)
    v_des = H.simulate(u_slow)
    fig, ax = plt.subplots(1, 2, figsize=(10, 3.6))
    ax[0].plot(v_des, Hinv.simulate(v_des), lw=0.8)
    ax[0].set(
        xlabel="desired output (model units)",
        ylabel="input (V)",
        title="inverse model H^-1 (exact)",
    )
    stage_h = stage.H
    ax[1].plot(u_slow, stage_h.simulate(u_slow), "--", lw=0.8, label="without H^-1")
    ax[1].plot(u_slow, stage_h.simulate(Hinv.simulate(u_slow)), lw=0.8, label="with H^-1")
    ax[1].set(
        xlabel="desired (model units)",
        ylabel="output (model units)",
        title="compensated hysteresis",
    )
    ax[1].legend()
    report.figure(
        fig,
        "fig8_inverse_compensation",
        "The exact inverse of the fitted P-I model and the compensated loop (Shan & Leang Fig. 8)",
    )
    comp = stage_h.simulate(Hinv.simulate(u_slow))
    lin_err = 100 * np.abs(comp - u_slow).max() / np.ptp(u_slow)
    report.paragraph(
        f"With the fitted model's exact inverse in front of the stage's hysteresis, the "
        f"residual nonlinearity at 1 Hz is {lin_err:.2f} % of range (uncompensated loop "
        f"width: {100 * np.abs(stage_h.simulate(u_slow) - u_slow).max() / np.ptp(u_slow):.1f} "
        "% of range)."
    )
    return lin_err


def _repetitive(report: Report, quick: bool) -> dict:
    """Section 2, Shan & Leang's Table I, its convergence and stability, and
    section 3 (Fig. 10)."""
    plt = _plt()
    tab = studies.repetitive(duration=1.5 if quick else 3.0)
    report.heading("2. Repetitive control with the P-I inverse (Shan & Leang, Table I)")
    report.paragraph(
        "PID (the paper's gains on the stage's sensor), plug-in RC (k_rc = 1.5, m1 = 6, "
        "m2 = 0, Q cut-off 250 Hz) and the exact P-I inverse H^-1, tracking 8 um triangles "
        "at 10 kHz. Errors in percent of range over the last period; convergence time of "
        "the error envelope."
    )
    rows = []
    for c in CONTROLLERS:
        row = [c]
        for f in (5, 10, 25):
            r = tab.row(c, f)
            row += [r["e_max"], TABLE_I[c][f][0], r["e_rms"], TABLE_I[c][f][1]]
        rows.append(row)
    hdr = ["controller"]
    for f in (5, 10, 25):
        hdr += [f"{f} Hz e_max", "paper", f"{f} Hz e_rms", "paper"]
    report.table(hdr, rows, caption="Table I: this run beside Shan & Leang")
    conv = [[c, tab.row(c, 25)["converge_s"]] for c in ("PID+RC", "PID+RC+H^-1")]
    conv = [[c, "did not converge" if t is None else t] for c, t in conv]
    conv[0].append(0.35)
    conv[1].append(0.2)
    report.table(
        ["controller at 25 Hz", "convergence (s)", "Shan & Leang"],
        conv,
        caption="Convergence of the tracking error (Shan & Leang Fig. 11(c))",
    )
    v = tab.stability[25]
    report.paragraph(
        f"Stability (rc_stability): exact small-gain bound k_rc_max = {v.k_rc_max:.3f} "
        f"(binding at {v.binding_frequency:.1f} Hz); Theorem 1's bound "
        f"{v.k_rc_max_theorem1:.3g} (phase condition {'holds' if v.phase_ok else 'fails'} "
        f"on the grid); loop without RC {'stable' if v.stable_without_rc else 'UNSTABLE'}; "
        f"k_rc = 1.5 is {'inside' if v.ok else 'OUTSIDE'} the exact bound."
    )
    fig, axs = plt.subplots(3, 1, figsize=(10, 7), sharex=True)
    for ax, group in zip(
        axs, (("PID", "PID+H^-1"), ("PID", "PID+RC"), ("PID+RC", "PID+RC+H^-1")), strict=True
    ):
        for c in group:
            res = tab.loops[(c, 25)]
            ax.plot(res.t, 100 * res.e / res.range, lw=0.6, label=c)
        ax.set_ylabel("error (% of range)")
        ax.legend(loc="upper right")
    axs[-1].set_xlabel("time (s)")
    report.figure(
        fig,
        "fig11_tracking_error_25hz",
        "Tracking error at 25 Hz for the four controllers (Shan & Leang Fig. 11)",
    )
    st = _hysteresis_margin(report, plt, quick)
    return {"table": tab, "stability": st}


def _hysteresis_margin(report: Report, plt, quick: bool):
    """Section 3: the PID's margin with and without hysteresis (Fig. 10); the study."""
    st = studies.stability(duration=0.6 if quick else 1.0)
    report.heading("3. Hysteresis and the PID's margin (Shan & Leang, Fig. 10)")
    rows = [
        [k, "yes" if c["diverged"] else "no", c["first"], c["last"]] for k, c in st.cases.items()
    ]
    report.table(
        ["loop", "diverged", "e_max first 0.2 s (%)", "e_max last 0.2 s (%)"],
        rows,
        caption=f"PID with gain margin {st.margin:.2f} on G alone, 25 Hz triangle",
    )
    report.paragraph(
        f"Gain margin of this PID on G alone: {st.margin:.2f}. With H in the loop, the "
        f"describing-function margin (python-control's convention, H's first harmonic) falls "
        f"to {st.margin_with_hysteresis:.2f} for oscillations of "
        f"{st.amplitudes[st.df_margins.argmin()]:.1f} V at H's input: the margin is lost. With "
        "H^-1 in front the loop is G again, sample for sample. In the time simulation the "
        "hysteresis costs tracking accuracy but the loop does not diverge (docs/repetitive.md)."
    )
    fig, ax = plt.subplots(figsize=(10, 3.2))
    for k, c in st.cases.items():
        res = c["result"]
        ax.plot(res.t, 100 * res.e / np.ptp(res.r), lw=0.6, label=k)
    ax.set(xlabel="time (s)", ylabel="error (% of range)")
    ax.legend()
    report.figure(
        fig,
        "fig10_stability",
        "Low-margin PID with and without hysteresis and with H^-1 (Shan & Leang Fig. 10)",
    )
    return st


def _iterative(report: Report, quick: bool) -> dict:
    """Section 4, Leang & Devasia's iterative control on the Preisach stage."""
    plt = _plt()
    iters = 30 if quick else 100
    study = studies.iterative(
        iterations=iters,
        starts=("zero", "model"),
        paper_gain=not quick,
        decay_from=None if quick else 10,
    )
    report.heading("4. Iterative control of hysteresis (Leang & Devasia, section VI)")
    report.paragraph(
        "Leang & Devasia's iterative control u_{k+1} = u_k + rho (v_d - v_k) on the built-in "
        "Preisach stage (about 50 um range, about 12 % hysteresis, 0.08 % rms sensor "
        "noise), each trial initialised by the decaying sinusoid; a 25 um ramp and a 0.5 Hz "
        "sinusoid, from u_0 = 0 and from a model-based start (the inverse of a Preisach "
        "model fitted to one recorded trial). Measured errors include the sensor noise; "
        "true errors are noise-free."
    )
    _ilc_table(report, study, iters)
    _ilc_figures(report, plt, study)
    if study.hysteresis_percent is not None:
        report.paragraph(
            f"Hysteresis in v_d against the learned input: {study.hysteresis_percent:.2f} % of "
            "range (Leang & Devasia: 12.26 %)."
        )
    return {"study": study}


def _ilc_table(report: Report, study, iters: int) -> None:
    """The errors of every run after the paper's iteration count (or the last)."""
    k = min(PAPER_ILC["iterations"], iters - 1)
    rows = []
    for run in study.runs:
        rows.append(
            [
                run["trajectory"],
                run["u0"],
                run.get("gain", ""),
                run["e_max"][k],
                run["e_rms"][k],
                run["true_e_max"][k],
                run["true_e_rms"][k],
                PAPER_ILC["e_max"],
                PAPER_ILC["e_rms"],
            ]
        )
    report.table(
        [
            "trajectory",
            "u0",
            "gain",
            f"e_max @{k}",
            f"e_rms @{k}",
            "true e_max",
            "true e_rms",
            "paper e_max",
            "paper e_rms",
        ],
        rows,
        caption=f"Errors after {k} iterations (% of range); Leang & Devasia: 0.22 % and 0.08 % "
        "after 70 iterations",
    )


def _ilc_figures(report: Report, plt, study) -> None:
    """Fig. 7(c)-(d), the errors against iteration, and Fig. 8(b), the desired
    output against the learned input."""
    fig, axs = plt.subplots(1, 2, figsize=(10, 3.6))
    for run in study.runs:
        lab = f"{run['trajectory']}, u0 {run['u0']}" + (
            f", {run['gain']}" if run.get("gain") else ""
        )
        axs[0].semilogy(run["e_max"], lw=0.9, label=lab)
        axs[1].semilogy(run["e_rms"], lw=0.9, label=lab)
    axs[0].set(xlabel="iteration", ylabel="e_max (% of range)", title="(c) e_max")
    axs[1].set(xlabel="iteration", ylabel="e_rms (% of range)", title="(d) e_rms")
    axs[0].legend(fontsize=7)
    report.figure(
        fig, "fig7cd_ilc_errors", "Tracking error against iteration (Leang & Devasia Fig. 7(c)-(d))"
    )
    sine = next(r for r in study.runs if r["trajectory"] == "sine")
    fig, ax = plt.subplots(figsize=(5, 4))
    ax.plot(sine["u"], sine["v_d"], lw=0.8)
    ax.set(
        xlabel="learned input u (V)",
        ylabel="desired output v_d (um)",
        title="v_d against the learned input",
    )
    report.figure(
        fig,
        "fig8b_learned_input",
        "Desired output against the learned input (Leang & Devasia Fig. 8(b))",
    )


def run_demo(
    out="hystcomp-demo", quick: bool = False, quiet: bool = False, seed: int = 0, force=False
):
    """Run both papers' studies and write the report; returns (path, results).
    ``force`` replaces write-protected report files (see atomic_write)."""
    out = Path(out)
    prog = _Progress(4, quiet)
    report = Report(
        f"hystcomp {__version__} demo: hysteresis compensation of piezo stages", out, force=force
    )
    report.paragraph(
        "Both papers' studies, end to end, on hystcomp's built-in simulated stages: "
        "Shan & Leang, repetitive control with a Prandtl-Ishlinskii inverse (Shan & Leang), and "
        "Leang & Devasia, iterative feedforward compensation of hysteresis (Leang & Devasia). "
        + ("Quick mode: shorter runs and fewer iterations." if quick else "")
    )
    results = {}
    prog("identifying the P-I model and the cascade")
    results["identify"] = _identify(report, quick, seed)
    prog("Table I and Fig. 10 studies (repetitive control)")
    results["repetitive"] = _repetitive(report, quick)
    prog("Leang & Devasia's iterative-control study")
    results["iterative"] = _iterative(report, quick)
    prog("writing the report")
    report.paragraph(
        f"Generated by `hystcomp demo{' --quick' if quick else ''}` in {prog.total():.1f} s."
    )
    path = report.write()
    prog("")
    return path, results
