"""The periodic feedforward of a stage with several inputs and outputs: the
linear inversion checked through scipy's dlsim of the true system, and the
learning loop run on the coupled stage itself, whose errors it measures."""

import numpy as np
import pytest
from scipy import signal

from hystcomp import ParameterError
from hystcomp.commissioning import mimo_feedforward, mimo_multisine
from hystcomp.identify import fit_mimo
from hystcomp.stages import coupled_stage

DT = 1e-3


def _system():
    """A stable coupled 3x3 system: two lightly damped pole pairs, full B and C."""
    a = np.zeros((4, 4))
    a[:2, :2] = 0.97 * np.array([[np.cos(0.5), -np.sin(0.5)], [np.sin(0.5), np.cos(0.5)]])
    a[2:, 2:] = 0.9 * np.array([[np.cos(1.3), -np.sin(1.3)], [np.sin(1.3), np.cos(1.3)]])
    b = np.array([[1.0, 0.5, -0.3], [0.2, 0.4, 0.1], [0.3, -0.6, 0.8], [0.1, 0.2, 0.5]])
    c = np.array([[0.5, 0.1, 0.3, 0.0], [0.2, 0.6, -0.1, 0.3], [0.0, 0.2, 0.4, 0.5]])
    return a, b, c, np.full((3, 3), 0.05) + 0.1 * np.eye(3)


def _reference(n, amplitude=1.0, harmonics=(1, 3)):
    t = np.arange(n)[:, None]
    phase = 2 * np.pi * np.arange(3)[None, :] / 3
    return amplitude * sum(np.sin(2 * np.pi * k * t / n + phase) / k for k in harmonics)


def test_the_linear_inversion_tracks_the_reference_through_the_true_system():
    """The fit of an exactly linear system: the first command, played through
    scipy's dlsim of the true system into its steady state, gives the
    reference (offsets included)."""
    sys = _system()
    ex = mimo_multisine(DT, -2, 2, 3, realisations=3, periods=3, period=256, seed=4)
    exps = [(u, signal.dlsim((*sys, DT), u)[1] + 0.3) for u in ex.experiments]
    fit = fit_mimo(exps, DT, order=4)
    r = 0.3 + _reference(64, 0.5)
    ff = mimo_feedforward(fit, r, iterations=0, band_hz=0.5 / DT)
    y = signal.dlsim((*sys, DT), np.tile(ff.u, (40, 1)))[1][-64:] + 0.3
    np.testing.assert_allclose(y, r, atol=1e-5 * np.ptp(r))  # the fit of noise-free data
    assert not ff.measured and ff.harmonics == 32


@pytest.fixture(scope="module")
def coupled():
    stage = coupled_stage()
    ex = mimo_multisine(stage.dt, -100, 100, 3, realisations=2, periods=3, rms=11.0, seed=5)
    exps = [(u, stage.record(u, seed=k)) for k, u in enumerate(ex.experiments)]
    return stage, fit_mimo(exps, stage.dt)


@pytest.mark.parametrize("frequency", [25.0, 100.0])
def test_learning_on_the_coupled_stage_measures_its_own_error(coupled, frequency):
    """A rotating tilt of 3 um on the three sensors: the linear inversion's error
    on the true stage is what a model fitted to multisines leaves; learning on
    the stage brings the measured error below 1 % in ten rounds, and every
    figure it reports is the stage's own (recomputed here)."""
    stage, fit = coupled
    n = int(round(1 / (frequency * stage.dt)))
    r = _reference(n, 3.0, harmonics=(1,))
    seeds = iter(range(1000))
    played = []

    def on_stage(u):
        played.append(u)
        return stage.record(u, seed=next(seeds))

    ff = mimo_feedforward(fit, r, stage=on_stage, u_min=-100, u_max=100)
    first, last = ff.rounds[0]["e_max"], min(x["e_max"] for x in ff.rounds)
    print(
        f"\n{frequency:g} Hz: measured e_max by round {[round(x['e_max'], 2) for x in ff.rounds]}"
    )
    assert ff.measured and len(played) == 11
    assert last < 1.0 and last < first / 10
    # the kept command, played again on the stage: its error is the one reported
    y = stage.record(np.tile(ff.u, (ff.periods, 1)), seed=999)[-n:]
    again = 100 * np.max(np.abs(r - y).max(axis=0) / np.ptp(r, axis=0))
    best = min(ff.rounds, key=lambda x: x["e_rms"])
    assert again == pytest.approx(best["e_max"], rel=0.25)  # another noise draw
    assert np.abs(ff.u).max() <= 100


