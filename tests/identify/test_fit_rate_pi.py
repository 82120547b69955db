"""The rate-dependent P-I fit on a simulated stage whose loop widens with the
scan rate for a reason of its own: a drive amplifier's first-order lag before a
rate-independent Bouc-Wen stack, a faster sensor lag after it (zero-order hold,
so a sample of delay), and white sensor noise. Fitted at 1, 20 and 200 Hz, it
predicts a 50 Hz scan within twice the noise floor; the rate-independent
families, alone or with linear dynamics after them (Hammerstein), do not.

``pytest -s tests/identify/test_fit_rate_pi.py -k table`` prints the table
that docs/identification.md shows.
"""

from __future__ import annotations

import math

import numpy as np
import pytest
from scipy.signal import lfilter

import hystcomp
from hystcomp import ParameterError, identify

DT = 1e-4  # 10 kHz
TAU_AMP, TAU_SENSOR, NOISE = 3e-4, 5e-5, 0.01  # seconds, seconds, output units
HYST = hystcomp.BoucWen(1.0, 0.6, 0.5, 0.5)
FIT_RATES, TEST_RATE = (1.0, 20.0, 200.0), 50.0


def lag(x, tau):
    """A first-order lag sampled by zero-order hold (one sample of delay)."""
    a = math.exp(-DT / tau)
    return lfilter([0.0, 1.0 - a], [1.0, -a], x)


def triangle(freq):
    """A 0 -> 10 -> 0 triangle scan: three periods, at least 0.1 s."""
    n = round(max(3.0 / freq, 0.1) / DT)
    ph = (np.arange(n) * DT * freq) % 1.0
    return 10.0 * (1.0 - np.abs(2.0 * ph - 1.0))


def stage(freq, seed, noise=NOISE):
    u = triangle(freq)
    y = lag(HYST.simulate(lag(u, TAU_AMP)), TAU_SENSOR)
    return u, y + noise * np.random.default_rng(seed).standard_normal(u.size)


def warmup(u):
    """From the first top of the scan on (the hysteresis' memory wiped)."""
    return int(np.argmax(u >= u.max() - 1e-9)) + 1


def rms(pred, y, w):
    return float(np.sqrt(np.mean((pred[w:] - y[w:]) ** 2)))


ALL_RATES = (1.0, 10.0, 20.0, 50.0, 100.0, 200.0)


@pytest.fixture(scope="module")
def recordings():
    return {f: stage(f, seed) for seed, f in enumerate(ALL_RATES)}


def test_the_stage_loop_widens_with_rate():
    """The mechanism the fit must capture: the loop's width at mid-range grows
    with the scan rate (noise-free stage)."""

    def width(freq):
        u, y = stage(freq, 0, noise=0.0)
        last = slice(u.size - round(1.0 / freq / DT), u.size)  # the last period
        up = np.r_[False, np.diff(u[last]) > 0]
        mid = np.abs(u[last] - 5.0) < 0.5
        return np.mean(y[last][~up & mid]) - np.mean(y[last][up & mid])

    w1, w50, w200 = width(1.0), width(50.0), width(200.0)
    assert w1 < w50 < w200 and w200 > 1.5 * w1


def comparison(recordings):
    """``(floor, rows)``: the 50 Hz scan's noise floor and, per model, its
    rms prediction error on that scan (output units) and the ratio to the floor."""
    train = [recordings[f] for f in FIT_RATES]
    u_cat = np.concatenate([u for u, _ in train])
    y_cat = np.concatenate([y for _, y in train])
    u4, y4 = recordings[TEST_RATE]
    w = warmup(u4)
    floor = identify.noise_floor(y4)
    rows = {"rate-dependent P-I (fit_rate_pi)": identify.fit_rate_pi(train, dt=DT).predict(u4)}
    families = {
        "P-I exponential (fit_pi)": lambda: identify.fit_pi(u_cat, y_cat, 12),
        "P-I free (fit_pi, form='free')": lambda: identify.fit_pi(u_cat, y_cat, 12, form="free"),
        "modified P-I (fit_modified_pi)": lambda: identify.fit_modified_pi(u_cat, y_cat, 12),
    }
    slow = recordings[FIT_RATES[0]]
    families["P-I free at 1 Hz (H from the slow scan)"] = lambda: identify.fit_pi(
        *slow, 12, form="free"
    )
    for name, fit in families.items():
        h = fit()
        rows[name] = h.predict(u4)
        for order in (1, 2):  # Hammerstein: G(z) after H, on the three recordings
            label = f"{name} + G order {order} (fit_dynamics, 'oe')"
            try:
                g = identify.fit_dynamics(h.predict(u_cat), y_cat, DT, order=order, method="oe")
            except ParameterError:  # G's simulation diverged while fitting
                g = None
            if g is None or np.abs(np.roots(g.model.den)).max() >= 1.0:
                rows[label] = None  # an unstable G: its prediction diverges
            else:
                rows[label] = g.predict(h.predict(u4))
    # the Hammerstein structure at its best: the stage's own Bouc-Wen as H (no
    # fit error in H), G fitted after it
    for order in (1, 2):
        g = identify.fit_dynamics(HYST.simulate(u_cat), y_cat, DT, order=order)
        label = f"the stage's own Bouc-Wen + G order {order} (fit_dynamics, 'arx')"
        rows[label] = g.predict(HYST.simulate(u4))
    out = {}
    for name, pred in rows.items():
        e = math.inf if pred is None else rms(pred, y4, w)
        out[name] = (e, e / floor)
    return floor, out


