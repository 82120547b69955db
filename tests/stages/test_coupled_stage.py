"""The coupled stage: its small-amplitude state space against its simulation, the
coupling it promises (off-diagonal terms as large as the diagonal at DC, larger
at a resonance), modes that soften with amplitude, seeded noise, refusals."""

from __future__ import annotations

import dataclasses
import pickle

import numpy as np
import pytest
from scipy.signal import dlsim

from hystcomp import ParameterError
from hystcomp.commissioning import mimo_multisine
from hystcomp.models import BoucWen
from hystcomp.stages import COUPLED_LEVELS, COUPLED_MODES, CoupledStage, coupled_stage


def _linear_actuators(stage: CoupledStage) -> CoupledStage:
    """The stage with its hysteresis made negligible (A tiny, the slope d - A kept
    to within 1e-6) and its modes not softened: the linear stage."""
    acts = tuple(BoucWen(H.d - H.A + 1e-8, 1e-8, H.beta, H.gamma) for H in stage.actuators)
    modes = tuple(m[:5] + (0.0,) for m in stage.modes)
    return dataclasses.replace(stage, actuators=acts, modes=modes)


def test_simulation_of_the_linear_stage_is_its_true_linear_state_space():
    stage = coupled_stage()
    lin = _linear_actuators(stage)
    u = np.random.default_rng(0).uniform(-50, 50, (3000, 3))
    ss = stage.true_linear()
    y_ref = dlsim((ss.A, ss.B, ss.C, ss.D, ss.dt), u)[1]
    assert np.allclose(lin.simulate(u), y_ref, atol=1e-6 * np.abs(y_ref).max())
    assert ss.A.shape == (2 * len(COUPLED_MODES),) * 2 and ss.dt == pytest.approx(1 / 6400)


def test_small_commands_follow_the_true_linear_system():
    stage = coupled_stage()
    u = np.random.default_rng(1).uniform(-0.05, 0.05, (3000, 3))
    ss = stage.true_linear()
    y_ref = dlsim((ss.A, ss.B, ss.C, ss.D, ss.dt), u)[1]
    err = np.sqrt(np.mean((stage.simulate(u) - y_ref) ** 2)) / np.std(y_ref)
    assert err < 0.02


def test_coupling_off_the_diagonal_at_dc_and_at_a_resonance():
    ss = coupled_stage().true_linear()
    n = ss.A.shape[0]
    dc = ss.C @ np.linalg.solve(np.eye(n) - ss.A, ss.B)
    for i in range(3):  # every sensor sees an actuator it is not named after about as much
        off = np.delete(np.abs(dc[i]), i)
        assert off.max() >= 0.75 * abs(dc[i, i])
    f_tilt = COUPLED_MODES[1][0]
    G = _response(ss, f_tilt)
    ratio = [np.delete(np.abs(G[i]), i).max() / abs(G[i, i]) for i in range(3)]
    assert max(ratio) > 5  # a sensor near the tilt's node line sees its neighbours


def _response(ss, f):
    z = np.exp(2j * np.pi * f * ss.dt)
    return ss.C @ np.linalg.solve(z * np.eye(ss.A.shape[0]) - ss.A, ss.B) + ss.D


def test_modes_soften_with_amplitude():
    stage = coupled_stage(noise_rms=0.0)
    peaks = []
    for level in (COUPLED_LEVELS[0], COUPLED_LEVELS[-1]):
        ex = mimo_multisine(stage.dt, -100, 100, 3, realisations=1, periods=3, rms=level)
        u = ex.experiments[0]
        y = stage.simulate(u)[4096:]
        spec = np.abs(np.fft.rfft(y[:4096], axis=0)).sum(axis=1) / level
        f = np.fft.rfftfreq(4096, stage.dt)
        band = (f > 560) & (f < 680)  # around the piston mode
        peaks.append(f[band][np.argmax(spec[band])])
    assert peaks[1] < peaks[0]


def test_record_is_seeded_and_the_stage_pickles():
    stage = coupled_stage()
    u = np.zeros((200, 3))
    a, b = stage.record(u, seed=3), stage.record(u, seed=3)
    assert np.array_equal(a, b) and not np.array_equal(a, stage.record(u, seed=4))
    assert np.std(a) == pytest.approx(stage.noise_rms, rel=0.1)
    back = pickle.loads(pickle.dumps(stage))
    assert np.array_equal(back.simulate(u + 1.0), stage.simulate(u + 1.0))


def test_refusals_name_the_parameter():
    stage = coupled_stage()
    with pytest.raises(ParameterError, match=r"u: expected an array \(n, 3\)"):
        stage.simulate(np.zeros((10, 2)))
    with pytest.raises(ParameterError, match="u: expected finite commands within"):
        stage.simulate(np.full((10, 3), 150.0))
    with pytest.raises(ParameterError, match="inputs"):
        coupled_stage(inputs=0)
    with pytest.raises(ParameterError, match="noise_rms"):
        coupled_stage(noise_rms=-1.0)
