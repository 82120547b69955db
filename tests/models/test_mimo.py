"""Multi-input multi-output models: the state space against scipy.signal.dlsim
(delays as shifted inputs), the Hammerstein model against each actuator then
dlsim, the LFR against a numpy loop of its equations, steppers and states,
files, and the refusals of bad inputs."""

from __future__ import annotations

import json
import pickle

import numpy as np
import pytest
from scipy import signal

import hystcomp
from hystcomp import ModelFileError, ParameterError, StateError
from hystcomp.models import LFR, Hammerstein, StateSpace

DT = 1e-4


def stable(n: int, m: int, p: int, seed: int) -> tuple[np.ndarray, ...]:
    """A random stable (A, B, C, D): A scaled to spectral radius 0.9."""
    rng = np.random.default_rng(seed)
    a = rng.standard_normal((n, n))
    a *= 0.9 / max(abs(np.linalg.eigvals(a)))
    return a, rng.standard_normal((n, m)), rng.standard_normal((p, n)), rng.standard_normal((p, m))


def shifted(u: np.ndarray, delays) -> np.ndarray:
    """Each column of ``u`` delayed by its count of samples (zeros before)."""
    out = np.zeros_like(u)
    for i, d in enumerate(delays):
        out[d:, i] = u[: len(u) - d, i]
    return out


def dlsim(a, b, c, d, u) -> np.ndarray:
    return signal.dlsim((a, b, c, d, DT), u)[1]


U = np.random.default_rng(7).standard_normal((400, 2))


def test_state_space_is_dlsim_of_the_shifted_inputs():
    a, b, c, d = stable(4, 2, 3, seed=1)
    for delays in (None, [3, 0], [1, 5]):
        ss = StateSpace(a, b, c, d, DT, delays=delays)
        assert (ss.inputs, ss.outputs, ss.order) == (2, 3, 4)
        want = dlsim(a, b, c, d, shifted(U, delays or [0, 0]))
        np.testing.assert_allclose(ss.simulate(U), want, atol=1e-10)


def test_scipy_conversions_keep_the_delays():
    a, b, c, d = stable(3, 2, 2, seed=2)
    ss = StateSpace(a, b, c, d, DT, delays=[2, 1])
    sys = ss.to_scipy()
    assert sys.dt == DT and sys.A.shape == (6, 6)  # 3 states and 3 delay-line states
    np.testing.assert_allclose(signal.dlsim(sys, U)[1], ss.simulate(U), atol=1e-10)
    back = StateSpace.from_scipy(signal.StateSpace(a, b, c, d, dt=DT), delays=[2, 1])
    assert back == ss
    tf = StateSpace.from_scipy(signal.TransferFunction([0.5], [1.0, -0.5], dt=DT))
    np.testing.assert_allclose(
        tf.simulate(U[:, 0])[:, 0], signal.lfilter([0.0, 0.5], [1.0, -0.5], U[:, 0]), atol=1e-12
    )
    with pytest.raises(ParameterError, match="sys: expected a discrete system"):
        StateSpace.from_scipy(signal.StateSpace(a, b, c, d))


def test_python_control_systems_convert_both_ways():
    control = pytest.importorskip("control")
    a, b, c, d = stable(3, 2, 2, seed=9)
    ss = StateSpace(a, b, c, d, DT, delays=[0, 2])
    sys = ss.to_control()
    assert sys.dt == DT and sys.nstates == 5
    y = control.forced_response(sys, U=U.T).outputs.T
    np.testing.assert_allclose(y, ss.simulate(U), atol=1e-10)
    back = StateSpace.from_control(control.ss(a, b, c, d, DT), delays=[0, 2])
    assert back == ss
    h = Hammerstein([hystcomp.Play(0.0)] * 2, control.ss(a, b, c, d, DT))
    np.testing.assert_allclose(h.simulate(U), dlsim(a, b, c, d, U), atol=1e-10)
    with pytest.raises(ParameterError, match="sys: expected a discrete system"):
        StateSpace.from_control(control.ss(a, b, c, d))


