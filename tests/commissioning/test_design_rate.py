"""design's hysteresis step with a rate-dependent candidate: a method that
needs the sample time is fitted on every sample of the segment, at the
recording's own dt, while the rate-independent families keep their stride; by
default design tries only the rate-independent families (its G carries the
dynamics)."""

from __future__ import annotations

import numpy as np
from scipy.signal import lfilter

import hystcomp
from hystcomp.commissioning import _identification

DT = 1e-4


def test_a_rate_dependent_candidate_is_not_strided():
    n = 3 * _identification.MAX_HYSTERESIS_SAMPLES  # a stride of 3 for the others
    ph = (np.arange(n) * DT * 40.0) % 1.0
    u = 1.0 - np.abs(2.0 * ph - 1.0)
    a = np.exp(-DT / 3e-4)
    H = hystcomp.PrandtlIshlinskii([0.0, 0.2, 0.4], [0.5, 0.3, 0.2], k=0.2)
    y = H.simulate(lfilter([0.0, 1.0 - a], [1.0, -a], u))
    y = y + 1e-3 * np.random.default_rng(1).standard_normal(n)
    best, strides = _identification._fit_hysteresis(
        u, y, (0, n), DT, {"methods": ["rate-pi", "pi-free"], "n": 6}
    )
    assert strides == {"rate-pi": 1, "pi-free": 3}
    rate, pi = best.fits["rate-pi"], best.fits["pi-free"]
    assert rate.model.dt == DT  # the compensator runs at the controller's dt
    # each the whole-record fit of its run, every sample or every third
    assert rate.n_train == n and pi.n_train == n // 3
    # both scored by cross-validation in percent of range; the rows of both runs kept
    assert [r["method"] for r in best.rows] == ["pi-free", "rate-pi"]
    assert best.method == min(best.fits, key=lambda m: best.fits[m].val_e_rms)
    # a segment short enough for no stride: one comparison, every stride 1
    best1, strides1 = _identification._fit_hysteresis(
        u[:3000], y[:3000], (0, 3000), DT, {"methods": ["rate-pi", "pi-free"], "n": 6}
    )
    assert strides1 == {"rate-pi": 1, "pi-free": 1}


def test_design_tries_the_rate_dependent_kind_only_when_asked():
    n = 3000
    ph = (np.arange(n) * DT * 40.0) % 1.0
    u = 1.0 - np.abs(2.0 * ph - 1.0)
    H = hystcomp.PrandtlIshlinskii([0.0, 0.2, 0.4], [0.5, 0.3, 0.2], k=0.2)
    y = H.simulate(u) + 1e-3 * np.random.default_rng(2).standard_normal(n)
    best, strides = _identification._fit_hysteresis(u, y, (0, n), DT, {"n": 4, "levels": 4})
    tried = {r["method"] for r in best.rows}
    assert "rate-pi" not in tried and "pi-free" in tried
    assert set(strides.values()) == {1}
