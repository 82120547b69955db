"""The closed loop honours a strict model's input range, and "converged" means
the error envelope entered its tolerance band and stayed in it."""

from __future__ import annotations

import copy
import json
import math
import pickle

import numpy as np
import pytest

import hystcomp as hc
from hystcomp._signals import triangle
from hystcomp.cli import main

DT = 1e-4


# ---------------------------------------------------------------- strict range
def _strict_loop():
    P = hc.Preisach.gaussian(20, -1.0, 1.0, 2.0, 10.0, strict=True)
    G = hc.DiscreteTF([0.0, 0.1], [1.0, -0.9], DT)
    pid = hc.PID(0.5, 0.02, 0.0, DT)
    # a slow ramp to 3: the command must leave [-1, 1] to follow it
    r = np.linspace(0.0, 3.0, 4000)
    return P, G, pid, r


def _first_out_of_range(P, G, pid, r):
    """An independent loop (y_k from G's difference equation, e = r - y,
    u = PID(e), G driven by P(u)) that returns the first sample whose command
    leaves [u_min, u_max], and that command."""
    b1, a1 = 0.1, -0.9
    y, integ, e_prev = 0.0, 0.0, 0.0
    s = P.stepper()
    hs = hc.Preisach(P.weights, P.u_min, P.u_max).stepper()  # the same, not strict
    del s
    for k, rk in enumerate(r):
        e = rk - y
        integ += e
        u = pid.kp * e + pid.ki * integ + pid.kd * (e - e_prev)
        e_prev = e
        if not P.u_min <= u <= P.u_max:
            return k, u
        h = hs.step(u)
        y = b1 * h - a1 * y
    return None, None


def test_simulate_loop_raises_the_models_error_with_the_partial_result():
    P, G, pid, r = _strict_loop()
    k, u_k = _first_out_of_range(P, G, pid, r)
    assert k is not None and k > 10
    with pytest.raises(hc.ParameterError) as info:
        hc.simulate_loop(hc.Cascade(P, G), r, pid)
    err = info.value
    assert err.sample == k
    res = err.result
    assert isinstance(res, hc.LoopResult)
    # the loop's command is the reference loop's up to rounding (the core's
    # loop may fuse a product and its sum), and the error is the model's own
    # for that command
    assert res.u[k] == pytest.approx(u_k, rel=1e-12)
    with pytest.raises(hc.ParameterError) as exc:
        P.simulate(np.r_[0.0, res.u[k]])
    model_msg = str(exc.value).replace("element 1", f"element {k}")
    assert model_msg in str(err)
    assert np.all(np.abs(res.u[:k]) <= 1.0)
    assert np.isfinite(res.y[: k + 1]).all() and np.isnan(res.y[k + 1 :]).all()
    # the same loop with a non-strict model runs through (it saturates)
    loose = hc.Preisach(P.weights, P.u_min, P.u_max)
    out = hc.simulate_loop(hc.Cascade(loose, G), r, pid)
    np.testing.assert_array_equal(out.u[:k], res.u[:k])
    assert np.abs(out.u).max() > 1.0


def test_loop_stepper_raises_the_same_error_and_stays_stopped():
    P, G, pid, r = _strict_loop()
    k, _ = _first_out_of_range(P, G, pid, r)
    lp = hc.LoopStepper(hc.Cascade(P, G), pid)
    lp.run(r[:10])
    with pytest.raises(hc.ParameterError, match="strict=True") as info:
        lp.run(r[10:])
    assert info.value.sample == k
    y, u, e = info.value.result
    assert y.size == r.size - 10 and np.isnan(y[k - 10 + 1 :]).all()
    assert lp.diverged
    with pytest.raises(hc.DivergenceError):
        lp.run(r[:5])
    lp.reset()
    lp.run(r[:10])


# ---------------------------------------------------------------- convergence
def _reference_convergence(env, dt_period, fraction=0.05):
    """Convergence by the definition, written independently: finite, in the
    band ``env - final <= fraction (peak - final)`` from some period to the
    end, not growing over the last fifth; flat converges at 0."""
    env = [float(v) for v in env]
    if len(env) < 2:
        return math.nan
    if any(not math.isfinite(v) for v in env):
        return None
    final, peak = env[-1], max(env)
    band = fraction * (peak - final)
    start = min(int(0.8 * len(env)), len(env) - 2)
    if final - env[start] > max(band, 1e-9 * peak):
        return None
    if peak - final <= 1e-9 * peak:
        return 0.0
    p = len(env)
    while p > 0 and env[p - 1] - final <= band:
        p -= 1
    return p * dt_period