def test_a_static_gain_has_no_state():
    g = StateSpace([], [], [[], []], [[1.0, 2.0], [0.0, -1.0]], DT, delays=[0, 1])
    assert g.order == 0 and g.state_len == 1
    want = shifted(U, [0, 1]) @ np.array([[1.0, 2.0], [0.0, -1.0]]).T
    np.testing.assert_allclose(g.simulate(U), want, atol=1e-12)
    assert hystcomp.io.Model.from_dict(g.to_dict()) == g


def hammerstein(delays=(1, 0)) -> tuple[Hammerstein, tuple[np.ndarray, ...]]:
    a, b, c, d = stable(5, 2, 3, seed=3)
    actuators = [
        hystcomp.PrandtlIshlinskii([0.0, 0.3, 0.6], [0.6, 0.25, 0.15], k=0.8),
        hystcomp.BoucWen(1.0, 0.4, 0.2, 0.05),
    ]
    return Hammerstein(actuators, StateSpace(a, b, c, d, DT, delays=list(delays))), (a, b, c, d)


def test_hammerstein_is_each_actuator_then_the_linear_part():
    h, (a, b, c, d) = hammerstein()
    u = 2.0 * np.column_stack([np.sin(np.linspace(0, 20, 600)), np.cos(np.linspace(0, 9, 600))])
    v = np.column_stack([act.simulate(u[:, i]) for i, act in enumerate(h.actuators)])
    want = dlsim(a, b, c, d, shifted(v, [1, 0]))
    np.testing.assert_allclose(h.simulate(u), want, atol=1e-10)
    # the hysteresis shows: the same input twice gives different outputs
    assert not np.allclose(v[:, 0], h.actuators[0].k * u[:, 0])


def play(z: float, w: float, r: float) -> float:
    return max(z - r, min(z + r, w))


def test_lfr_follows_its_equations():
    rng = np.random.default_rng(4)
    n, m, p, q = 4, 2, 2, 2
    a, bu, cy, dyu = stable(n, m, p, seed=5)
    bw, dyw = 0.3 * rng.standard_normal((n, q)), 0.3 * rng.standard_normal((p, q))
    cz, dzu = rng.standard_normal((q, n)), rng.standard_normal((q, m))
    delays = [0, 2]
    nl = [hystcomp.Play(0.2), hystcomp.Affine(1.5, -0.1)]
    model = LFR(StateSpace(a, bu, cy, dyu, DT, delays=delays), bw, dyw, cz, dzu, nl)
    ud = shifted(U, delays)
    x, wp, out = np.zeros(n), 0.0, []
    for k in range(len(U)):
        z = cz @ x + dzu @ ud[k]
        wp = play(z[0], wp, 0.2)
        w = np.array([wp, 1.5 * z[1] - 0.1])
        out.append(cy @ x + dyu @ ud[k] + dyw @ w)
        x = a @ x + bu @ ud[k] + bw @ w
    np.testing.assert_allclose(model.simulate(U), np.array(out), atol=1e-10)


def test_steppers_continue_and_states_restore():
    h, _ = hammerstein()
    u = 1.5 * np.sin(np.linspace(0, 10, 300))[:, None] * np.array([[1.0, -0.7]])
    whole = h.simulate(u)
    s = h.stepper()
    first = np.array([s.step(row) for row in u[:120]])
    np.testing.assert_array_equal(first, whole[:120])
    np.testing.assert_array_equal(h.simulate(u[120:], state=s.state), whole[120:])
    np.testing.assert_array_equal(s.copy().simulate(u[120:]), whole[120:])
    s.reset()
    np.testing.assert_array_equal(s.state, h.initial_state())
    with pytest.raises(StateError):
        s.state = np.zeros(h.state_len + 1)
    with pytest.raises(ParameterError, match="u: expected 2 values"):
        s.step([1.0])
    before = s.state
    with pytest.raises(ParameterError, match="state is unchanged"):
        s.step([np.nan, 0.0])
    np.testing.assert_array_equal(s.state, before)


