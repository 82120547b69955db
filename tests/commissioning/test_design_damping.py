"""The damping filters and loops of ``design(..., damping=True)``: the notches
against scipy's response of their own coefficients, the loop the design tunes on
against independent products of responses, the positive-position-feedback loop
against python-control's closed loops, the robust feedforward against a
least-squares solution, and the design on lightly damped stages (a damping
filter or loop kept, the moved-mode loop on the true stage stable) and on a well
damped one (none tried)."""

from __future__ import annotations

import json
import math

import control as ct
import numpy as np
import pytest
from scipy import signal

import hystcomp
from helpers import CHROMIUM_MISSING, chromium, rendered_figures, run_true
from hystcomp import ParameterError
from hystcomp.cli import _design_row, build_parser
from hystcomp.commissioning import _robust, periodic_feedforward
from hystcomp.commissioning._damping import (
    NOTCH_SHAPES,
    NOTCH_SPAN,
    DampingLoop,
    candidates,
    filters_response,
    lightly_damped_modes,
    loop_frf,
    loop_plant,
    notch_for,
    ppf_for,
)
from hystcomp.commissioning._design_report import DAMPING_FIGURE
from hystcomp.commissioning._frf import Frf
from hystcomp.stages import lightly_damped_stage, off_axis_stage

DT = 5e-5
FRF = Frf(
    frequency_hz=np.array([10.0, 790.0, 2310.0]),
    response=np.array([1.0 + 0.5j, -3.0j, 0.2 + 0.1j]),
    std=np.array([0.01, 0.2, 0.03]),
    periods=8,
)
"""A measured FRF of three lines, one near each mode of the lightly damped stage."""


def test_the_notches_against_freqz_of_their_coefficients():
    """Each notch tried: its response is scipy's of its own biquad, its gain at
    the mode is its depth, and the band where it stays below half-way between
    its depth and 1 spans the mode +-20 % (the uncertainty set)."""
    f_n = 800.0
    f = np.linspace(10.0, 0.5 / DT, 5000, endpoint=False)
    for width_factor, depth in NOTCH_SHAPES:
        n = notch_for(f_n, width_factor, depth, DT)
        _, want = signal.freqz(n.num, n.den, worN=2 * np.pi * f * DT)
        got = filters_response((n,), 2 * np.pi * f, DT)
        np.testing.assert_allclose(got, want, rtol=1e-10, atol=1e-12)
        _, at = signal.freqz(n.num, n.den, worN=2 * np.pi * np.array([f_n]) * DT)
        assert abs(at[0]) == pytest.approx(depth, abs=1e-9)
        _, edges = signal.freqz(
            n.num, n.den, worN=2 * np.pi * f_n * np.array([1 - NOTCH_SPAN, 1 + NOTCH_SPAN]) * DT
        )
        assert np.all(np.abs(edges) < 0.5 * (1 + depth))
        assert abs(filters_response((n,), np.array([0.0]), DT)[0]) == pytest.approx(1.0)


def test_the_loop_plant_is_the_product_of_the_responses():
    """``loop_plant(G, filters)`` (what every margin, bound and steady-state error
    of the design is taken on) and ``loop_frf`` against scipy's responses of G
    and of each filter, multiplied here."""
    G = lightly_damped_stage().G  # the modes and the delay
    filters = (notch_for(800.0, 2.0, 0.1, DT), notch_for(2300.0, 1.0, 0.3, DT))
    w = np.linspace(0.001, np.pi, 3001)[:-1]
    want = signal.freqz(G.num, G.den, worN=w)[1]
    for n in filters:
        want = want * signal.freqz(n.num, n.den, worN=w)[1]
    L = loop_plant(G, filters)
    np.testing.assert_allclose(L(np.exp(1j * w)), want, rtol=1e-8, atol=1e-14)
    assert loop_plant(G, ()) is G

    frf = FRF
    wl = 2 * np.pi * frf.frequency_hz * DT
    nl = np.ones(3, complex)
    for n in filters:
        nl = nl * signal.freqz(n.num, n.den, worN=wl)[1]
    seen = loop_frf(frf, filters)
    np.testing.assert_allclose(seen.response, frf.response * nl, rtol=1e-10)
    np.testing.assert_allclose(seen.std, frf.std * np.abs(nl), rtol=1e-10)


