"""Iterative control (Leang & Devasia): the learning law, its rate, monotone
partitioning, the convergence bound, the plant contract and bad input."""

from __future__ import annotations

import math
import pickle
from types import SimpleNamespace

import numpy as np
import pytest
from hypothesis import given
from hypothesis import strategies as st
from scipy.optimize import brentq

import hystcomp as hc
from hystcomp import stages

# -- the learning law, eq. (3), by hand --------------------------------------


def cubic(u):
    return u + 0.1 * u**3


def test_learning_law_by_hand():
    v_d = np.array([0.0, 1.0, 2.0])
    r = hc.IterativeControl(0.5).run(cubic, v_d, 2, keep_history=True)
    # trial 0: u0 = 0, v0 = 0, e0 = v_d  ->  u1 = 0.5 v_d
    # trial 1: v1 = [0, 0.5 + 0.0125, 1 + 0.1], e1 = [0, 0.4875, 0.9]
    # u2 = u1 + 0.5 e1 = [0, 0.74375, 1.45]
    np.testing.assert_allclose(r.u_history[0], [0, 0, 0])
    np.testing.assert_allclose(r.u_history[1], [0, 0.5, 1.0])
    np.testing.assert_allclose(r.u_history[2], [0, 0.74375, 1.45])
    np.testing.assert_allclose(r.u, [0, 0.74375, 1.45])
    np.testing.assert_allclose(r.v, cubic(np.array([0, 0.74375, 1.45])))
    # metrics in percent of the range of v_d (= 2)
    assert r.e_max[0] == pytest.approx(100.0)
    assert r.e_rms[0] == pytest.approx(math.sqrt(5 / 3) / 2 * 100)
    assert r.e_max[1] == pytest.approx(0.9 / 2 * 100)
    assert r.e_rms[1] == pytest.approx(math.sqrt((0.4875**2 + 0.9**2) / 3) / 2 * 100)
    assert r.trials == 3 and r.iterations == 2 and r.stopped == "iterations"
    assert r.true_e_max is None and not r.converged


def test_rate_is_gamma_on_a_linear_plant():
    # v = c u: eta_1 = eta_2 = c, gamma = 1 - rho c exactly (eq. (18))
    c, rho = 4.0, 0.1
    v_d = np.linspace(0.0, 10.0, 50)
    r = hc.IterativeControl(rho).run(lambda u: c * u, v_d, 20, keep_history=True)
    gamma = 1 - rho * c
    u_d = v_d / c
    err = np.abs(r.u_history - u_d).max(axis=1)
    np.testing.assert_allclose(err, gamma ** np.arange(21) * np.abs(u_d).max(), rtol=1e-9)
    np.testing.assert_allclose(r.e_max, 100 * gamma ** np.arange(21), rtol=1e-9)


def test_theorem_1_bound_on_a_static_nonlinearity():
    # F(u) = 2u + sin(u): slope in [1, 3], so eta_1 = 1, eta_2 = 3
    def F(u):
        return 2 * u + np.sin(u)

    rho = 1 / 3
    gamma = 1 - rho * 1.0
    v_d = np.linspace(-8.0, 8.0, 41)
    u_d = np.array([brentq(lambda x, y=y: F(x) - y, -10, 10, xtol=1e-14) for y in v_d])
    r = hc.IterativeControl(rho).run(F, v_d, 30, keep_history=True)
    err = np.abs(r.u_history - u_d).max(axis=1)
    bound = gamma ** np.arange(31) * err[0]
    assert (err <= bound + 1e-12).all()
    assert err[-1] < 1e-3 * err[0]


# -- monotone_partition (Fig. 6) ---------------------------------------------


