"""The multi-axis controller and its loop, against independent references: with
M = I it is the axes stepped on their own; with a general M it is numpy's
``M @ r``, ``M @ y`` fed to each single-axis Controller; the core's loop equals a
slow Python loop of the plant's stepper and the controller's step; files,
pickles and copies keep it; every bad input is refused naming the parameter."""

from __future__ import annotations

import copy
import json
import pickle

import numpy as np
import pytest

import hystcomp
from hystcomp import ModelFileError, ParameterError, StateError
from hystcomp.control import PID, Controller, MimoController, simulate_mimo_loop
from hystcomp.models import LFR, Duhem, Hammerstein, Play, PrandtlIshlinskii, StateSpace

DT = 1e-4


def axes() -> list[Controller]:
    """Two different axes: a PI with a P-I compensator previewed by 2 samples; a
    PID with command limits previewed by 1."""
    H = PrandtlIshlinskii([0.0, 0.05, 0.15], [0.6, 0.2, 0.1])
    return [
        Controller(PID(0.3, 0.05, 0.0, DT), None, H.inverse(), dt=DT, delay=2),
        Controller(PID(0.2, 0.04, 0.01, DT), dt=DT, delay=1, u_min=-2.0, u_max=2.0),
    ]


def signals(n: int, p: int, seed: int) -> tuple[np.ndarray, np.ndarray]:
    """A smooth reference and a measurement near it, ``(n, p)`` each."""
    k = np.arange(n)[:, None]
    c = np.arange(p)[None, :]
    r = 0.4 * np.sin(2 * np.pi * k * (c + 1) / 300 + c) + 0.5
    y = r + 0.05 * np.random.default_rng(seed).standard_normal((n, p))
    return r, y


def plant(d: float = 0.0) -> Hammerstein:
    """A coupled stage: a play and a P-I actuator, then a coupled second-order
    linear part, its second input delayed (``d`` from input 0 straight to output
    1, a direct feedthrough)."""
    pi = PrandtlIshlinskii([0.0, 0.1, 0.3], [0.6, 0.2, 0.1])
    linear = StateSpace(
        [[0.8, 0.1], [-0.1, 0.85]],
        [[0.2, 0.05], [0.04, 0.15]],
        [[1.0, 0.2], [0.1, 1.0]],
        [[0.0, 0.0], [d, 0.0]],
        DT,
        delays=[0, 1],
    )
    return Hammerstein([Play(0.02), pi], linear)


def test_the_identity_is_each_axis_on_its_own():
    c = MimoController(np.eye(2), axes())
    each = axes()
    r, y = signals(300, 2, seed=1)
    for k in range(300):
        u = c.step(r[k], y[k])
        for j in range(2):
            assert u[j] == each[j].step(float(r[k, j]), float(y[k, j])), (k, j)
    # the block form previews each axis by its own delay, as Controller.run does
    c.reset()
    u = c.run(r, y)
    for j, a in enumerate(axes()):
        np.testing.assert_array_equal(u[:, j], a.run(r[:, j], y[:, j]))


def test_a_general_decoupler_is_numpys_rows_into_each_axis():
    M = np.array([[0.9, -0.2, 0.1], [0.3, 1.1, -0.4]])  # p = 3 outputs, m = 2 axes
    c = MimoController(M, axes())
    assert (c.inputs, c.outputs) == (3, 2)
    each = axes()
    r, y = signals(250, 3, seed=2)
    ahead, _ = signals(250, 3, seed=3)
    for k in range(250):
        u = c.step(r[k], y[k], ahead[k])
        rd, yd, ad = M @ r[k], M @ y[k], M @ ahead[k]
        want = [each[j].step(rd[j], yd[j], ad[j]) for j in range(2)]
        np.testing.assert_allclose(u, want, rtol=1e-12, atol=1e-12)
    # run: axis j's compensator takes row j of M r[min(k + delay_j, n - 1)]
    c.reset()
    u = c.run(r, y)
    each = axes()
    n = len(r)
    for k in range(n):
        for j, a in enumerate(each):
            rk = M @ r[min(k + a.delay, n - 1)]
            want = a.step((M @ r[k])[j], (M @ y[k])[j], rk[j])
            assert abs(u[k, j] - want) <= 1e-12 * (1 + abs(want)), (k, j)


