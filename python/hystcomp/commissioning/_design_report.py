"""The design report: what :meth:`Design.report` writes (Markdown, HTML, figures)."""

from __future__ import annotations

import math

import matplotlib.pyplot as plt
import numpy as np

from .._errors import ParameterError
from .._report import Report
from ..control import PID
from . import _robust
from ._damping import DAMPING_NOMINAL, filters_response, loop_response
from ._prediction import FF_MODEL_SPREAD

FIGURES = (
    "hysteresis_fit",
    "dynamics_fit",
    "loop_margins",
    "rc_bound",
    "predicted_errors",
    "command",
)

DAMPING_FIGURE = "damping_filters"
"""The figure of the damping filters' effect, when the design tried them."""

RETARGET_HZ = (10.0, 25.0, 50.0, 100.0)
"""The scan frequencies the report predicts the design at (each re-tuned from the
same identification, Design.retarget), besides its own."""
"""The figures of the report, by file name (``.png``)."""


def _pct(v):
    return None if v is None or not math.isfinite(v) else float(v)


def write_report(d, out, *, force: bool = False):
    """Write the report of the design ``d`` into the folder ``out``: the recording,
    then one section per design step (H, G and the delay, PID and margins, RC, the
    predicted table), each with its table and figure; the path of ``report.html``."""
    rep = Report("hystcomp design report", out, force=force)
    s = d.settings
    a, b = s["segments"]["hysteresis"]
    rep.paragraph(
        f"Recording: {s['samples']} samples at dt = {s['dt']:g} s; hysteresis segment "
        f"samples {a}-{b}, dynamics segment samples {s['segments']['dynamics'][0]}-"
        f"{s['segments']['dynamics'][1]}. Scan: {s['frequency']:g} Hz triangles from "
        f"{s['scan'][0]:.4g} to {s['scan'][1]:.4g} (the 5th to 95th percentile of the "
        f"recorded output). Deployed controller: {d.name}."
    )

    _hysteresis_section(rep, d)
    w, resp = _dynamics_section(rep, d)
    _pid_section(rep, d, w, resp)
    if d.damping:
        _damping_section(rep, d, w, resp)
    _rc_section(rep, d)
    _predicted_section(rep, d)
    _robustness_section(rep, d)
    return rep.write()


def _robustness_section(rep, d) -> None:
    """The deployed controller with the modes of G moved (Design.robustness), the
    worst case named beside the nominal."""
    rows = d.robustness()
    rep.heading("Robustness: the modes moved")
    worst = max(rows[1:], key=lambda r: r["e_max"])
    rep.paragraph(
        f"The deployed {d.name} on the identified model with every lightly damped mode "
        f"of G at 0.8 and 1.2 times its frequency and 0.5 and 2 times its damping (a "
        f"load, a temperature, another stage of the make), the same scan and noise: "
        f"nominal e_max {rows[0]['e_max']:.3f} %, worst {worst['e_max']:.4g} % with the "
        f"modes at x{worst['frequency_scale']:g} frequency and x{worst['damping_scale']:g} "
        "damping" + ("" if worst["stable"] else ", where the loop is unstable") + "."
    )
    rep.table(
        ["frequency x", "damping x", "gain margin", "phase margin", "e_max %", "e_rms %", "stable"],
        [
            [
                r["frequency_scale"],
                r["damping_scale"],
                r["gain_margin"],
                r["phase_margin"],
                _pct(r["e_max"]),
                _pct(r["e_rms"]),
                "yes" if r["stable"] else "NO",
            ]
            for r in rows
        ],
        "Least margins over the slopes of H, and the predicted errors (last period)",
    )


