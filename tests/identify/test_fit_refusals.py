"""A recording that cannot identify a stage is refused by every fit method, with
a RecordingError saying why: an output unrelated to the input (the fit explains
less than half its variance) and a clipped sensor; ``check=False`` fits anyway;
the command line exits 2 with the reason on one line."""

from __future__ import annotations

import numpy as np
import pytest

import hystcomp
from hystcomp import RecordingError, identify
from hystcomp.cli import main

DT = 1e-3
N = 2400
T = np.arange(N)
U = 1.8 + 1.5 * np.sin(2 * np.pi * T / 400) * np.linspace(1, 0.3, N)
STAGE_Y = 3.0 * hystcomp.BoucWen(1.0, 0.6, 0.4, 0.1).simulate(U) + 1.0


@pytest.mark.parametrize("method", sorted(identify.METHODS))
@pytest.mark.parametrize("seed", [1, 2])
def test_an_unrelated_output_is_refused_by_every_method(method, seed):
    y = np.random.default_rng(seed).standard_normal(N)
    with pytest.raises(RecordingError, match="^y: .* explains"):
        identify.fit(method, U, y, DT, validation=0.25)
    # the same recording fits when asked to, and the fit is indeed poor
    f = identify.fit(method, U, y, DT, validation=0.25, check=False)
    assert f.e_rms > 10


@pytest.mark.parametrize("method", ["pi", "bouc-wen", "preisach"])
def test_a_clipped_sensor_is_refused_and_the_stage_itself_is_not(method):
    clipped = np.minimum(STAGE_Y, np.percentile(STAGE_Y, 90))
    with pytest.raises(RecordingError, match="clipped sensor"):
        identify.fit(method, U, clipped, DT)
    assert identify.fit(method, U, STAGE_Y, DT).e_rms < 5


def test_the_command_line_refuses_with_the_reason(tmp_path, capsys):
    rec = tmp_path / "r.csv"
    y = np.random.default_rng(3).standard_normal(N)
    np.savetxt(rec, np.column_stack([U, y]), delimiter=",", header="u,y", comments="")
    assert main(["fit", str(rec), "--model", "pi", "-o", str(tmp_path / "m.json")]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "explains" in err[0]
    assert not (tmp_path / "m.json").exists()


def test_check_must_be_a_bool():
    with pytest.raises(hystcomp.ParameterError, match="^check:"):
        identify.fit("pi", U, STAGE_Y, check="yes")