def test_candidates_sit_on_the_first_lightly_damped_mode():
    """The true G of the lightly damped stage: its two modes read back, and the
    candidates are one notch per shape at the first, 800 Hz, then one damping
    loop."""
    G = lightly_damped_stage().linear
    modes = lightly_damped_modes(G)
    assert [round(f) for f, _ in modes] == [800, 2300]
    assert [z for _, z in modes] == pytest.approx([0.02, 0.015], rel=1e-3)
    tried = candidates(G)
    assert len(tried) == len(NOTCH_SHAPES) + 1
    assert [type(c[0]) for c in tried] == [hystcomp.Biquad] * len(NOTCH_SHAPES) + [DampingLoop]
    for (n,), (_, depth) in zip(tried[:-1], NOTCH_SHAPES, strict=True):
        _, at = n.freqresp(np.array([2 * np.pi * 800.0]))
        assert abs(at[0]) == pytest.approx(depth, abs=1e-3)
    well = lightly_damped_stage(modes=((800.0, 0.3, 1.0), (2300.0, 0.3, 1.0))).linear
    assert candidates(well) == []


def moved(stage, kf, kd):
    """The true stage rebuilt with its modes at ``kf`` times their frequency and
    ``kd`` times their damping."""
    return type(stage)(
        **{**stage.__dict__, "modes": tuple((f * kf, z * kd, g) for f, z, g in stage.modes)}
    )


def designed(stage, **options):
    ex = hystcomp.excitation(stage.dt, *stage.input_range)
    y = stage.record(ex.u, seed=1)
    return hystcomp.design(ex.u, y, stage.dt, 25.0, damping=True, **options)


@pytest.fixture(scope="module")
def off_axis():
    stage = off_axis_stage()
    return stage, designed(stage)


def test_a_damping_block_is_kept_and_holds_the_true_stage_with_its_modes_moved(off_axis, tmp_path):
    """On the off-axis stage (three modes with damping 0.01-0.02) a filter or
    loop at the first mode lowers the worst predicted e_max below the loop's
    without, tuned the same way; the controller (and its file) carries it, and on
    the true stage rebuilt at every vertex the deployed controller is stable,
    within 1.5 x the design's prediction there and within 3 x its nominal."""
    stage, d = off_axis
    assert d.settings["damping"] is True
    kept = [r for r in d.damping if r["kept"]]
    assert len(kept) == 1 and len(d.filters) + len(d.damping_loop) == 1
    base = d.damping[0]
    assert not base["kept"] and base["filters"] == "none"
    assert kept[0]["worst_e_max"] < base["worst_e_max"]
    assert kept[0]["e_max"] <= 1.25 * base["e_max"]
    assert list(d.controller.filters) == list(d.filters)
    assert list(d.controller.damping) == list(d.damping_loop)
    c = kept[0]["controller"]
    assert kept[0]["pid"] == d.pid.params() and (c.filters, c.damping) == (
        d.filters,
        d.damping_loop,
    )
    hystcomp.save(d.controller, tmp_path / "c.json")
    back = hystcomp.load(tmp_path / "c.json")
    assert (back.filters, back.damping) == (d.filters, d.damping_loop)
    rows = d.robustness()
    assert all(r["stable"] for r in rows)
    assert max(r["e_max"] for r in rows) == pytest.approx(kept[0]["worst_e_max"], rel=1e-9)
    measured = true_errors(stage, d, rows, "off-axis, PID+RC+H^-1")
    for row, got in zip(rows, measured, strict=True):
        assert math.isfinite(got)
        assert got / 1.5 <= row["e_max"] <= 1.5 * got
    assert max(measured) <= 3 * measured[0]


