"""The piezo Bouc-Wen model against an independent ODE integration of its path
equation, its bounds and monotonicity conditions, its inverses and its files."""

from __future__ import annotations

import numpy as np
import pytest
from scipy.integrate import solve_ivp

import hystcomp
from hystcomp import NoInverseError, ParameterError

# (d, A, beta, gamma): gamma > beta, gamma < beta, beta = 0, gamma < 0.
PARAMS = [
    (2.0, 1.0, 0.6, 0.4),
    (1.5, 1.0, 0.2, 0.8),
    (1.2, 1.0, 0.0, 1.0),
    (3.5, 1.0, 1.5, -0.5),
]


def ode_path(d, A, beta, gamma, initial, u):
    """Outputs by integrating dh/ds = sigma A - beta h - gamma sigma |h| along
    each segment with DOP853 (input 0 before the first sample)."""
    h, prev, out = initial, 0.0, []
    for x in u:
        du = x - prev
        if du != 0.0:
            sigma = np.sign(du)

            def f(_s, z, sigma=sigma):
                return [sigma * A - beta * z[0] - gamma * sigma * abs(z[0])]

            sol = solve_ivp(f, (0.0, abs(du)), [h], method="DOP853", rtol=1e-12, atol=1e-15)
            h = float(sol.y[0, -1])
        prev = x
        out.append(d * x - h)
    return np.array(out)


def random_path(rng, n=60, scale=3.0):
    return np.cumsum(rng.normal(0.0, scale / 3, n))


@pytest.mark.parametrize("p", PARAMS)
def test_matches_the_ode_integration(p):
    rng = np.random.default_rng(1)
    bound = p[1] / (p[2] + p[3])
    worst = 0.0
    crossings = 0
    for initial in (0.0, 0.9 * bound, -bound):
        u = random_path(rng)
        model = hystcomp.BoucWen(*p, initial=initial)
        y = model.simulate(u)
        want = ode_path(*p, initial, u)
        h = p[0] * u - y
        crossings += int(np.sum(np.diff(np.sign(np.r_[initial, h])) != 0))
        worst = max(worst, np.abs(y - want).max() / np.ptp(want))
    assert crossings > 5  # the paths cross h = 0 inside steps
    assert worst < 1e-8, worst


@pytest.mark.parametrize("p", PARAMS)
def test_h_stays_bounded(p):
    rng = np.random.default_rng(2)
    bound = p[1] / (p[2] + p[3])
    for initial in (-bound, 0.0, bound):
        u = random_path(rng, n=400, scale=20.0)
        h = p[0] * u - hystcomp.BoucWen(*p, initial=initial).simulate(u)
        assert np.abs(h).max() <= bound * (1 + 1e-12)
        assert np.abs(h).max() > 0.99 * bound  # large swings reach the bound


def _monotone(model, u):
    return bool(np.all(np.diff(model.simulate(u)) > 0))


def test_monotone_iff_the_slope_condition_holds():
    rng = np.random.default_rng(3)
    # A max(1, 2 beta / (beta + gamma)) = 1.5 for beta = 0.75, gamma = 0.25.
    A, beta, gamma = 1.0, 0.75, 0.25
    bound = A / (beta + gamma)
    for d in (1.51, 2.0):
        for _ in range(20):
            u = np.sort(rng.uniform(-5, 5, 200))
            model = hystcomp.BoucWen(d, A, beta, gamma, initial=rng.uniform(-bound, bound))
            assert _monotone(model, u)
            assert np.all(np.diff(model.simulate(u[::-1])) < 0)
    # d = 1.45 < 1.5: rising from h = -bound, dh/du = A + (beta - gamma) bound = 1.5,
    # so y falls while u rises (and likewise falling from h = +bound).
    up = np.linspace(0.0, 0.01, 50)
    y = hystcomp.BoucWen(1.45, A, beta, gamma, initial=-bound).simulate(up)
    assert np.all(np.diff(y) < 0)
    y = hystcomp.BoucWen(1.45, A, beta, gamma, initial=bound).simulate(-up)
    assert np.all(np.diff(y) > 0)
    # d = 1.45 > A: from h = 0 the slope is d - A > 0, so the failure is the
    # 2 beta / (beta + gamma) term, reached only near the bound.
    assert _monotone(hystcomp.BoucWen(1.45, A, beta, gamma), up)


