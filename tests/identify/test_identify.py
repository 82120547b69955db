"""hystcomp.identify: parameter recovery, real-data figures, recordings, bad input."""

from __future__ import annotations

import pickle
from pathlib import Path

import numpy as np
import pytest
from scipy import signal

import hystcomp
from conftest import AYE, needs_aye
from hystcomp import ParameterError, Play, PrandtlIshlinskii
from hystcomp.identify import (
    Fit,
    Recording,
    auto_warmup,
    errors,
    fit_dynamics,
    fit_inverse_play,
    fit_modified_pi,
    fit_modified_pi_creep,
    fit_pi,
    fit_preisach,
    load_recording,
)
from hystcomp.models import SHAN_LEANG_PI

# the parameters the fit estimates (k is fixed at 1), from the one constant
PAPER = {k: SHAN_LEANG_PI[k] for k in ("g0", "g1", "lam", "delta", "rho")}


def paper_pi():
    return PrandtlIshlinskii.exponential(n=8, k=1.0, **PAPER)


def triangle(t, f=1.0):
    return 2 / np.pi * np.arcsin(np.sin(2 * np.pi * f * t))


def paper_excitation(fs=1000):
    """Shan & Leang IV-B: 1 Hz triangle, 2 V for seven cycles, then decreasing to
    zero over two cycles."""
    t = np.arange(0, 9, 1 / fs)
    amp = np.where(t < 7, 2.0, 2.0 * (9 - t) / 2)
    return amp * triangle(t)


def noisy(y, level, seed):
    rng = np.random.default_rng(seed)
    return y + level * np.ptp(y) * rng.standard_normal(y.size)


def slow_pi_reference(H: PrandtlIshlinskii, u):
    """numpy reference of the P-I operator, for cross-checking the core (slow)."""
    f = H.g0 * np.asarray(u) + H.g1
    out = H.offset + H.k * f
    for r, w, y0 in zip(H.thresholds, H.weights, H.initial, strict=True):
        p, prev = np.empty_like(f), y0
        for i, x in enumerate(f):
            prev = max(x - r, min(x + r, prev))
            p[i] = prev
        out = out + w * p
    return out


# ------------------------------------------------------------------ P-I fits


def test_exponential_fit_recovers_the_papers_parameters():
    H = paper_pi()
    u = paper_excitation()
    y = H.simulate(u)
    fit = fit_pi(u, y, n=8, offset=False, warmup=0, delay=0)
    assert isinstance(fit, Fit)
    assert fit.success, fit.message
    for name, true in PAPER.items():
        assert fit.info["params"][name] == pytest.approx(true, rel=1e-5), name
    assert fit.info["params"]["k"] == 1.0
    assert fit.e_max < 1e-6
    np.testing.assert_allclose(fit.predict(u), y, atol=1e-9)
    assert fit.result.cost < 1e-20


def test_exponential_fit_with_offset_and_negative_sign():
    """A sensor that reads 5 - 2 v: the sign goes into g0, the scale into f and
    the thresholds (k stays 1), the zero into the offset."""
    H = paper_pi()
    u = paper_excitation()
    y = 5.0 - 2.0 * H.simulate(u)
    fit = fit_pi(u, y, n=8, delay=0)
    p = fit.info["params"]
    assert p["g0"] == pytest.approx(-2 * PAPER["g0"], rel=1e-4)
    assert p["rho"] == pytest.approx(2 * PAPER["rho"], rel=1e-4)
    assert p["lam"] == pytest.approx(PAPER["lam"] / 2, rel=1e-3)
    assert p["delta"] == pytest.approx(PAPER["delta"] / 2, rel=1e-4)
    assert fit.e_max < 1e-4
    # after the warm-up the prediction is the recording
    w = fit.warmup
    np.testing.assert_allclose(fit.predict(u)[w:], y[w:], atol=1e-5 * np.ptp(y))


def test_model_evaluation_matches_numpy_reference():
    u = paper_excitation(fs=200)
    y = -3 * paper_pi().simulate(u) + 1
    fit = fit_pi(u, y, form="free", delay=0)
    np.testing.assert_allclose(fit.model.simulate(u), slow_pi_reference(fit.model, u), atol=1e-12)


