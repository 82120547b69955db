"""The generalized Duhem model against an independent ODE integration of its
path equation, its monotonicity conditions, its inverse, its input range, its
describing function and its files."""

from __future__ import annotations

import numpy as np
import pytest
from numpy.polynomial import polynomial as P
from scipy.integrate import solve_ivp

import hystcomp
from hystcomp import NoInverseError, ParameterError

# (alpha, f, g, u_range): classical (b < a, b > a), a constant in f, and
# polynomials checked over a range.
CASES = [
    (2.0, [0.0, 1.0], [0.7], None),
    (0.5, [0.0, 2.0], [3.0], None),
    (3.0, [0.4, 1.5], [1.0], None),
    (1.5, [0.1, 1.0, 0.02, -0.005], [0.9, 0.0, 0.02], (-3.0, 3.0)),
    (0.8, [0.0, 1.2, 0.0, 0.0, 0.0, 0.001], [1.0, 0.05], (-2.5, 2.5)),
]


def ode_path(alpha, f, g, initial, u):
    """Outputs by integrating dy/du = alpha sigma (f(u) - y) + g(u) along each
    segment with DOP853 (input 0 before the first sample)."""
    y, prev, out = initial, 0.0, []
    for x in u:
        if x != prev:
            sigma = np.sign(x - prev)

            def rhs(v, z, sigma=sigma):
                return [alpha * sigma * (P.polyval(v, f) - z[0]) + P.polyval(v, g)]

            sol = solve_ivp(rhs, (prev, x), [y], method="DOP853", rtol=1e-12, atol=1e-14)
            y = float(sol.y[0, -1])
        prev = x
        out.append(y)
    return np.array(out)


def random_path(rng, n=60, lim=3.0):
    """A random walk folded into [-lim, lim] (large and small reversals)."""
    u = np.cumsum(rng.normal(0.0, lim / 3, n))
    return lim - np.abs((u + lim) % (4 * lim) - 2 * lim)


@pytest.mark.parametrize("case", CASES)
def test_matches_the_ode_integration(case):
    alpha, f, g, r = case
    rng = np.random.default_rng(1)
    lim = 3.0 if r is None else 0.99 * r[1]
    worst = 0.0
    for initial in (0.0, 0.3, -0.2):
        u = random_path(rng, lim=lim)
        y = hystcomp.Duhem(alpha, f, g, initial=initial, u_range=r).simulate(u)
        want = ode_path(alpha, f, g, initial, u)
        worst = max(worst, np.abs(y - want).max() / np.ptp(want))
    assert worst < 1e-8, worst


def test_classical_closed_form_by_hand():
    # rising from (0, 0): y = a u + (b - a)(1 - exp(-alpha u)) / alpha
    alpha, a, b = 2.0, 1.0, 0.7
    u = np.linspace(0.0, 3.0, 31)[1:]
    y = hystcomp.Duhem(alpha, [0.0, a], [b]).simulate(u)
    want = a * u + (b - a) * (1 - np.exp(-alpha * u)) / alpha
    assert np.abs(y - want).max() < 1e-14


def _slopes(model, u):
    y = model.simulate(u)
    return np.diff(y) / np.diff(u)


@pytest.mark.parametrize(("a", "b"), [(1.0, 0.52), (1.0, 3.0), (2.0, 1.5)])
def test_classical_smallest_slope_is_min_a_2b_minus_a(a, b):
    alpha = 1.5
    rng = np.random.default_rng(3)
    model = hystcomp.Duhem(alpha, [0.0, a], [b])
    lo = min(a, 2 * b - a)
    # along random paths of small steps every slope is at least lo ...
    worst = np.inf
    for _ in range(10):
        u = random_path(rng, n=400, lim=4.0)
        u = np.interp(np.linspace(0, u.size - 1, 20 * u.size), np.arange(u.size), u)
        du = np.diff(u)
        s = _slopes(model, u)[du != 0]
        worst = min(worst, s.min())
    assert worst >= lo * (1 - 1e-9)
    # ... and it is approached: by the steady rising slope a when b >= a, by
    # the first slope of a reversal after a long rise (2b - a) when b < a
    u = np.linspace(0, 12, 400)
    if b < a:
        u = np.r_[u, 12 - 1e-6]
    s = _slopes(model, u)
    assert abs(s[-1] - lo) < 1e-3 * max(a, b)


