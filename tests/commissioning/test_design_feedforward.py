"""The periodic dynamic feedforward of ``design``: the inversion of G at the scan's
harmonics checked against scipy's simulation of G over many periods, harmonics
where |G| is tiny refused with the reason, and the deployed "PID+RC+FF" row on
the lightly damped simulated stage: the controller file holds its period, its
error measured on the true stage (not the identified model) against the
prediction, and beside the measured error of PID+RC+H^-1."""

from __future__ import annotations

import numpy as np
import pytest
from scipy import signal

import hystcomp
from helpers import run_true
from hystcomp.commissioning import periodic_feedforward
from hystcomp.stages import lightly_damped_stage

DT = 5e-5


def lightly_damped_g():
    """800 Hz, damping 0.02, two samples of delay after the hold's one."""
    wn = 2 * np.pi * 800.0
    G = hystcomp.DiscreteTF.from_continuous(([wn**2], [1.0, 2 * 0.02 * wn, wn**2]), DT)
    return hystcomp.DiscreteTF(np.concatenate([[0.0, 0.0], G.num]), G.den, DT)


def steady_output(G, v, periods=60):
    """The last period of ``G`` driven by ``v`` repeated, by scipy's lfilter."""
    y = signal.lfilter(np.asarray(G.num), np.asarray(G.den), np.tile(v, periods))
    return y[-v.size :]


def test_v_through_g_is_the_band_limited_reference():
    G = lightly_damped_g()
    N = 400  # a 50 Hz scan
    k = np.arange(N)
    r = 2.0 + np.abs(((k / N) % 1.0) * 2 - 1)  # a triangle, 2..3
    offset = 0.3
    whole = periodic_feedforward(G, r, output_offset=offset, band_hz=0.5 / DT, min_gain=1e-9)
    assert not whole.refused
    np.testing.assert_allclose(steady_output(G, whole.v) + offset, r, rtol=0, atol=1e-9)
    # The triangle's lines above the band are left out: the output is the
    # reference's Fourier series cut there, computed here from its DFT.
    band = 2000.0
    cut = periodic_feedforward(G, r, output_offset=offset, band_hz=band)
    R = np.fft.rfft(r)
    R[np.arange(R.size) / (N * DT) > band] = 0.0
    np.testing.assert_allclose(
        steady_output(G, cut.v) + offset, np.fft.irfft(R, n=N), rtol=0, atol=1e-9
    )
    assert cut.harmonics == 20  # the odd lines 50, 150, ..., 1950 Hz
    assert not cut.refused


def test_a_feedforward_pickled_where_it_was_defined_before_loads():
    """``PeriodicFeedforward`` was defined in ``commissioning._design``: a pickle
    naming it there still loads (the module keeps the name)."""
    import pickle

    ff = periodic_feedforward(lightly_damped_g(), 2.0 + np.hanning(400), band_hz=2000.0)
    text = pickle.dumps(ff, protocol=0)
    here = f"{type(ff).__module__}\n{type(ff).__name__}".encode()
    assert here in text
    old = text.replace(here, b"hystcomp.commissioning._design\nPeriodicFeedforward")
    back = pickle.loads(old)
    assert type(back) is type(ff)
    np.testing.assert_array_equal(back.v, ff.v)


def test_harmonics_where_g_is_tiny_are_refused_with_the_reason():
    c = np.cos(2 * np.pi * 1000.0 * DT)  # zeros on the unit circle at 1 kHz
    notch = hystcomp.DiscreteTF([1.0, -2 * c, 1.0], [1.0, -1.8 * c, 0.81], DT)
    N = 400
    r = np.sin(2 * np.pi * np.arange(N) / N) + 0.1 * np.sin(2 * np.pi * 20 * np.arange(N) / N)
    ff = periodic_feedforward(notch, r, band_hz=5000.0)
    assert [row["frequency_hz"] for row in ff.refused] == [pytest.approx(1000.0)]
    assert "below 0.02 x its static gain" in ff.refused[0]["reason"]
    V = np.fft.rfft(ff.v)
    assert abs(V[20]) < 1e-9 and abs(V[1]) > 1.0  # the 1 kHz line is not inverted
    for bad, name in (
        ({"band_hz": 0.0}, "band_hz"),
        ({"band_hz": 10.0, "min_gain": -1}, "min_gain"),
    ):
        with pytest.raises(hystcomp.ParameterError, match=name):
            periodic_feedforward(notch, r, **bad)
    with pytest.raises(hystcomp.ParameterError, match="r_period"):
        periodic_feedforward(notch, [1.0, 2.0], band_hz=10.0)


@pytest.fixture(scope="module")
def stage_designs():
    stage = lightly_damped_stage()
    ex = hystcomp.excitation(stage.dt, *stage.input_range)
    y = stage.record(ex.u, seed=1)
    d = hystcomp.design(ex.u, y, stage.dt, 25.0, feedforward=True)
    return stage, {25.0: d, 100.0: d.retarget(100.0)}