def test_free_form_is_invertible_and_accurate():
    u = paper_excitation()
    y = paper_pi().simulate(u)
    fit = fit_pi(u, y, n=16, form="free", delay=0)
    assert (fit.model.weights >= 0).all()
    assert fit.model.k > 0
    assert fit.e_rms < 0.05 and fit.e_max < 0.3
    inv = fit.model.inverse()
    np.testing.assert_allclose(inv.simulate(fit.model.simulate(u)), u, atol=1e-9)


def test_free_form_regression_columns_are_plays():
    """The free form is a linear fit on play outputs: data built from exactly
    those columns is fitted exactly."""
    u = paper_excitation(fs=200)
    thr = np.array([0.1, 0.4, 0.9])
    w = np.array([0.2, 0.1, 0.3])
    f = u - 0.5 * (u.max() + u.min())
    y = 0.7 + 1.3 * f + sum(wi * Play(r).simulate(f) for r, wi in zip(thr, w, strict=True))
    fit = fit_pi(u, y, form="free", thresholds=thr, delay=0, warmup=0)
    np.testing.assert_allclose(fit.model.weights, w, atol=1e-9)
    assert fit.model.k == pytest.approx(1.3)
    assert fit.model.offset == pytest.approx(0.7)


@pytest.mark.parametrize(
    ("form", "n"),
    [("exponential", 8), ("free", 16)],
)
def test_noise_validation_error_below_half_percent(form, n):
    """0.1 % rms sensor noise, 1 Hz triangle at 1 kHz, last 30 % held out."""
    t = np.arange(0, 10, 1e-3)
    u = 1.0 + triangle(t)
    y = noisy(paper_pi().simulate(u), 0.001, seed=3)
    fit = fit_pi(u, y, n=n, form=form, validation=0.3)
    assert fit.val_e_max < 0.5
    assert fit.val_e_rms < 0.12
    assert fit.delay == 0


@pytest.mark.parametrize("form", ["exponential", "free"])
def test_mid_loop_start_and_two_sample_lag_fit_like_a_clean_record(form):
    t = np.arange(0, 10, 1e-3)
    u = triangle(t) * 1.5
    y = 2.0 - paper_pi().simulate(u)  # decreasing sensor with an offset
    clean = fit_pi(u, noisy(y, 0.001, 5), form=form, n=12, validation=0.3)
    start = 1300  # a third of the way into the second cycle
    y_lag = np.concatenate([np.full(2, y[0]), y[:-2]])
    uu, yy = u[start:], noisy(y_lag, 0.001, 5)[start:]
    fit = fit_pi(uu, yy, form=form, n=12, validation=0.3)
    assert fit.delay == 2
    assert clean.delay == 0
    assert fit.warmup > 0
    assert fit.val_e_max < clean.val_e_max + 0.1
    assert fit.val_e_rms < clean.val_e_rms * 1.2
    assert fit.val_e_max < 0.5


def test_detrend_linear_estimates_drift():
    t = np.arange(0, 8, 1e-3)
    u = triangle(t)
    drift = 2e-5  # output units per sample
    y = paper_pi().simulate(u) + drift * np.arange(u.size)
    plain = fit_pi(u, y, form="free", delay=0)
    fit = fit_pi(u, y, form="free", delay=0, detrend="linear")
    assert fit.drift == pytest.approx(drift, rel=0.02)
    assert fit.e_rms < plain.e_rms / 3
    exp = fit_pi(u, y, delay=0, detrend="linear")
    assert exp.drift == pytest.approx(drift, rel=0.02)


def test_not_converged_is_reported():
    u = paper_excitation(fs=200)
    y = paper_pi().simulate(u)
    fit = fit_pi(u, y, delay=0, max_nfev=2)
    assert not fit.success
    assert "NOT CONVERGED" in fit.summary()


def test_fit_result_summary_and_pickle():
    u = paper_excitation(fs=200)
    y = paper_pi().simulate(u)
    fit = fit_pi(u, y, form="free", delay=0, validation=0.25)
    text = str(fit)
    assert "validation" in text and f"{fit.val_e_rms:7.3f}" in text
    assert fit.validation == {"e_max": fit.val_e_max, "e_rms": fit.val_e_rms}
    again = pickle.loads(pickle.dumps(fit))
    np.testing.assert_array_equal(again.predict(u), fit.predict(u))