def test_exact_inverse_round_trip():
    rng = np.random.default_rng(4)
    for p in PARAMS:
        model = hystcomp.BoucWen(*p, initial=0.3 * p[1] / (p[2] + p[3]))
        yd = 3.0 * np.sin(np.linspace(0, 6 * np.pi, 500)) + rng.normal(0, 0.2, 500)
        u = model.inverse().simulate(yd)
        err = np.abs(model.simulate(u) - yd).max() / np.ptp(yd)
        assert err < 1e-12, err
        assert model.inverse().inverse() == model


def test_approximate_inverse_against_exact():
    model = hystcomp.BoucWen(2.0, 1.0, 0.6, 0.4)
    yd = 3.0 * np.sin(np.linspace(0, 4 * np.pi, 2000))
    exact = model.inverse().simulate(yd)
    approx = model.approximate_inverse().simulate(yd)
    diff = np.abs(approx - exact).max() / np.ptp(exact)
    tracking = np.abs(model.simulate(approx) - yd).max() / np.ptp(yd)
    # one sample of lag in h: small at 1000 samples per period, not zero
    assert 1e-6 < diff < 1e-2, diff
    assert 1e-6 < tracking < 1e-2, tracking
    assert model.approximate_inverse().exact_inverse is False


@pytest.mark.parametrize(
    ("args", "name"),
    [
        ((2.0, 1.0, 1.0, 1.0, 2.0), "initial"),
        ((float("nan"), 1.0, 1.0, 1.0), "d"),
        ((2.0, 0.0, 1.0, 1.0), "A"),
        ((2.0, 1.0, -0.1, 1.0), "beta"),
        ((2.0, 1.0, 0.5, -0.5), "gamma"),
        ((2.0, 1.0, 0.5, 0.5, float("inf")), "initial"),
    ],
)
def test_bad_parameters_are_refused(args, name):
    with pytest.raises(ParameterError, match=f"^{name}"):
        hystcomp.BoucWen(*args)


def test_no_inverse_when_the_condition_fails():
    with pytest.raises(NoInverseError, match="slopes"):
        hystcomp.BoucWen(1.45, 1.0, 0.75, 0.25).inverse()
    with pytest.raises(NoInverseError, match="slopes"):
        hystcomp.BoucWen(1.0, 1.0, 0.2, 0.8).inverse()  # d = A
    with pytest.raises(ParameterError, match="^mode"):
        hystcomp.BoucWen(2.0, 1.0, 0.5, 0.5, mode="backwards")


def test_save_load_round_trip(tmp_path):
    u = random_path(np.random.default_rng(5))
    for model in hystcomp.models.BoucWen._corpus_examples().values():
        path = tmp_path / "m.json"
        hystcomp.save(model, path)
        back = hystcomp.load(path)
        assert back == model
        assert np.array_equal(back.simulate(u), model.simulate(u))


def test_stepper_matches_simulate():
    model = hystcomp.BoucWen(2.0, 1.0, 0.6, 0.4, initial=0.2)
    u = random_path(np.random.default_rng(6))
    s = model.stepper()
    assert np.array_equal([s.step(x) for x in u], model.simulate(u))


@pytest.mark.parametrize(("beta", "gamma"), [(0.5, 0.5), (1.5, 0.5), (0.2, 1.0), (1.0, -0.5)])
def test_exact_inverse_holds_to_the_edge_of_its_stated_margin(beta, gamma):
    """Just inside the stated margin (smallest slope 2e-9 of the largest) the
    round trip stays within 1e-12 of the range on random paths; just outside it
    (1e-10) the inverse is refused naming the slopes, instead of degrading."""
    slope = max(1.0, 2 * beta / (beta + gamma))  # A = 1
    rng = np.random.default_rng(7)
    m = hystcomp.BoucWen(slope / (1 - 2e-9), 1.0, beta, gamma)
    for _ in range(3):
        y = np.cumsum(rng.normal(0, 0.2, 3000))
        back = m.simulate(m.inverse().simulate(y))
        assert np.abs(back - y).max() <= 1e-12 * np.ptp(y)
    with pytest.raises(hystcomp.NoInverseError, match="slopes"):
        hystcomp.BoucWen(slope * (1 + 1e-10), 1.0, beta, gamma).inverse()