def test_partition_sampled_sinusoid():
    v = np.sin(2 * np.pi * np.arange(401) / 200)  # peaks sampled exactly
    np.testing.assert_array_equal(hc.monotone_partition(v), [0, 50, 150, 250, 350, 400])
    # peaks between samples: the cut is the sampled extremum
    w = np.sin(2 * np.pi * (np.arange(300) + 0.3) / 97)
    cuts = hc.monotone_partition(w)
    expected = [0]
    for i in range(1, 299):
        if (w[i] - w[i - 1]) * (w[i + 1] - w[i]) < 0:
            expected.append(i)
    np.testing.assert_array_equal(cuts, expected + [299])


def test_partition_triangle_and_flat_stretches():
    tri = np.interp(np.arange(101), [0, 30, 70, 100], [0, 5, -2, 1])
    np.testing.assert_array_equal(hc.monotone_partition(tri), [0, 30, 70, 100])
    # ramp with flats: inside a run, at the start and end (no cut), and a flat top
    v = np.array([0, 0, 0, 1, 2, 2, 2, 3, 3, 2, 1, 1, 0, 0], dtype=float)
    np.testing.assert_array_equal(hc.monotone_partition(v), [0, 7, 13])
    np.testing.assert_array_equal(hc.monotone_partition(np.full(5, 2.0)), [0, 4])
    np.testing.assert_array_equal(hc.monotone_partition([3.0]), [0])
    np.testing.assert_array_equal(hc.monotone_partition(np.arange(10.0)), [0, 9])


def test_partition_tolerance_ignores_noise():
    rng = np.random.default_rng(1)
    v = np.interp(np.arange(1000), [0, 400, 1000], [0, 10, 0]) + rng.normal(0, 0.01, 1000)
    assert hc.monotone_partition(v).size > 10  # every wiggle cuts
    cuts = hc.monotone_partition(v, tol=0.2)
    assert cuts.size == 3 and abs(cuts[1] - 400) < 10


@given(st.lists(st.integers(-3, 3), min_size=2, max_size=60))
def test_partition_sections_are_monotone_and_alternate(steps):
    v = np.cumsum(np.asarray(steps, dtype=float))
    cuts = hc.monotone_partition(v)
    assert cuts[0] == 0 and cuts[-1] == v.size - 1 and (np.diff(cuts) > 0).all()
    dirs = []
    for a, b in zip(cuts[:-1], cuts[1:], strict=True):
        d = np.diff(v[a : b + 1])
        assert (d >= 0).all() or (d <= 0).all()
        dirs.append(np.sign(d.sum()))
    if len(dirs) > 1:  # minimal: neighbouring sections change direction
        assert all(x * y < 0 for x, y in zip(dirs[:-1], dirs[1:], strict=True))


# -- ilc_bound, eqs. (6), (18), (31), (39)-(42) -------------------------------


def test_ilc_bound_against_the_equations():
    b = hc.ilc_bound(0.02, 0.5, 0.1, -5.0, 5.0, 0.05, 0.01, sections=3)
    eta_1 = 2 * 0.02 * 0.1  # eq. (31)
    eta_2 = 2 * 0.5 * 10.0  # eq. (31)
    gamma = 1 - 0.05 * eta_1  # eq. (18)
    K = math.log(0.01 / 10.0) / math.log(1 - 2 * 0.05 * 0.02 * 0.1)  # eqs. (39)-(40)
    assert b.eta_1 == pytest.approx(0.004) and b.eta_2 == pytest.approx(10.0)
    assert b.eta_1 == pytest.approx(eta_1) and b.eta_2 == pytest.approx(eta_2)
    assert b.gamma == pytest.approx(gamma) == pytest.approx(0.9998)
    assert b.rho_max == pytest.approx(0.1) and b.rho_admissible
    assert b.K == pytest.approx(K) == pytest.approx(34535.3, abs=0.1)
    assert b.iterations == math.floor(K) + 1
    assert b.K_star == pytest.approx(3 * K)  # eq. (42)
    assert b.iterations_total == 3 * (math.floor(K) + 1)
    # the guarantee itself: gamma^k (u_max - u_min) < delta for k > K
    assert gamma**b.iterations * 10.0 < 0.01 <= gamma ** math.floor(K) * 10.0


