"""The exponential P-I fit's one-pass Jacobian and reduced problem (the core's
``exponential_pi_jacobian`` / ``exponential_pi_reduced``) against scipy's
finite differences of the model simulated through ``PrandtlIshlinskii``, and
against numpy's QR of the full rows; and the fit against a fit with
finite-difference Jacobians."""

from __future__ import annotations

import numpy as np
import pytest
from scipy.optimize._numdiff import approx_derivative

import hystcomp
from hystcomp import _core
from hystcomp.identify import _pi, fit_pi

N = 4000
START, STEP = 13, 3


def _x():
    t = np.arange(N) / N
    rng = np.random.default_rng(7)
    return (1.0 - 0.5 * t) * np.sin(2 * np.pi * 6 * t) + 0.02 * rng.standard_normal(N)


def _model_out(q, x):
    g0, g1, lam, delta, rho = q
    n = 5
    H = hystcomp.PrandtlIshlinskii.exponential(n, rho, lam, delta, 1.0, g0, g1, offset=0.3)
    return H.simulate(x)[START::STEP]


@pytest.mark.parametrize("q", [(0.9, 0.05, 0.7, -1.3, 0.13), (1.2, -0.1, 2.0, 3.0, 0.05)])
def test_jacobian_matches_finite_differences(q):
    x = _x()
    q = np.array(q)
    out, J = _core.exponential_pi_jacobian(
        x, (5, (q[4], q[2], q[3], 1.0, q[0], q[1], 0.3)), START, STEP
    )
    np.testing.assert_allclose(out, _model_out(q, x), rtol=0, atol=1e-12)
    fd = approx_derivative(lambda p: _model_out(p, x), q, method="3-point", rel_step=1e-7)
    # a play corner crossed between the shifted runs makes a few rows
    # one-sided: compare column norms of the difference
    for c in range(5):
        err = np.linalg.norm(J[:, c] - fd[:, c]) / np.linalg.norm(fd[:, c])
        assert err < 1e-6, (c, err)


def test_reduced_problem_is_the_qr_of_the_full_rows():
    x = _x()
    z = 0.8 * x + 0.05 * np.sin(9 * x)
    g0, g1, lam, delta, rho, c, dr = 0.9, 0.0, 0.7, -1.3, 0.13, 0.3, 0.2
    cols = [0, 2, 3, 4, 5, 6]
    params = (5, (rho, lam, delta, 1.0, g0, g1, c))
    R, qtr, rest = _core.exponential_pi_reduced(x, z, params, (dr, 1.0 / N), START, STEP, cols)
    out, J5 = _core.exponential_pi_jacobian(x, params, START, STEP)
    k = np.arange(START, N, STEP)
    t = k / N
    res = out + dr * t - z[k]
    J = np.column_stack([J5, np.ones_like(t), t])[:, cols]
    np.testing.assert_allclose(R.T @ R, J.T @ J, rtol=1e-10, atol=1e-9)
    np.testing.assert_allclose(R.T @ qtr, J.T @ res, rtol=1e-10, atol=1e-9)
    np.testing.assert_allclose(qtr @ qtr + rest**2, res @ res, rtol=1e-12)
    assert np.all(np.tril(R, -1) == 0)


def test_search_options_are_checked():
    x = _x()
    with pytest.raises(hystcomp.ParameterError, match="jacobian"):
        fit_pi(x, x, jacobian="numeric")
    with pytest.raises(hystcomp.ParameterError, match="search"):
        fit_pi(x, x, search="W")


def test_core_errors_name_the_parameter():
    x = _x()
    with pytest.raises(hystcomp.ParameterError, match="rho"):
        _core.exponential_pi_jacobian(x, (5, (0.0, 1.0, 0.0, 1.0, 1.0, 0.0, 0.0)), 0, 1)
    with pytest.raises(hystcomp.ParameterError, match="columns"):
        params = (5, (0.1, 1.0, 0.0, 1.0, 1.0, 0.0, 0.0))
        _core.exponential_pi_reduced(x, x, params, (0.0, 1.0), 0, 1, [7])