@pytest.mark.parametrize("frequency", [25.0, 100.0])
def test_the_deployed_feedforward_on_the_true_stage(stage_designs, frequency, tmp_path):
    stage, designs = stage_designs
    d = designs[frequency]
    assert d.name == "PID+RC+FF" and d.settings["feedforward"] is True
    assert [r["controller"] for r in d.table][-2:] == ["PID+FF", "PID+RC+FF"]
    # The controller file holds the period; it loads back the same controller.
    N = d.settings["period"]
    np.testing.assert_array_equal(d.controller.feedforward, d.feedforward.v)
    assert d.controller.feedforward.size == N
    back = hystcomp.load(hystcomp.save(d.controller, tmp_path / "c.json"))
    assert back == d.controller
    # Measured on the true stage (its Bouc-Wen H, creep and modes), not the model.
    r = d.reference
    span = float(np.ptp(r))

    def measured(controller):
        e = run_true(stage, controller, r, seed=7)
        return 100 * float(np.abs(e[-N:]).max()) / span

    ff = measured(back)
    plain = measured(d.controller_for("PID+RC+H^-1"))
    predicted = d.predicted["e_max"]
    print(
        f"\n{frequency:g} Hz: PID+RC+FF predicted e_max {predicted:.3f} %, on the true "
        f"stage {ff:.3f} %; PID+RC+H^-1 predicted {d.row('PID+RC+H^-1')['e_max']:.3f} %, "
        f"on the true stage {plain:.3f} %"
    )
    # On the chosen H alone the prediction runs the inversion on the model it
    # inverted, optimistic by the model's error; the worst over the H models the
    # recording cannot tell apart is what the true stage shows.
    nominal = d.row("PID+RC+FF")["e_max_nominal"]
    print(f"  on the chosen H alone {nominal:.3f} %, over {d.row('PID+RC+FF')['models']}")
    assert nominal <= ff
    assert abs(predicted - ff) <= 0.3 * ff
    assert ff < plain / 4
    assert "FF: G inverted at" in d.summary()


def test_the_report_shows_the_feedforward_rows_and_their_band(stage_designs, tmp_path):
    import matplotlib

    matplotlib.use("Agg", force=True)
    _, designs = stage_designs
    d = designs[100.0]
    text = (d.report(tmp_path).parent / "report.md").read_text()
    for row in ("PID+FF", "PID+RC+FF"):
        assert f"| {row} |" in text
    assert f"up to {d.feedforward.band_hz:g} Hz" in text
    models = ", ".join(d.row("PID+RC+FF")["models"])
    assert "give the worst" in text and f"({models})" in text


def test_the_preview_controller_tracks_a_general_reference_on_the_true_stage(stage_designs):
    """A smooth random reference (band-limited to 200 Hz over the scan's range),
    known 128 samples ahead: Design.preview_controller run with step_window on
    the true stage, against PID+H^-1 with the plain preview."""
    from scipy import signal

    stage, designs = stage_designs
    d = designs[25.0]
    lo, hi = d.settings["scan"]
    n, ahead = 12_000, 128
    b, a = signal.butter(4, 200.0 * 2 * stage.dt)
    w = signal.filtfilt(b, a, np.random.default_rng(3).normal(size=n + 2000))[1000:-1000]
    r = lo + (hi - lo) * (w - w.min()) / np.ptp(w)
    ss = stage.linear.to_statespace()
    A, B, C = (np.asarray(m, float) for m in (ss.A, ss.B, ss.C))
    B, C = B[:, 0], C[0]

    def measured(c, window):
        x, h = np.zeros(A.shape[0]), stage.H.stepper()
        noise = np.random.default_rng(7).normal(0.0, stage.noise_rms, n)
        c.reset()
        m = n - ahead
        e = np.empty(m)
        for k in range(m):
            meas = float(C @ x) + noise[k]
            e[k] = r[k] - meas
            if window:
                u = c.step_window(r[k : k + c.window_len], meas)
            else:
                u = c.step(r[k], meas, r[k + c.delay])
            x = A @ x + B * h.step(u)
        return 100 * float(np.abs(e[2000:]).max()) / float(np.ptp(r))

    pv = d.preview_controller(past=128, ahead=ahead)
    assert pv.window_len == ahead and pv.rc is None
    with_filter = measured(pv, True)
    plain = measured(d.controller_for("PID+H^-1"), False)
    print(
        f"\ngeneral reference: preview filter e_max {with_filter:.3f} %, "
        f"PID+H^-1 with preview {plain:.3f} %"
    )
    assert with_filter < plain / 1.3


def test_the_preview_controller_refuses_taps_that_cannot_hold_the_inverse(stage_designs):
    """Four past and four future taps cannot hold the inverse of a lightly damped
    G at any band tried: refused, naming the taps, rather than deployed wrong."""
    _, designs = stage_designs
    with pytest.raises(hystcomp.ParameterError, match="ahead: 4 past and 4 ahead taps"):
        designs[25.0].preview_controller(past=4, ahead=4)