def test_ilc_bound_flags_inadmissible_gain_and_takes_a_model():
    b = hc.ilc_bound(0.02, 0.5, 0.1, -5.0, 5.0, 0.2, 0.01)
    assert not b.rho_admissible and math.isnan(b.K) and math.isnan(b.K_star)
    assert b.gamma == pytest.approx(1 - 0.2 * 0.004)
    model = SimpleNamespace(mu_min=0.02, mu_max=0.5, u_min=-5.0, u_max=5.0)
    m = hc.ilc_bound(eps=0.1, rho=0.05, delta=0.01, model=model)
    assert m == hc.ilc_bound(0.02, 0.5, 0.1, -5.0, 5.0, 0.05, 0.01)
    assert hc.ilc_bound.from_model(model, 0.1, 0.05, 0.01, sections=2).K_star == pytest.approx(
        2 * m.K
    )
    # delta as large as the input range: the bound holds from the start
    assert hc.ilc_bound(0.02, 0.5, 0.1, -5.0, 5.0, 0.05, 20.0).K == 0.0


@pytest.mark.parametrize(
    "kwargs, name",
    [
        ({"mu_min": 0.0}, "mu_min"),
        ({"mu_max": 0.01}, "mu_max"),
        ({"eps": 0.0}, "eps"),
        ({"u_max": -5.0}, "u_max"),
        ({"rho": 0.0}, "rho"),
        ({"rho": float("nan")}, "rho"),
        ({"delta": -1.0}, "delta"),
        ({"mu_min": None}, "mu_min"),
    ],
)
def test_ilc_bound_bad_input(kwargs, name):
    args = {
        "mu_min": 0.02,
        "mu_max": 0.5,
        "eps": 0.1,
        "u_min": -5.0,
        "u_max": 5.0,
        "rho": 0.05,
        "delta": 0.01,
    }
    args.update(kwargs)
    with pytest.raises(hc.ParameterError, match=name):
        hc.ilc_bound(**args)


# -- the plant contract --------------------------------------------------------


def test_plain_callable_is_called_once_per_trial_with_full_length_input():
    calls = []

    def hardware(u):
        calls.append(np.array(u))
        return 3.0 * np.asarray(u)

    v_d = np.linspace(0, 1, 25)
    r = hc.IterativeControl(0.2).run(hardware, v_d, 7)
    assert len(calls) == 8 == r.trials
    assert all(c.shape == (25,) for c in calls)
    np.testing.assert_allclose(calls[-1], r.u)
    # a plant object with trial() works the same way
    obj = SimpleNamespace(trial=hardware)
    r2 = hc.IterativeControl(0.2).run(obj, v_d, 7)
    np.testing.assert_allclose(r2.e_max, r.e_max)


def test_tol_stops_early():
    v_d = np.linspace(0.0, 10.0, 50)
    r = hc.IterativeControl(0.1).run(lambda u: 4 * u, v_d, 100, tol=1.0)
    # e_max[k] = 100 * 0.6^k <= 1  first at k = 10
    assert r.trials == 11 and r.iterations == 10
    assert r.stopped == "tol" and r.converged
    assert r.e_max[-1] <= 1.0 < r.e_max[-2]


def test_callback_sees_each_trial_and_can_stop():
    seen = []

    def cb(k, u, v):
        seen.append((k, u.copy(), v.copy()))
        return k < 3

    v_d = np.linspace(0.0, 2.0, 10)
    r = hc.IterativeControl(0.1).run(lambda u: 4 * u, v_d, 50, callback=cb)
    assert [k for k, _, _ in seen] == [0, 1, 2, 3]
    assert r.trials == 4 and r.stopped == "callback" and not r.converged
    for _, u, v in seen:
        np.testing.assert_allclose(v, 4 * u)


