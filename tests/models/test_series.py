"""Series of blocks: the blocks in turn (against scipy for linear ones), the
reversed inverse and its refusals, state, files, and Cascade as a Series."""

from __future__ import annotations

import json

import numpy as np
import pytest
from scipy import signal

import hystcomp
from hystcomp import NoInverseError, ParameterError

H = hystcomp.PrandtlIshlinskii([0.2, 0.6, 1.0], [0.3, 0.2, 0.1], k=0.7)
S = hystcomp.DeadZone([-0.5, 0.0, 1.0], [0.2, 1.0, 0.3])
DT = 1e-3
LEAD = hystcomp.DiscreteTF([1.0, -0.5], [1.0, -0.2], DT)  # zero 0.5, pole 0.2


def test_blocks_run_in_turn_against_scipy():
    u = np.sin(np.linspace(0, 12, 1500)) * 1.5
    m = hystcomp.Series(H, LEAD, S)
    want = S.simulate(signal.lfilter(LEAD.num, LEAD.den, H.simulate(u)))
    np.testing.assert_allclose(m.simulate(u), want, atol=1e-12)
    assert not m.rate_independent and m.dt == DT
    # python-control systems are taken as linear blocks too
    control = pytest.importorskip("control")
    m2 = hystcomp.Series(H, control.tf([1.0, -0.5], [1.0, -0.2], DT), S)
    np.testing.assert_allclose(m2.simulate(u), want, atol=1e-12)


def test_inverse_is_reversed_and_refused_with_reasons():
    m = hystcomp.Series(H, LEAD, S)
    inv = m.inverse()
    assert [type(b).__name__ for b in inv.blocks] == ["DeadZone", "DiscreteTF", "PrandtlIshlinskii"]
    y = np.sin(np.linspace(0, 12, 1500))
    np.testing.assert_allclose(m.simulate(inv.simulate(y)), y, atol=1e-10)
    delay = hystcomp.DiscreteTF([0.0, 0.5], [1.0, -0.5], DT)
    with pytest.raises(NoInverseError, match=r"blocks\[1\].*num\[0\] = 0"):
        hystcomp.Series(H, delay).inverse()
    nmp = hystcomp.DiscreteTF([1.0, 1.5], [1.0, -0.5], DT)  # zero at -1.5
    with pytest.raises(NoInverseError, match=r"blocks\[0\].*z = -1.5"):
        hystcomp.Series(nmp, H).inverse()
    with pytest.raises(NoInverseError, match=r"blocks\[1\] \(Play\)"):
        hystcomp.Series(H, hystcomp.Play(0.1)).inverse()


def test_state_round_trip_and_files(tmp_path):
    m = hystcomp.Series(H, LEAD, hystcomp.Creep([0.05], [0.1], 1.0, DT), S)
    rng = np.random.default_rng(8)
    u = np.cumsum(rng.normal(0, 0.1, 1200))
    st = m.stepper()
    st.simulate(u[:500])
    saved = st.state
    assert saved.size == H.n + 1 + 1  # plays, the lead's state, one creep section
    st2 = m.stepper()
    st2.state = saved
    np.testing.assert_array_equal(st2.simulate(u[500:]), m.simulate(u)[500:])
    again = hystcomp.load(hystcomp.save(m, tmp_path / "m.json"))
    assert again == m
    assert json.loads((tmp_path / "m.json").read_text())["kind"] == "Series"


def test_bad_blocks_are_named():
    with pytest.raises(ParameterError, match="blocks"):
        hystcomp.Series()
    with pytest.raises(ParameterError, match=r"blocks\[1\]"):
        hystcomp.Series(H, "G")
    other = hystcomp.DiscreteTF([1.0], [1.0], 2 * DT)
    with pytest.raises(ParameterError, match="sample time"):
        hystcomp.Series(LEAD, other)


def test_cascade_is_a_series_with_its_old_files(tmp_path):
    G = hystcomp.DiscreteTF([0.0, 0.2], [1.0, -0.8], DT)
    c = hystcomp.Cascade(H, G)
    assert isinstance(c, hystcomp.Series)
    assert c.H is H and c.G == G and c.blocks == (H, G)
    d = c.to_dict()
    assert d["kind"] == "Cascade" and set(d["params"]) == {"H", "G"}
    assert hystcomp.Model.from_dict(d) == c
    u = np.sin(np.linspace(0, 6, 800))
    np.testing.assert_array_equal(c.simulate(u), G.simulate(H.simulate(u)))
    np.testing.assert_allclose(c.stepper().simulate(u), c.simulate(u), atol=1e-15)
    with pytest.raises(NoInverseError, match="num\\[0\\] = 0"):
        c.inverse()  # G is strictly proper: a delay has no causal inverse
    # a series whose last block is not linear cannot be a loop plant
    pid = hystcomp.PID(0.1, 0.01, 0.0, DT)
    with pytest.raises(ParameterError, match="plant"):
        hystcomp.simulate_loop(hystcomp.Series(H, S), u, pid)