def slow_loop(c: MimoController, G: Hammerstein, r: np.ndarray, w: np.ndarray):
    """The loop written out in Python: ``y_k`` from a copy of the plant's stepper
    stepped with zeros (no feedthrough: the output does not depend on it), the
    controller's step, then the plant's real step."""
    st = G.stepper()
    c = copy.copy(c)
    c.reset()
    ys, us = [], []
    for k in range(len(r)):
        y = st.copy().step(np.zeros(G.inputs))
        u = c.step(r[k], y + w[k])
        st.step(u)
        ys.append(y)
        us.append(u)
    return np.array(ys), np.array(us)


def lfr() -> LFR:
    """The coupled linear part with a hysteretic stiffness inside its loop: a
    play on the first state, fed back into both states."""
    linear = plant().linear
    return LFR(linear, [[-0.05], [0.02]], [[0.0], [0.0]], [[1.0, 0.0]], [[0.0, 0.0]], [Play(0.01)])


PLANTS = {
    "hammerstein": plant,
    "lfr": lfr,
    "state_space": lambda: plant().linear,
}


@pytest.mark.parametrize("make", PLANTS.values(), ids=PLANTS.keys())
def test_the_core_loop_is_the_loop_written_out(make):
    M = np.array([[0.95, -0.2], [-0.1, 1.1]])
    c = MimoController(M, axes())
    G = make()
    r, _ = signals(600, 2, seed=4)
    w = 1e-3 * np.random.default_rng(5).standard_normal(r.shape)
    res = simulate_mimo_loop(c, G, r, noise=w, preview=False)
    ys, us = slow_loop(c, G, r, w)
    np.testing.assert_array_equal(res.y, ys)
    np.testing.assert_array_equal(res.u, us)
    np.testing.assert_array_equal(res.e, r - (ys + w))
    assert not res.diverged and res.diverged_at is None
    assert res.y.shape == (600, 2) and res.u.shape == (600, 2)
    np.testing.assert_array_equal(res.t, np.arange(600) * DT)
    # the controller's own state is neither used nor changed
    np.testing.assert_array_equal(c.state, MimoController(M, axes()).state)
    # the metrics: per output, percent of its reference range, over the period
    res = simulate_mimo_loop(c, G, r, noise=w, preview=False, period=300)
    for i in range(2):
        e = res.e[300:600, i]
        span = np.ptp(r[:, i])
        assert res.e_max[i] == pytest.approx(np.abs(e).max() / span * 100)
        assert res.e_rms[i] == pytest.approx(np.sqrt(np.mean(e**2)) / span * 100)


def test_a_preview_leads_each_axis_by_its_delay():
    M = np.array([[1.0, 0.1], [0.0, 1.0]])
    c = MimoController(M, axes())
    G = plant()
    r, _ = signals(200, 2, seed=6)
    res = simulate_mimo_loop(c, G, r)  # preview by default, as Controller.simulate
    st, each, n = G.stepper(), axes(), len(r)
    for k in range(n):
        y = st.copy().step(np.zeros(2))
        np.testing.assert_array_equal(res.y[k], y)
        u = [
            a.step((M @ r[k])[j], (M @ y)[j], (M @ r[min(k + a.delay, n - 1)])[j])
            for j, a in enumerate(each)
        ]
        np.testing.assert_allclose(res.u[k], u, rtol=1e-12, atol=1e-14)
        st.step(res.u[k])


def test_a_diverging_loop_says_so_and_keeps_its_partial_signals():
    bad = Controller(PID(-3.0, 0.0, 0.0, DT), dt=DT)
    c = MimoController(np.eye(2), [bad, bad])
    G = plant()
    res = simulate_mimo_loop(c, G, np.ones((300, 2)), divergence_bound=10.0)
    assert res.diverged
    k = res.diverged_at
    assert 0 < k < 300
    assert np.isnan(res.y[k:]).all() and np.isnan(res.u[k:]).all()
    assert np.isfinite(res.y[:k]).all() and np.abs(res.y[:k]).max() <= 10.0
    assert "diverged" in repr(res)