def test_fit_plot_draws_loops_and_error(tmp_path):
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    u = paper_excitation(fs=200)
    y = paper_pi().simulate(u)
    fit = fit_pi(u, y, form="free", delay=0, validation=0.25)
    fig = fit.plot(dt=1 / 200, path=tmp_path / "fit.png")
    assert (tmp_path / "fit.png").stat().st_size > 1000
    loops, err = fig.axes
    np.testing.assert_allclose(loops.lines[2].get_ydata(), fit.predict(u)[fit.warmup :])
    assert err.get_xlabel() == "time (s)"
    plt.close(fig)


def test_validation_on_a_separate_record():
    # g1 = 0: with an offset fitted, g1 is fixed at the centre of the input, and
    # the plays a smaller validation swing never moves keep that initial state
    H = PrandtlIshlinskii.exponential(n=8, k=1.0, **{**PAPER, "g1": 0.0})
    t = np.arange(0, 6, 1e-3)
    u = triangle(t)
    u2 = 0.8 * np.sin(2 * np.pi * 2 * t)
    fit = fit_pi(u, H.simulate(u), validation=(u2, H.simulate(u2)), delay=0)
    assert fit.val_e_max < 1e-3
    assert fit.info["validation_warmup"] == auto_warmup(u2)


def test_errors_metric_definition():
    meas = np.array([0.0, 1.0, 2.0, 4.0])
    pred = meas + np.array([0.0, 0.4, 0.0, 0.0])
    e_max, e_rms = errors(pred, meas)
    assert e_max == pytest.approx(10.0)
    assert e_rms == pytest.approx(np.sqrt(0.16 / 4) / 4 * 100)


# ----------------------------------------------------- the built-in stage


@pytest.fixture(scope="module")
def stage_record():
    """Shan & Leang's built-in stage (its P-I model, then an 800 Hz flexure with one
    sample of computation delay, 10 kHz): 1 Hz triangle +-2 V for 6 s, sensor
    noise 0.1 % of range rms."""
    from hystcomp.stages import repetitive_stage

    st = repetitive_stage()
    t = np.arange(0, 6, st.dt)
    u = 2.0 * triangle(t)
    y0 = st.simulate(u)
    y = st.record(u, seed=1, noise_rms=0.001 * np.ptp(y0))
    return st, u, y, y0


@pytest.mark.parametrize(("form", "n"), [("exponential", 8), ("free", 16)])
def test_builtin_stage_fit_validation_below_half_percent(stage_record, form, n):
    st, u, y, _ = stage_record
    fit = fit_pi(u, y, n=n, form=form, validation=0.3)
    # the sensor noise alone reaches about 0.4 % of the range: the model adds little
    assert fit.val_e_max < 0.5
    assert fit.val_e_rms < 0.12
    assert fit.delay == 2  # the stage's computation delay plus the flexure's lag


def test_builtin_stage_inverse_play(stage_record):
    st, u, y, y0 = stage_record
    fit = fit_inverse_play(u, y, n=8, validation=0.3)
    d = fit.info["alignment_delay"]
    # the sensor noise enters the inverse model's input, so the noisy validation
    # tail holds it to the noise's level; against the noise-free output it is closer:
    assert fit.val_e_max < 0.6
    n_val = fit.info["validation_samples"]
    u_hat = fit.predict(y0[d:])
    e_max, _ = errors(u_hat[-n_val:], u[: u.size - d][-n_val:])
    assert e_max < 0.2


def test_builtin_stage_cascade_identification(stage_record):
    """Shan & Leang Fig. 2(a): H from a slow triangle, then G by output error from
    random steps passed through the fitted H; the cascade predicts a 100 Hz sine."""
    st, u, y, _ = stage_record
    H = fit_pi(u, y, validation=0.3).model
    rng = np.random.default_rng(5)
    ur = np.repeat(rng.uniform(-2, 2, 4000), 5)
    yr = st.record(ur, seed=2, noise_rms=0.01)
    G = fit_dynamics(H.simulate(ur), yr, st.dt, order=(2, 2), nk=2, method="oe").model

    def modes(tf):  # DiscreteTF pads num/den to one length: drop the poles at 0
        p = tf.poles()
        return np.sort_complex(p[np.abs(p) > 1e-9])

    np.testing.assert_allclose(modes(G), modes(st.G), atol=2e-3)
    ts = np.arange(0, 0.1, st.dt)
    us = 1.5 * np.sin(2 * np.pi * 100 * ts)
    e_max, _ = errors(hystcomp.Cascade(H, G).simulate(us), st.simulate(us))
    assert e_max < 1.5  # a 100 Hz input the fit never saw, through G's dynamics