def _hysteresis_section(rep, d) -> None:
    """The candidate hysteresis families and the kept fit's loops."""
    s = d.settings
    rep.heading("Hysteresis H")
    rep.paragraph(
        f"Every hysteresis family fitted on the hysteresis segment (every "
        f"{s['hysteresis_stride']}-th sample), the last quarter held out. Kept: {d.H_method}; "
        f"its {d.hysteresis.fits[d.H_method].floor_report()}."
    )
    rep.table(
        ["method", "e_max %", "e_rms %", "val e_max %", "val e_rms %", "note"],
        [
            [
                r["method"],
                _pct(r["e_max"]),
                _pct(r["e_rms"]),
                _pct(r["val_e_max"]),
                _pct(r["val_e_rms"]),
                r["note"],
            ]
            for r in d.hysteresis.rows
        ],
        "Candidate families (errors in percent of the output range)",
    )
    f = d.hysteresis.fits[d.H_method]
    rep.figure(
        f.plot(dt=s["dt"] * s["hysteresis_stride"]),
        FIGURES[0],
        f"{d.H_method}: measured and modelled loops, and the error",
    )


def _dynamics_section(rep, d):
    """The ARX orders, G's response and its validation; the frequency grid (rad/s)
    and G's response on it, which the loop's figure reuses."""
    s = d.settings
    rep.heading("Dynamics G and delay")
    g = d.dynamics
    rep.paragraph(
        f"ARX fits of (H[u], y) on the dynamics segment, the last quarter held out; kept "
        f"{g.method}: validation e_max {g.val_e_max:.3f} %, e_rms {g.val_e_rms:.3f} %; "
        f"delay {d.delay} samples; DC gain {d.G.dcgain():.4g}; model error "
        f"{s['model_error_rms']:.3g} rms (G's validation residual); sensor noise "
        f"measured {s['noise_rms']:.3g} rms (period-to-period differences of the "
        "multisine)."
    )
    best_rows = sorted(d.dynamics_rows, key=lambda r: r["val_e_rms"])[:6]
    rep.table(
        ["na", "nb", "nk", "val e_max %", "val e_rms %", "stable"],
        [
            [r["na"], r["nb"], r["nk"], r["val_e_max"], r["val_e_rms"], r["stable"]]
            for r in best_rows
        ],
        "The six best orders by validation rms error",
    )
    fig, ax = plt.subplots(1, 3, figsize=(15, 4))
    w = np.linspace(1.0, math.pi / s["dt"], 4000)
    _, resp = d.G.freqresp(w)
    _frf_overlay(ax[0], ax[1], d, w, resp)
    u_rec, y_rec, _ = g._data
    n_show = min(y_rec.size, int(0.02 / s["dt"]))
    t = np.arange(n_show) * s["dt"]
    ax[2].plot(t, y_rec[-n_show:], lw=1, label="measured")
    ax[2].plot(t, g.predict(u_rec)[-n_show:], lw=1, ls="--", label="model")
    ax[2].set_xlabel("time (s), end of the validation part")
    ax[2].legend()
    fig.tight_layout()
    gap = d.frf_disagreement
    if gap is not None:
        bands = ", ".join(f"{a:g}-{b:g} Hz" for a, b in gap["bands_hz"]) or "none"
        rep.paragraph(
            f"G against the measured FRF: a median error of {100 * gap['median_relative']:.1f} "
            f"% of the FRF ({gap['median_sigmas']:.1f} of its standard deviations); it departs "
            f"by more than 10 % and three standard deviations at {gap['outside']} of the "
            f"{gap['lines']} excited lines (bands: {bands})."
        )
    rep.figure(fig, FIGURES[1], "Identified G, and its validation against the recording")
    return w, resp


def _frf_overlay(mag, phase, d, w, resp) -> None:
    """Magnitude and phase of the identified G over frequency, with the measured
    FRF at its lines and two standard deviations about it."""
    f = w / (2 * math.pi)
    mag.semilogx(f, 20 * np.log10(np.abs(resp)), label="identified G")
    phase.semilogx(f, np.degrees(np.unwrap(np.angle(resp))), label="identified G")
    if d.frf is not None:
        fl, r, sd = d.frf.frequency_hz, d.frf.response, d.frf.std
        lo = 20 * np.log10(np.maximum(np.abs(r) - 2 * sd, 1e-12 * np.abs(r).max()))
        hi = 20 * np.log10(np.abs(r) + 2 * sd)
        mag.fill_between(fl, lo, hi, color="0.8", label="measured FRF, 2 sd")
        mag.semilogx(fl, 20 * np.log10(np.abs(r)), "k.", ms=2, label="measured FRF")
        _, gl = d.G.freqresp(2 * math.pi * fl)
        # the FRF's phase unwrapped from the model's at its lowest line
        ph = np.degrees(np.unwrap(np.angle(r)))
        ph += 360.0 * np.round((np.degrees(np.unwrap(np.angle(gl)))[0] - ph[0]) / 360.0)
        phase.semilogx(fl, ph, "k.", ms=2, label="measured FRF")
    mag.set_xlabel("frequency (Hz)")
    mag.set_ylabel("|G| (dB)")
    mag.set_title("identified G and the measured FRF")
    mag.legend(fontsize=7)
    phase.set_xlabel("frequency (Hz)")
    phase.set_ylabel("phase (deg)")