def test_classical_not_monotone_below_b_half_a():
    a, b = 1.0, 0.45
    model = hystcomp.Duhem(1.5, [0.0, a], [b])
    u = np.r_[np.linspace(0, 12, 400), np.linspace(12, 11.99, 20)[1:]]
    y = model.simulate(u)
    assert np.all(np.diff(y[-20:]) > 0)  # y rises while u falls: slope 2b - a < 0
    with pytest.raises(NoInverseError, match="slopes"):
        model.inverse()


@pytest.mark.parametrize("case", [c for c in CASES if c[3] is not None])
def test_polynomial_monotone_over_the_range(case):
    alpha, f, g, r = case
    rng = np.random.default_rng(4)
    model = hystcomp.Duhem(alpha, f, g, u_range=r)
    model.inverse()  # the condition holds
    for _ in range(10):
        u = random_path(rng, n=300, lim=r[1])
        du = np.diff(u)
        assert np.all(_slopes(model, u)[du != 0] > 0)


@pytest.mark.parametrize("case", CASES)
def test_exact_inverse_round_trip(case):
    alpha, f, g, r = case
    rng = np.random.default_rng(5)
    lim = 3.0 if r is None else 0.99 * r[1]
    model = hystcomp.Duhem(alpha, f, g, initial=0.1, u_range=r)
    u = random_path(rng, n=400, lim=lim)
    yd = model.simulate(u)
    back = model.inverse().simulate(yd)
    assert np.abs(model.simulate(back) - yd).max() / np.ptp(yd) < 1e-8
    assert np.abs(back - u).max() / np.ptp(u) < 1e-8
    assert model.inverse().inverse() == model


def test_no_inverse_reasons():
    with pytest.raises(NoInverseError, match="^u_range"):
        hystcomp.Duhem(1.0, [0.0, 1.0, 0.1], [0.8]).inverse()
    with pytest.raises(NoInverseError, match="^slopes"):
        hystcomp.Duhem(1.0, [0.0, 1.0, 0.5], [0.8], u_range=(-2, 2)).inverse()
    with pytest.raises(NoInverseError, match="^initial"):
        hystcomp.Duhem(1.0, [0.0, 1.0], [0.8], initial=0.9).inverse()
    # alpha |initial| < b is enough: the same model from 0.7 has an inverse
    hystcomp.Duhem(1.0, [0.0, 1.0], [0.8], initial=0.7).inverse()
    with pytest.raises(NoInverseError, match="^slopes"):
        hystcomp.Duhem(1.0, [0.0, -1.0], [0.8], mode="inverse")


def test_u_range_names_the_sample():
    model = hystcomp.Duhem(1.5, [0.1, 1.0, 0.02, -0.005], [0.9, 0.0, 0.02], u_range=(-3, 3))
    u = np.array([0.0, 1.0, 2.5, 3.5, 1.0])
    with pytest.raises(ParameterError, match=r"^u: sample 3 \(3\.5\) is outside u_range"):
        model.simulate(u)
    s = model.stepper()
    s.simulate(u[:3])
    state = s.state
    with pytest.raises(ParameterError, match="^x"):
        s.step(-3.01)
    assert np.array_equal(s.state, state)  # the refused sample left no trace
    with pytest.raises(ParameterError, match="sample 1"):
        s.simulate([1.0, 4.0, 0.0])
    # the state is that after the last accepted sample
    assert np.array_equal(s.state, [model.simulate(np.r_[u[:3], 1.0])[-1], 1.0])
    # the inverse: a target beyond y(3) needs an input outside the range
    top = model.simulate([3.0])[0]
    inv = model.inverse()
    with pytest.raises(ParameterError, match=r"^u: sample 1 .* outside u_range"):
        inv.simulate([0.5 * top, top + 0.1])
    assert inv.simulate([top])[0] == pytest.approx(3.0, abs=1e-12)