# ------------------------------------------------------------ inverse-play


@pytest.mark.parametrize("form", ["exponential", "free"])
def test_inverse_play_fit_maps_output_to_input(form):
    t = np.arange(0, 8, 1e-3)
    u = 1.0 + triangle(t)
    y = paper_pi().simulate(u)
    fit = fit_inverse_play(u, y, form=form, validation=0.25)
    assert isinstance(fit.model, hystcomp.InversePlay)
    w = fit.warmup
    u_hat = fit.predict(y)
    e_max, _ = errors(u_hat[w:], u[w:])
    assert e_max == pytest.approx(fit.e_max)
    assert fit.e_max < (0.2 if form == "exponential" else 0.6)
    cmp = fit.info["comparison"]
    assert set(cmp) == {"direct", "exact_inverse"}
    assert cmp["exact_inverse"]["e_max"] < 0.6
    assert "val_e_max" in cmp["exact_inverse"]
    # the directly fitted inverse is invertible: its inverse is a forward P-I model
    fwd = fit.model.inverse()
    assert isinstance(fwd, PrandtlIshlinskii)


# ------------------------------------------------------------------ Preisach

needs_preisach = pytest.mark.skipif(
    not hasattr(hystcomp, "Preisach"), reason="hystcomp.Preisach not in this build"
)


def preisach_records():
    P = hystcomp.Preisach.gaussian(10, 0.0, 2.0, 10.0, 12.0)
    t = np.arange(0, 12, 1e-3)
    # a sinusoid decaying from the full range: every cell is switched on its own
    u = 1 + 0.999 * np.sin(2 * np.pi * t) * np.clip(1 - t / 10, 0, 1)
    t2 = t[:5000]
    u2 = 1 + 0.7 * np.sin(2 * np.pi * 1.5 * t2) + 0.2 * np.sin(2 * np.pi * 0.4 * t2)
    return P, u, P.simulate(u), u2, P.simulate(u2)


@needs_preisach
def test_fit_preisach_recovers_cell_weights_on_the_same_grid():
    P, u, y, u2, y2 = preisach_records()
    fit = fit_preisach(u, y, levels=10, u_min=0.0, u_max=2.0, validation=(u2, y2))
    np.testing.assert_allclose(fit.model.weights, P.weights, atol=1e-9)
    assert fit.e_max < 1e-8 and fit.val_e_max < 1e-8
    assert (fit.model.weights >= 0).all()


@needs_preisach
def test_fit_preisach_noise_sign_offset_and_smoothing():
    P, u, y, u2, y2 = preisach_records()
    rng = np.random.default_rng(0)
    yn = 3 - 2 * y + 0.001 * np.ptp(y) * 2 * rng.standard_normal(y.size)
    fit = fit_preisach(u, yn, levels=10, u_min=0.0, u_max=2.0, validation=(u2, 3 - 2 * y2))
    assert fit.info["output_gain"] == -1.0
    assert fit.info["output_offset"] == pytest.approx(3.0, abs=0.05)  # range ~20
    assert fit.delay == 0
    # against the noise-free validation record: far below the training noise
    assert fit.val_e_max < 0.1
    assert fit.e_max < 0.5  # the noise itself
    rough = fit_preisach(u, yn, levels=10, u_min=0.0, u_max=2.0, smooth=1e-2)
    d_fit = np.abs(np.diff(fit.model.weights, axis=0)).sum()
    d_rough = np.abs(np.diff(rough.model.weights, axis=0)).sum()
    assert d_rough < d_fit  # the penalty smooths the weight surface


