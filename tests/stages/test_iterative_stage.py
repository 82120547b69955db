"""The built-in Preisach stage of Leang & Devasia and the iterative-control study on it."""

from __future__ import annotations

import pickle

import numpy as np
import pytest

import hystcomp as hc
from hystcomp import stages, studies

pytestmark = pytest.mark.skipif(
    not hasattr(hc, "Preisach"), reason="needs hystcomp.Preisach (issue: Preisach model)"
)


@pytest.fixture(scope="module")
def stage():
    return stages.iterative_stage(seed=3)


@pytest.fixture(scope="module")
def quiet():
    return stages.iterative_stage(noise_rms=0.0)


def branch_inverse(stage, v_d):
    """u_d for an increasing v_d on the ascending branch from the initial state."""
    ug = np.linspace(0.0, 5.0, 200_001)
    vg = stage.hysteresis_output(ug)
    return np.interp(v_d, vg, ug)


# -- the stage's numbers ----------------------------------------------------------


def test_stage_range_and_hysteresis_match_the_spec(stage):
    cfg = stages.ITERATIVE_STAGE
    assert stage.input_range == (-5.0, 5.0)
    lo, hi = stage.reachable
    assert hi - lo == pytest.approx(cfg["output_range"], rel=1e-3)  # ~50 um class, 55 um
    assert lo < -25 and hi > 25  # the paper's +-25 um sinusoid is reachable
    assert stage.hysteresis.hysteresis_percent == pytest.approx(11.15, abs=0.01)
    # Fig. 8(b): the 50 um sinusoid against its exact input is 12.26 % wide
    v_d = studies.desired_trajectories()["sine"]
    H0 = hc.Preisach(stage.hysteresis.weights, -5, 5, initial=stage.initial_state())
    u_d = H0.inverse().simulate(v_d + stage.output_offset)
    width = studies._iterative.loop_width_percent(u_d, v_d)
    assert width == pytest.approx(12.26, abs=0.05)
    assert stage.hysteresis.levels == 100


def test_initialisation_leaves_u_and_v_at_zero(stage):
    init = stage.initialization
    assert init[0] == 0.0 and init[-1] == 0.0  # u(t_0) = 0
    assert init.max() == 5.0 and init.min() == -5.0  # from 5.0 V, both limits
    assert stage.hysteresis_output([0.0])[0] == pytest.approx(0.0, abs=1e-12)  # v(t_0) = 0
    assert 0 < stage.eps < 0.1


def test_initialisation_is_replayed_exactly_whatever_came_before(quiet):
    H = quiet.hysteresis
    u = 4 * np.sin(np.linspace(0, 7, 3000)) * np.linspace(1, 0.3, 3000)
    init = quiet.initialization
    for start in ("negative", "positive"):
        Hs = hc.Preisach(H.weights, -5, 5, initial=start)
        y = Hs.simulate(np.concatenate([init, u]))
        ref = y[init.size :] - y[init.size - 1]
        np.testing.assert_allclose(quiet.trial(u), ref, atol=1e-9)
    # after an arbitrary earlier history too
    st = H.stepper()
    st.simulate(np.array([3.0, -1.0, 2.0, 0.5]))
    y = st.simulate(np.concatenate([init, u]))
    np.testing.assert_allclose(quiet.trial(u), y[init.size :] - y[init.size - 1], atol=1e-9)


def test_noise_is_as_specified_and_seeded():
    a, b, c = (stages.iterative_stage(seed=s) for s in (7, 7, 8))
    zero = np.zeros(10_000)
    na, nb, nc = a.trial(zero), b.trial(zero), c.trial(zero)
    np.testing.assert_array_equal(na, nb)
    assert not np.allclose(na, nc)
    assert np.std(na) == pytest.approx(0.02, rel=0.03)  # 0.08 % of 25 um
    assert np.std(na) / 25 * 100 == pytest.approx(0.08, rel=0.03)
    assert not np.allclose(a.trial(zero), na)  # the next trial draws new noise
    assert a.trials_run == 2
    a.reset()
    np.testing.assert_array_equal(a.trial(zero), na)


def test_stage_is_a_plain_value():
    s = stages.iterative_stage(seed=4)
    s.trial(np.zeros(10))
    t = pickle.loads(pickle.dumps(s))
    assert t == s and t.trials_run == 1
    np.testing.assert_array_equal(t.trial(np.zeros(10)), s.trial(np.zeros(10)))
    assert hc.loads(__import__("json").dumps(s.to_dict())) == s


def test_stage_refuses_inputs_outside_its_range(stage):
    with pytest.raises(hc.ParameterError, match="input range"):
        stage.trial(np.array([0.0, 5.5]))


# -- Theorem 2 and eq. (6) on the noise-free stage ------------------------------


@pytest.mark.parametrize("fraction", [1.0, 0.5])
def test_monotone_error_contracts_at_least_as_fast_as_theorem_2(quiet, fraction):
    rho = fraction * quiet.rho_max  # in (0, 1 / eta_2]
    v_d = np.linspace(0.0, 20.0, 400)
    u_d = branch_inverse(quiet, v_d)
    r = hc.IterativeControl(rho).run(quiet, v_d, 60, keep_history=True)
    assert r.rho_admissible
    b = hc.ilc_bound.from_model(quiet.hysteresis, eps=quiet.eps, rho=rho, delta=1e-3)
    assert b.rho_max == pytest.approx(quiet.rho_max)
    err = np.abs(r.u_history - u_d).max(axis=1)
    k = np.arange(err.size)
    assert (err <= b.gamma**k * err[0] + 1e-9).all()  # eq. (37)
    assert (np.diff(err) <= 1e-9).all()  # a contraction at every trial
    assert err[-1] < 0.05 * err[0]