def test_files_round_trip(tmp_path):
    h, _ = hammerstein(delays=(2, 3))
    a, bu, cy, dyu = stable(3, 2, 2, seed=6)
    lfr = LFR(
        StateSpace(a, bu, cy, dyu, DT),
        np.ones((3, 1)),
        np.ones((2, 1)),
        np.ones((1, 3)),
        np.ones((1, 2)),
        [hystcomp.Play(0.1)],
    )
    for model in (h, h.linear, lfr):
        path = tmp_path / f"{model.kind}.json"
        hystcomp.save(model, path)
        back = hystcomp.load(path)
        assert type(back) is type(model) and back == model
        np.testing.assert_array_equal(back.simulate(U), model.simulate(U))
    assert hystcomp.load(tmp_path / "Hammerstein.json").linear.delays == (2, 3)
    # plain values: they pickle (to worker processes) through their model file
    assert pickle.loads(pickle.dumps(lfr)) == lfr


def test_one_input_takes_a_1d_array():
    ss = StateSpace([[0.5]], [[1.0]], [[1.0], [2.0]], [[0.0], [0.0]], DT)
    y = ss.simulate(np.ones(4))
    np.testing.assert_allclose(y, [[0, 0], [1, 2], [1.5, 3], [1.75, 3.5]])


def test_bad_inputs_are_refused_by_name():
    a, b, c, d = stable(2, 2, 2, seed=8)

    def refused(name, make):
        with pytest.raises(ParameterError) as info:
            make()
        assert str(info.value).startswith(f"{name}:"), str(info.value)

    refused("b", lambda: StateSpace(a, b[:1], c, d, DT))
    refused("c", lambda: StateSpace(a, b, c[:, :1], d, DT))
    refused("a", lambda: StateSpace(a[:1], b, c, d, DT))
    refused("d", lambda: StateSpace(a, b, c, np.array([[np.nan, 0.0], [0.0, 0.0]]), DT))
    refused("d", lambda: StateSpace(a, b, c, [1.0, 2.0], DT))
    refused("dt", lambda: StateSpace(a, b, c, d, 0.0))
    refused("delays", lambda: StateSpace(a, b, c, d, DT, delays=[1]))
    refused("delays", lambda: StateSpace(a, b, c, d, DT, delays=[1.5, 0]))
    refused("delays", lambda: StateSpace(a, b, c, d, DT, delays=[-1, 0]))
    ss = StateSpace(a, b, c, d, DT)
    refused("actuators", lambda: Hammerstein([hystcomp.Play(0.1)], ss))
    refused("actuators[1]", lambda: Hammerstein([hystcomp.Play(0.1), "x"], ss))
    refused("linear", lambda: Hammerstein([hystcomp.Play(0.1)] * 2, [[1.0]]))
    nl = [hystcomp.Play(0.1)]
    refused("c_z", lambda: LFR(ss, np.ones((2, 1)), np.ones((2, 1)), np.ones((2, 2)), [[1, 1]], nl))
    refused("nonlinearities", lambda: LFR(ss, [], [], [], [], []))
    refused("u", lambda: ss.simulate(np.ones((5, 3))))
    refused("u", lambda: ss.simulate(np.ones(5)))
    refused("u", lambda: ss.simulate(np.array([[0.0, np.inf]])))
    with pytest.raises(StateError):
        ss.simulate(U, state=np.zeros(5))
    # a hostile file: a delay line longer than the limit is refused before it exists
    d_ = ss.to_dict()
    d_["params"]["delays"] = [10**12, 0]
    with pytest.raises(ModelFileError, match="delays"):
        hystcomp.io.Model.from_dict(d_)


def test_the_scalar_operator_interface_is_not_theirs():
    h, _ = hammerstein()
    assert not isinstance(h, hystcomp.Operator)
    with pytest.raises(ParameterError, match="is not an operator"):
        hystcomp._core.Operator.from_model(json.dumps(h.to_dict()).encode())


U0 = np.array([0.8, -1.2])


