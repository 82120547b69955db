"""Steppers copied, pickled and shared by threads: a copy is independent and
continues bit for bit as the original would; a shared stepper runs each call
whole."""

from __future__ import annotations

import copy
import pickle
import threading

import numpy as np
import pytest

import hystcomp as hc
from hystcomp._errors import HystcompError

DT = 1e-4
U = np.sin(np.linspace(0.0, 12.0, 300)) * np.linspace(0.2, 0.9, 300)


def _preisach():
    return hc.Preisach.gaussian(24, -1.0, 1.0, 2.0, 12.0)


def _operators():
    pi = hc.PrandtlIshlinskii([0.0, 0.2, 0.4], [1.0, 0.5, 0.25])
    return {
        "play": hc.Play(0.3),
        "pi": pi,
        "preisach": _preisach(),
        "preisach_inverse": _preisach().inverse(),
    }


@pytest.fixture(params=["play", "pi", "preisach", "preisach_inverse"])
def op(request):
    return _operators()[request.param]


@pytest.mark.parametrize("how", [copy.copy, copy.deepcopy])
def test_a_copy_is_independent_and_continues_bit_for_bit(op, how):
    s = op.stepper()
    s.simulate(U[:100])
    before = s.state.copy()
    c = how(s)
    assert type(c) is type(s)
    c.step(-0.7)
    c.simulate(U[100:150])
    np.testing.assert_array_equal(s.state, before)  # the original has not moved
    # Both continue exactly as the original would: a fresh stepper run over the
    # same whole history is the reference.
    ref = op.stepper()
    ref.simulate(U[:100])
    want = ref.simulate(U[100:])
    c2 = how(s)
    np.testing.assert_array_equal(s.simulate(U[100:]), want)
    np.testing.assert_array_equal(c2.simulate(U[100:]), want)


def test_copy_of_a_stepper_after_step_minus_1_5():
    H = hc.PrandtlIshlinskii([0.0, 0.2, 0.4], [1.0, 0.5, 0.25])
    s = H.stepper()
    s.step(1.0)
    c = copy.copy(s)
    c.step(-1.5)
    # by hand, v = k u + sum w_j P_j[u] after 1.0 then 0.5: the plays give 0.5
    # (r = 0), 0.7 (r = 0.2) and 0.6 (r = 0.4 holds; from -1.5 it gives 0.1)
    want = 0.5 + (1.0 * 0.5 + 0.5 * 0.7 + 0.25 * 0.6)
    assert s.step(0.5) == pytest.approx(want, abs=1e-15)
    assert s.step(0.5) == H.simulate([1.0, 0.5, 0.5])[-1]


def test_inverse_stepper_copy_keeps_its_saturation():
    inv = _preisach().inverse()
    s = inv.stepper()
    s.step(5.0)  # out of reach above
    c = copy.copy(s)
    c.step(0.0)
    assert s.saturation == "upper"
    assert c.saturation == "none"


def test_pickle_gives_the_same_stepper(op):
    s = op.stepper()
    s.simulate(U[:120])
    p = pickle.loads(pickle.dumps(s))
    assert type(p) is type(s)
    np.testing.assert_array_equal(p.state, s.state)
    np.testing.assert_array_equal(p.simulate(U[120:]), s.simulate(U[120:]))


def test_a_strict_preisach_stepper_copy_stays_strict():
    s = hc.Preisach.gaussian(16, -1.0, 1.0, 2.0, 10.0, strict=True).stepper()
    c = copy.copy(s)
    with pytest.raises(hc.ParameterError, match="strict"):
        c.step(1.5)


def _hammer(call, threads=8, calls=8):
    """Run ``call(i)`` from ``threads`` threads ``calls`` times each; return the
    exceptions raised."""
    errors: list[BaseException] = []
    start = threading.Barrier(threads)

    def work(i):
        start.wait()
        for j in range(calls):
            try:
                call(i * calls + j)
            except BaseException as exc:  # noqa: BLE001 - collected for the assert
                errors.append(exc)

    ts = [threading.Thread(target=work, args=(i,)) for i in range(threads)]
    for t in ts:
        t.start()
    for t in ts:
        t.join()
    return errors


def test_a_stepper_shared_by_8_threads_runs_every_call(op):
    # Each block starts with a full excursion (+5 then -5), which wipes out the
    # memory of every operator here, so a block run whole gives the same output
    # whatever ran before it; a call interleaved with another would not.
    block = np.r_[5.0, -5.0, np.tile(U, 30)]  # long: the core releases the GIL
    want = op.stepper().simulate(block)
    s = op.stepper()
    out = []
    errors = _hammer(lambda k: out.append(s.simulate(block)))
    assert errors == []
    assert len(out) == 64
    for y in out:
        np.testing.assert_array_equal(y, want)


def test_shared_stepper_step_and_state_from_threads():
    s = hc.Play(0.25).stepper()
    errors = _hammer(lambda k: (s.step(float(k % 3) - 1.0), s.state, s.reset()))
    assert errors == []


def test_a_shared_loop_stepper_runs_every_call():
    G = hc.DiscreteTF([0.0, 0.1], [1.0, -0.9], DT)
    pid = hc.PID(1.0, 0.05, 0.0, DT)
    lp = hc.LoopStepper(G, pid)
    r = np.ones(20_000)
    errors = _hammer(lambda k: lp.run(r[: 10 + 5000 * (k % 2)]))
    assert errors == []
    assert lp.samples == 32 * 10 + 32 * 5010


def test_no_bare_runtime_error_from_a_shared_stepper():
    # the old failure: RuntimeError("Already borrowed") for most calls
    s = _preisach().stepper()
    u = np.tile(U, 50)
    errors = _hammer(lambda k: s.simulate(u))
    assert not [e for e in errors if not isinstance(e, HystcompError)]
    assert errors == []
