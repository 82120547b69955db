"""The PID judged on the worse of the identified G and the measured FRF: a
measured response with more gain than G scales the PID down until the FRF meets
the gain margin; one whose phase no PID gain can save is refused, naming the
margin and both figures."""

from __future__ import annotations

import numpy as np
import pytest

from hystcomp import ParameterError
from hystcomp.commissioning._frf import Frf
from hystcomp.commissioning._tuning import _frf_scaled, _judged, _tune_pid
from hystcomp.stages import flexure

DT = 1e-4
SLOPES = (0.8, 1.0, 1.2)


@pytest.fixture(scope="module")
def tuned():
    G = flexure(800.0, 0.05, gain=1.0, delay=1, dt=DT)
    return G, _tune_pid(G, SLOPES, 25.0, 2.0, 45.0)


def _judge(G, frf, pid, slopes, gm_min, pm_min):
    """The design's judgement: scaled to the FRF, then both margins checked."""
    pid = _frf_scaled(frf, pid, slopes, gm_min)
    return (pid, *_judged(G, frf, pid, slopes, gm_min, pm_min))


def measured(G, factor):
    f = np.arange(1, 2501) * 1.0
    _, g = G.freqresp(2 * np.pi * f)
    return Frf(f, factor(f) * g, np.full(f.size, 1e-6), 20)


def test_more_gain_measured_scales_the_pid_down(tuned):
    G, pid = tuned
    out, on_g, on_frf = _judge(G, measured(G, lambda f: 1.5), pid, SLOPES, 2.0, 45.0)
    assert min(r["gain_margin"] for r in on_frf) >= 2.0
    assert out.ki < pid.ki and out.kp / out.ki == pytest.approx(pid.kp / pid.ki)
    # G is the measured response over 1.5: its gain margins are 1.5 times larger
    for a, b in zip(on_g, on_frf, strict=True):
        assert a["gain_margin"] == pytest.approx(1.5 * b["gain_margin"], rel=0.03)


def test_the_same_response_changes_nothing(tuned):
    G, pid = tuned
    out, on_g, on_frf = _judge(G, measured(G, lambda f: 1.0), pid, SLOPES, 2.0, 45.0)
    assert out is pid
    for a, b in zip(on_g, on_frf, strict=True):
        assert b["gain_margin"] == pytest.approx(a["gain_margin"], rel=0.03)


def test_a_response_no_gain_can_save_is_refused_naming_both_figures(tuned):
    G, pid = tuned
    turned = measured(G, lambda f: -1.0)  # the sign turned: no gain gives a margin
    with pytest.raises(
        ParameterError,
        match=r"^(gain|phase)_margin: .* on the measured FRF and .* on the identified G",
    ):
        _judge(G, turned, pid, SLOPES, 2.0, 45.0)