@needs_preisach
def test_fit_preisach_on_the_iterative_stage():
    """Leang & Devasia's built-in Preisach stage (L = 100, +-5 V, 55 um): a 20-level fit
    from a decaying sinusoid with 0.1 % noise predicts a two-tone input."""
    from hystcomp.stages import iterative_stage

    H = iterative_stage(noise_rms=0).hysteresis
    k = np.arange(25 * 160)
    u = 5 * (1 - k / k.size) * np.sin(2 * np.pi * k / 160)
    y = noisy(H.simulate(u), 0.001, seed=0)
    t = np.arange(4000) / 2000
    u2 = 3.5 * np.sin(2 * np.pi * 1.3 * t) + 1.0 * np.sin(2 * np.pi * 3.1 * t)
    fit = fit_preisach(u, y, levels=20, u_min=-5, u_max=5, validation=(u2, H.simulate(u2)))
    # a grid of 20 levels against the stage's 100 still predicts the noise-free
    # two-tone record below the training noise
    assert fit.val_e_max < 0.4
    assert fit.val_e_rms < 0.12
    assert fit.delay == 0


@needs_preisach
def test_fit_preisach_bad_input():
    P, u, y, _, _ = preisach_records()
    with pytest.raises(ParameterError, match="^levels:"):
        fit_preisach(u, y, levels=0)
    with pytest.raises(ParameterError, match="^smooth:"):
        fit_preisach(u, y, levels=4, smooth=-1.0)
    with pytest.raises(ParameterError, match="^u: expected at least 213 samples"):
        fit_preisach(u[:40], y[:40], levels=20)


# ------------------------------------------------------------------ dynamics


NUM, DEN = [0.0, 0.1, 0.05], [1.0, -1.5, 0.7]


def test_fit_dynamics_oe_recovers_coefficients_with_output_noise():
    rng = np.random.default_rng(0)
    u = rng.standard_normal(6000)
    y = signal.lfilter(NUM, DEN, u)
    y = y + 0.02 * np.std(y) * rng.standard_normal(y.size) + 3.0
    fit = fit_dynamics(u, y, dt=1e-4, order=2, method="oe")
    np.testing.assert_allclose(fit.info["num"], NUM, atol=3e-3)
    np.testing.assert_allclose(fit.info["den"], DEN, atol=3e-3)
    assert fit.info["output_offset"] == pytest.approx(3.0, abs=1e-2)
    assert fit.success and fit.info["stable"]


def test_fit_dynamics_arx_recovers_coefficients_with_equation_noise():
    rng = np.random.default_rng(1)
    u = rng.standard_normal(6000)
    e = 0.05 * rng.standard_normal(u.size)
    y = signal.lfilter(NUM, DEN, u) + signal.lfilter([1.0], DEN, e)
    fit = fit_dynamics(u, y, dt=1e-4, order=(2, 2), method="arx", offset=False)
    np.testing.assert_allclose(fit.info["num"], NUM, atol=5e-3)
    np.testing.assert_allclose(fit.info["den"], DEN, atol=5e-3)


def test_fit_dynamics_against_scipy_signal():
    rng = np.random.default_rng(2)
    u = rng.standard_normal(3000)
    y = signal.lfilter(NUM, DEN, u) + 0.5
    fit = fit_dynamics(u, y, dt=1e-3, order=2, validation=0.3)
    num, den = fit.info["num"], fit.info["den"]
    np.testing.assert_allclose(fit.predict(u), signal.lfilter(num, den, u) + 0.5, atol=1e-8)
    assert fit.val_e_max < 1e-6
    np.testing.assert_allclose(num, fit.model.num)
    np.testing.assert_allclose(den, fit.model.den)
    f = np.array([1.0, 50.0, 200.0])
    _, h = signal.freqz(NUM, DEN, worN=2 * np.pi * f * 1e-3)
    assert isinstance(fit.model, hystcomp.DiscreteTF)
    np.testing.assert_allclose(fit.model.freqresp(2 * np.pi * f)[1], h, rtol=1e-6)


def test_fit_dynamics_to_control():
    control = pytest.importorskip("control")
    rng = np.random.default_rng(4)
    u = rng.standard_normal(2000)
    fit = fit_dynamics(u, signal.lfilter(NUM, DEN, u), dt=1e-3, order=2, offset=False)
    sys = fit.model.to_control()
    assert sys.dt == 1e-3
    _, yc = control.forced_response(sys, U=u)
    np.testing.assert_allclose(np.ravel(yc), fit.predict(u), atol=1e-8)