def test_files_pickles_and_copies_keep_it(tmp_path):
    c = MimoController(
        [[1.0, -0.1], [0.05, 0.9]], axes(), units={"input_units": "V", "output_units": "um"}
    )
    r, y = signals(50, 2, seed=7)
    c.run(r, y)
    path = hystcomp.save(c, tmp_path / "mimo.json")
    d = json.loads(path.read_text())
    assert d["kind"] == "MimoController" and len(d["params"]["axes"]) == 2
    assert d["params"]["axes"][0]["kind"] == "Controller"
    back = hystcomp.load(path)
    assert isinstance(back, MimoController) and back == c
    assert back.units == {"input_units": "V", "output_units": "um"}
    np.testing.assert_array_equal(back.decoupler, c.decoupler)
    # pickles and copies carry the state; copies step on their own
    for other in (pickle.loads(pickle.dumps(c)), copy.copy(c), copy.deepcopy(c)):
        np.testing.assert_array_equal(other.state, c.state)
        np.testing.assert_array_equal(other.step(r[0], y[0]), copy.copy(c).step(r[0], y[0]))
    before = c.state
    copy.copy(c).step(r[0], y[0])
    np.testing.assert_array_equal(c.state, before)
    # the flat state is each axis's, axis 0 first, and restores
    lens = [a.state_len for a in c.axes]
    assert c.state_len == sum(lens) == c.state.size
    fresh = MimoController(c.decoupler, axes())
    fresh.state = c.state
    np.testing.assert_array_equal(fresh.step(r[1], y[1]), c.step(r[1], y[1]))
    fresh.reset()
    np.testing.assert_array_equal(fresh.state, MimoController(c.decoupler, axes()).state)


def test_a_refused_sample_changes_no_axis():
    # axis 1's compensator inverts a Duhem model limited to u in [-1, 1]: it has
    # no command for a reference of 5, so the sample is refused, and axis 0
    # (stepped first) is restored too
    H = Duhem(2.0, [0.0, 1.0], [0.8], u_range=(-1.0, 1.0))
    a = axes()
    a[1] = Controller(PID(0.2, 0.04, 0.0, DT), None, H.inverse(), dt=DT)
    c = MimoController(np.eye(2), a)
    for k in range(20):
        c.step([0.01 * k, 0.01 * k], [0.0, 0.0])
    before = c.state
    with pytest.raises(ParameterError) as exc:
        c.step([0.1, 5.0], [0.0, 0.0])
    assert exc.value.parameter == "compensator"
    np.testing.assert_array_equal(c.state, before)
    with pytest.raises(ParameterError) as exc:
        c.run([[0.1, 0.1], [0.1, 5.0]], np.zeros((2, 2)))
    assert exc.value.parameter == "compensator"
    np.testing.assert_array_equal(c.state, before)


def test_bad_inputs_are_refused_naming_the_parameter():
    c = MimoController(np.eye(2), axes())
    before = c.state
    nan = np.nan
    for args, name in [
        (([0.1], [0.0, 0.0]), "reference"),
        (([0.1, 0.2], [0.0, 0.0, 0.0]), "measurement"),
        (([0.1, 0.2], [0.0, 0.0], [0.0]), "reference_ahead"),
        (([nan, 0.2], [0.0, 0.0]), "reference"),
        (([0.1, 0.2], [0.0, np.inf]), "measurement"),
        (([0.1, 0.2], [0.0, 0.0], [nan, 0.0]), "reference_ahead"),
        ((["a", 0.2], [0.0, 0.0]), "reference"),
        (([1.5e308, 0.2], [-1.5e308, 0.0]), "error"),
    ]:
        with pytest.raises(ParameterError, match=name):
            c.step(*args)
        np.testing.assert_array_equal(c.state, before)
    for r, y, name in [
        (np.zeros((5, 3)), np.zeros((5, 3)), "reference"),
        (np.zeros((5, 2)), np.zeros((4, 2)), "measurement"),
        (np.full((5, 2), nan), np.zeros((5, 2)), "reference"),
        (np.zeros((5, 2)), np.full((5, 2), np.inf), "measurement"),
    ]:
        with pytest.raises(ParameterError, match=name):
            c.run(r, y)
        np.testing.assert_array_equal(c.state, before)
    with pytest.raises(StateError):
        c.state = np.zeros(c.state_len + 1)
    with pytest.raises(StateError, match="state"):
        c.state = [nan] * c.state_len
    np.testing.assert_array_equal(c.state, before)