def true_errors(stage, d, rows, label) -> list[float]:
    """The deployed controller's e_max (last period, % of the scan range) on the
    true stage rebuilt at each of ``rows``' scales (:meth:`Design.robustness`),
    stepped by the test's own loop, each printed beside the prediction."""
    r, N = d.reference, d.settings["period"]
    measured = []
    for row in rows:
        e = run_true(moved(stage, row["frequency_scale"], row["damping_scale"]), d.controller, r, 7)
        measured.append(100 * float(np.abs(e[-N:]).max()) / float(np.ptp(r)))
        print(
            f"\n{label}: modes f x{row['frequency_scale']:g}, damping "
            f"x{row['damping_scale']:g}: predicted {row['e_max']:.3f} %, true stage "
            f"{measured[-1]:.3f} %"
        )
    return measured


def grid_gain_margin(L):
    """1 / |L| where ``L`` crosses the negative real axis, the least."""
    cross = np.flatnonzero((np.diff(np.sign(L.imag)) != 0) & (L.real[:-1] < 0))
    return float(np.min(1 / np.abs(L[cross]))) if cross.size else np.inf


def test_a_kept_loop_refused_on_its_margins_gives_way_to_the_next(off_axis, monkeypatch):
    """The loops tried are judged on python-control's margins once kept: when the
    loop kept is refused there, its row says why and the next best is kept, the
    design then that loop's (the same as the loop's own row); the scans predicted
    on two threads are those on one."""
    from hystcomp.commissioning import _design

    stage, d = off_axis
    first = next(r for r in d.damping if r["kept"])["filters"]
    judged = _design._judged

    def refuse_first(G, frf, pid, slopes, gm, pm, filters=()):
        if _design._filters_text(filters) == first:
            raise hystcomp.ParameterError("phase_margin: refused here")
        return judged(G, frf, pid, slopes, gm, pm, filters)

    monkeypatch.setattr(_design, "_judged", refuse_first)
    threads = hystcomp.get_threads()
    hystcomp.set_threads(1)
    try:
        again = designed(stage)
    finally:
        hystcomp.set_threads(threads)
    rows = {r["filters"]: r for r in again.damping}
    assert not rows[first]["kept"] and rows[first]["note"] == "phase_margin: refused here"
    assert math.isnan(rows[first]["e_max"]) and rows[first]["controller"] is None
    kept = [r for r in again.damping if r["kept"]]
    assert len(kept) == 1 and kept[0]["filters"] != first
    assert again.pid.params() == kept[0]["pid"]
    # the other rows, predicted on one thread, are the two-thread design's
    for r in d.damping:
        if r["filters"] != first:
            assert rows[r["filters"]]["e_max"] == r["e_max"]
            assert rows[r["filters"]]["worst_e_max"] == r["worst_e_max"]


def test_the_margins_are_those_of_the_loop_with_the_filters(off_axis):
    """The margins the design reports (python-control's) against the gain margin
    of ``k C N G / (1 + G D)`` on a dense grid, each factor scipy's response of
    its own coefficients; without ``N`` and ``D`` the figure would differ."""
    _, d = off_axis
    w = np.linspace(1e-4, np.pi, 200_001)[:-1]
    z = np.exp(1j * w)
    p = d.pid
    C = p.kp + p.ki * z / (z - 1) + p.kd * (z - 1) / z
    G = signal.freqz(d.G.num, d.G.den, worN=w)[1]
    N = np.ones_like(z)
    for f in d.filters:
        N = N * signal.freqz(f.num, f.den, worN=w)[1]
    D = np.zeros_like(z)
    for q in d.damping_loop:  # one block: the loop's response is its own
        D = signal.freqz(q.num, q.den, worN=w)[1]
    seen = N * G / (1 + G * D)
    for row, k in zip(d.margins, d.slopes, strict=True):
        with_n, without = grid_gain_margin(k * C * seen), grid_gain_margin(k * C * G)
        print(
            f"\n{row['slope']}: gain margin reported {row['gain_margin']:.4g}, of C N G "
            f"{with_n:.4g}, of C G {without:.4g}"
        )
        assert row["gain_margin"] == pytest.approx(with_n, rel=0.02)
        assert abs(without - with_n) > 0.1 * with_n