# ------------------------------------------------------------- recordings


def test_load_csv_with_header_and_time_column(tmp_path):
    p = tmp_path / "rec.csv"
    t = np.arange(5) * 0.01
    rows = "\n".join(
        f"{a:.3f},{b},{c}" for a, b, c in zip(t, [1, 2, 3, 4, 5], [5, 4, 3, 2, 1], strict=True)
    )
    p.write_text("time,u,y\n" + rows + "\n")
    r = load_recording(p)
    assert isinstance(r, Recording)
    np.testing.assert_array_equal(r.u, [1, 2, 3, 4, 5])
    np.testing.assert_array_equal(r.y, [5, 4, 3, 2, 1])
    assert r.dt == pytest.approx(0.01)
    assert r.metadata["header"] == ["time", "u", "y"]
    r2 = load_recording(p, u="y", y="u")
    np.testing.assert_array_equal(r2.u, [5, 4, 3, 2, 1])


def test_load_csv_without_header_semicolon(tmp_path):
    p = tmp_path / "rec.csv"
    p.write_text("1;10;100\n2;20;200\n3;30;300\n")
    r = load_recording(p, u=2, y=0, dt=0.5)
    np.testing.assert_array_equal(r.u, [100, 200, 300])
    np.testing.assert_array_equal(r.t, [0, 0.5, 1.0])
    assert r.metadata["header"] is None


def test_load_whitespace_text_column_selection(tmp_path):
    p = tmp_path / "rec.dat"
    p.write_text("# comment\n1.0\t0\t7\n2.0\t0\t8\n\n3.0\t0\t9\n")
    r = load_recording(p, u=0, y=2)
    np.testing.assert_array_equal(r.y, [7, 8, 9])
    assert r.dt is None


def test_load_mat_variables_and_matrix_columns(tmp_path):
    from scipy.io import savemat

    p = tmp_path / "rec.mat"
    savemat(p, {"vin": np.arange(4.0)[:, None], "xout": np.arange(4.0) * 2, "Ts": 0.001})
    r = load_recording(p, u="vin", y="xout")
    np.testing.assert_array_equal(r.y, [0, 2, 4, 6])
    assert r.dt == 0.001
    q = tmp_path / "m.mat"
    savemat(q, {"data": np.column_stack([np.arange(3.0), 10 + np.arange(3.0)])})
    r = load_recording(q, u=1, y=0, dt=1.0)
    np.testing.assert_array_equal(r.u, [10, 11, 12])
    with pytest.raises(ParameterError, match="no variable 'nope'"):
        load_recording(p, u="nope", y="xout")


def test_load_npz(tmp_path):
    p = tmp_path / "rec.npz"
    np.savez(p, u=np.arange(3.0), y=np.arange(3.0) + 1, t=np.array([0.0, 0.1, 0.2]))
    r = load_recording(p)
    np.testing.assert_array_equal(r.y, [1, 2, 3])
    assert r.dt == pytest.approx(0.1)


def test_load_nan_rows_are_reported_or_dropped(tmp_path):
    p = tmp_path / "rec.csv"
    p.write_text("u,y\n1,2\n3,\n5,6\nnan,8\n")
    with pytest.raises(ParameterError, match=r"data row 1 \(line 3"):
        load_recording(p)
    r = load_recording(p, nan="drop")
    np.testing.assert_array_equal(r.u, [1, 5])
    assert r.metadata["dropped_rows"] == [1, 3]


