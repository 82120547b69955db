"""The rate-dependent P-I operator against a slow reference written from its
equations, the rate-independent P-I it is at rest, its exact inverse, its
checks and its files (Python; the C handle runs its corpus files in
tests/capi/test_capi.py)."""

from __future__ import annotations

import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

import hystcomp
from hystcomp import ParameterError

DT = 1e-4
THR, W = [0.0, 0.3, 0.7, 1.2], [0.4, 0.3, 0.2, 0.1]


def reference(u, thresholds, weights, k, beta, tau, dt, g0=1.0, g1=0.0, offset=0.0):
    """The model's equations, one sample and one play at a time."""
    c = 1.0 if tau == 0 else 1.0 - math.exp(-dt / tau)
    f_prev, v = 0.0, 0.0
    p = [0.0] * len(thresholds)
    out = []
    for x in u:
        f = g0 * x + g1
        v = (1.0 - c) * v + c * (f - f_prev) / dt
        f_prev = f
        y = offset + k * f
        for j, (r, w) in enumerate(zip(thresholds, weights, strict=True)):
            rr = r + beta * abs(v)
            p[j] = min(f + rr, max(f - rr, p[j]))
            y += w * p[j]
        out.append(y)
    return np.array(out)


def triangle(freq, amp=2.0, n=4000):
    ph = (np.arange(n) * DT * freq) % 1.0
    return amp * (1.0 - np.abs(2.0 * ph - 1.0)) - amp / 2


def model(beta=2e-4, tau=5e-4, **kw):
    return hystcomp.RatePrandtlIshlinskii(THR, W, 0.2, beta, tau, dt=DT, **kw)


def test_forward_matches_the_equations():
    rng = np.random.default_rng(3)
    u = np.cumsum(rng.normal(scale=0.05, size=3000))
    for kw in ({}, {"g0": -2.0, "g1": 0.3, "offset": 1.5}):
        m = model(**kw)
        want = reference(u, THR, W, 0.2, 2e-4, 5e-4, DT, **kw)
        np.testing.assert_allclose(m.simulate(u), want, rtol=0, atol=1e-12)
        s = m.stepper()
        np.testing.assert_allclose([s.step(x) for x in u[:300]], want[:300], rtol=0, atol=1e-12)
    # tau = 0: the plain difference of consecutive samples
    m0 = hystcomp.RatePrandtlIshlinskii(THR, W, 0.2, 0.5 * DT, 0.0, dt=DT)
    np.testing.assert_allclose(
        m0.simulate(u), reference(u, THR, W, 0.2, 0.5 * DT, 0.0, DT), rtol=0, atol=1e-12
    )


def test_at_rest_it_is_the_rate_independent_pi():
    u = triangle(50.0)
    pi = hystcomp.PrandtlIshlinskii(THR, W, k=0.2, g0=-1.0, g1=0.5)
    np.testing.assert_allclose(
        model(beta=0.0, g0=-1.0, g1=0.5).simulate(u), pi.simulate(u), rtol=0, atol=1e-13
    )


def test_its_loop_widens_with_the_scan_rate():
    """On a steady triangle of rate V every threshold is beta V wider: on the
    falling branch the play with threshold r sits at f + r + beta V."""
    m = model(beta=1e-4, tau=5e-4)
    widths = []
    for freq in (1.0, 20.0, 100.0):
        u = triangle(freq, n=round(3 / freq / DT))
        y = m.simulate(u)
        half = u.size // 3
        last = slice(u.size - half, u.size)
        up = np.diff(u[last]) > 0
        mid = np.abs(u[last][1:]) < 0.1
        widths.append(np.mean(y[last][1:][~up & mid]) - np.mean(y[last][1:][up & mid]))
    assert widths[0] < widths[1] < widths[2]
    # Half-way down the steady falling branch of a +-1 triangle (V = 2 amp
    # freq), the input has fallen 1 from the top: the plays with 2 (r + beta V)
    # < 1 (r = 0, 0.3) follow the branch at f + r + beta V, the one with r =
    # 0.7 holds what it had at the top, 1 - 0.7 - beta V, and the one with r =
    # 1.2 never left 0 (2 (r + beta V) exceeds the travel of 2). (With beta <
    # tau / 2 the band's lower edge does not rise after the reversal while the
    # rate estimate turns, so the held play keeps its value exactly.)
    freq, amp = 20.0, 2.0
    bv = 1e-4 * 2 * amp * freq
    u = triangle(freq, amp, n=round(3 / freq / DT))
    y = m.simulate(u)
    i = u.size - round(0.25 / freq / DT)
    assert u[i] < u[i - 1] and abs(u[i]) < 1e-9
    f = u[i]
    want = 0.2 * f + 0.4 * (f + bv) + 0.3 * (f + 0.3 + bv) + 0.2 * (1 - 0.7 - bv) + 0.1 * 0.0
    assert abs(y[i] - want) < 1e-6