def test_fit_is_the_finite_difference_fit(monkeypatch):
    """The fit with the core's reduced problem and the fit with the full rows
    and finite-difference Jacobians (the inverse-play family's path, run on
    the P-I model) land on the same model."""
    H = hystcomp.PrandtlIshlinskii.exponential(**hystcomp.models.SHAN_LEANG_PI)
    t = np.arange(20_000) / 10_000
    u = 2 * np.sin(2 * np.pi * t) * (1 - 0.3 * t)
    y = H.simulate(u) + 0.002 * np.random.default_rng(3).standard_normal(t.size)
    fast = fit_pi(u, y, delay=0)
    calls = []
    real = _core.exponential_pi_reduced

    def refuse(*args):
        calls.append(1)
        raise AssertionError("the reference fit must not use the reduced problem")

    monkeypatch.setattr(_core, "exponential_pi_reduced", refuse)
    slow = fit_pi(u, y, delay=0, jacobian="differences")
    monkeypatch.setattr(_core, "exponential_pi_reduced", real)
    assert not calls
    for key in ("g0", "lam", "delta", "rho"):
        a, b = fast.info["params"][key], slow.info["params"][key]
        assert abs(a - b) <= 1e-5 * abs(b), (key, a, b)
    assert abs(fast.e_rms - slow.e_rms) <= 1e-6 * slow.e_rms


@pytest.mark.parametrize("q", [(0.9, 0.05, 0.7, -1.3, 0.13), (1.2, -0.1, 2.0, 3.0, 0.05)])
def test_centred_jacobian_matches_finite_differences(q):
    """The fit's search parameters (g0, g1, W, delta, rho), W the weight at the
    thresholds' centre: the core's Jacobian taken through the chain rule
    against scipy's differences of the model simulated from W."""
    x = _x()
    n, centre = 5, 3.0
    g0, g1, w, delta, rho = q

    def lam(p):
        return _pi._lam_of(p[2], p[3], p[4], centre)

    def out_w(p):
        return _model_out((p[0], p[1], lam(p), p[3], p[4]), x)

    _, J = _core.exponential_pi_jacobian(
        x, (n, (rho, lam(q), delta, 1.0, g0, g1, 0.3)), START, STEP
    )
    J = _pi._centred_jacobian(J, 2, lam(q), delta, rho, centre)
    ref = approx_derivative(out_w, np.array(q), method="3-point")
    scale = np.abs(ref).max(axis=0)
    assert np.all(np.abs(J - ref).max(axis=0) <= 1e-6 * scale), np.abs(J - ref).max(axis=0) / scale


def test_fit_does_not_depend_on_the_weight_scale():
    """Searching over the centre weight W or over lam itself (as the fit did
    before) lands on the same model: the parameterisation changes the path,
    not the minimum."""
    H = hystcomp.PrandtlIshlinskii.exponential(**hystcomp.models.SHAN_LEANG_PI)
    t = np.arange(20_000) / 10_000
    u = 2 * np.sin(2 * np.pi * t) * (1 - 0.3 * t)
    y = H.simulate(u) + 0.002 * np.random.default_rng(5).standard_normal(t.size)
    centred = fit_pi(u, y, delay=0)
    plain = fit_pi(u, y, delay=0, search="lam")
    for key in ("g0", "lam", "delta", "rho"):
        a, b = centred.info["params"][key], plain.info["params"][key]
        assert abs(a - b) <= 1e-5 * abs(b), (key, a, b)
    assert abs(centred.e_rms - plain.e_rms) <= 1e-6 * plain.e_rms


def test_a_given_start_names_lam():
    """A start passed by the user is in the documented parameters (lam, not
    the centre weight the search runs over): stopped at its first evaluation,
    the search reports the same cost for it whichever way it runs."""
    H = hystcomp.PrandtlIshlinskii.exponential(**hystcomp.models.SHAN_LEANG_PI)
    t = np.arange(20_000) / 10_000
    u = 2 * np.sin(2 * np.pi * t) * (1 - 0.3 * t)
    y = H.simulate(u) + 0.002 * np.random.default_rng(5).standard_normal(t.size)
    # normalised (g0, lam, delta, rho, c): rising weights
    start = [[0.7, 0.05, -8.0, 0.08, 0.0]]
    centred = fit_pi(u, y, delay=0, starts=start, max_nfev=1)
    plain = fit_pi(u, y, delay=0, starts=start, max_nfev=1, search="lam")
    assert centred.info["start_costs"] == pytest.approx(plain.info["start_costs"], rel=1e-9)