def test_load_errors_name_the_problem(tmp_path):
    with pytest.raises(FileNotFoundError, match="no such recording"):
        load_recording(tmp_path / "missing.csv")
    p = tmp_path / "rec.dat"
    p.write_text("1 2\n3 4\n")
    with pytest.raises(ParameterError, match="y: column 5 does not exist; the file has 2"):
        load_recording(p, u=0, y=5)
    with pytest.raises(ParameterError, match="no header"):
        load_recording(p, u="u", y=1)
    bad = tmp_path / "junk.mat"
    bad.write_bytes(b"\x00\x01garbage" * 10)
    with pytest.raises(ParameterError, match="MATLAB"):
        load_recording(bad)
    txt = tmp_path / "junk.txt"
    txt.write_bytes(b"\xff\xfe\x00binary")
    with pytest.raises(ParameterError, match="not a text file"):
        load_recording(txt)
    ragged = tmp_path / "r.csv"
    ragged.write_text("1,2\n3,4,5\n")
    with pytest.raises(ParameterError, match="line 2"):
        load_recording(ragged)
    tt = tmp_path / "t.csv"
    tt.write_text("t,u,y\n0,1,1\n0,2,2\n")
    with pytest.raises(ParameterError, match="time stamps must increase"):
        load_recording(tt)


# ------------------------------------------------------------------ bad input


@pytest.mark.parametrize(
    ("kwargs", "match"),
    [
        ({"y": np.zeros(10)}, "^y: expected as many samples"),
        ({"u": np.r_[np.arange(99.0), np.nan]}, "^u: expected finite numbers, element 99"),
        ({"u": np.arange(5.0), "y": np.arange(5.0)}, "^u: expected at least"),
        ({"n": 0}, "^n: expected an integer >= 1"),
        ({"n": 2.5}, "^n: expected an integer"),
        ({"form": "spline"}, "^form: expected one of"),
        ({"u": np.ones(100)}, "^u: the input is constant"),
        ({"validation": 1.5}, "^validation: expected a fraction"),
        ({"detrend": "cubic"}, "^detrend:"),
        ({"delay": -1}, "^delay: expected an integer >= 0"),
        ({"warmup": "sometimes"}, "^warmup:"),
    ],
)
def test_fit_pi_bad_input(kwargs, match):
    u = np.sin(np.linspace(0, 20, 100))
    args = {"u": u, "y": 2 * u, **kwargs}
    with pytest.raises(ParameterError, match=match):
        fit_pi(args.pop("u"), args.pop("y"), **args)


def test_fit_dynamics_bad_input():
    u = np.random.default_rng(0).standard_normal(50)
    with pytest.raises(ParameterError, match="^method:"):
        fit_dynamics(u, u, 1e-3, 2, method="nn")
    with pytest.raises(ParameterError, match="^dt:"):
        fit_dynamics(u, u, 0.0, 2)
    with pytest.raises(ParameterError, match="^order:"):
        fit_dynamics(u, u, 1e-3, (1, 2, 3))
    with pytest.raises(ParameterError, match="^u: expected at least"):
        fit_dynamics(u[:6], u[:6], 1e-3, 3)


# ------------------------------------------------------------------ real data


@pytest.fixture(scope="module")
def recorded():
    return load_recording(AYE / "Model_Vi_Do.dat", u=0, y=4, dt=1 / 200)


@pytest.fixture(scope="module")
def recorded_runs():
    return load_recording(AYE / "Test_Vi_Do_Di.dat", u=0, y=4, dt=1 / 200)


@needs_aye
def test_micromanipulator_recording_reads_its_columns(recorded):
    assert len(recorded) == 8027
    assert recorded.u.min() == pytest.approx(0.0) and recorded.u.max() == pytest.approx(3.6)
    assert -124 < recorded.y.min() < -122 and -74 < recorded.y.max() < -73


@needs_aye
@pytest.mark.parametrize(
    # docs/identification.md's validation figures, with a margin
    ("form", "rms_max", "max_max"),
    [("free", 1.0, 2.3), ("exponential", 1.0, 2.3)],
)
def test_pi_fit_on_recorded_first_half_predicts_second_half(recorded, form, rms_max, max_max):
    fit = fit_pi(recorded.u, recorded.y, n=8, form=form, validation=0.5)
    assert fit.success, fit.message
    # the free form must reach e_rms <= 1.2 % and e_max <= 3 % on validation
    assert fit.val_e_rms <= rms_max
    assert fit.val_e_max <= max_max
    assert fit.e_rms < 0.8
    assert 3 <= fit.delay <= 5  # a lag of 15-25 ms at 1 Hz, 200 Hz sampling
    assert fit.model.g0 > 0  # this raw sensor reading rises with the command