def _pid_section(rep, d, w, resp) -> None:
    """The PID gains, the margins at each slope of H, and the loop's Bode plot
    (``resp``: G's response on the grid ``w``)."""
    s = d.settings
    rep.heading("PID and margins")
    p = d.pid
    c = p.continuous()
    standard = "".join(
        f", {name} = {c[name]:.4g} s" for name in ("Ti", "Td") if c[name] is not None
    )
    rep.paragraph(
        f"kp = {p.kp:.5g}, ki = {p.ki:.5g}, kd = {p.kd:.5g} (per sample, Shan & Leang's "
        f"discrete PID; continuous equivalents Kp = {c['Kp']:.4g}, Ki = {c['Ki']:.4g} /s, "
        f"Kd = {c['Kd']:.4g} s{standard}), the least sensitivity at {s['frequency']:g} Hz "
        f"meeting a gain margin of {s['gain_margin']:g} and a phase margin of "
        f"{s['phase_margin']:g} deg at every slope of H (python-control, every crossing)."
    )
    rows = [("G", m) for m in d.margins] + [("measured FRF", m) for m in d.frf_margins]
    rep.table(
        [
            "on",
            "slope of H",
            "k",
            "gain margin",
            "phase margin deg",
            "phase crossover Hz",
            "gain crossover Hz",
        ],
        [
            [
                on,
                m["slope"],
                m["k"],
                m["gain_margin"],
                m["phase_margin"],
                m["phase_crossover_hz"],
                m["gain_crossover_hz"],
            ]
            for on, m in rows
        ],
        "Margins of Gc N k G / (1 + G D) (N the feedback filters, D the damping loop; 1 and 0 "
        "without), on the identified G and on the measured FRF (its lines)",
    )
    fig, ax = plt.subplots(3, 1, sharex=True, figsize=(8, 8))
    _, gc = p.freqresp(w)
    seen = loop_response(d._blocks, resp, w, s["dt"])  # the loop is C N G / (1 + G D)
    for m in d.margins:
        L = m["k"] * gc * seen
        ax[0].semilogx(w / (2 * math.pi), 20 * np.log10(np.abs(L)), lw=1, label=m["slope"])
        ax[1].semilogx(w / (2 * math.pi), np.degrees(np.unwrap(np.angle(L))), lw=1)
        ax[2].semilogx(w / (2 * math.pi), 20 * np.log10(np.abs(1 / (1 + L))), lw=1)
    _worst_sensitivity(ax[2], d, w, gc, d._blocks)
    if d.frf is not None:  # the measured FRF's loop at the nominal slope, its lines
        f = d.frf.frequency_hz
        _, gcf = p.freqresp(2 * math.pi * f)
        Lf = d.slopes[1] * gcf * loop_response(d._blocks, d.frf.response, 2 * math.pi * f, s["dt"])
        ax[0].semilogx(f, 20 * np.log10(np.abs(Lf)), "k.", ms=2, label="measured FRF, nominal")
        ax[1].semilogx(f, np.degrees(np.unwrap(np.angle(Lf))), "k.", ms=2)
    _mark_margins(ax, d.margins[1])
    ax[0].axhline(0, color="k", lw=0.6)
    ax[0].set_ylabel("|L| (dB)")
    ax[0].legend()
    ax[1].axhline(-180, color="k", lw=0.6)
    ax[1].set_ylabel("phase (deg)")
    ax[2].axhline(0, color="k", lw=0.6)
    ax[2].set_ylabel("|S| (dB)")
    ax[2].set_xlabel("frequency (Hz)")
    ax[2].legend(fontsize=7)
    rep.figure(
        fig,
        FIGURES[2],
        "The loop Gc N k G / (1 + G D) at the smallest, nominal and largest slope of H, and the "
        "sensitivity 1/(1 + L) with its worst case over the moved modes",
    )


