"""The modified P-I and creep fits: recovery of their own family from noise-free
data, their exact inverses, the creep compensation of a held step, and the
method table."""

from __future__ import annotations

import numpy as np
import pytest

import hystcomp
from hystcomp import ParameterError
from hystcomp.identify import (
    METHODS,
    fit,
    fit_creep,
    fit_modified_pi,
    fit_modified_pi_creep,
    fit_pi,
)

THR = 2.0 * (np.arange(1, 9) - 0.5) / 8
H = hystcomp.PrandtlIshlinskii(THR, [0.3, 0.2, 0.15, 0.1, 0.08, 0.05, 0.03, 0.02], k=0.6)
S = hystcomp.DeadZone([-1.0, -0.4, 0.0, 0.5, 1.2], [0.3, 0.2, 1.0, 0.4, -0.3])


def loops() -> np.ndarray:
    """Sine cycles of several amplitudes from 0, the same set twice (both halves
    of the record reach the same extremes)."""
    theta = np.linspace(0, 2 * np.pi, 400, endpoint=False)
    half = np.concatenate([a * np.sin(theta) for a in (2.0, 1.5, 0.7, 1.9, 1.0, 1.7, 0.4, 1.2)])
    return np.concatenate([half, half])


def test_modified_pi_recovers_its_own_family():
    u = loops()
    y = hystcomp.Series(H, S).simulate(u)
    r_inv = S.inverse().thresholds  # S^-1's thresholds, in output units
    f = fit_modified_pi(
        u, y, thresholds=THR, dead_zone_thresholds=r_inv, center=0.0, delay=0, validation=0.5
    )
    assert f.val_e_max < 0.05, f.val_e_max
    fH, fS = f.model.blocks
    np.testing.assert_allclose(fS.weights, S.weights, atol=1e-9)
    np.testing.assert_allclose(fH.weights, H.weights, atol=1e-9)
    # the fitted model comes with its exact inverse
    inv = f.model.inverse()
    np.testing.assert_allclose(f.model.simulate(inv.simulate(y)), y, atol=1e-9)


def test_modified_pi_default_grid_fits_an_asymmetric_loop_better_than_a_pi():
    u = loops()
    y = 5.0 + hystcomp.Series(H, S).simulate(u)  # with an offset
    f = fit_modified_pi(u, y, 8, delay=0, validation=0.5)
    p = fit_pi(u, y, 8, form="free", validation=0.5)
    assert f.val_e_max < 0.3 * p.val_e_max, (f.val_e_max, p.val_e_max)
    assert f.model.blocks[-1].offset == pytest.approx(5.0 + 0.0, abs=np.ptp(y))
    inv = f.model.inverse()
    y_d = np.linspace(y.min(), y.max(), 50)
    np.testing.assert_allclose(f.model.simulate(inv.simulate(y_d)), y_d, atol=1e-9)


def holds(dt: float, hold: float) -> np.ndarray:
    """Sweeps of 0.5 s cycles, then holds at four levels, each followed by the
    sweeps again."""
    theta = np.linspace(0, 2 * np.pi, int(round(0.5 / dt)), endpoint=False)
    sweep = np.concatenate([a * np.sin(theta) for a in (1.0, 0.6, 0.9, 0.3, 0.8)])
    parts = [sweep]
    for level in (0.8, -0.5, 0.3, -0.9):
        parts += [np.full(int(round(hold / dt)), level), sweep]
    return np.concatenate(parts)


HC = hystcomp.PrandtlIshlinskii(THR / 2, [0.3, 0.2, 0.15, 0.1, 0.08, 0.05, 0.03, 0.02], k=0.6)
TAUS = [0.3, 3.0, 30.0]


def test_creep_recovers_its_own_family():
    dt = 0.01
    C = hystcomp.Creep(TAUS, [0.01, 0.01, 0.01], 1.0, dt)
    u = holds(dt, 60.0)
    y = hystcomp.Series(HC, C).simulate(u)
    f = fit_creep(u, y, dt, thresholds=THR / 2, taus=TAUS, delay=0, validation=0.5)
    assert f.val_e_max < 0.05, f.val_e_max
    fC = f.model.blocks[1]
    np.testing.assert_allclose(fC.weights, C.weights, atol=1e-6)
    assert fC.c0 == 1.0


