"""The Controller's preview filter for general references: ``step_window`` feeds
the compensator the FIR of the window of future references and the past ones it
keeps, checked against the command written out here; refused samples record
nothing; the file round trip; and the taps of ``preview_filter`` invert a lightly
damped G with its delay (checked with scipy's lfilter)."""

from __future__ import annotations

import numpy as np
import pytest
from scipy import signal

import hystcomp
from hystcomp import ParameterError
from hystcomp.commissioning import preview_filter

DT = 1e-4


def parts():
    pid = hystcomp.PID(0.2, 0.04, 0.05, DT)
    H = hystcomp.PrandtlIshlinskii.exponential(8, 0.12, 0.8, 1.2, 1.0, 1.0, 0.1)
    taps = np.array([0.05, -0.2, 0.1, 1.3, -0.4, 0.2, -0.05])
    return pid, H.inverse(), taps, 3


def test_step_window_is_the_compensator_on_the_fir_plus_the_pid(tmp_path):
    pid, Hinv, taps, past = parts()
    c = hystcomp.Controller(pid, None, Hinv, dt=DT, preview_taps=taps, preview_past=past)
    ahead = c.window_len
    assert ahead == taps.size - past
    n = 300
    r = 0.5 + 0.3 * np.sin(np.arange(n + ahead) * 0.03)
    y = 0.9 * r[:n]
    padded = np.concatenate([np.zeros(past), r])  # no references before the first
    v = np.array([padded[k : k + taps.size] @ taps for k in range(n)])
    fb = hystcomp.Controller(pid, dt=DT)
    want = Hinv.stepper().simulate(v) + fb.run(r[:n], y)
    got = np.array([c.step_window(r[k : k + ahead], y[k]) for k in range(n)])
    np.testing.assert_allclose(got, want, rtol=0, atol=1e-12)
    np.testing.assert_array_equal(c.state[-past:], r[n - 1 : n - 1 - past : -1])
    # A refused sample records nothing; a short window is named.
    before = c.state
    with pytest.raises(ParameterError, match="error"):
        c.step_window([1e308] * ahead, -1e308)
    with pytest.raises(ParameterError, match="window"):
        c.step_window(r[: ahead - 1], 0.0)
    np.testing.assert_array_equal(c.state, before)
    # The file round trip; a file without the keys loads as before.
    back = hystcomp.load(hystcomp.save(c, tmp_path / "pv.json"))
    assert back == c and back.preview_past == past
    np.testing.assert_array_equal(back.preview_taps, taps)
    d = c.to_dict()
    del d["params"]["preview_taps"], d["params"]["preview_past"]
    assert hystcomp.Controller.from_dict(d).window_len == 0
    with pytest.raises(ParameterError, match="preview_taps"):
        hystcomp.Controller.from_dict(d).step_window(r[:4], 0.0)


def test_bad_preview_filters_are_refused_naming_them():
    pid, Hinv, taps, _ = parts()
    with pytest.raises(ParameterError, match="preview_past"):
        hystcomp.Controller(pid, None, Hinv, dt=DT, preview_taps=taps, preview_past=taps.size)
    with pytest.raises(ParameterError, match="preview_past"):
        hystcomp.Controller(pid, None, Hinv, dt=DT, preview_past=2)
    with pytest.raises(ParameterError, match="preview_taps"):
        hystcomp.Controller(pid, None, Hinv, dt=DT, preview_taps=[1.0, np.inf])
    with pytest.raises(ParameterError, match="preview_taps"):
        hystcomp.Controller(pid, None, Hinv, dt=DT, preview_taps=taps, feedforward=[0.1, 0.2])


def test_preview_filter_inverts_a_lightly_damped_stage_with_its_delay():
    dt = 5e-5
    wn = 2 * np.pi * 800.0
    G0 = hystcomp.DiscreteTF.from_continuous(([wn**2], [1.0, 2 * 0.02 * wn, wn**2]), dt)
    G = hystcomp.DiscreteTF(np.concatenate([[0.0, 0.0], G0.num]), G0.den, dt)
    b, a = signal.butter(4, 1000.0 * 2 * dt)
    r = signal.lfilter(b, a, np.random.default_rng(0).normal(size=6000))
    past = ahead = 128
    h = preview_filter(G, band_hz=3000.0, past=past, ahead=ahead)
    assert h.size == past + ahead
    padded = np.concatenate([np.zeros(past), r, np.zeros(ahead)])
    v = np.array([padded[k : k + h.size] @ h for k in range(r.size)])
    y = signal.lfilter(np.asarray(G.num), np.asarray(G.den), v)
    inner = slice(1000, -1000)
    assert np.abs(y - r)[inner].max() < 0.01 * np.ptp(r)
    # Without the preview (the same FIR, its future taps cut) the delay and
    # the mode are not inverted.
    causal = np.where(np.arange(h.size) <= past, h, 0.0)
    v0 = np.array([padded[k : k + h.size] @ causal for k in range(r.size)])
    y0 = signal.lfilter(np.asarray(G.num), np.asarray(G.den), v0)
    assert np.abs(y0 - r)[inner].max() > 10 * np.abs(y - r)[inner].max()
    for bad, name in ((dict(past=-1), "past"), (dict(ahead=0), "ahead")):
        with pytest.raises(ParameterError, match=name):
            preview_filter(G, band_hz=3000.0, **{"past": 4, "ahead": 4, **bad})
