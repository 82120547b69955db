"""The lightly damped stages: their linear part against the continuous-time modal
model discretised by scipy, their hysteresis width, creep and noise."""

from __future__ import annotations

import numpy as np
import pytest
import scipy.signal as ss

from hystcomp import ParameterError
from hystcomp.stages import ModalStage, lightly_damped_stage, off_axis_stage


def continuous(stage: ModalStage):
    """The modes as one continuous transfer function (numpy polynomials in s)."""
    num, den = (np.array([1.0]) if stage.series else np.array([0.0])), np.array([1.0])
    for f, zeta, r in stage.modes:
        wn = 2 * np.pi * f
        b, a = np.array([r * wn**2]), np.array([1.0, 2 * zeta * wn, wn**2])
        if stage.series:
            num, den = np.polymul(num, b / r), np.polymul(den, a)
        else:
            num, den = np.polyadd(np.polymul(num, a), np.polymul(b, den)), np.polymul(den, a)
    return num, den


@pytest.mark.parametrize("make", [lightly_damped_stage, off_axis_stage])
def test_modes_match_scipy_zoh(make):
    stage = make()
    num, den = continuous(stage)
    bd, ad, _ = ss.cont2discrete((num, den), stage.dt, method="zoh")
    w = np.linspace(0.01, 0.99 * np.pi, 500)
    _, ref = ss.freqz(np.ravel(bd), ad, worN=w)
    ref = ref * np.exp(-1j * w * stage.delay)
    _, got = stage.G.freqresp(w / stage.dt)
    assert np.allclose(got, ref, rtol=1e-6, atol=1e-9)


def test_lightly_damped_peaks_and_delay():
    stage = lightly_damped_stage()
    assert stage.dt == 5e-5 and stage.delay == 2 and stage.input_range == (0.0, 150.0)
    f = np.linspace(10.0, 9000.0, 90_000)
    _, g = stage.G.freqresp(2 * np.pi * f)
    m = np.abs(g)
    peaks = np.flatnonzero((m[1:-1] > m[:-2]) & (m[1:-1] > m[2:])) + 1
    # a series of unit-gain modes: 1/(2 zeta) at 800 Hz times the 2.3 kHz mode's
    # gain there, 1/(1 - (800/2300)^2)
    assert f[peaks] == pytest.approx([800.0, 2300.0], rel=0.01)
    assert m[peaks[0]] == pytest.approx(1 / 0.04 / (1 - (800 / 2300) ** 2), rel=0.02)
    impulse = stage.G.simulate(np.r_[1.0, np.zeros(9)])
    # the hold's sample, then the two of the input delay
    assert np.all(impulse[:3] == 0) and impulse[3] > 0


def test_off_axis_sensor_is_non_minimum_phase():
    stage = off_axis_stage()
    num, _ = continuous(stage)
    assert np.roots(num).real.max() > 0  # a right-half-plane zero of the modal sum
    assert np.abs(stage.G.zeros()).max() > 1.0
    assert stage.G.dcgain() == pytest.approx(1.0, rel=1e-6)


@pytest.mark.parametrize("make", [lightly_damped_stage, off_axis_stage])
def test_hysteresis_width_and_linear_part(make):
    stage = make()
    lo, hi = stage.input_range
    up = np.linspace(lo, hi, 3001)
    h = stage.H.simulate(np.r_[up, up[::-1]])
    width = np.max(np.abs(h[:3001] - h[3001:][::-1])) / np.ptp(h)
    assert 0.08 < width < 0.18  # about Leang & Devasia's 12 %
    u = np.random.default_rng(1).uniform(lo, hi, 4000)
    x = stage.H.simulate(u)
    # the creep's own sections, written out: x_j[k+1] = a x_j[k] + (1 - a) x[k]
    c = stage.creep
    out = c.c0 * x
    for tau, w in zip(c.taus, c.weights, strict=True):
        a = np.exp(-stage.dt / tau)
        out = out + w * ss.lfilter([0.0, 1 - a], [1.0, -a], x)
    assert np.allclose(stage.simulate(u), stage.G.simulate(out), atol=1e-9)
    assert np.allclose(stage.linear.simulate(x), stage.G.simulate(out), rtol=1e-6, atol=1e-6)


def test_record_adds_the_stated_noise():
    stage = lightly_damped_stage()
    u = np.full(20_000, 10.0)
    e = [np.std(stage.record(u, seed=s) - stage.simulate(u)) for s in range(3)]
    assert np.allclose(e, 0.005, rtol=0.05)
    with pytest.raises(ParameterError, match="u: expected commands within"):
        stage.simulate([-1.0, 0.0])
    with pytest.raises(ParameterError, match="nosie"):
        lightly_damped_stage(nosie=1.0)