@settings(max_examples=40, deadline=None)
@given(
    ys=st.lists(st.floats(-3.0, 3.0), min_size=1, max_size=300),
    b=st.floats(0.0, 1.0),
    tau=st.floats(1e-5, 1e-2),
    g0=st.sampled_from([1.0, -2.5]),
)
def test_forward_after_inverse_is_the_identity(ys, b, tau, g0):
    c = -math.expm1(-DT / tau)
    beta = b * (1 - c / 2) * DT / c * (1 - 1e-12)
    m = hystcomp.RatePrandtlIshlinskii(THR, W, 0.2, beta, tau, dt=DT, g0=g0)
    u = m.inverse().simulate(ys)
    np.testing.assert_allclose(m.simulate(u), ys, rtol=0, atol=1e-10)


def test_inverse_of_the_model_output_gives_the_input():
    rng = np.random.default_rng(8)
    u = np.cumsum(rng.normal(scale=0.05, size=2000))
    m = model(g0=-1.5, g1=0.2, offset=0.3)
    np.testing.assert_allclose(m.inverse().simulate(m.simulate(u)), u, rtol=0, atol=1e-10)
    assert m.inverse().mode == "inverse" and m.inverse().inverse() == m


def test_files_round_trip(tmp_path):
    m = model(g0=-1.5, g1=0.2, offset=0.3)
    for x in (m, m.inverse()):
        path = tmp_path / "m.json"
        hystcomp.save(x, path)
        back = hystcomp.load(path)
        assert back == x and isinstance(back, hystcomp.RatePrandtlIshlinskii)
        u = triangle(30.0)
        np.testing.assert_array_equal(back.simulate(u), x.simulate(u))


def test_it_is_rate_dependent():
    m = model()
    assert isinstance(m, hystcomp.RateDependentOperator)
    assert not isinstance(m, hystcomp.RateIndependentOperator)
    with pytest.raises(ParameterError, match="not rate-independent"):
        m.describing_function(1.0)


@pytest.mark.parametrize(
    ("kw", "name"),
    [
        ({"k": 0.0}, "k"),
        ({"weights": [0.4, -0.1, 0.2, 0.1]}, "weights"),
        ({"beta": -1e-4}, "beta"),
        ({"tau": -1.0}, "tau"),
        ({"beta": math.nan}, "beta"),
        ({"dt": 0.0}, "dt"),
        ({"thresholds": [0.0, 0.7, 0.3, 1.2]}, "thresholds"),
        ({"weights": [0.4, 0.3]}, "weights"),
        ({"g0": 0.0}, "g0"),
        ({"mode": "backwards"}, "mode"),
        # the inverse's condition: beta c / dt <= (1 + exp(-dt / tau)) / 2
        ({"beta": 0.51 * DT, "tau": 0.0}, "beta"),
        ({"beta": 1.01e-3, "tau": 1e-3}, "beta"),
    ],
)
def test_refuses_bad_parameters_naming_them(kw, name):
    args = {"thresholds": THR, "weights": W, "k": 0.2, "beta": 2e-4, "tau": 5e-4, "dt": DT}
    with pytest.raises(ParameterError, match=rf"^{name}\b"):
        hystcomp.RatePrandtlIshlinskii(**{**args, **kw})


def test_a_controller_takes_it_at_its_own_sample_time():
    pid = hystcomp.PID(0.1, 0.05, 0.0, DT)
    inv = model().inverse()
    c = hystcomp.Controller(pid, compensator=inv, dt=DT)
    assert c.compensator == inv
    other = hystcomp.RatePrandtlIshlinskii(THR, W, 0.2, 2e-4, 5e-4, dt=2 * DT).inverse()
    with pytest.raises(hystcomp.ParameterError, match="compensator: sample time"):
        hystcomp.Controller(pid, compensator=other, dt=DT)


def test_the_inverse_pole_is_the_rate_laws_zero():
    """On a rising branch the model is (k + W) f - W beta v, so the inverse
    answers an impulse in its input with the geometric ratio z0 = ((k + W) a -
    W b) / (k + W (1 - b)), a = exp(-dt/tau), b = beta c / dt: near -1 at the
    largest beta the check lets through (an oscillating but stable inverse)."""
    k, w, tau = 0.1, 1.0, DT
    a = math.exp(-DT / tau)
    c = 1.0 - a
    b = (1.0 + a) / 2.0 * (1.0 - 1e-9)
    m = hystcomp.RatePrandtlIshlinskii([0.0], [w], k, b * DT / c, tau, dt=DT)
    y = 1e-3 * np.arange(200)  # a steady rise: the play stays on its lower edge
    bump = y.copy()
    bump[100] += 1e-6
    d = m.inverse().simulate(bump) - m.inverse().simulate(y)
    z0 = ((k + w) * a - w * b) / (k + w * (1.0 - b))
    assert -1.0 < z0 < -0.6
    ratios = d[102:120] / d[101:119]
    np.testing.assert_allclose(ratios, z0, rtol=1e-4)
    with pytest.raises(ParameterError, match="^beta"):
        hystcomp.RatePrandtlIshlinskii([0.0], [w], k, 1.001 * (1 + a) / 2 * DT / c, tau, dt=DT)
