"""The actuators of a multi-axis Hammerstein model fitted for given linear
dynamics, checked against the true model simulated in the test by scipy."""

import numpy as np
import pytest
from scipy import signal

from hystcomp import ParameterError, PrandtlIshlinskii
from hystcomp.identify._mimo_hammerstein import fit_actuators, frequency_response


def _random_system(rng, n=6, m=3, p=3):
    """A stable discrete system: complex pole pairs of radius 0.9-0.98."""
    blocks = []
    for _ in range(n // 2):
        r, th = rng.uniform(0.9, 0.98), rng.uniform(0.2, 2.5)
        blocks.append(r * np.array([[np.cos(th), -np.sin(th)], [np.sin(th), np.cos(th)]]))
    a = np.zeros((n, n))
    for i, blk in enumerate(blocks):
        a[2 * i : 2 * i + 2, 2 * i : 2 * i + 2] = blk
    return a, rng.normal(size=(n, m)), rng.normal(size=(p, n)), rng.normal(size=(p, m)) * 0.3


def test_frequency_response_equals_scipy_per_channel():
    rng = np.random.default_rng(1)
    a, b, c, d = _random_system(rng)
    w = np.linspace(0.01, 3.1, 17)
    g = frequency_response(a, b, c, d, np.exp(1j * w), delays=[0, 2, 1])
    for i, k in enumerate([0, 2, 1]):
        for o in range(3):
            num, den = signal.ss2tf(a, b, c, d, input=i)
            _, h = signal.freqz(num[o], den, worN=w)
            np.testing.assert_allclose(g[:, o, i], h * np.exp(-1j * w * k), rtol=1e-8, atol=1e-10)


def _true_actuators():
    thr = np.array([0.25, 0.5, 1.0, 1.5])
    return [
        PrandtlIshlinskii(thr, [0.3, 0.2, 0.1, 0.05], k=0.8, g1=-2.0),
        PrandtlIshlinskii(thr, [0.1, 0.25, 0.0, 0.1], k=1.1, g1=-2.0),
        PrandtlIshlinskii(thr, [0.4, 0.0, 0.15, 0.02], k=0.6, g1=-2.0),
    ]


def _experiments(rng, a, b, c, d, actuators, delays, n_exp=4, period=512, reps=3):
    """Periodic multisines through the true actuators and scipy's dlsim; the
    last period of each (steady state)."""
    k = np.arange(1, 40)
    out = []
    for _ in range(n_exp):
        t = np.arange(period)[:, None]
        phases = rng.uniform(0, 2 * np.pi, size=(len(k), 3))
        u = 2.0 + 1.2 / len(k) ** 0.5 * sum(
            np.cos(2 * np.pi * kk * t / period + phases[j]) for j, kk in enumerate(k)
        )
        whole = np.tile(u, (reps, 1))
        z = np.column_stack([h.simulate(whole[:, i]) for i, h in enumerate(actuators)])
        z = np.column_stack(
            [np.r_[np.zeros(dl), z[: len(z) - dl, i]] for i, dl in enumerate(delays)]
        )
        _, y, _ = signal.dlsim((a, b, c, d, 1.0), z)
        out.append((u, y[-period:] + np.array([0.5, -1.0, 2.0])))
    return out


def test_recovers_the_true_actuators_and_offsets():
    rng = np.random.default_rng(2)
    a, b, c, d = _random_system(rng)
    true = _true_actuators()
    delays = [1, 0, 2]
    periods = _experiments(rng, a, b, c, d, true, delays, reps=12)
    fitted, y0 = fit_actuators(
        periods, a, b, c, d, delays=delays, centres=[2.0] * 3, thresholds=true[0].thresholds
    )
    for h, t in zip(fitted, true, strict=True):
        assert h.k == pytest.approx(t.k, abs=1e-6)
        np.testing.assert_allclose(h.weights, t.weights, atol=1e-6)
    np.testing.assert_allclose(y0, [0.5, -1.0, 2.0], atol=1e-6)


def test_default_thresholds_predict_the_steady_state():
    rng = np.random.default_rng(3)
    a, b, c, d = _random_system(rng)
    true = _true_actuators()
    periods = _experiments(rng, a, b, c, d, true, [0, 0, 0], reps=12)
    fitted, y0 = fit_actuators(periods[:3], a, b, c, d, n=12)
    # the held-out experiment, simulated by scipy through the fitted actuators
    u, y = periods[3]
    whole = np.tile(u, (12, 1))
    z = np.column_stack([h.simulate(whole[:, i]) for i, h in enumerate(fitted)])
    _, pred, _ = signal.dlsim((a, b, c, d, 1.0), z)
    err = np.sqrt(np.mean((pred[-len(u) :] + y0 - y) ** 2)) / np.ptp(y)
    assert err < 0.01
    assert all(h.k >= 1e-3 and (h.weights >= 0).all() for h in fitted)


def test_bad_periods_name_the_parameter():
    rng = np.random.default_rng(4)
    a, b, c, d = _random_system(rng)
    with pytest.raises(ParameterError, match="periods"):
        fit_actuators([], a, b, c, d)
    with pytest.raises(ParameterError, match=r"periods\[0\].*3 inputs"):
        fit_actuators([(np.zeros((16, 2)), np.zeros((16, 3)))], a, b, c, d)
    with pytest.raises(ParameterError, match=r"periods\[0\].*finite"):
        fit_actuators([(np.full((16, 3), np.nan), np.zeros((16, 3)))], a, b, c, d)
    with pytest.raises(ParameterError, match="thresholds"):
        fit_actuators([(np.ones((16, 3)), np.zeros((16, 3)))], a, b, c, d, thresholds=[[-1.0]])