def test_the_report_shows_the_filters(off_axis, tmp_path):
    """The report's damping section: the loops tried, the one kept, its figure,
    every figure loaded in headless Chromium."""
    _, d = off_axis
    html = d.report(tmp_path / "report")
    md = (tmp_path / "report" / "report.md").read_text()
    assert "Damping filters" in md
    assert d.damping[0]["filters"] in md
    assert next(r["filters"] for r in d.damping if r["kept"]) in md
    assert (tmp_path / "report" / f"{DAMPING_FIGURE}.png").is_file()
    if chromium() is None:
        pytest.skip(CHROMIUM_MISSING)
    ok, total, dom = rendered_figures(html)
    assert ok == total and f"{DAMPING_FIGURE}.png" in dom


def test_no_filter_on_a_well_damped_stage():
    """The lightly damped stage with its modes at damping 0.3: G has no lightly
    damped mode, no filter is tried, and the design is the robust one."""
    stage = lightly_damped_stage(modes=((800.0, 0.3, 1.0), (2300.0, 0.3, 1.0)))
    d = designed(stage)
    assert lightly_damped_modes(d.G) == []
    assert d.filters == () and d.damping == [] and d.controller.filters == ()
    robust = d.robustness()
    assert all(r["stable"] for r in robust)
    assert min(r["gain_margin"] for r in robust) >= 0.98 * d.settings["gain_margin"]


def test_the_command_line_gives_the_filters(off_axis):
    """``hystcomp design --damping`` asks for it, and its ``--json`` row holds the
    kept filters' coefficients and every loop tried (without its controller)."""
    args = build_parser().parse_args(["design", "r.csv", "--frequency", "25", "--damping"])
    assert args.damping is True
    _, d = off_axis
    row = json.loads(json.dumps(_design_row(d, None, None), default=float))
    assert row["filters"] == [f.params() for f in d.filters]
    assert row["damping_loop"] == [f.params() for f in d.damping_loop]
    assert [r["filters"] for r in row["damping"]] == [r["filters"] for r in d.damping]
    assert [r["kept"] for r in row["damping"]] == [r["kept"] for r in d.damping]
    assert all("controller" not in r for r in row["damping"])


def test_the_loop_plant_closes_the_damping_loop():
    """``loop_plant`` and ``loop_frf`` with a damping loop ``D`` beside a notch
    ``N``: ``N G / (1 + G D)`` from scipy's responses of G, N and D, and the
    FRF's standard deviation scaled by ``|N| / |1 + G D|^2``."""
    G = lightly_damped_stage().G
    n = notch_for(2300.0, 1.0, 0.3, DT)
    q = hystcomp.Biquad.low_pass(1200.0, 0.7, -0.5, DT)
    blocks = (n, DampingLoop(q))
    w = np.linspace(0.001, np.pi, 3001)[:-1]
    g = signal.freqz(G.num, G.den, worN=w)[1]
    nn = signal.freqz(n.num, n.den, worN=w)[1]
    dd = signal.freqz(q.num, q.den, worN=w)[1]
    L = loop_plant(G, blocks)
    np.testing.assert_allclose(L(np.exp(1j * w)), nn * g / (1 + g * dd), rtol=1e-7, atol=1e-13)
    frf = FRF
    wl = 2 * np.pi * frf.frequency_hz * DT
    nl, dl = signal.freqz(n.num, n.den, worN=wl)[1], signal.freqz(q.num, q.den, worN=wl)[1]
    seen = loop_frf(frf, blocks)
    np.testing.assert_allclose(seen.response, nl * frf.response / (1 + frf.response * dl))
    np.testing.assert_allclose(seen.std, frf.std * np.abs(nl) / np.abs(1 + frf.response * dl) ** 2)