def test_bad_parameters_and_wrong_kinds_are_refused_by_name():
    slow = Controller(PID(0.1, 0.0, 0.0, 2 * DT), dt=2 * DT)
    for args, name in [
        ((np.eye(2), []), "axes"),
        ((np.eye(2), [axes()[0], "x"]), "axes"),
        ((np.eye(2), axes()[0]), "axes"),
        ((np.eye(3), axes()), "decoupler"),
        ((np.ones((2, 1)), axes()), "outputs"),
        (([[1.0, np.nan], [0.0, 1.0]], axes()), "decoupler"),
        ((np.eye(2), [axes()[0], slow]), "axes"),
    ]:
        with pytest.raises(ParameterError, match=name):
            MimoController(*args)
    c = MimoController(np.eye(2), axes())
    r = np.zeros((10, 2))
    for kwargs, name in [
        ({"controller": axes()[0], "plant": plant()}, "controller"),
        ({"controller": c, "plant": PrandtlIshlinskii([0.0], [1.0])}, "plant"),
        ({"controller": c, "plant": plant(d=0.3)}, "plant"),
        ({"controller": c, "plant": plant(), "reference": np.zeros((10, 3))}, "reference"),
        ({"controller": c, "plant": plant(), "noise": np.zeros((9, 2))}, "noise"),
        ({"controller": c, "plant": plant(), "noise": -1.0}, "noise"),
        ({"controller": c, "plant": plant(), "divergence_bound": 0.0}, "divergence_bound"),
    ]:
        kwargs.setdefault("reference", r)
        with pytest.raises(ParameterError, match=name):
            simulate_mimo_loop(**kwargs)
    # an LFR whose nonlinearity takes input 0 now and reaches output 0 now
    through = LFR(
        plant().linear, [[0.0], [0.0]], [[0.3], [0.0]], [[0.0, 0.0]], [[1.0, 0.0]], [Play(0.01)]
    )
    with pytest.raises(ParameterError, match="plant") as exc:
        simulate_mimo_loop(c, through, r)
    assert exc.value.parameter == "plant"
    wide = StateSpace([[0.5]], [[1.0, 0.0, 0.0]], [[1.0], [0.0]], np.zeros((2, 3)), DT)
    with pytest.raises(ParameterError, match="plant"):
        simulate_mimo_loop(c, wide, r)
    other_dt = StateSpace([[0.5]], [[1.0, 0.0]], [[1.0], [0.0]], np.zeros((2, 2)), 2 * DT)
    with pytest.raises(ParameterError, match="plant") as exc:
        simulate_mimo_loop(c, other_dt, r)
    assert exc.value.parameter == "plant"


def test_single_and_multi_axis_files_are_not_confused(tmp_path):
    c = MimoController(np.eye(2), axes())
    single = axes()[0]
    with pytest.raises(ModelFileError, match="kind"):
        Controller.from_dict(c.to_dict())
    with pytest.raises(ModelFileError, match="kind"):
        MimoController.from_dict(single.to_dict())
    d = c.to_dict()
    d["params"]["axes"][1] = PID(0.1, 0.0, 0.0, DT).to_dict()
    with pytest.raises(ModelFileError, match="axes") as exc:
        hystcomp.io.loads(json.dumps(d))
    assert exc.value.parameter == "axes"
    d = c.to_dict()
    d["params"]["decoupler"] = [[1.0, 0.0], [0.0]]
    with pytest.raises(ModelFileError, match="decoupler"):
        hystcomp.io.loads(json.dumps(d))
