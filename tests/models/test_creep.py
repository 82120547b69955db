"""The linear creep block against scipy's zero-order hold of its continuous
model, its sampled-inverse condition, its inverse, state and files."""

from __future__ import annotations

import numpy as np
import pytest
from scipy import signal

import hystcomp
from hystcomp import NoInverseError, ParameterError

TAUS, WEIGHTS, C0, DT = [0.3, 3.0, 30.0], [0.01, 0.01, 0.01], 1.0, 0.01


def continuous(taus, weights, c0):
    """C(s) = c0 + sum_j w_j / (tau_j s + 1) as one (num, den) in powers of s."""
    den = np.array([1.0])
    for t in taus:
        den = np.polymul(den, [t, 1.0])
    num = c0 * den
    for j, w in enumerate(weights):
        part = np.array([w])
        for i, ti in enumerate(taus):
            if i != j:
                part = np.polymul(part, [ti, 1.0])
        num = np.polyadd(num, part)
    return num, den


def test_matches_scipy_zero_order_hold():
    c = hystcomp.Creep(TAUS, WEIGHTS, C0, DT)
    rng = np.random.default_rng(5)
    u = np.cumsum(rng.normal(size=3000))
    numd, dend, _ = signal.cont2discrete(continuous(TAUS, WEIGHTS, C0), DT, method="zoh")
    want = signal.lfilter(np.squeeze(numd), dend, u)
    np.testing.assert_allclose(c.simulate(u), want, atol=1e-9 * np.abs(want).max())
    # the one transfer function it converts to is the same system
    np.testing.assert_allclose(c.to_tf().simulate(u), want, atol=1e-9 * np.abs(want).max())
    # a step rises from c0 to c0 + sum(weights) along the sampled exponentials
    k = np.arange(20000)
    step = c.simulate(np.ones(k.size))
    exact = C0 + sum(w * (1 - np.exp(-k * DT / t)) for t, w in zip(TAUS, WEIGHTS, strict=True))
    np.testing.assert_allclose(step, exact, atol=1e-13)


def test_the_sampled_inverse_condition():
    # c0 = 1, one weight of 3, tau = dt: C(z) = 1 + 3 (1 - a) / (z - a), a = e^-1,
    # zero at a - 3 (1 - a) = -1.53, outside the unit circle.
    bad = hystcomp.Creep([1.0], [3.0], 1.0, 1.0)
    a = np.exp(-1.0)
    assert np.allclose(bad.to_tf().zeros(), [a - 3 * (1 - a)])
    assert abs(a - 3 * (1 - a) + 1.528) < 1e-3
    assert 1.0 < 3.0 * np.tanh(0.5)
    with pytest.raises(NoInverseError, match=r"c0.*z = -1.528"):
        bad.inverse()
    # just inside the condition: the leftmost zero is inside, the inverse stable
    w = 0.99 / np.tanh(0.5)
    ok = hystcomp.Creep([1.0], [w], 1.0, 1.0)
    assert np.abs(ok.to_tf().zeros()).max() < 1.0
    inv = ok.inverse()
    assert np.abs(inv.to_tf().poles()).max() < 1.0
    # for random blocks the condition decides exactly where the leftmost zero is
    rng = np.random.default_rng(6)
    for _ in range(200):
        n = int(rng.integers(1, 4))
        taus = np.sort(rng.uniform(0.2, 5.0, n))
        weights = rng.uniform(0.0, 3.0, n)
        c = hystcomp.Creep(taus, weights, 1.0, 1.0)
        zeros = c.to_tf().zeros()
        inside = bool(np.abs(zeros).max() < 1.0)
        margin = 1.0 - np.sum(weights * np.tanh(1.0 / (2 * taus)))
        if abs(margin) < 1e-9:
            continue
        assert inside == (margin > 0)
        # the other zeros interlace the poles in (0, 1)
        assert np.all(np.abs(zeros.imag) < 1e-9)


def test_inverse_round_trip_and_state():
    c = hystcomp.Creep(TAUS, WEIGHTS, C0, DT)
    inv = c.inverse()
    rng = np.random.default_rng(7)
    y = np.cumsum(rng.normal(size=2000))
    np.testing.assert_allclose(c.simulate(inv.simulate(y)), y, atol=1e-10 * np.abs(y).max())
    assert inv.inverse() == c
    s = c.stepper()
    s.simulate(y[:700])
    saved = s.state
    assert saved.shape == (3,)
    rest = s.simulate(y[700:])
    s2 = c.stepper()
    s2.state = saved
    np.testing.assert_array_equal(s2.simulate(y[700:]), rest)
    np.testing.assert_array_equal(rest, c.simulate(y)[700:])


def test_bad_parameters_and_files(tmp_path):
    with pytest.raises(ParameterError, match="taus"):
        hystcomp.Creep([0.0], [0.1], 1.0, DT)
    with pytest.raises(ParameterError, match="weights"):
        hystcomp.Creep([1.0], [-0.1], 1.0, DT)
    with pytest.raises(ParameterError, match="c0"):
        hystcomp.Creep([1.0], [0.1], 0.0, DT)
    with pytest.raises(ParameterError, match="dt"):
        hystcomp.Creep([1.0], [0.1], 1.0, 0.0)
    c = hystcomp.Creep(TAUS, WEIGHTS, C0, DT)
    for m in (c, c.inverse()):
        assert hystcomp.load(hystcomp.save(m, tmp_path / "c.json", force=True)) == m
    with pytest.raises(ParameterError, match="rate-independent"):
        c.describing_function(1.0)


def test_hysteresis_then_creep_inverts_in_reverse():
    H = hystcomp.PrandtlIshlinskii([0.2, 0.6], [0.3, 0.2], k=0.7)
    c = hystcomp.Creep(TAUS, WEIGHTS, C0, DT)
    M = hystcomp.Series(H, c)
    assert not M.rate_independent
    inv = M.inverse()
    assert inv.blocks == (c.inverse(), H.inverse())
    y = np.sin(np.linspace(0, 10, 3000))
    np.testing.assert_allclose(M.simulate(inv.simulate(y)), y, atol=1e-10)
    # in the loop: plant Series(H, creep, G), compensator the Series inverse
    G = hystcomp.DiscreteTF([0.0, 0.2], [1.0, -0.8], DT)
    pid = hystcomp.PID(0.2, 0.05, 0.0, DT)
    res = hystcomp.simulate_loop(hystcomp.Series(H, c, G), y, pid, feedforward=inv)
    np.testing.assert_allclose(res.y, hystcomp.simulate_loop(G, y, pid).y, atol=1e-9)