def _tf(G):
    """python-control's transfer function of a DiscreteTF (or Biquad): its
    coefficients in powers of z^-1, padded to one length, are those in z."""
    m = max(len(G.num), len(G.den))
    pad = lambda c: np.pad(np.asarray(c, float), (0, m - len(c)))  # noqa: E731
    return ct.tf(pad(G.num), pad(G.den), G.dt)


def test_the_damping_loop_damps_the_mode_wherever_it_moves():
    """The positive-position-feedback loop chosen for the lightly damped stage's
    true G: by python-control's closed loops of G and of G at every vertex of
    the moved modes, the inner loop is stable with its gain and twice it, and the
    resonance peak of G / (1 + G D) is at most half of G's at each."""
    G = lightly_damped_stage().linear
    variants = [_robust.at(G, v) for v in _robust.vertices()[1:]]
    q = ppf_for(G, 800.0, variants)
    assert q is not None and q.num[0] < 0  # positive position feedback: D(1) < 0
    twice = hystcomp.Biquad(*(2 * q.num), *q.den[1:], q.dt)
    f = np.linspace(1.0, 1.6 * 800.0, 4000)
    for g in (G, *variants):
        for d in (q, twice):
            closed = ct.feedback(_tf(g), _tf(d))
            assert np.abs(ct.poles(closed)).max() < 1.0
        closed = ct.feedback(_tf(g), _tf(q))
        mag = np.abs(closed(np.exp(2j * np.pi * f * DT)))
        base = np.abs(_tf(g)(np.exp(2j * np.pi * f * DT)))
        print(f"\nresonance peak {base.max() / base[0]:.3g} -> {mag.max() / mag[0]:.3g}")
        assert mag.max() / mag[0] <= 0.5 * base.max() / base[0]


def test_the_robust_feedforward_is_the_least_squares_inversion():
    """``periodic_feedforward(..., uncertainty=, damping=)``: each harmonic's
    line is numpy's least-squares solution of ``sqrt(w_t) G_t V = sqrt(w_t) R``
    over G and the set (``w_t = 1 / |1 + G_t D|^2``); with the set G itself it is
    the exact inversion; a set entry of the wrong type is named."""
    G = lightly_damped_stage().G
    others = [_robust.at(G, v) for v in ((0.8, 0.5), (1.2, 2.0), (0.9, 1.0))]
    q = hystcomp.Biquad.low_pass(1200.0, 0.7, -0.5, DT)
    N = 400
    r = 1.0 + 0.5 * np.abs((np.arange(N) / N) * 2 - 1)
    exact = periodic_feedforward(G, r, band_hz=3000.0)
    same = periodic_feedforward(G, r, band_hz=3000.0, uncertainty=[G, G])
    np.testing.assert_allclose(same.v, exact.v, rtol=0, atol=1e-12)
    ff = periodic_feedforward(G, r, band_hz=3000.0, uncertainty=others, damping=[q])
    assert ff.uncertainty == 3 and exact.uncertainty == 0
    R, V = np.fft.rfft(r), np.fft.rfft(ff.v)
    k = np.arange(R.size)
    z = np.exp(2j * np.pi * k / N)
    dk = signal.freqz(q.num, q.den, worN=2 * np.pi * k / N)[1]
    for i in np.flatnonzero(k * 1 / (N * DT) <= 3000.0)[::7]:
        g = np.array([p(z[i : i + 1])[0] for p in (G, *others)])
        sw = 1 / np.abs(1 + g * dk[i])
        want = np.linalg.lstsq((sw * g)[:, None], sw * R[i], rcond=None)[0][0]
        assert V[i] == pytest.approx(want, rel=1e-9, abs=1e-9 * abs(R).max())
    with pytest.raises(ParameterError, match="^uncertainty: expected DiscreteTF"):
        periodic_feedforward(G, r, band_hz=3000.0, uncertainty=[1.0])
    with pytest.raises(ParameterError, match="^damping: expected Biquad or DiscreteTF"):
        periodic_feedforward(G, r, band_hz=3000.0, uncertainty=others, damping=[0.5])
    with pytest.raises(ParameterError, match="^damping: expected Biquad or DiscreteTF"):
        periodic_feedforward(G, r, band_hz=3000.0, damping=["D"])
    with pytest.raises(ParameterError, match="^damping: expected a list"):
        periodic_feedforward(G, r, band_hz=3000.0, uncertainty=others, damping=q)
    with pytest.raises(ParameterError, match="^uncertainty: expected a list"):
        periodic_feedforward(G, r, band_hz=3000.0, uncertainty=G)
    other_dt = hystcomp.Biquad.low_pass(1200.0, 0.7, -0.5, 2 * DT)
    with pytest.raises(ParameterError, match="^damping: "):
        periodic_feedforward(G, r, band_hz=3000.0, uncertainty=others, damping=[other_dt])
    with pytest.raises(ParameterError, match="^uncertainty: "):
        periodic_feedforward(G, r, band_hz=3000.0, uncertainty=[lightly_damped_stage(dt=2 * DT).G])