def _damping_section(rep, d, w, resp) -> None:
    """The damping filters tried, the one kept and why, and its effect on the
    loop gain and the sensitivity against the loop without (each with its own
    PID)."""
    rep.heading("Damping filters")
    kept = next(r for r in d.damping if r["kept"])
    base = d.damping[0]
    rep.paragraph(
        f"Kept: {kept['filters']}. Every loop below, the one without filters too, has its "
        "PID and RC tuned behind its filters on G at every vertex of the moved modes "
        "(frequency x0.8/x1.2, damping x0.5/x2), and is judged by the deployed controller's "
        "worst predicted e_max over the nominal and the vertices; a filter is kept when its "
        "worst case is the least and below the loop's without filters, its nominal e_max "
        f"within {DAMPING_NOMINAL:g} x that loop's. The kept loop's worst case: "
        f"{kept['worst_e_max']:.4g} %, without filters {base['worst_e_max']:.4g} % (nominal "
        f"{kept['e_max']:.3f} % and {base['e_max']:.3f} %)."
    )
    rep.table(
        [
            "filters",
            "nominal e_max %",
            "worst e_max %",
            "worst at (f x, damping x)",
            "kept",
            "note",
        ],
        [
            [
                r["filters"],
                _pct(r["e_max"]),
                _pct(r["worst_e_max"]),
                "" if r["worst_at"] is None else f"{r['worst_at'][0]:g}, {r['worst_at'][1]:g}",
                "yes" if r["kept"] else "",
                r["note"],
            ]
            for r in d.damping
        ],
        "The loops tried (predicted, last period, percent of the scan range)",
    )
    f = w / (2 * math.pi)
    fig, ax = plt.subplots(2, 1, sharex=True, figsize=(8, 6))
    k = d.slopes[1]
    blocks = d._blocks
    for label, filters, pid in (
        ("without filters", (), base["pid"]),
        ("with " + ("the kept filters" if blocks else "none"), blocks, kept["pid"]),
    ):
        if pid is None:
            continue
        _, gc = PID(pid["kp"], pid["ki"], pid["kd"], pid["dt"]).freqresp(w)
        L = k * gc * loop_response(filters, resp, w, d.settings["dt"])
        (line,) = ax[0].semilogx(f, 20 * np.log10(np.abs(L)), lw=1, label=label)
        ax[1].semilogx(f, 20 * np.log10(np.abs(1 / (1 + L))), lw=1, label=label)
        worst = f"worst {label}, modes moved"
        _worst_sensitivity(ax[1], d, w, gc, filters, worst, line.get_color())
    if d.filters:
        n = filters_response(d.filters, w, d.settings["dt"])
        ax[0].semilogx(f, 20 * np.log10(np.abs(n)), "k:", lw=1, label="|N|, the filters")
    if d.damping_loop:  # what the loop multiplies G by: its attenuation at the mode
        inner = 1.0 + resp * filters_response(d.damping_loop, w, d.settings["dt"])
        ax[0].semilogx(
            f, -20 * np.log10(np.abs(inner)), "k--", lw=1, label="|1 / (1 + G D)|, the damping loop"
        )
    ax[0].axhline(0, color="k", lw=0.6)
    ax[0].set_ylabel("|L| (dB)")
    ax[0].legend(fontsize=7)
    ax[1].axhline(0, color="k", lw=0.6)
    ax[1].set_ylabel("|S| (dB)")
    ax[1].set_xlabel("frequency (Hz)")
    ax[1].legend(fontsize=7)
    rep.figure(
        fig,
        DAMPING_FIGURE,
        "The loop gain C N G / (1 + G D) and the sensitivity 1/(1 + L) at the nominal slope of H, "
        "with the kept filters and without (each loop with its own PID), and each loop's "
        "worst |S| over the moved modes and the slopes of H, dashed; |N| of the kept "
        "notch, or |1 / (1 + G D)| of the kept damping loop (its attenuation of G)",
    )