@needs_aye
def test_pi_fit_predicts_the_recorded_runs_runs(recorded, recorded_runs):
    fit = fit_pi(
        recorded.u, recorded.y, n=8, form="free", validation=(recorded_runs.u, recorded_runs.y)
    )
    # part of the error is a sensor offset between the runs (reported, not removed)
    assert fit.val_e_rms < 1.8
    assert fit.val_e_max < 4.5
    assert 0.3 < fit.info["validation_mean_error"] < 0.8


@needs_aye
def test_creep_from_rest_predicts_the_second_half_and_the_runs(recorded, recorded_runs):
    """The run starts from the 0 V rest and creeps towards the sine's mean
    level: with creep from rest the modified P-I extrapolates that trend over
    the held-out half (docs/identification.md's figures, with a margin)."""
    u, y, dt = recorded.u, recorded.y, recorded.dt
    plain = fit_modified_pi(u, y, validation=0.5)
    fit = fit_modified_pi_creep(u, y, dt, validation=0.5)
    assert fit.val_e_rms < 0.35 < 0.55 < plain.val_e_rms
    assert fit.delay == plain.delay == 4
    runs = fit_modified_pi_creep(u, y, dt, validation=(recorded_runs.u, recorded_runs.y))
    w, m = runs.info["validation_warmup"], runs.info["validation_mean_error"]
    _, rms = errors(runs.predict(recorded_runs.u)[w:] - m, recorded_runs.y[w:])
    assert rms < 0.63


@needs_aye
def test_inverse_play_fit_on_recorded_first_half_matches_exact_inverse(recorded):
    fit = fit_inverse_play(recorded.u, recorded.y, n=8, form="free", validation=0.5)
    cmp = fit.info["comparison"]
    # the direct fit and the exact inverse of the forward fit agree to within the noise
    assert cmp["direct"]["val_e_rms"] < 1.0
    assert cmp["exact_inverse"]["val_e_rms"] < 1.0
    assert fit.val_e_max < 2.3


@needs_aye
def test_inverse_play_fit_predicts_the_recorded_runs_runs(recorded, recorded_runs):
    fit = fit_inverse_play(
        recorded.u, recorded.y, n=8, form="free", validation=(recorded_runs.u, recorded_runs.y)
    )
    cmp = fit.info["comparison"]
    assert cmp["direct"]["val_e_rms"] == fit.val_e_rms
    # both ways the test runs' minor loops stay within the forward fit's bound
    assert fit.val_e_rms < 1.8
    assert cmp["exact_inverse"]["val_e_rms"] < 1.8


@needs_aye
@needs_preisach
def test_preisach_fit_on_recorded_first_half_predicts_second_half(recorded):
    fit = fit_preisach(recorded.u, recorded.y, levels=16, validation=0.5)
    # docs/identification.md's figures, with a margin
    assert fit.val_e_rms < 0.7
    assert fit.val_e_max < 1.6
    assert 0 <= fit.delay <= 2


@needs_aye
@needs_preisach
def test_preisach_fit_on_a_major_loop_misses_minor_loops_more_than_pi(recorded, recorded_runs):
    """The identification run is one full-range sine: only the major loop's
    boundary of the Preisach plane is identified, so the test runs' smaller
    swings are predicted worse than by P-I."""
    pre = fit_preisach(
        recorded.u, recorded.y, levels=16, validation=(recorded_runs.u, recorded_runs.y)
    )
    pi = fit_pi(
        recorded.u, recorded.y, n=8, form="free", validation=(recorded_runs.u, recorded_runs.y)
    )
    assert pre.val_e_rms > pi.val_e_rms
    assert pre.val_e_rms < 3.0


@needs_aye
def test_docs_example_runs(monkeypatch, capsys):
    import re

    repo = Path(__file__).resolve().parents[2]
    text = (repo / "docs" / "identification.md").read_text()
    code = re.findall(r"```python\n(.*?)```", text, flags=re.S)[0]
    monkeypatch.chdir(repo)
    if not Path("../shared/data/aye2018/Model_Vi_Do.dat").is_file():
        code = code.replace("../shared/data/aye2018", str(AYE))
    exec(compile(code, "docs/identification.md", "exec"), {})
    assert "validation e_max" in capsys.readouterr().out