@pytest.fixture(scope="module")
def lightly_damped_ff():
    stage = lightly_damped_stage()
    return stage, designed(stage, feedforward=True)


def test_the_damping_loop_meets_the_scan_goals_on_the_true_stage(lightly_damped_ff):
    """The lightly damped stage (modes at 800 Hz and 2.3 kHz, damping 0.02 and
    0.015), ``design(..., damping=True, feedforward=True)`` at 25 Hz: a damping
    loop is kept and deployed; on the true stage (its Bouc-Wen H, creep and
    modes) the deployed controller's e_max is at most 0.5 % nominal and within
    3 x that with the modes moved to every vertex, each within 2 x of the
    design's own prediction there."""
    stage, d = lightly_damped_ff
    assert len(d.damping_loop) == 1 and d.controller.damping == d.damping_loop
    assert d.feedforward.uncertainty == len(_robust.FF_GRID) - 1
    rows = d.robustness()
    measured = true_errors(stage, d, rows, "lightly damped, PID+RC+FF")
    for row, got in zip(rows, measured, strict=True):
        assert got / 2 <= row["e_max"] <= 2 * got
    assert measured[0] <= 0.5
    assert max(measured) <= 3 * measured[0]


def test_without_a_compensator_the_damping_loop_goes_through_the_slope(lightly_damped_ff):
    """Shan & Leang's controllers without ``H^-1`` carry the damping loop divided
    by H's nominal slope (the compensator's small-signal gain), so the linear
    part sees the same inner loop: their predictions stay bounded, and so does
    the PID alone on the true stage."""
    stage, d = lightly_damped_ff
    q = d.damping_loop[0]
    c = d.controller_for("PID")
    assert c.compensator is None and len(c.damping) == 1
    np.testing.assert_allclose(c.damping[0].num, np.asarray(q.num) / d.slopes[1], rtol=1e-12)
    np.testing.assert_array_equal(c.damping[0].den, q.den)
    assert d.controller_for("PID+RC+H^-1").damping == (q,)
    for name in ("PID", "PID+RC"):
        assert d.row(name)["e_max"] < 20.0
    r, N = d.reference, d.settings["period"]
    e = run_true(stage, c, r, 7)
    measured = 100 * float(np.abs(e[-N:]).max()) / float(np.ptp(r))
    print(f"\nPID with the damping loop through the slope, true stage: {measured:.2f} %")
    assert measured < 2 * d.row("PID")["e_max"]