def test_rho_outside_the_admissible_range_runs_but_is_flagged(quiet):
    v_d = np.linspace(0.0, 10.0, 200)
    r = hc.IterativeControl(2.5 * quiet.rho_max).run(quiet, v_d, 5)
    assert r.rho_admissible is False and r.rho_max == pytest.approx(quiet.rho_max)
    assert r.trials == 6
    assert hc.IterativeControl(quiet.rho_max).run(quiet, v_d, 1).rho_admissible is True


def test_sections_auto_on_the_preisach_stage(quiet):
    t = np.arange(3000)
    v_d = 20 * np.sin(2 * np.pi * t / 1200) * np.exp(-t / 3000)
    r = hc.IterativeControl(quiet.rho_max).run(quiet, v_d, 300, sections="auto", tol=0.1)
    assert len(r.sections) == hc.monotone_partition(v_d).size - 1 >= 5
    assert r.converged and all(s.converged for s in r.sections)
    assert r.true_e_max[-1] <= 0.1
    b = hc.ilc_bound.from_model(
        quiet.hysteresis, eps=quiet.eps, rho=quiet.rho_max, delta=0.01, sections=len(r.sections)
    )
    report = r.against_bound(b)
    assert report["iterations_total"] == sum(report["iterations_per_section"])
    assert report["within_bound"]  # the bound is (very) conservative


def test_v_d_beyond_the_stage_is_refused_with_its_reach(stage):
    with pytest.raises(hc.ParameterError, match=r"reach.*27\.5"):
        hc.IterativeControl(0.01).run(stage, np.linspace(0, 30, 100), 3)


def test_hardware_style_callable_plant(stage):
    calls = []

    def hardware(u):  # what a user writes around their DAQ
        calls.append(1)
        return stage.trial(u)

    v_d = studies.desired_trajectories()["ramp"][::10]
    r = hc.IterativeControl(stage.rho_max).run(hardware, v_d, 20)
    assert len(calls) == 21 and r.true_e_max is None
    assert r.e_max[-1] < 0.1 * r.e_max[0]


# -- the study --------------------------------------------------------------------


@pytest.fixture(scope="module")
def study():
    return studies.iterative()


def test_study_runs_have_the_promised_fields(study):
    keys = {(r["trajectory"], r["u0"], r["gain"]) for r in study.runs}
    for traj in ("ramp", "sine"):
        for u0 in ("zero", "model"):
            assert (traj, u0, "eq6") in keys
        assert (traj, "zero", "paper") in keys
    for r in study.runs:
        for name in ("e_max", "e_rms", "true_e_max", "true_e_rms"):
            assert r[name].shape == (101,)
        assert (r["e_rms"] >= r["true_e_rms"] * 0.5).all()


def test_study_reaches_the_noise_level_on_the_ramp(study):
    r = study.run("ramp", "zero")
    ok = (r["e_rms"] <= 0.1) & (r["true_e_max"] <= 0.22)
    assert ok[:71].any()  # within 70 iterations (the paper: 0.22 % / 0.08 %)
    assert r["e_rms"][-1] == pytest.approx(0.08, abs=0.01)  # the noise floor
    m = study.run("ramp", "model")
    ok = (m["e_rms"] <= 0.1) & (m["true_e_max"] <= 0.22)
    assert ok[:11].any()  # model-based start: within 10
    # the true error ends well below the sensor noise
    h = study.run("ramp", "model", "harmonic")
    assert h["true_e_rms"][-1] < 0.25 * 0.08
    assert h["true_e_rms"][-1] < m["true_e_rms"][-1]


def test_study_reproduces_fig_8b_width(study):
    assert study.hysteresis_percent == pytest.approx(12.26, abs=0.3)


def test_study_is_pure():
    a = studies.iterative(iterations=3, trajectories=("ramp",), paper_gain=False, decay_from=None)
    b = studies.iterative(iterations=3, trajectories=("ramp",), paper_gain=False, decay_from=None)
    for x, y in zip(a.runs, b.runs, strict=True):
        np.testing.assert_array_equal(x["e_max"], y["e_max"])


# -- docs and plots ---------------------------------------------------------------


def test_docs_example_runs():
    import contextlib
    import io
    import re

    from conftest import REPO

    text = (REPO / "docs" / "iterative.md").read_text()
    code = re.findall(r"```python\n(.*?)```", text, flags=re.S)[0]
    code = code.replace("res.plot()", "pass")
    out = io.StringIO()
    with contextlib.redirect_stdout(out):
        exec(compile(code, "docs/iterative.md", "exec"), {})
    e_max, e_rms, true_e_max = (float(x) for x in out.getvalue().split())
    assert e_rms <= 0.1 and true_e_max <= 0.25 and e_max < 0.5


def test_plots_draw(study):
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig = study.run("ramp", "zero")["result"].plot()
    assert len(fig.axes) == 4
    fig2 = study.plot()
    assert len(fig2.axes) == 3
    plt.close("all")
