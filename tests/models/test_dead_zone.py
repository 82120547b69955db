"""Kuhnen's dead-zone operator against its defining sum, its monotonicity
condition, its closed-form inverse against a numerical inverse, and the modified
Prandtl-Ishlinskii model as a Series."""

from __future__ import annotations

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from scipy.optimize import brentq

import hystcomp
from hystcomp import NoInverseError, ParameterError

THRESHOLDS = [-1.0, -0.25, 0.0, 0.5, 1.5]
WEIGHTS = [0.3, 0.2, 1.0, 0.4, -0.3]


def reference(thresholds, weights, x):
    """S[x] = sum_i w_i s_{r_i}(x), written out."""
    x = np.asarray(x, dtype=float)
    out = np.zeros_like(x)
    for r, w in zip(thresholds, weights, strict=True):
        if r > 0:
            out += w * np.maximum(x - r, 0.0)
        elif r < 0:
            out += w * np.minimum(x - r, 0.0)
        else:
            out += w * x
    return out


def condition(thresholds, weights) -> bool:
    """The stated condition: a threshold at 0, and every partial sum of the
    weights outward from 0 (starting with the weight at 0) positive."""
    r, w = np.asarray(thresholds), np.asarray(weights)
    if not (r == 0).any():
        return False
    w0 = w[r == 0][0]
    up = w0 + np.cumsum(np.r_[0.0, w[r > 0]])
    down = w0 + np.cumsum(np.r_[0.0, w[r < 0][::-1]])
    return bool((up > 0).all() and (down > 0).all())


def numerical_inverse(thresholds, weights, y):
    """The root of S(x) = y by Brent's method, to 1e-14."""
    out = []
    for v in np.atleast_1d(y):
        lo, hi = -1.0, 1.0
        while reference(thresholds, weights, [lo])[0] > v:
            lo *= 2
        while reference(thresholds, weights, [hi])[0] < v:
            hi *= 2
        f = lambda x, v=v: reference(thresholds, weights, [x])[0] - v  # noqa: E731
        out.append(brentq(f, lo, hi, xtol=1e-15, rtol=1e-15, maxiter=500))
    return np.array(out)


def test_matches_the_defining_sum():
    x = np.linspace(-4.0, 4.0, 801)
    S = hystcomp.DeadZone(THRESHOLDS, WEIGHTS)
    np.testing.assert_allclose(S.simulate(x), reference(THRESHOLDS, WEIGHTS, x), atol=1e-14)
    st_ = S.stepper()
    assert st_.state.size == 0  # memoryless
    assert [st_.step(v) for v in x[:50]] == S.simulate(x[:50]).tolist()
    # memoryless: the output does not depend on the path
    np.testing.assert_array_equal(S.simulate(x[::-1])[::-1], S.simulate(x))


thresholds_st = st.lists(
    st.floats(-3.0, 3.0, allow_nan=False).map(lambda v: round(v, 3)), min_size=1, max_size=6
).map(lambda xs: sorted(set(xs) | {0.0}))


@settings(max_examples=60, deadline=None)
@given(thresholds_st, st.data())
def test_strictly_increasing_iff_the_condition_holds(thresholds, data):
    weights = data.draw(
        st.lists(
            st.integers(-8, 16).map(lambda k: k / 8),  # exact in binary: partial sums are
            min_size=len(thresholds),  # exactly 0 when they are 0
            max_size=len(thresholds),
        )
    )
    if data.draw(st.booleans()):  # sometimes without the threshold at 0
        i = thresholds.index(0.0)
        thresholds, weights = thresholds[:i] + thresholds[i + 1 :], weights[:i] + weights[i + 1 :]
        if not thresholds:
            return
    S = hystcomp.DeadZone(thresholds, weights)
    # every interval between thresholds (and beyond them) sampled
    edges = np.r_[min(thresholds) - 1.0, thresholds, max(thresholds) + 1.0]
    x = np.unique(
        np.concatenate([np.linspace(a, b, 7) for a, b in zip(edges[:-1], edges[1:], strict=True)])
    )
    increasing = bool(np.all(np.diff(S.simulate(x)) > 0))
    assert increasing == condition(thresholds, weights)
    if increasing:
        inv = S.inverse()
        y = S.simulate(x)
        np.testing.assert_allclose(inv.simulate(y), x, atol=1e-12 * (1 + np.abs(x).max()))
    else:
        with pytest.raises(NoInverseError, match="weights"):
            S.inverse()


