"""The blind test: a stage unlike the built-in ones, excited with
``hystcomp.excitation``, identified and designed for by ``hystcomp.design``, then
``Design.controller`` run step by step against the true stage (``step(reference,
measurement, reference_ahead)``, the reference ``delay`` samples ahead, as the
predictions run it) on 25 Hz triangles over 80 % of the recorded output.

The loop here is written from the controller's public ``step`` and the true
stage's own parts (a state-space G, the true P-I's stepper), not from the
design's simulation code."""

from __future__ import annotations

import numpy as np
import pytest

import hystcomp
from hystcomp.stages import flexure

DT = 1e-4
F = 25.0


def true_stage():
    """Its own P-I (seven plays, an input scaling and an offset: 0..100 V to about
    3..40 um), a 1.5 kHz mode with damping 0.05 and static gain 1.8, one sample of
    computation delay."""
    H = hystcomp.PrandtlIshlinskii(
        [0.0, 4.0, 9.0, 15.0, 22.0, 30.0, 40.0],
        [0.35, 0.22, 0.15, 0.1, 0.07, 0.05, 0.03],
        k=1.0,
        g0=0.12,
        g1=-6.0,
        offset=3.0,
    )
    return H, flexure(1500.0, 0.05, gain=1.8, delay=1, dt=DT)


def run_true(controller, H, G, r, noise):
    """``controller.step(r_k, y_k + noise_k, r_{k + delay})`` against the true
    stage; the measured error ``r - (y + noise)``."""
    ss = G.to_statespace()  # python-control's state space of the true G
    A, b, c = np.asarray(ss.A, float), np.asarray(ss.B, float)[:, 0], np.asarray(ss.C, float)[0]
    x = np.zeros(A.shape[0])
    h = H.stepper()
    controller.reset()
    e = np.empty(r.size)
    for k in range(r.size):
        y = float(c @ x)
        meas = y + noise[k]
        e[k] = r[k] - meas
        u = controller.step(r[k], meas, r[min(k + controller.delay, r.size - 1)])
        x = A @ x + b * h.step(u)
    return e


@pytest.fixture(scope="module")
def blind():
    H, G = true_stage()
    ex = hystcomp.excitation(DT, 0.0, 100.0)
    y_true = hystcomp.Cascade(H, G).simulate(ex.u)
    sd = 5e-4 * float(np.ptp(y_true))  # 0.05 % of range rms
    y = y_true + np.random.default_rng(11).normal(0.0, sd, y_true.size)
    design = hystcomp.design(ex.u, y, DT, F)
    lo, hi = np.percentile(y, [5, 95])
    N = int(round(1 / (F * DT)))
    t = np.arange(int(2.0 / DT)) * DT
    r = 0.5 * (lo + hi) + 0.5 * (hi - lo) * (2 / np.pi) * np.arcsin(np.sin(2 * np.pi * F * t))
    noise = np.random.default_rng(12).normal(0.0, sd, r.size)
    measured = {}
    for name in ("PID", "PID+H^-1", "PID+RC", "PID+RC+H^-1"):
        e = run_true(design.controller_for(name), H, G, r, noise)
        last = e[-N:]
        span = float(np.ptp(r))
        measured[name] = (
            100 * float(np.abs(last).max()) / span,
            100 * float(np.sqrt(np.mean(last**2))) / span,
        )
    return design, measured


def test_blind_stage_tracks_within_2_5_percent(blind):
    design, measured = blind
    full, pid_only = measured["PID+RC+H^-1"][0], measured["PID"][0]
    print(f"\nblind stage, 25 Hz, last period: e_max {full:.3f} % (PID only {pid_only:.3f} %)")
    assert design.name == "PID+RC+H^-1"
    assert full <= 2.5
    assert pid_only >= 3 * full


def test_predictions_within_1_5x(blind):
    design, measured = blind
    for name, (em, er) in measured.items():
        row = design.row(name)
        print(f"{name:<12} predicted {row['e_max']:.3f} / {row['e_rms']:.3f}", end="")
        print(f"  true {em:.3f} / {er:.3f}")
        assert 1 / 1.5 <= row["e_max"] / em <= 1.5, name
        assert 1 / 1.5 <= row["e_rms"] / er <= 1.5, name


def test_pid_only_design_is_the_pid_variant(blind):
    """``controller_for("PID")`` is the controller ``design(..., rc=False,
    compensator=False)`` deploys: the PID alone, with the same limits."""
    design, _ = blind
    c = design.controller_for("PID")
    assert c.rc is None and c.compensator is None
    assert c.pid.params() == design.pid.params()
    full = design.controller
    assert full.rc == design.rc and full.compensator is not None
