"""The multi-axis design: its frequency responses and margins against scipy,
python-control and a second method, and its deployed controllers run on the
simulated coupled stage itself, against three single-axis designs."""

import json
import math
import types

import numpy as np
import pytest

import hystcomp
from hystcomp import ParameterError
from hystcomp.commissioning import design_mimo, mimo_multisine, run_mimo_scan
from hystcomp.commissioning._mimo_design import (
    _closed_loop_radius,
    _loop_figures,
    _loops,
    _response,
    _simultaneous_gain_margin,
    triangle_scan,
)
from hystcomp.control import PID, simulate_mimo_loop
from hystcomp.identify import fit_mimo
from hystcomp.stages import coupled_stage

control = pytest.importorskip("control")

DT = 1e-3


def _system(seed=0, n=6, m=3):
    """A stable coupled system with lightly damped pole pairs and no feedthrough."""
    rng = np.random.default_rng(seed)
    a = np.zeros((n, n))
    for k in range(n // 2):
        r, th = 0.97 - 0.02 * k, 0.3 + 0.5 * k
        a[2 * k : 2 * k + 2, 2 * k : 2 * k + 2] = r * np.array(
            [[np.cos(th), -np.sin(th)], [np.sin(th), np.cos(th)]]
        )
    b = rng.normal(size=(n, m)) * 0.1
    c = rng.normal(size=(m, n))
    # a static gain near the identity, so one PID per axis closes each loop
    g0 = c @ np.linalg.solve(np.eye(n) - a, b)
    c = np.linalg.solve(g0, c)
    return a, b, c, np.zeros((m, m))


def test_the_response_is_the_state_space_at_each_frequency():
    """``G(z) = c (zI - a)^-1 b + d``, each frequency solved directly."""
    a, b, c, d = _system()
    z = np.exp(1j * np.linspace(0.01, 3.1, 50))
    got = _response(a, b, c, d + 0.1, z)
    for k, zk in enumerate(z):
        want = c @ np.linalg.solve(zk * np.eye(a.shape[0]) - a, b) + d + 0.1
        np.testing.assert_allclose(got[k], want, rtol=1e-9, atol=1e-12)


def test_a_diagonal_loop_has_each_axis_own_margins():
    """Three uncoupled axes: the characteristic loci are the three loops, and
    their worst margins are python-control's worst over the three."""
    dens = ([1.0, -1.6, 0.8], [1.0, -1.2, 0.5], [1.0, -1.75, 0.9])
    nums = ([0.0, 0.1, 0.1], [0.0, 0.2, 0.1], [0.0, 0.05, 0.1])
    pids = [PID(0.2, 0.05, 0.1, DT), PID(0.5, 0.1, 0.0, DT), PID(0.1, 0.02, 0.3, DT)]
    w = np.linspace(0.0, math.pi, 4096 + 2)[1:-1]
    z = np.exp(1j * w)
    G = np.zeros((z.size, 3, 3), complex)
    gms, pms = [], []
    for j, (nm, dn, pid) in enumerate(zip(nums, dens, pids, strict=True)):
        G[:, j, j] = np.polyval(nm, z) / np.polyval(dn, z)
        g = control.tf(nm, dn, DT)
        k = control.tf([pid.kp + pid.ki + pid.kd, -(pid.kp + 2 * pid.kd), pid.kd], [1, -1, 0], DT)
        gm, pm, *_ = control.stability_margins(k * g)
        gms.append(gm)
        pms.append(pm)
    fig = _loop_figures(_loops(G, z, np.eye(3), pids, [np.ones(3)])[0])
    assert fig["gain_margin"] == pytest.approx(min(gms), rel=2e-3)
    assert fig["phase_margin"] == pytest.approx(min(pms), abs=0.2)


def test_the_simultaneous_gain_margin_is_where_the_loci_cross_minus_one():
    """Two methods for one number on a coupled loop: the bisection on the
    closed loop's eigenvalues and the generalized Nyquist loci's gain margin."""
    a, b, c, d = _system(seed=3)
    pids = [PID(0.05, 0.08, 0.3, DT) for _ in range(3)]
    M = np.eye(3)
    s = np.ones(3)
    by_eigen = _simultaneous_gain_margin(a, b, c, M, pids, [s])
    z = np.exp(1j * np.linspace(0.0, math.pi, 20000)[1:-1])
    zn = np.array([-1.0 + 0j])
    L, end = (_loops(_response(a, b, c, d, x), x, M, pids, [s])[0] for x in (z, zn))
    by_loci = _loop_figures(L, end[0])["gain_margin"]
    assert 1.0 < by_eigen < 100
    assert by_loci == pytest.approx(by_eigen, rel=5e-3)
    assert _closed_loop_radius(a, b, c, M, pids, s, 0.99 * by_eigen) < 1.0
    assert _closed_loop_radius(a, b, c, M, pids, s, 1.01 * by_eigen) > 1.0


def test_the_scan_is_a_closed_path_through_each_axis_range():
    r = triangle_scan([-1.0, 0.0, 2.0], [1.0, 4.0, 3.0], 64)
    step = 2 * np.array([2.0, 4.0, 1.0]) / 64  # a sample's move on each axis
    assert np.all(r.min(axis=0) >= [-1.0, 0.0, 2.0])
    assert np.all(r.max(axis=0) <= [1.0, 4.0, 3.0])
    np.testing.assert_array_less([1.0, 4.0, 3.0] - r.max(axis=0), step)
    np.testing.assert_array_less(r.min(axis=0) - [-1.0, 0.0, 2.0], step)
    np.testing.assert_allclose(r[0, 0], 0.0, atol=1e-12)  # axis 0 starts at its middle
    assert r[1, 0] > r[0, 0]  # rising
    # each axis the same triangle, a third of a period later
    np.testing.assert_allclose((r[:, 1] - 2.0) / 2.0, np.roll(r[:, 0], -64 // 3), atol=0.07)


@pytest.fixture(scope="module")
def coupled():
    stage = coupled_stage()
    ex = mimo_multisine(stage.dt, -100, 100, 3, realisations=2, periods=3, rms=11.0, seed=5)
    exps = [(u, stage.record(u, seed=k)) for k, u in enumerate(ex.experiments)]
    fit = fit_mimo(exps, stage.dt, model="hammerstein", feedthrough=False)
    return stage, exps, fit


@pytest.fixture(scope="module")
def lfr(coupled):
    stage, exps, _ = coupled
    return fit_mimo(exps, stage.dt, model="lfr", feedthrough=False)


def _on_true_stage(design, stage, periods=None):
    """The deployed controllers around the simulated stage, stepped here."""
    N = design.settings["period"]
    reps = periods or max(20, math.ceil(0.5 / (N * stage.dt)))
    r = np.tile(design.reference, (reps, 1))
    noise = np.random.default_rng(77).normal(0.0, stage.noise_rms, r.shape)
    M = design.decoupler
    for ctrl in design.controllers:
        ctrl.reset()
    st, y = stage.stepper(), np.empty_like(r)
    for k in range(r.shape[0]):
        y[k] = st.output
        rt, yt, ra = M @ r[k], M @ (y[k] + noise[k]), M @ r[min(k + 1, len(r) - 1)]
        st.step([c.step(rt[j], yt[j], ra[j]) for j, c in enumerate(design.controllers)])
    e = (r - y)[-N:]
    return float(np.max(100 * np.abs(e).max(axis=0) / np.ptp(r[-N:], axis=0)))


def _true_closed_loop_stable(design, stage) -> bool:
    """python-control's poles of the stage's own small-signal dynamics under the
    designed PIDs and decoupler (nothing of the design's own loop code)."""
    sys = stage.true_linear()
    P = control.ss(sys.A, sys.B, sys.C, sys.D, stage.dt)
    # volts to um at the actuators' small-signal slope, as the PIDs drive it
    ks = []
    for pid in design.pids:
        ks.append(
            control.tf(
                [pid.kp + pid.ki + pid.kd, -(pid.kp + 2 * pid.kd), pid.kd], [1, -1, 0], stage.dt
            )
        )
    K = control.append(*[control.ss(k) for k in ks])
    M = control.ss(np.zeros((0, 0)), np.zeros((0, 3)), np.zeros((3, 0)), design.decoupler, stage.dt)
    loop = K * M * P
    cl = control.feedback(loop, np.eye(3))
    return bool(np.abs(cl.poles()).max() < 1.0)


@pytest.mark.slow
@pytest.mark.parametrize("frequency", [25.0, 100.0])
def test_the_decoupled_design_tracks_the_true_stage(coupled, frequency):
    """The feedforward learnt on the stage, deployed with the decoupled PIDs:
    measured on the simulated stage itself, the error is below 1 % at 25 and
    100 Hz; three single-axis designs of the same recordings do not come close.
    The loop the design calls stable is stable on the true stage's dynamics."""
    stage, exps, fit = coupled
    seeds = iter(range(10**6))

    def on_stage(u):
        return stage.record(u, seed=next(seeds))

    mimo = design_mimo(exps, frequency, fit=fit, stage=on_stage)
    siso = design_mimo(exps, frequency, fit=fit, stage=on_stage, decouple=False)
    e_mimo, e_siso = _on_true_stage(mimo, stage), _on_true_stage(siso, stage)
    print(
        f"\n{frequency:g} Hz on the true stage: decoupled {e_mimo:.3f} %, per axis {e_siso:.2f} %"
    )
    print(mimo.summary())
    assert mimo.margins["stable"] and _true_closed_loop_stable(mimo, stage)
    assert e_mimo < 1.0
    assert e_siso > 10 * e_mimo
    stage_row = [r for r in mimo.table if r["source"] == "stage"][0]
    assert e_mimo == pytest.approx(stage_row["e_max"], rel=0.6)  # the feedforward's own figure
    assert mimo.margins["model"]["gain_margin"] >= 2.0
    assert mimo.margins["frf"]["phase_margin"] >= 45.0


@pytest.mark.slow
def test_a_prediction_checked_on_a_second_model_holds_on_the_true_stage(coupled, lfr):
    """Without learning on the stage, the Hammerstein model predicts its own
    inverse nearly perfect, which the true stage is not; the row's figure is the
    worse of that and the LFR's prediction of the same controllers, which is
    within a factor of three of what the true stage measures (the models'
    error on a scan, not the controller's)."""
    stage, exps, fit = coupled
    d = design_mimo(exps, 25.0, fit=fit, check=lfr)
    row = [r for r in d.table if r["controller"] == "PID+RC+FF"][0]
    true = _on_true_stage(d, stage, periods=32)
    print(f"\npredicted {row['models']}, measured on the true stage {true:.2f} %")
    assert row["models"]["Hammerstein"] < true / 10  # what one model alone would claim
    assert true / 3 < row["e_max"] < 3 * true


def test_a_prediction_on_the_model_is_the_model_simulated(coupled):
    """The table's model rows: the loop's commands, simulated through the fit in
    one block, give the outputs the loop saw (no feedthrough, no drift)."""
    from hystcomp.commissioning._mimo_design import _ModelPlant

    stage, exps, fit = coupled
    d = design_mimo(exps, 100.0, fit=fit, feedforward=False, rc=False)
    r = np.tile(d.reference, (6, 1))
    y, u_fit = run_mimo_scan(d.controller, _ModelPlant(fit), r)
    np.testing.assert_allclose(y, fit.predict(u_fit), atol=1e-9 * np.ptp(r))
    # the same loop as the core runs it around the model (no operating point)
    bare = types.SimpleNamespace(model=fit.model, u0=np.zeros(3), y0=np.zeros(3))
    y, u = run_mimo_scan(d.controller, _ModelPlant(bare), r)
    res = simulate_mimo_loop(d.controller, fit.model, r)
    np.testing.assert_allclose(res.y, y, rtol=0, atol=1e-12 * np.ptp(r))
    np.testing.assert_allclose(res.u, u, rtol=0, atol=1e-12 * np.abs(u).max())
    assert [row["controller"] for row in d.table] == ["PID+H^-1"]
    # the deployed controller is one model file, read back to the same steps
    back = hystcomp.loads(json.dumps(d.controller.to_dict()))
    assert back == d.controller
    np.testing.assert_array_equal(run_mimo_scan(back, _ModelPlant(fit), r)[1], u_fit)
    assert d.table[0]["source"] == "model"


@pytest.mark.parametrize(
    "bad, match",
    [
        (lambda y: y[:2], r"plant.step returned shape \(2,\); expected \(3,\)"),
        (lambda y: y * np.nan, r"plant.step returned a non-finite value \(nan\) at sample 0"),
        (lambda y: y + 1j, "plant.step returned complex values"),
        (lambda y: "um", "plant.step returned something that is not an array"),
    ],
)
def test_a_plant_that_answers_badly_is_named_with_its_step(coupled, bad, match):
    """What a stage stepped from Python returns is checked at every step (a
    complex answer would lose its imaginary part with only a warning)."""
    from hystcomp.commissioning._mimo_design import _ModelPlant

    stage, exps, fit = coupled
    d = design_mimo(exps, 100.0, fit=fit, feedforward=False, rc=False)
    plant = _ModelPlant(fit)
    good, steps = plant.step, []

    def step(u):
        steps.append(u)
        return bad(good(u)) if len(steps) == 6 else good(u)

    plant.step = step
    with pytest.raises(hystcomp.ParameterError, match=match) as err:
        run_mimo_scan(d.controller, plant, np.tile(d.reference, (2, 1)))
    assert str(err.value).endswith("(step 5)")


def test_bad_arguments_name_the_parameter(coupled):
    stage, exps, fit = coupled
    with pytest.raises(ParameterError, match="frequency"):
        design_mimo(exps, 33.3, fit=fit)
    with pytest.raises(ParameterError, match="gain_margin"):
        design_mimo(exps, 25.0, fit=fit, gain_margin=1.0)
    with pytest.raises(ParameterError, match="experiments"):
        design_mimo([], 25.0, fit=fit)
    with pytest.raises(ParameterError, match="experiments"):
        design_mimo([(exps[0][0][:, :2], exps[0][1])], 25.0, fit=fit)
    with pytest.raises(ParameterError, match="dt"):
        design_mimo(exps, 25.0)
    with pytest.raises(ParameterError, match="decouple"):
        design_mimo(exps, 25.0, fit=fit, decouple="yes")
    with pytest.raises(ParameterError, match="rc"):
        design_mimo(exps, 25.0, fit=fit, rc=1)
    with pytest.raises(ParameterError, match="check"):
        design_mimo(exps, 25.0, fit=fit, check="lfr")
    with pytest.raises(ParameterError, match="u_min: expected one number or one for each"):
        design_mimo(exps, 25.0, fit=fit, u_min=[-1.0, -2.0])
    with pytest.raises(ParameterError, match="u_min, u_max: expected u_min < u_max"):
        design_mimo(exps, 25.0, fit=fit, u_min=10.0, u_max=-10.0)
    with pytest.raises(ParameterError, match="seed"):
        design_mimo(exps, 25.0, fit=fit, seed="a")
    with pytest.raises(ParameterError, match="stage: expected a callable"):
        design_mimo(exps, 25.0, fit=fit, stage=3)
    with pytest.raises(ParameterError, match="experiments: expected a list"):
        design_mimo("recordings.csv", 25.0, fit=fit)
    bad = [(np.full_like(exps[0][0], np.nan), exps[0][1])]
    with pytest.raises(ParameterError, match="experiments: expected finite"):
        design_mimo(bad, 25.0, fit=fit)
    linear = fit_mimo(exps[:3], stage.dt, order=8, refine=False)
    with pytest.raises(ParameterError, match="fit: expected a Hammerstein"):
        design_mimo(exps, 25.0, fit=linear)