def test_stepper_state_round_trip():
    model = hystcomp.Duhem(2.0, [0.0, 1.0], [0.8], initial=0.1)
    u = random_path(np.random.default_rng(6))
    s = model.stepper()
    assert np.array_equal([s.step(x) for x in u], model.simulate(u))
    s.reset()
    s.simulate(u[:30])
    saved = s.state
    rest = s.simulate(u[30:])
    s.state = saved
    assert np.array_equal(s.simulate(u[30:]), rest)
    with pytest.raises(hystcomp.StateError):
        s.state = [0.0]


def test_save_load_round_trip(tmp_path):
    u = random_path(np.random.default_rng(7), lim=2.9)
    for model in hystcomp.models.Duhem._corpus_examples().values():
        path = tmp_path / "m.json"
        hystcomp.save(model, path)
        back = hystcomp.load(path)
        assert back == model
        x = u if model.mode == "forward" else model.inverse().simulate(u)  # reachable targets
        assert np.array_equal(back.simulate(x), model.simulate(x))


@pytest.mark.parametrize(
    ("kwargs", "name"),
    [
        ({"alpha": 0.0}, "alpha"),
        ({"alpha": float("nan")}, "alpha"),
        ({"f": []}, "f"),
        ({"g": [1.0] * 7}, "g"),
        ({"g": [float("inf")]}, "g"),
        ({"initial": float("nan")}, "initial"),
        ({"u_range": (1.0, 2.0)}, "u_range"),
        ({"u_range": (1.0, -1.0)}, "u_range"),
        ({"u_range": (-1.0, 0.0, 1.0)}, "u_range"),
        ({"mode": "backwards"}, "mode"),
    ],
)
def test_bad_parameters_are_refused(kwargs, name):
    args = {"alpha": 1.0, "f": [0.0, 1.0], "g": 0.8, **kwargs}
    with pytest.raises(ParameterError, match=f"^{name}"):
        hystcomp.Duhem(**args)


def _projected_df(model, a, periods=30, n=2048):
    """N(A) of the periodic steady state, projected numerically (independent of
    the closed form)."""
    theta = np.linspace(0, 2 * np.pi, n, endpoint=False)
    y = model.simulate(np.tile(a * np.sin(theta), periods))[-n:]
    return (y @ np.sin(theta) + 1j * (y @ np.cos(theta))) * 2 / n / a


@pytest.mark.parametrize("case", CASES[:3])
def test_describing_function_closed_form(case):
    alpha, f, g, _ = case
    model = hystcomp.Duhem(alpha, f, g)
    amps = np.array([0.05, 0.5, 2.0, 8.0])
    got = model.describing_function(amps)
    want = np.array([_projected_df(model, a) for a in amps])
    # the projection's quadrature error at 2048 points per period
    assert np.abs(got - want).max() < 1e-5 * np.abs(want).max()
    # b < a1: a counter-clockwise loop (the output lags), b > a1: clockwise
    assert np.all(np.sign(got.imag) == np.sign(g[0] - f[1]))


@pytest.mark.parametrize("alpha", [0.5, 2.0])
def test_exact_inverse_holds_to_the_edge_of_its_stated_margin(alpha):
    """f = u, g = b: the slopes of y lie in [2 b - 1, 1]. With 2 b - 1 = 2e-9 the
    round trip stays within 1e-12 of the range; with 1e-10 the inverse is
    refused naming the slopes."""
    rng = np.random.default_rng(3)
    m = hystcomp.Duhem(alpha, [0.0, 1.0], [0.5 * (1 + 2e-9)])
    for _ in range(3):
        y = np.cumsum(rng.normal(0, 0.2, 3000))
        back = m.simulate(m.inverse().simulate(y))
        assert np.abs(back - y).max() <= 1e-12 * np.ptp(y)
    with pytest.raises(hystcomp.NoInverseError, match="slopes"):
        hystcomp.Duhem(alpha, [0.0, 1.0], [0.5 * (1 + 1e-10)]).inverse()