def test_bad_arguments_name_the_parameter(coupled):
    _, fit = coupled
    r = _reference(64)
    with pytest.raises(ParameterError, match="r_period"):
        mimo_feedforward(fit, r[:, :2])
    with pytest.raises(ParameterError, match="r_period"):
        mimo_feedforward(fit, np.full((64, 3), np.nan))
    with pytest.raises(ParameterError, match="gain"):
        mimo_feedforward(fit, r, gain=1.5)
    with pytest.raises(ParameterError, match="iterations"):
        mimo_feedforward(fit, r, iterations=-1)
    with pytest.raises(ParameterError, match="band_hz"):
        mimo_feedforward(fit, r, band_hz=-1.0)
    with pytest.raises(ParameterError, match="u_min: expected one number or one for each"):
        mimo_feedforward(fit, r, u_min=[1.0, 2.0])
    with pytest.raises(ParameterError, match="stage: expected a callable"):
        mimo_feedforward(fit, r, stage="the stage")
    with pytest.raises(
        ParameterError, match=r"stage returned shape \(\d+, 2\); expected \(\d+, 3\)"
    ):
        mimo_feedforward(fit, r, stage=lambda u: u[:, :2])
    with pytest.raises(ParameterError, match=r"stage returned a non-finite value \(nan\)"):
        mimo_feedforward(fit, r, stage=lambda u: np.full(u.shape, np.nan))
    with pytest.raises(ParameterError, match="stage returned complex values"):
        mimo_feedforward(fit, r, stage=lambda u: u + 1j)
    with pytest.raises(ParameterError, match="stage returned something that is not an array"):
        mimo_feedforward(fit, r, stage=lambda u: "volts")

    def tripped(u):
        raise OSError("amplifier tripped")

    with pytest.raises(ParameterError, match="stage raised OSError: amplifier tripped") as err:
        mimo_feedforward(fit, r, stage=tripped)
    assert isinstance(err.value.__cause__, OSError)
    # a stage that turns bad in a later round is reported, not taken for divergence
    calls = []

    def worsening(u):
        calls.append(1)
        return np.zeros(u.shape) if len(calls) < 3 else np.full(u.shape, np.inf)

    with pytest.raises(ParameterError, match="stage returned a non-finite value"):
        mimo_feedforward(fit, r, stage=worsening)


def test_three_single_axis_loops_fight_the_coupling(coupled):
    """The same learning with each axis inverted alone (1 / G_ii, the coupling
    left out, as three single-axis designs would): on the coupled stage it does
    not converge, where the MIMO inversion does; both measured on the stage."""
    stage, fit = coupled
    n = int(round(1 / (25.0 * stage.dt)))
    r = _reference(n, 3.0, harmonics=(1,))
    out = {}
    for per_axis in (False, True):
        seeds = iter(range(1000))
        ff = mimo_feedforward(
            fit,
            r,
            stage=lambda u, seeds=seeds: stage.record(u, seed=next(seeds)),
            u_min=-100,
            u_max=100,
            per_axis=per_axis,
        )
        out[per_axis] = [x["e_max"] for x in ff.rounds]
    print(
        f"\nMIMO {[round(e, 2) for e in out[False]]}\nper axis {[round(e, 2) for e in out[True]]}"
    )
    assert min(out[True]) > 10 * min(out[False])
    assert out[True][-1] > out[True][0]  # the single-axis loops run away
    with pytest.raises(ParameterError, match="per_axis"):
        fit2 = fit_mimo(
            [(u[:, :2], y) for u, y in _two_input_experiments(stage)], stage.dt, order=4
        )
        mimo_feedforward(fit2, r, per_axis=True)


def _two_input_experiments(stage):
    """Two of the stage's inputs driven, the third at rest: a 2-input, 3-output fit."""
    ex = mimo_multisine(stage.dt, -100, 100, 2, realisations=1, periods=3, period=512, seed=2)
    out = []
    for k, u in enumerate(ex.experiments):
        full = np.column_stack([u, np.zeros(len(u))])
        out.append((full, stage.record(full, seed=k)))
    return out