def _signal(env, period):
    """An error whose per-period max |e| is ``env``."""
    e = np.zeros(len(env) * period)
    for i, v in enumerate(env):
        e[i * period + period // 2] = -v if i % 2 else v
    return e


ENVELOPES = {
    "decaying": [10, 5, 2, 1, 0.6, 0.5, 0.5, 0.5, 0.5, 0.5],
    "flat": [3.0] * 10,
    "growing": list(np.linspace(2.5, 12.9, 40)),
    "decays_then_grows": [10, 5, 1, 0.5, 0.5, 0.5, 0.5, 0.5, 2, 4],
    "nan": [10, 5, 1, float("nan"), 0.5, 0.5],
    "inf": [10, 5, 1, 0.5, float("inf")],
    "noisy_floor": [10, 3, 1, 0.52, 0.5, 0.51, 0.5, 0.52, 0.51, 0.505],
    "two": [1.0, 2.0],
}


@pytest.mark.parametrize("name", sorted(ENVELOPES))
def test_convergence_time_matches_the_definition(name):
    env = ENVELOPES[name]
    period, dt = 8, 0.5
    want = _reference_convergence(env, period * dt)
    got = hc.convergence_time(_signal(env, period), period, dt)
    if want is None:
        assert got is None
    else:
        assert got == pytest.approx(want)


def test_envelopes_by_hand():
    period, dt = 4, 1.0
    ct = hc.convergence_time
    assert ct(_signal(ENVELOPES["decaying"], period), period, dt) == 4 * period * dt
    assert ct(_signal(ENVELOPES["flat"], period), period, dt) == 0.0
    assert ct(_signal(ENVELOPES["growing"], period), period, dt) is None
    assert ct(_signal(ENVELOPES["decays_then_grows"], period), period, dt) is None
    assert ct(_signal(ENVELOPES["nan"], period), period, dt) is None
    assert ct(_signal(ENVELOPES["inf"], period), period, dt) is None


def test_an_unstable_rc_loop_does_not_converge():
    G = hc.DiscreteTF([0.0, 0.1], [1.0, -0.9], DT)
    period = 400
    pid = hc.PID(0.015, 0.015, 0.06, DT)  # the settings of ``hystcomp rc``
    rc = hc.RepetitiveControl.with_cutoff(period, 1.5, 250.0, DT, m1=6, m2=0)
    r = triangle(25.0, 4.0, DT, 40)
    res = hc.simulate_loop(G, r, pid, rc=rc)
    env = res.envelope
    assert env[0] == pytest.approx(2.5, abs=0.05) and env[-1] == pytest.approx(12.9, abs=0.05)
    assert res.e_max == pytest.approx(161.209, abs=1e-3)
    assert np.all(np.diff(env[-8:]) > 0)  # grows over the last fifth
    assert res.convergence_time is None
    assert "did not converge" in repr(res)


def test_cli_rc_says_did_not_converge(tmp_path, capsys):
    tf = tmp_path / "tf.json"
    hc.save(hc.DiscreteTF([0, 0.1], [1, -0.9], 1e-4), tf)
    main(["rc", "--plant", str(tf)])
    out = capsys.readouterr().out
    assert "did not converge" in out and "converged after" not in out
    main(["rc", "--plant", str(tf), "--json"])
    data = json.loads(capsys.readouterr().out)
    assert data["convergence_time"] is None
    assert data["e_max"] == pytest.approx(161.209, abs=1e-3)


def test_divergence_result_has_no_convergence_time():
    G = hc.DiscreteTF([0.0, 1.0], [1.0], DT)
    pid = hc.PID(3.0, 0.0, 0.0, DT)
    with pytest.raises(hc.DivergenceError) as info:
        hc.simulate_loop(G, np.ones(400), pid, period=20, divergence_bound=1e3)
    assert np.isnan(info.value.result.envelope).any()
    assert info.value.result.convergence_time is None


# ---------------------------------------------------------------- loop stepper copies
def _loop():
    G = hc.DiscreteTF([0.0, 0.1, 0.05], [1.0, -1.2, 0.45], DT)
    pid = hc.PID(0.2, 0.05, 0.1, DT)
    rc = hc.RepetitiveControl.with_cutoff(100, 0.5, 250.0, DT, m1=3, m2=1)
    H = hc.Play(0.05)
    return hc.Cascade(H, G), pid, rc


@pytest.mark.parametrize("how", [copy.copy, copy.deepcopy])
def test_a_loop_stepper_copy_is_independent_and_bit_for_bit(how):
    plant, pid, rc = _loop()
    r = np.sin(np.arange(1000) * 2 * np.pi / 100)
    whole = hc.simulate_loop(plant, r, pid, rc=rc)
    lp = hc.LoopStepper(plant, pid, rc)
    lp.run(r[:300])
    c = how(lp)
    c.run(-r[:150])  # the copy moves elsewhere
    assert lp.samples == 300 and c.samples == 450
    c2 = how(lp)
    for s in (lp, c2):
        y, u, e = s.run(r[300:])
        np.testing.assert_array_equal(y, whole.y[300:])
        np.testing.assert_array_equal(u, whole.u[300:])
        np.testing.assert_array_equal(e, whole.e[300:])


def test_pickling_a_loop_stepper_is_refused_clearly():
    plant, pid, rc = _loop()
    with pytest.raises(hc.StateError, match="cannot be pickled"):
        pickle.dumps(hc.LoopStepper(plant, pid, rc))
