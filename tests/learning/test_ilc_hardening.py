"""Iterative control against plants and callbacks that misbehave: complex outputs
are refused (not cut to their real part), and a callback that raises keeps the
trials done, as a failed trial does."""

from __future__ import annotations

import numpy as np
import pytest

import hystcomp
from hystcomp import IterativeControl, TrialError

V_D = np.linspace(0.0, 1.0, 50)


def test_a_plant_returning_complex_values_raises_trial_error():
    def plant(u):
        return u + 1e-3j * u

    with pytest.raises(TrialError, match="complex") as info:
        IterativeControl(0.5).run(plant, V_D, iterations=3, progress=False)
    assert info.value.trial == 0


def test_a_callback_that_raises_keeps_the_trials_done():
    calls = []

    def callback(k, u, v):
        calls.append(k)
        if k == 2:
            raise RuntimeError("amplifier tripped")

    with pytest.raises(TrialError, match="callback raised RuntimeError") as info:
        IterativeControl(0.5).run(
            lambda u: 0.8 * u, V_D, iterations=10, callback=callback, progress=False
        )
    err = info.value
    assert err.trial == 2 and calls == [0, 1, 2]
    res = err.result
    assert res.trials == 3 and res.e_max.size == 3
    # the recorded errors are those of the plant v = 0.8 u under u_{k+1} = u_k + 0.5 e_k,
    # computed independently here
    u, expect = np.zeros_like(V_D), []
    for _ in range(3):
        e = V_D - 0.8 * u
        expect.append(np.abs(e).max() / np.ptp(V_D) * 100)
        u = u + 0.5 * e
    np.testing.assert_allclose(res.e_max, expect, rtol=1e-12)
    assert isinstance(err, hystcomp.HystcompError)