@pytest.mark.filterwarnings("ignore::RuntimeWarning")  # a diverging G's least squares
def test_table_fitted_at_three_rates_it_predicts_a_fourth(recordings):
    floor, rows = comparison(recordings)
    rate = rows["rate-dependent P-I (fit_rate_pi)"]
    print(f"\n50 Hz scan, fitted at 1, 20 and 200 Hz; noise floor {floor:.4f} (output units)")
    print("| model | e_rms at 50 Hz | / noise floor |\n| --- | --- | --- |")
    for name, (e, ratio) in rows.items():
        if math.isinf(e):
            print(f"| {name} | diverges (G unstable) | - |")
        else:
            print(f"| {name} | {e:.4f} | {ratio:.2f} |")
    # the noise floor estimate is near the noise the stage adds
    assert 0.8 * NOISE < floor < 1.3 * NOISE
    assert rate[1] <= 2.0
    others = [ratio for name, (_, ratio) in rows.items() if not name.startswith("rate")]
    assert all(rate[1] < 0.5 * r for r in others)


def test_table_at_every_rate(recordings):
    """The prediction error over the whole range of rates, against each scan's
    own noise floor (the smoothing estimate grows above the noise at 200 Hz,
    where the scan has content near Nyquist)."""
    train = [recordings[f] for f in FIT_RATES]
    u_cat = np.concatenate([u for u, _ in train])
    y_cat = np.concatenate([y for _, y in train])
    models = {
        "rate-dependent P-I": identify.fit_rate_pi(train, dt=DT).predict,
        "P-I free": identify.fit_pi(u_cat, y_cat, 12, form="free").predict,
    }
    ratios = {}
    print("\n| scan rate (Hz) | " + " | ".join(f"{m} / floor" for m in models) + " |")
    print("| --- |" + " --- |" * len(models))
    for f, (u, y) in recordings.items():
        floor = identify.noise_floor(y)
        ratios[f] = [rms(p(u), y, warmup(u)) / floor for p in models.values()]
        fitted = " (fitted)" if f in FIT_RATES else ""
        print(f"| {f:g}{fitted} | " + " | ".join(f"{r:.2f}" for r in ratios[f]) + " |")
    # within twice the floor from 1 to 50 Hz; from 20 Hz on, where the loop has
    # widened, better than the rate-independent P-I
    assert all(ratios[f][0] <= 2.0 for f in ALL_RATES if f <= TEST_RATE)
    assert all(ratios[f][0] < ratios[f][1] for f in ALL_RATES if f >= 20.0)


def test_the_fit_finds_the_lag_and_deploys(recordings):
    train = [recordings[f] for f in FIT_RATES]
    fit = identify.fit_rate_pi(train, dt=DT)
    m = fit.model
    assert isinstance(m, hystcomp.RatePrandtlIshlinskii) and m.dt == DT
    # the rate law takes up the amplifier's lag (the sensor's delay and lag
    # trade against it): tau between half and twice the amplifier's
    assert 0.5 * TAU_AMP < m.tau < 2.0 * TAU_AMP
    # complete: the model's own output is the prediction of the delayed input
    u, _ = recordings[TEST_RATE]
    d = fit.delay
    np.testing.assert_allclose(m.simulate(np.r_[np.full(d, u[0]), u[: u.size - d]]), fit.predict(u))
    assert fit.deployable is m
    # its inverse compensates the model: model(inverse(v)) = v
    v = m.simulate(u)
    np.testing.assert_allclose(m.simulate(m.inverse().simulate(v)), v, atol=1e-9)
    # a separate validation recording (predicted from rest), and Recordings
    u4, y4 = recordings[TEST_RATE]
    recs = [hystcomp.io.Recording(a, b, DT) for a, b in train]
    held = identify.fit_rate_pi(recs, dt=DT, validation=(u4, y4))
    assert held.model == m
    floor_pct = 100.0 * identify.noise_floor(y4) / np.ptp(y4)
    assert held.val_e_rms < 2.0 * floor_pct
    # one recording is accepted too, with a held-out tail
    u1, y1 = recordings[200.0]
    one = identify.fit_rate_pi(u1, y1, DT, validation=0.25)
    assert one.val_e_rms is not None and np.isfinite(one.val_e_rms)


def test_fit_best_tries_it_when_dt_is_given(recordings):
    u, y = recordings[200.0]
    best = identify.fit_best(u, y, DT, methods=["rate-pi", "pi-free"])
    assert "rate-pi" in best.fits
    m = identify.METHODS["rate-pi"]
    assert m.is_candidate and m.needs_dt
    # without dt it is skipped, not failed
    best = identify.fit_best(u, y, methods=["rate-pi", "pi-free"])
    assert "rate-pi" not in best.fits


@pytest.mark.parametrize(
    ("call", "name"),
    [
        (lambda u, y: identify.fit_rate_pi(u, y, None), "dt"),
        (lambda u, y: identify.fit_rate_pi(u, y, DT, n=0), "n"),
        (lambda u, y: identify.fit_rate_pi([(u, y), (u,)], dt=DT), "u"),
        (lambda u, y: identify.fit_rate_pi([(u, y), (u, y)], dt=DT, validation=0.2), "validation"),
        (lambda u, y: identify.fit_rate_pi(u, y, DT, taus=[1e-3, -1.0]), "taus"),
        (lambda u, y: identify.fit_rate_pi(u, y, DT, delay=-1), "delay"),
        (lambda u, y: identify.fit_rate_pi(np.ones(500), y[:500], DT), "u"),
    ],
)
def test_refuses_bad_input_naming_it(recordings, call, name):
    u, y = recordings[200.0]
    with pytest.raises(ParameterError, match=rf"^{name}\b"):
        call(u, y)