def test_progress_bar_can_be_forced(capsys):
    hc.IterativeControl(0.1).run(lambda u: 4 * u, np.arange(5.0), 3, progress=True)
    assert "ILC" in capsys.readouterr().err
    hc.IterativeControl(0.1).run(lambda u: 4 * u, np.arange(5.0), 3)
    assert capsys.readouterr().err == ""  # not a terminal: silent


def test_settings_are_plain_values():
    ctl = hc.IterativeControl(0.3, decay_from=20, input_range=(-5, 5))
    assert pickle.loads(pickle.dumps(ctl)) == ctl
    assert hc.loads(__import__("json").dumps(ctl.to_dict())) == ctl
    assert ctl.gain(19) == 0.3 and ctl.gain(40) == pytest.approx(0.15)


def test_input_range_clips_the_learned_input():
    r = hc.IterativeControl(1.0, input_range=(-1, 1)).run(lambda u: u, np.linspace(0, 3, 5), 5)
    assert r.u.max() == 1.0


# -- sections="auto" (Proposition 2) on a hysteretic stage --------------------


def pi_stage(noise=0.0, seed=0):
    H = hc.PrandtlIshlinskii.exponential(n=8, rho=0.5, lam=1.0, delta=0.3, k=5.0)
    return stages.HystereticStage(H, dt=1e-3, noise_rms=noise, seed=seed)


def test_sections_auto_converges_section_by_section():
    stage = pi_stage()
    t = np.arange(1200)
    v_d = 15 * np.sin(2 * np.pi * t / 600) * np.minimum(1, t / 300 + 0.5)
    cuts = hc.monotone_partition(v_d)
    assert cuts.size - 1 >= 4
    r = hc.IterativeControl(0.05).run(stage, v_d, 200, sections="auto", tol=0.05)
    np.testing.assert_array_equal(r.cuts, cuts)
    assert r.converged and len(r.sections) == cuts.size - 1
    assert all(s.converged and s.iterations > 0 for s in r.sections)
    assert r.iterations == sum(r.iterations_per_section)
    assert r.true_e_max[-1] <= 0.05
    # each trial learnt one section, in order
    assert (np.diff(r.section_of_trial) >= 0).all()
    bound = SimpleNamespace(K=100.0, K_star=500.0, iterations_total=10**6)
    assert r.against_bound(bound)["within_bound"]


def test_plain_run_also_converges_on_the_hysteretic_stage():
    stage = pi_stage()
    v_d = np.linspace(0, 20, 500)
    r = hc.IterativeControl(0.05).run(stage, v_d, 150)
    assert r.true_e_max[-1] < 0.01
    assert r.true_e_max[-1] == r.e_max[-1]  # noise-free stage


# -- bad input --------------------------------------------------------------------


@pytest.mark.parametrize("rho", [0, -0.1, float("nan"), float("inf"), "0.3", None])
def test_bad_rho(rho):
    with pytest.raises(hc.ParameterError, match="rho"):
        hc.IterativeControl(rho)


def test_bad_run_arguments():
    ctl = hc.IterativeControl(0.1)
    ok = np.linspace(0, 1, 10)
    with pytest.raises(hc.ParameterError, match="v_d"):
        ctl.run(lambda u: u, np.array([0, np.nan, 1.0]), 3)
    with pytest.raises(hc.ParameterError, match="v_d"):
        ctl.run(lambda u: u, np.zeros(5), 3)
    with pytest.raises(hc.ParameterError, match="u0"):
        ctl.run(lambda u: u, ok, 3, u0=np.zeros(9))
    with pytest.raises(hc.ParameterError, match="iterations"):
        ctl.run(lambda u: u, ok, -1)
    with pytest.raises(hc.ParameterError, match="plant"):
        ctl.run(42, ok, 3)
    with pytest.raises(hc.ParameterError, match="sections"):
        ctl.run(lambda u: u, ok, 3, sections="monotone")
    with pytest.raises(hc.ParameterError, match="sections"):
        ctl.run(lambda u: u, ok, 3, sections=[0, 5, 4, 9])
    with pytest.raises(hc.ParameterError, match="tol"):
        ctl.run(lambda u: u, ok, 3, tol=-1)
    with pytest.raises(hc.ParameterError, match="callback"):
        ctl.run(lambda u: u, ok, 3, callback=1)