def _mark_margins(ax, m) -> None:
    """The nominal slope's gain margin at its phase crossover (on |L|) and phase
    margin at its gain crossover (on the phase), marked and labelled."""
    f180, fc = m["phase_crossover_hz"], m["gain_crossover_hz"]
    if math.isfinite(f180) and f180 > 0 and math.isfinite(m["gain_margin"]):
        level = -20 * math.log10(m["gain_margin"])
        ax[0].vlines(f180, level, 0.0, color="r", lw=1.2)
        ax[0].annotate(f"GM {m['gain_margin']:.3g}", (f180, level), color="r", fontsize=8)
    if math.isfinite(fc) and fc > 0 and math.isfinite(m["phase_margin"]):
        ax[1].vlines(fc, -180.0, -180.0 + m["phase_margin"], color="r", lw=1.2)
        ax[1].annotate(
            f"PM {m['phase_margin']:.0f} deg",
            (fc, -180.0 + m["phase_margin"]),
            color="r",
            fontsize=8,
        )


def _worst_sensitivity(ax, d, w, gc, blocks, label="worst, modes moved", color="k") -> None:
    """The largest |S| over the moved modes of :meth:`Design.robustness`'s default
    scales and the slopes of H, at each frequency, dashed (``gc``: the PID's
    response; ``blocks``: the feedback filters and damping loop of the loop)."""
    worst = np.zeros(w.size)
    for vertex in _robust.vertices()[1:]:
        _, g = _robust.at(d.G, vertex).freqresp(w)
        seen = loop_response(blocks, g, w, d.settings["dt"])
        for k in d.slopes:
            worst = np.maximum(worst, np.abs(1 / (1 + k * gc * seen)))
    ax.semilogx(w / (2 * math.pi), 20 * np.log10(worst), "--", color=color, lw=1, label=label)


def _rc_section(rep, d) -> None:
    """The repetitive controller kept, the candidates and the bound on k_rc."""
    s = d.settings
    rep.heading("Repetitive control")
    rc = d.rc
    rep.paragraph(
        f"N = {rc.period} samples, m1 = {rc.m1}, Q cut-off {s['cutoff_hz']:g} Hz "
        f"(q = ({rc.q[0]:.5g}, {rc.q[1]:.5g})), k_rc = {rc.k_rc:.4g} = "
        f"{s['k_rc_fraction']:g} x the exact bound {s['k_rc_max']:.4g} (the least over the "
        f"slopes of H). {d.stability}"
    )
    rep.table(
        [
            "m1",
            "cut-off Hz",
            "k_rc max",
            "k_rc",
            "linear e_max %",
            "simulated e_max %",
            "simulated e_rms %",
        ],
        [
            [
                r["m1"],
                r["cutoff_hz"],
                r["k_rc_max"],
                r["k_rc"],
                r["linear_e_max"],
                r["e_max"],
                r["e_rms"],
            ]
            for r in d.rc_rows[:12]
        ],
        "The best RC candidates by the linear steady-state error; the first few simulated",
    )
    fig, ax = plt.subplots(figsize=(8, 3.8))
    st = d.stability
    ax.semilogy(st.frequency_hz, np.clip(st.k_max_per_frequency, 1e-3, 1e3), lw=1)
    ax.axhline(rc.k_rc, color="r", lw=1, label=f"k_rc = {rc.k_rc:.3g}")
    ax.set_xlabel("frequency (Hz)")
    ax.set_ylabel("admissible k_rc")
    ax.legend()
    rep.figure(fig, FIGURES[3], "The exact small-gain bound on k_rc over frequency (nominal slope)")


