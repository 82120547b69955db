"""Learning a design's periodic feedforward on the stage (``Design.learn``),
with the lightly damped stage simulated as the hardware: its true Bouc-Wen H,
creep and modes, which the design only knows through its identified model."""

from __future__ import annotations

import numpy as np
import pytest

import hystcomp
from helpers import run_true
from hystcomp.stages import lightly_damped_stage


@pytest.fixture(scope="module")
def setup():
    stage = lightly_damped_stage()
    ex = hystcomp.excitation(stage.dt, *stage.input_range)
    y = stage.record(ex.u, seed=2)
    d = hystcomp.design(ex.u, y, stage.dt, 25.0, feedforward=True, damping=True)
    return stage, d.retarget(100.0), (ex.u, y)


def true_stage(stage, *, noise_rms=None, seed=7, calls=None, change=None):
    """A trial callback on the true stage: the controller and the true plant
    stepped in the core, with fresh sensor noise each trial; ``change(k,
    controller)`` may replace the controller of call ``k``."""
    plant = hystcomp.Cascade(stage.H, stage.linear)
    rng = np.random.default_rng(seed)
    sigma = stage.noise_rms if noise_rms is None else noise_rms
    log = [] if calls is None else calls

    def trial(controller, reference):
        if change is not None:
            controller = change(len(log), controller)
        log.append(controller)
        res = controller.simulate(plant, reference, rng.normal(0.0, sigma, reference.size))
        return res.y + res.noise

    return trial


def test_learning_reaches_what_the_model_cannot(setup, tmp_path):
    """At 100 Hz the model's error is left at the scan's harmonics, which the
    loop is too slow to reject; six trials on the stage take most of it, and
    the kept controller, replayed by a per-sample loop against
    python-control's realisation of the true stage, measures what the result
    says."""
    stage, d, _ = setup
    learnt = d.learn(true_stage(stage))
    assert learnt.stopped == "trials" and learnt.e_max.size == 8
    assert learnt.kept >= 2 and learnt.e_max[learnt.kept] == min(np.delete(learnt.e_max, 1))
    assert learnt.confirmed_e_max < 0.6 * learnt.e_max[0]
    assert 0 < learnt.frequency_hz.size <= learnt.band_harmonics
    np.testing.assert_allclose(learnt.frequency_hz % 100.0, 0.0, atol=1e-9)
    r, N = d.reference, d.settings["period"]
    e = run_true(stage, learnt.controller, r, seed=11)
    replay = 100 * float(np.abs(e[-N:]).max()) / float(np.ptp(r))
    assert replay == pytest.approx(learnt.confirmed_e_max, rel=0.15)
    # the learnt period is the controller file's; it loads back the same
    back = hystcomp.load(hystcomp.save(learnt.controller, tmp_path / "c.json"))
    assert back == learnt.controller and back.feedforward.size == N
    assert not np.array_equal(back.feedforward, d.controller.feedforward)
    assert back.meta == d.controller.meta and back.meta is not None
    assert "kept trial" in learnt.summary()
    # the periods before and after are the measured errors the figures come from
    span = float(np.ptp(r))
    assert 100 * np.abs(learnt.error_before).max() / span == pytest.approx(learnt.e_max[0])
    assert 100 * np.abs(learnt.error_after).max() / span == pytest.approx(learnt.confirmed_e_max)
    fig = learnt.plot()
    bars, period = fig.axes
    heights = [p.get_height() for p in bars.patches]
    np.testing.assert_allclose(heights, [*learnt.e_max, learnt.confirmed_e_max])
    np.testing.assert_array_equal(period.lines[1].get_ydata(), learnt.error_after)
    fig.clear()


def test_each_trial_takes_rho_of_the_error_at_a_harmonic_learnt(setup):
    """Each trial multiplies the error at the harmonics learnt by ``1 - rho``:
    the trials' controllers replayed on the true stage without noise, at the
    harmonics that carry the error (the loop is nearly linear: the compensator
    inverts the model's H, close to the stage's)."""
    stage, d, _ = setup
    calls: list = []
    rho = 0.5
    learnt = d.learn(true_stage(stage, calls=calls), trials=3, rho=rho)
    N = d.settings["period"]
    r = d.reference
    plant = hystcomp.Cascade(stage.H, stage.linear)

    def spectrum(controller):
        e = r - controller.simulate(plant, r).y
        return np.fft.rfft(e[-N:])

    k = np.rint(learnt.frequency_hz * N * d.controller.dt).astype(int)
    E2, E3 = spectrum(calls[2]), spectrum(calls[3])
    big = np.abs(E2[k]) > 0.2 * np.abs(E2[k]).max()  # the harmonics that carry the error
    ratio = np.abs(E3[k][big]) / np.abs(E2[k][big])
    np.testing.assert_allclose(np.median(ratio), 1 - rho, atol=0.1)