def test_inverse_is_exact_against_a_numerical_inverse():
    S = hystcomp.DeadZone(THRESHOLDS, WEIGHTS)
    inv = S.inverse()
    assert isinstance(inv, hystcomp.DeadZone)
    y = np.linspace(-5.0, 5.0, 401)
    want = numerical_inverse(THRESHOLDS, WEIGHTS, y)
    np.testing.assert_allclose(inv.simulate(y), want, rtol=0, atol=1e-12)
    # its thresholds are S(r_i); the inverse of the inverse is S again
    np.testing.assert_allclose(inv.thresholds, reference(THRESHOLDS, WEIGHTS, THRESHOLDS))
    back = inv.inverse()
    np.testing.assert_allclose(back.thresholds, THRESHOLDS, atol=1e-12)
    np.testing.assert_allclose(back.weights, WEIGHTS, atol=1e-12)


def test_bad_parameters_are_named():
    with pytest.raises(ParameterError, match="thresholds"):
        hystcomp.DeadZone([1.0, 0.0], [1.0, 1.0])
    with pytest.raises(ParameterError, match="weights"):
        hystcomp.DeadZone([0.0, 1.0], [1.0])
    with pytest.raises(ParameterError, match="weights"):
        hystcomp.DeadZone([0.0], [np.nan])
    with pytest.raises(NoInverseError, match="threshold at 0"):
        hystcomp.DeadZone([-1.0, 1.0], [1.0, 1.0]).inverse()


def test_describing_function_closed_form_matches_projection():
    S = hystcomp.DeadZone(THRESHOLDS, WEIGHTS)
    theta = np.linspace(0.0, 2 * np.pi, 20000, endpoint=False)
    for a in (0.1, 0.4, 1.2, 3.0):
        y = reference(THRESHOLDS, WEIGHTS, a * np.sin(theta))
        want = 2.0 / theta.size * (y @ np.sin(theta)) / a
        got = S.describing_function(a)
        assert abs(got.imag) < 1e-15
        assert abs(got.real - want) < 1e-6


def test_files_round_trip(tmp_path):
    S = hystcomp.DeadZone(THRESHOLDS, WEIGHTS)
    assert hystcomp.load(hystcomp.save(S, tmp_path / "s.json")) == S
    M = hystcomp.Series(hystcomp.PrandtlIshlinskii([0.2, 0.6], [0.3, 0.2], k=0.7), S)
    again = hystcomp.load(hystcomp.save(M, tmp_path / "m.json"))
    assert again == M and again.to_dict()["kind"] == "Series"


def test_modified_pi_inverse_is_the_reversed_series():
    H = hystcomp.PrandtlIshlinskii([0.2, 0.6, 1.0], [0.3, 0.2, 0.1], k=0.7)
    S = hystcomp.DeadZone(THRESHOLDS, WEIGHTS)
    M = hystcomp.Series(H, S)
    inv = M.inverse()
    assert inv.blocks == (S.inverse(), H.inverse())
    rng = np.random.default_rng(4)
    y = np.cumsum(rng.normal(0, 0.2, 500))
    u = inv.simulate(y)
    np.testing.assert_allclose(M.simulate(u), y, atol=1e-9 * np.ptp(y))
    # the series is S after H, as the blocks run in turn
    np.testing.assert_allclose(M.simulate(u), S.simulate(H.simulate(u)), atol=1e-15)


def test_closed_loop_takes_the_modified_pi_and_its_inverse():
    H = hystcomp.PrandtlIshlinskii([0.2, 0.6, 1.0], [0.3, 0.2, 0.1], k=0.7)
    M = hystcomp.Series(H, hystcomp.DeadZone(THRESHOLDS, WEIGHTS))
    G = hystcomp.DiscreteTF([0.0, 0.2], [1.0, -0.8], 1e-3)  # unit DC gain
    pid = hystcomp.PID(0.2, 0.05, 0.0, 1e-3)
    r = 1.5 * np.sin(np.linspace(0, 4 * np.pi, 4000))
    with_ff = hystcomp.simulate_loop(hystcomp.Cascade(M, G), r, pid, feedforward=M.inverse())
    without = hystcomp.simulate_loop(hystcomp.Cascade(M, G), r, pid)
    # the exact inverse makes the plant G as seen by the PID: the linear loop's output
    linear = hystcomp.simulate_loop(G, r, pid).y
    np.testing.assert_allclose(with_ff.y, linear, atol=1e-9)
    assert np.abs(without.y - linear).max() > 0.01 * np.ptp(r)
    # the same loop with the plant as one Series (H, S, G), block by block
    plant = hystcomp.Series(H, M.blocks[1], G)
    res = hystcomp.simulate_loop(plant, r, pid, feedforward=M.inverse())
    np.testing.assert_allclose(res.y, with_ff.y, atol=1e-12)
    stepper = hystcomp.LoopStepper(plant, pid, feedforward=M.inverse())
    y, _, _ = stepper.run(r)
    np.testing.assert_allclose(y, with_ff.y, atol=1e-12)