def _predicted_section(rep, d) -> None:
    """The predicted Table I with the feedforward rows, each controller's error
    over two periods, and what the periodic feedforward inverted."""
    s = d.settings
    rep.heading("Predicted tracking (Table I layout)")
    rep.table(
        ["controller", "e_max %", "e_rms %"],
        [[r["controller"], r["e_max"], r["e_rms"]] for r in d.table],
        f"Predicted on the identified model at {s['frequency']:g} Hz, last period, percent of "
        "the scan range"
        + (" (with preview)" if s["preview"] else " (step(r, y), no preview)")
        + "; the FF rows feed the compensator one period of the scan inverted through G",
    )
    ff = d.feedforward
    if ff is not None:
        models = ", ".join(d.row("PID+RC+FF").get("models", [d.H_method]))
        refused = ", ".join(f"{r['frequency_hz']:g} Hz ({r['reason']})" for r in ff.refused)
        rep.paragraph(
            f"Periodic feedforward (PID+FF, PID+RC+FF): the scan's period divided by G at "
            f"{ff.harmonics} harmonics up to {ff.band_hz:g} Hz ({ff.band_reason}), zero above; "
            "the compensator H^-1 maps it to the command, sample by sample from the period's "
            "start. A feedforward's error is first order in the model's, so its rows are "
            "predicted on the chosen H and on each other hysteresis model that fits within "
            f"{FF_MODEL_SPREAD:g} x its validation error ({models}), and give the worst."
            + (f" Refused harmonics: {refused}." if refused else "")
        )
    fig, ax = plt.subplots(figsize=(8, 4))
    N = s["period"]
    span = float(np.ptp(d.reference))
    tt = np.arange(2 * N) * s["dt"]
    for name, (_, _, e) in d.loops.items():
        ax.plot(tt, 100 * e[-2 * N :] / span, lw=0.9, label=name)
    ax.set_xlabel("time (s), last two periods")
    ax.set_ylabel("error (% of range)")
    ax.legend()
    rep.figure(fig, FIGURES[4], "Predicted tracking error of each controller of the table")
    _command_section(rep, d)
    _frequencies_section(rep, d)


def _command_section(rep, d) -> None:
    """The deployed controller's predicted command over the last two periods
    against the command limits, and its largest slew."""
    s = d.settings
    N, dt = s["period"], s["dt"]
    _, u, _ = d.loops[d.name]
    u = u[-2 * N :]
    units = (s.get("units") or {}).get("input_units", "command units")
    slew = float(np.max(np.abs(np.diff(u)))) / dt
    rep.paragraph(
        f"The deployed {d.name}'s predicted command spans {u.min():.4g} to {u.max():.4g} "
        f"{units} within the limits {s['u_min']:.4g} to {s['u_max']:.4g} {units}; its largest slew "
        f"is {slew:.4g} {units}/s (check it against the amplifier's)."
    )
    fig, ax = plt.subplots(figsize=(8, 3.5))
    ax.plot(np.arange(u.size) * dt, u, lw=0.9, label="command")
    for lim in (s["u_min"], s["u_max"]):
        ax.axhline(lim, color="k", lw=0.7, ls="--")
    ax.set_xlabel("time (s), last two periods")
    ax.set_ylabel(f"command ({units})")
    rep.figure(fig, FIGURES[5], "Predicted command of the deployed controller and its limits")


def _frequencies_section(rep, d) -> None:
    """The design re-tuned at other scan frequencies from the same identification
    (Design.retarget), its predicted errors at each."""
    own = d.settings["frequency"]
    rows = []
    for f in sorted({*RETARGET_HZ, own}):
        if not f < 0.25 / d.settings["dt"]:
            continue
        try:
            di = d if f == own else d.retarget(f)
        except ParameterError as exc:
            rows.append([f, None, None, str(exc).split(";")[0]])
            continue
        r = di.row(di.name)
        rows.append([f, _pct(r["e_max"]), _pct(r["e_rms"]), di.name])
    rep.heading("Predicted error at other scan frequencies")
    rep.table(
        ["scan Hz", "e_max %", "e_rms %", "controller"],
        rows,
        "Each frequency re-tuned from this identification (Design.retarget), predicted as "
        "the table above",
    )