def test_v_d_outside_the_reachable_range_names_it():
    stage = pi_stage()
    lo, hi = stage.reachable
    with pytest.raises(hc.ParameterError, match="reach") as e:
        hc.IterativeControl(0.05).run(stage, np.linspace(0, hi * 1.1, 50), 3)
    assert f"{hi:.6g}" in str(e.value)


def flaky(bad_at, bad):
    count = [0]

    def plant(u):
        count[0] += 1
        if count[0] - 1 == bad_at:
            return bad(u)
        return 2 * u

    return plant


@pytest.mark.parametrize(
    "bad, match",
    [
        (lambda u: 2 * u[:-1], "shape"),
        (lambda u: np.full_like(u, np.nan), "non-finite"),
        (lambda u: "x", "not an array"),
    ],
)
def test_bad_plant_output_stops_and_keeps_the_trials_done(bad, match):
    with pytest.raises(hc.TrialError, match=match) as e:
        hc.IterativeControl(0.1).run(flaky(2, bad), np.linspace(0, 1, 10), 10)
    assert e.value.trial == 2 and "trial 2" in str(e.value)
    assert isinstance(e.value, ValueError)
    done = e.value.result
    assert done.trials == 2 and done.e_max.size == 2 and done.e_max[0] == pytest.approx(100)


def test_plant_exception_becomes_a_trial_error():
    def broken(u):
        raise RuntimeError("amplifier tripped")

    with pytest.raises(hc.TrialError, match="amplifier tripped") as e:
        hc.IterativeControl(0.1).run(broken, np.linspace(0, 1, 10), 10)
    assert e.value.trial == 0 and isinstance(e.value.__cause__, RuntimeError)
    assert e.value.result.trials == 0


def test_stage_with_optional_dynamics():
    G = hc.DiscreteTF([0.5], [1, -0.5], 1e-3)  # unit DC gain, starts at rest
    H = hc.PrandtlIshlinskii.exponential(n=8, rho=0.5, lam=1.0, delta=0.3, k=5.0)
    stage = stages.HystereticStage(H, dt=1e-3, dynamics=G)
    u = np.linspace(0, 2, 50)
    np.testing.assert_allclose(stage.trial(u), G.simulate(stage.hysteresis_output(u)))
    assert hc.loads(__import__("json").dumps(stage.to_dict())) == stage
    with pytest.raises(hc.ParameterError, match="dynamics"):
        stages.HystereticStage(H, dt=1e-3, dynamics=3)


def test_decaying_sinusoid_shape_and_bad_input():
    s = stages.decaying_sinusoid(5.0, cycles=10, samples_per_cycle=40)
    assert s.size == 401 and s[0] == 0 and s[-1] == 0
    assert s[10] == 5.0 and s[30] == -5.0  # first cycle at full amplitude
    peaks = np.abs(s[hc.monotone_partition(s)[1:-1]])
    assert (np.diff(peaks[1:]) < 0).all()  # then strictly shrinking swings
    with pytest.raises(hc.ParameterError, match="samples_per_cycle"):
        stages.decaying_sinusoid(samples_per_cycle=30)
    with pytest.raises(hc.ParameterError, match="amplitude"):
        stages.decaying_sinusoid(amplitude=-1)


def test_runs_on_the_same_stage_are_reproducible():
    from hystcomp import IterativeControl, stages

    stage = stages.iterative_stage()
    v_d = np.linspace(0, 10, 400)
    a = IterativeControl(stage.rho_max).run(stage, v_d, 4, progress=False)
    b = IterativeControl(stage.rho_max).run(stage, v_d, 4, progress=False)
    np.testing.assert_array_equal(a.e_max, b.e_max)