def test_creep_fit_compensates_a_held_step():
    """A P-I followed by creep of 3 % of a step (time constants 0.3 s to 30 s),
    identified from a recording with holds of 60 s: under the fitted Series
    inverse a held step stays within 0.3 % over its first 20 s; with the P-I
    inverse alone it drifts by close to the full 3 %."""
    dt = 2e-3
    stage = hystcomp.Series(HC, hystcomp.Creep(TAUS, [0.01, 0.01, 0.01], 1.0, dt))
    u = holds(dt, 60.0)
    f = fit_creep(u, stage.simulate(u), dt, delay=0, validation=0.5)
    C = f.model.blocks[1]
    # default time constants: one per decade from 10 dt to a third of the record
    assert C.taus[0] == pytest.approx(10 * dt)
    assert C.taus[-1] == pytest.approx(u.size * dt / 3)
    assert np.all(np.diff(np.log10(C.taus)) <= 1.0 + 1e-9)
    assert np.all(C.weights >= 0)
    assert C.c0 > np.sum(C.weights * np.tanh(dt / (2 * C.taus)))
    amplitude, n = 0.5, int(20.0 / dt)
    y_d = np.r_[np.zeros(100), np.full(n, amplitude)]
    drift = {}
    for name, inv in (("series", f.model.inverse()), ("pi", f.model.blocks[0].inverse())):
        y = stage.simulate(inv.simulate(y_d))
        drift[name] = np.abs(y[100:] - amplitude).max() / amplitude * 100
    assert drift["series"] < 0.3, drift
    assert 2.0 < drift["pi"] < 3.0, drift
    # the closed loop takes the fitted model as the plant's and its inverse as
    # the compensator: the loop then sees the linear part only
    G = hystcomp.DiscreteTF([0.0, 0.2], [1.0, -0.8], dt)
    pid = hystcomp.PID(0.2, 0.05, 0.0, dt)
    r = 0.4 * np.sin(np.linspace(0, 4 * np.pi, 3000))
    plant = hystcomp.Series(*f.model.blocks, G)
    res = hystcomp.simulate_loop(plant, r, pid, feedforward=f.model.inverse())
    np.testing.assert_allclose(res.y, hystcomp.simulate_loop(G, r, pid).y, atol=1e-9)


def test_the_methods_table_lists_both():
    assert METHODS["modified-pi"].function == "fit_modified_pi"
    assert METHODS["creep"].needs_dt
    u = loops()
    with pytest.raises(ParameterError, match="dt"):
        fit("creep", u, u)
    with pytest.raises(ParameterError, match="dead_zone_thresholds"):
        fit_modified_pi(u, u, dead_zone_thresholds=[-1.0, 1.0])


def creeping_stage(u_train, rest: float, dt: float):
    """The modified P-I with creep in the fit's form: ``y_c + S[C[H[u] - v_r] +
    v_r + c]``, ``H``'s input centred on the training input's range (the plays
    start there), ``v_r`` ``H``'s output at ``rest`` from that start."""
    u_c = 0.5 * (u_train.max() + u_train.min())
    H = hystcomp.PrandtlIshlinskii(THR / 2, HC.weights, k=0.6, g0=1.0, g1=-u_c)
    v_r = float(H.simulate(np.array([rest]))[0])
    H = hystcomp.PrandtlIshlinskii(THR / 2, HC.weights, k=0.6, g0=1.0, g1=-u_c, offset=-v_r)
    C = hystcomp.Creep(TAUS, [0.02, 0.01, 0.03], 1.0, dt)
    return hystcomp.Series(H, C, hystcomp.Affine(1.0, v_r + 0.2), S, hystcomp.Affine(1.0, 5.0))


def test_modified_pi_creep_recovers_its_own_family():
    """Noise-free records of the model itself, the stage resting at -0.5 before
    a record that starts at 0.3: the fit recovers the play weights, the dead
    zone and the creep weights, and predicts the held-out half."""
    dt, rest = 0.01, -0.5
    u = 0.3 + holds(dt, 20.0)
    stage = creeping_stage(u[: u.size // 2], rest, dt)
    y = stage.simulate(u)
    f = fit_modified_pi_creep(
        u,
        y,
        dt,
        thresholds=THR / 2,
        dead_zone_thresholds=S.inverse().thresholds,
        center=5.0,
        taus=TAUS,
        rest=rest,
        delay=0,
        validation=0.5,
    )
    assert f.val_e_max < 0.05, f.val_e_max
    fH, fC, _, fS, _ = f.model.blocks
    np.testing.assert_allclose(fC.weights, stage.blocks[1].weights, atol=1e-6)
    np.testing.assert_allclose(fS.weights, S.weights, atol=1e-6)
    np.testing.assert_allclose(fH.weights, HC.weights, atol=1e-6)
    assert f.n_params == 8 + 2 + 4 + 3
    # with the rest taken at the record's first input the slow creep is wrong
    wrong = fit_modified_pi_creep(
        u, y, dt, thresholds=THR / 2, taus=TAUS, rest=0.3, delay=0, validation=0.5
    )
    assert wrong.val_e_rms > 0.3, wrong.val_e_rms
    # the fitted model comes with its exact inverse
    inv = f.model.inverse()
    y_d = y[u.size // 2 :]
    np.testing.assert_allclose(f.model.simulate(inv.simulate(y_d)), y_d, atol=1e-9)


def test_modified_pi_creep_options_are_checked():
    u = loops()
    with pytest.raises(ParameterError, match="^rest:"):
        fit_modified_pi_creep(u, u, 1e-3, rest=float("nan"))
    with pytest.raises(ParameterError, match="^dt:"):
        fit("modified-pi-creep", u, u)
    with pytest.raises(ParameterError, match="^taus:"):
        fit_modified_pi_creep(u, u, 1e-3, taus=[0.1, -1.0])
    with pytest.raises(ParameterError, match="^dead_zone_thresholds:"):
        fit_modified_pi_creep(u, u, 1e-3, dead_zone_thresholds=[-1.0, 1.0])
    assert METHODS["modified-pi-creep"].needs_dt and METHODS["modified-pi-creep"].is_candidate
