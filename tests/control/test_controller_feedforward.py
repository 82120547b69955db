"""The Controller's periodic feedforward: one period played back by sample count
through the compensator in place of the previewed reference. Checked against the
command written out here from its equations (the compensator stepped on its own,
the PID as its difference equation), over several periods; a refused sample does
not advance the playback; the file round trip; files without it load as before."""

from __future__ import annotations

import json

import numpy as np
import pytest

import hystcomp
from hystcomp import ParameterError, StateError

DT = 1e-4


def parts():
    pid = hystcomp.PID(0.2, 0.04, 0.05, DT)
    H = hystcomp.PrandtlIshlinskii.exponential(8, 0.12, 0.8, 1.2, 1.0, 1.0, 0.1)
    ff = 0.5 + 0.4 * np.sin(2 * np.pi * np.arange(41) / 41) ** 3
    return pid, H.inverse(), ff


def pid_by_hand(pid, e):
    """Gc(z) = kp + ki z/(z-1) + kd (z-1)/z on the error sequence, from rest."""
    out, integral, prev = np.empty(e.size), 0.0, 0.0
    for k, x in enumerate(e):
        integral += pid.ki * x
        out[k] = pid.kp * x + integral + pid.kd * (x - prev)
        prev = x
    return out


@pytest.mark.parametrize("with_compensator", [True, False])
def test_the_command_is_the_compensator_on_the_period_plus_the_pid(with_compensator):
    pid, Hinv, ff = parts()
    comp = Hinv if with_compensator else None
    c = hystcomp.Controller(pid, None, comp, dt=DT, delay=3, feedforward=ff)
    n = 3 * ff.size + 17  # the playback wraps three times
    rng = np.random.default_rng(3)
    r = np.sin(np.arange(n) * 0.05)
    y = r + 0.01 * rng.normal(size=n)
    u = c.run(r, y)
    played = ff[np.arange(n) % ff.size]
    uff = Hinv.stepper().simulate(played) if with_compensator else played
    want = uff + pid_by_hand(pid, r - y)
    np.testing.assert_allclose(u, want, rtol=0, atol=1e-12)
    # step() plays the same, whatever the preview; the position is in the state.
    c.reset()
    stepped = [c.step(float(r[k]), float(y[k]), 123.0) for k in range(n)]
    np.testing.assert_array_equal(stepped, u)
    assert c.state[-1] == n % ff.size
    c.reset()
    assert c.state[-1] == 0


def test_a_refused_sample_does_not_advance_the_playback():
    pid, Hinv, ff = parts()
    c = hystcomp.Controller(pid, None, Hinv, dt=DT, feedforward=ff)
    twin = c.__copy__()
    for _ in range(5):
        c.step(0.1, 0.0)
        twin.step(0.1, 0.0)
    with pytest.raises(ParameterError, match="error"):
        c.step(1e308, -1e308)  # r - y overflows: refused
    with pytest.raises(ParameterError):
        c.run([0.1, 1.7e308], [0.0, -1.7e308])  # a block refused whole
    assert c.state[-1] == 5
    np.testing.assert_array_equal(c.state, twin.state)
    assert c.step(0.2, 0.1) == twin.step(0.2, 0.1)


def test_the_state_restores_the_position_and_refuses_a_bad_one():
    pid, Hinv, ff = parts()
    c = hystcomp.Controller(pid, None, Hinv, dt=DT, feedforward=ff)
    plain = hystcomp.Controller(pid, None, Hinv, dt=DT)
    assert c.state_len == plain.state_len + 1
    for _ in range(50):
        c.step(0.3, 0.2)
    s = c.state
    assert s[-1] == 50 - ff.size
    other = hystcomp.Controller(pid, None, Hinv, dt=DT, feedforward=ff)
    other.state = s
    assert other.step(0.3, 0.2) == c.step(0.3, 0.2)
    for bad in (ff.size, -1.0, 2.5):
        s[-1] = bad
        with pytest.raises(StateError, match="feedforward"):
            other.state = s


def test_the_file_round_trip_and_old_files(tmp_path):
    pid, Hinv, ff = parts()
    c = hystcomp.Controller(pid, None, Hinv, dt=DT, delay=2, feedforward=ff)
    path = hystcomp.save(c, tmp_path / "ff.json")
    text = json.loads(path.read_text())
    assert text["params"]["feedforward"] == ff.tolist()
    back = hystcomp.load(path)
    assert back == c
    np.testing.assert_array_equal(back.feedforward, ff)
    r = np.linspace(0.0, 1.0, 200)
    np.testing.assert_array_equal(back.run(r, r * 0.9), c.run(r, r * 0.9))
    # A file without the key is a controller without a feedforward, as before.
    del text["params"]["feedforward"]
    old = hystcomp.Controller.from_dict(text)
    assert old.feedforward is None
    assert old.state_len == c.state_len - 1
    assert old == hystcomp.Controller(pid, None, Hinv, dt=DT, delay=2)


def test_bad_feedforwards_are_refused_naming_it(tmp_path):
    pid, Hinv, ff = parts()
    for bad in ([], [0.0, np.nan], [[0.1, 0.2]], "abc"):
        with pytest.raises(ParameterError, match="feedforward"):
            hystcomp.Controller(pid, None, Hinv, dt=DT, feedforward=bad)
    d = hystcomp.Controller(pid, None, Hinv, dt=DT).to_dict()
    d["params"]["feedforward"] = [0.0] * ((1 << 20) + 1)
    with pytest.raises(hystcomp.ModelFileError, match="feedforward"):
        hystcomp.Controller.from_dict(d)
    d["params"]["feedforward"] = []
    with pytest.raises(hystcomp.ModelFileError, match="feedforward"):
        hystcomp.Controller.from_dict(d)
