"""noise_floor: each estimator against the noise a recording was made with, on
synthetic signals and on the lightly damped simulated stage (several noise
draws)."""

from __future__ import annotations

import numpy as np
import pytest

import hystcomp
from hystcomp import ParameterError
from hystcomp.identify import noise_floor
from hystcomp.stages import lightly_damped_stage


def test_period_differences_on_a_periodic_signal_with_drift():
    rng = np.random.default_rng(3)
    one = np.cumsum(rng.normal(size=500))  # an arbitrary periodic response
    clean = np.tile(one, 20) + np.linspace(0.0, 5.0, 10_000)  # and a slow drift
    for sigma in (0.01, 0.3):
        got = noise_floor(clean + rng.normal(0.0, sigma, clean.size), period=500)
        assert got == pytest.approx(sigma, rel=0.05)
    # the same period in seconds
    y = clean + rng.normal(0.0, 0.3, clean.size)
    assert noise_floor(y, 1e-3, period=0.5) == noise_floor(y, period=500)


def test_quiet_stretch_ignores_drift_and_a_spike():
    rng = np.random.default_rng(4)
    t = np.arange(4000) * 5e-5
    y = 3.0 + 0.2 * (1 - np.exp(-t / 0.05)) + rng.normal(0.0, 0.005, t.size)
    y[2000] += 1.0
    assert noise_floor(y, quiet=(1000, 4000)) == pytest.approx(0.005, rel=0.1)
    assert noise_floor(y, quiet=slice(1000, None)) == noise_floor(y, quiet=(1000, 4000))


def test_smoothing_residual_on_a_slow_signal():
    rng = np.random.default_rng(5)
    t = np.arange(20_000) * 1e-4
    y = 10 * np.sin(2 * np.pi * t) + rng.normal(0.0, 0.02, t.size)
    assert noise_floor(y) == pytest.approx(0.02, rel=0.1)


@pytest.fixture(scope="module")
def recordings():
    stage = lightly_damped_stage()
    ex = hystcomp.excitation(stage.dt, 0.0, 150.0)
    return stage, ex, [stage.record(ex.u, seed=s) for s in range(3)]


def test_within_a_factor_2_on_the_lightly_damped_stage(recordings):
    stage, ex, ys = recordings
    a, b = ex.segments["dynamics"]
    P = int(round(0.1 / stage.dt))
    for y in ys:
        for got in (
            noise_floor(y[a + 2 * P : b], period=P),
            noise_floor(y[: ex.segments["hysteresis"][1]]),
        ):
            assert 0.5 * stage.noise_rms <= got <= 2 * stage.noise_rms


def test_quiet_stretch_on_the_lightly_damped_stage():
    stage = lightly_damped_stage()
    n = int(0.5 / stage.dt)
    u = np.r_[np.linspace(0.0, 75.0, n), np.full(n, 75.0)]  # a ramp, then held
    for seed in range(3):
        got = noise_floor(stage.record(u, seed=seed), quiet=(n + n // 2, 2 * n))
        assert 0.5 * stage.noise_rms <= got <= 2 * stage.noise_rms


@pytest.mark.parametrize(
    ("kwargs", "match"),
    [
        (dict(quiet=(0, 100), period=10), "quiet: expected either"),
        (dict(period=600), "period: expected at least two periods"),
        (dict(quiet=(0, 5)), "quiet: expected at least 16"),
        (dict(quiet=(0, 5000)), "quiet: expected at least 16"),
        (dict(quiet="all"), "quiet: expected a slice"),
        (dict(dt=1e-3, period=0.0105), "period: expected a whole number"),
    ],
)
def test_bad_arguments_name_the_parameter(kwargs, match):
    with pytest.raises(ParameterError, match=match):
        noise_floor(np.random.default_rng(0).normal(size=1000), **kwargs)
    with pytest.raises(ParameterError, match="y: expected at least 16"):
        noise_floor(np.zeros(8))