def test_band_hz_bounds_the_harmonics_probed_and_learnt(setup):
    stage, d, _ = setup
    learnt = d.learn(true_stage(stage), trials=1, band_hz=1000.0)
    assert learnt.band_harmonics == 10 and learnt.frequency_hz.max() <= 1000.0
    default = d.learn(true_stage(stage), trials=1)
    band = d.feedforward.band_hz
    assert default.band_harmonics == int(band // 100.0) and default.frequency_hz.max() <= band
    every = d.learn(true_stage(stage), trials=1, band_hz=0.5 / d.controller.dt)
    assert every.band_harmonics == d.settings["period"] // 2 - 1


def test_a_stage_that_changes_after_the_probe_stops_the_run(setup):
    """The stage's response reversed after the two trials that measured it: the
    learning pushes the error up, the run stops, and the best trial is kept."""
    stage, d, _ = setup
    v0 = d.controller.feedforward

    def reverse(k, controller):
        if k < 2:
            return controller
        f = controller.to_dict()
        f["params"]["feedforward"] = (2 * v0 - controller.feedforward).tolist()
        return hystcomp.Controller.from_dict(f)

    learnt = d.learn(true_stage(stage, change=reverse), trials=20)
    assert learnt.stopped == "diverging" and learnt.e_max.size < 22
    assert learnt.e_max[-1] > 3.0 * min(np.delete(learnt.e_max[:-1], 1))
    assert learnt.kept == 0 and learnt.controller is d.controller


def test_a_probe_lost_in_the_noise_learns_nothing(setup):
    stage, d, _ = setup
    learnt = d.learn(true_stage(stage, noise_rms=0.5 * float(np.ptp(d.reference))), amplitude=1e-4)
    assert learnt.stopped == "unmeasured" and learnt.frequency_hz.size == 0
    assert learnt.e_max.size == 2 and learnt.kept == 0 and learnt.controller is d.controller
    assert "nothing learnt" in learnt.summary()


def test_bad_learning_options_name_the_parameter(setup):
    stage, d, (u, y) = setup
    trial = true_stage(stage)
    for kwargs, name in (
        ({"rho": 0.0}, "rho"),
        ({"rho": 1.5}, "rho"),
        ({"amplitude": 0.0}, "amplitude"),
        ({"amplitude": 0.5}, "amplitude"),
        ({"trials": 0}, "trials"),
        ({"band_hz": 0.0}, "band_hz"),
        ({"band_hz": "high"}, "band_hz"),
    ):
        with pytest.raises(hystcomp.ParameterError, match=name):
            d.learn(trial, **kwargs)
    with pytest.raises(hystcomp.ParameterError, match="trial: expected a callable"):
        d.learn("stage")
    plain = hystcomp.design(u, y, stage.dt, 100.0)
    with pytest.raises(hystcomp.ParameterError, match="feedforward=True"):
        plain.learn(trial)


def test_a_failing_trial_keeps_what_was_learnt(setup):
    stage, d, _ = setup
    inner = true_stage(stage)
    calls = []

    def short(controller, reference):
        calls.append(1)
        y = inner(controller, reference)
        return y[:-1] if len(calls) == 4 else y

    with pytest.raises(hystcomp.TrialError, match=r"trial 3: trial returned shape") as err:
        d.learn(short)
    assert err.value.trial == 3 and err.value.result.e_max.size == 3

    def broken(controller, reference):
        raise RuntimeError("amplifier off")

    with pytest.raises(hystcomp.TrialError, match="trial 0: trial raised RuntimeError") as err:
        d.learn(broken)
    assert err.value.result is None


def test_the_progress_bar_counts_the_trials(setup, capsys):
    stage, d, _ = setup
    d.learn(true_stage(stage), trials=1, progress=True)
    assert "learning on the stage" in capsys.readouterr().err