def test_offsets_run_each_kind_about_its_operating_point(tmp_path):
    """``y = F(u - input_offset) + output_offset``: the state space against dlsim
    of the deviations, the Hammerstein model against its actuators on them then
    dlsim, the LFR against itself without offsets; each file round trips."""
    u = U + U0
    a, b, c, d = stable(3, 2, 2, seed=11)
    ss = StateSpace(a, b, c, d, DT, input_offset=U0, output_offset=[5.0, -2.0])
    want = dlsim(a, b, c, d, U) + [5.0, -2.0]
    np.testing.assert_allclose(ss.simulate(u), want, rtol=1e-12, atol=1e-12)
    h0, (a, b, c, d) = hammerstein()
    h = Hammerstein(h0.actuators, h0.linear, input_offset=U0, output_offset=[1.0, 2.0, 3.0])
    v = np.column_stack([act.simulate(U[:, i]) for i, act in enumerate(h.actuators)])
    want = dlsim(a, b, c, d, shifted(v, [1, 0])) + [1.0, 2.0, 3.0]
    np.testing.assert_allclose(h.simulate(u), want, atol=1e-10)
    loop = (np.ones((3, 1)), 0.5 * np.ones((2, 1)), np.ones((1, 3)), np.ones((1, 2)))
    lin = StateSpace(*stable(3, 2, 2, seed=6), DT)
    lfr0 = LFR(lin, *loop, [hystcomp.Play(0.1)])
    lfr = lfr0.with_offsets(U0, [0.5, 0.25])
    np.testing.assert_allclose(lfr.simulate(u), lfr0.simulate(U) + [0.5, 0.25], atol=1e-12)
    assert np.ptp(lfr0.simulate(U)) > 0.1
    for model in (ss, h, lfr):
        np.testing.assert_array_equal(model.input_offset, U0)
        assert model.to_dict()["params"]["input_offset"] == U0.tolist()
        path = tmp_path / f"{model.kind}.json"
        hystcomp.save(model, path)
        back = hystcomp.load(path)
        assert back == model and pickle.loads(pickle.dumps(model)) == model
        np.testing.assert_array_equal(back.simulate(u), model.simulate(u))
        # with_offsets() back to zeros: the file of the model without them
        assert model.with_offsets() == type(model).from_dict(
            {**model.to_dict(), "params": {
                k: v for k, v in model.to_dict()["params"].items() if "offset" not in k}}
        )  # fmt: skip
    # a file without offsets has none (it reads as before)
    assert "input_offset" not in h0.to_dict()["params"] and h0.input_offset is None
    # with_offsets keeps the meta block
    tagged = ss.with_meta(input_units="V").with_offsets(output_offset=[0.0, 1.0])
    assert tagged.meta == {"input_units": "V"} and tagged.input_offset is None


def test_bad_offsets_are_refused_by_name():
    a, b, c, d = stable(2, 2, 3, seed=8)
    ss = StateSpace(a, b, c, d, DT)
    for kwargs, name, says in (
        ({"input_offset": [1.0]}, "input_offset", "one finite value per input"),
        ({"output_offset": [1.0, 2.0]}, "output_offset", "one finite value per output"),
        ({"input_offset": [1.0, np.nan]}, "input_offset", "element [1] is nan"),
        ({"output_offset": [0.0, np.inf, 0.0]}, "output_offset", "finite"),
        ({"input_offset": [[1.0, 2.0]]}, "input_offset", "1-D"),
        ({"input_offset": [1.0, 2.0j]}, "input_offset", "complex"),
    ):
        for make, args in (
            (StateSpace, (a, b, c, d, DT)),
            (Hammerstein, ([hystcomp.Play(0.1)] * 2, ss)),
            (ss.with_offsets, ()),
        ):
            with pytest.raises(ParameterError) as info:
                make(*args, **kwargs)
            assert str(info.value).startswith(f"{name}:") and says in str(info.value)
    # the operating point is the whole model's, not its linear part's
    inner = ss.with_offsets([1.0, 2.0])
    with pytest.raises(ParameterError, match="^linear: .*without input_offset"):
        Hammerstein([hystcomp.Play(0.1)] * 2, inner)
    with pytest.raises(ParameterError, match="^linear: "):
        LFR(inner, np.ones((2, 1)), np.ones((3, 1)), np.ones((1, 2)), np.ones((1, 2)),
            [hystcomp.Play(0.1)])  # fmt: skip
    # a file's offsets of the wrong length: named by the core's reader
    bad = ss.to_dict()
    bad["params"]["output_offset"] = [1.0]
    with pytest.raises(ModelFileError, match="output_offset"):
        hystcomp.io.Model.from_dict(bad)
