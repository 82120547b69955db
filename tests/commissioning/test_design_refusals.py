"""Recordings that cannot identify a stage are refused before any fit, naming why
(a RecordingError, also a ParameterError), on the lightly damped simulated stage
with several noise draws; the command line exits 2 with one line."""

from __future__ import annotations

import contextlib
import io

import numpy as np
import pytest

import hystcomp
from hystcomp import ParameterError, RecordingError
from hystcomp.cli import main
from hystcomp.stages import lightly_damped_stage

SEEDS = (0, 1, 2)


@pytest.fixture(scope="module")
def stage_and_excitation():
    stage = lightly_damped_stage()
    return stage, hystcomp.excitation(stage.dt, *stage.input_range)


@pytest.fixture(autouse=True)
def no_fit(monkeypatch):
    """Every refusal here comes before any fit."""

    def refuse(*args, **kwargs):
        raise AssertionError("a fit ran")

    monkeypatch.setattr(hystcomp.identify, "fit_best", refuse)


def refused(u, y, dt, match, **kwargs):
    with pytest.raises(RecordingError, match=match) as info:
        hystcomp.design(u, y, dt, 25.0, **kwargs)
    assert isinstance(info.value, ParameterError)
    return str(info.value)


@pytest.mark.parametrize("seed", SEEDS)
def test_unrelated_output(stage_and_excitation, seed):
    stage, ex = stage_and_excitation
    rng = np.random.default_rng(seed)
    other = rng.uniform(*stage.input_range, ex.u.size)
    y = stage.record(other, seed=seed)  # the stage, driven by another signal
    refused(ex.u, y, stage.dt, "^y: no coherence")
    noise = rng.normal(0.0, 1.0, ex.u.size)  # a disconnected sensor
    refused(ex.u, noise, stage.dt, "^y: no coherence")


@pytest.mark.parametrize("seed", SEEDS)
def test_saturated_sensor(stage_and_excitation, seed):
    stage, ex = stage_and_excitation
    y = stage.record(ex.u, seed=seed)
    clip = y.min() + 0.6 * np.ptp(y)  # a sensor saturated at 60 % of the range
    msg = refused(ex.u, np.minimum(y, clip), stage.dt, "^y: .* saturated or clipped")
    assert "maximum" in msg


@pytest.mark.parametrize("seed", SEEDS)
def test_inverted_sensor(stage_and_excitation, seed):
    stage, ex = stage_and_excitation
    y = stage.record(ex.u, seed=seed)
    refused(ex.u, -y, stage.dt, "^y: the output falls as the command rises.*inverted")


def test_too_short_and_wrong_dt(stage_and_excitation):
    stage, ex = stage_and_excitation
    y = stage.record(ex.u, seed=0)
    n = ex.segments["dynamics"][0] + int(0.3 / stage.dt)
    refused(ex.u[:n], y[:n], stage.dt, "^u: the recording is too short")
    # the recording's own dt, claimed twice as long: the segments still fit, the
    # multisine's period does not
    refused(ex.u, y, 2 * stage.dt, "^dt: the dynamics segment's command does not repeat")


def test_cli_exits_2_with_one_line(stage_and_excitation, tmp_path):
    stage, ex = stage_and_excitation
    y = -stage.record(ex.u, seed=0)
    rec = tmp_path / "inverted.npz"
    np.savez(rec, t=ex.t, u=ex.u, y=y)
    err = io.StringIO()
    with contextlib.redirect_stderr(err):
        code = main(["design", str(rec), "--columns", "u", "y", "--frequency", "25"])
    assert code == 2
    lines = err.getvalue().strip().splitlines()
    assert len(lines) == 1 and "inverted sensor" in lines[0]


def test_a_protected_plant_file_is_refused_before_the_work(stage_and_excitation, tmp_path):
    """`design -o c.json` writes c.plant.json too: a write-protected one is
    refused before anything is fitted or written (as c.json would be)."""
    stage, ex = stage_and_excitation
    rec = tmp_path / "rec.npz"
    np.savez(rec, t=ex.t, u=ex.u, y=stage.record(ex.u, seed=0))
    plant = tmp_path / "c.plant.json"
    plant.write_text("mine")
    plant.chmod(0o444)
    err = io.StringIO()
    with contextlib.redirect_stderr(err):
        args = ["design", str(rec), "--columns", "u", "y", "--frequency", "25"]
        code = main([*args, "-o", str(tmp_path / "c.json")])
    assert code == 2 and "c.plant.json" in err.getvalue()
    assert plant.read_text() == "mine" and not (tmp_path / "c.json").exists()
