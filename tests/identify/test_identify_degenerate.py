"""Degenerate recordings are refused, not fitted "successfully": a record that is
constant after its warm-up identifies nothing (its errors would be NaN), and the
command line saves nothing for it."""

from __future__ import annotations

import subprocess
import sys

import numpy as np
import pytest

import hystcomp
from hystcomp import identify

STEP = np.r_[np.zeros(100), np.ones(100)]


@pytest.mark.parametrize(
    "fit",
    [
        lambda u, y: identify.fit_pi(u, y, n=4),
        lambda u, y: identify.fit_pi(u, y, n=4, form="free"),
        lambda u, y: identify.fit_inverse_play(u, y, n=4),
        lambda u, y: identify.fit_preisach(u, y, levels=4),
    ],
    ids=["pi", "pi-free", "inverse-play", "preisach"],
)
def test_a_record_constant_after_its_warmup_is_refused(fit):
    with pytest.raises(hystcomp.ParameterError, match=r"^(u|y|validation): .*constant"):
        fit(STEP, STEP)


def test_a_constant_held_out_part_is_refused():
    t = np.linspace(0, 4, 800)
    u = np.r_[np.sin(2 * np.pi * t), np.zeros(400)]
    y = hystcomp.stages.shan_leang_hysteresis().simulate(u)
    with pytest.raises(hystcomp.ParameterError, match="^validation: "):
        identify.fit_pi(u, y, n=4, form="free", validation=0.3)


def test_a_moving_record_still_fits():
    t = np.linspace(0, 4, 2000)
    u = 2 * np.sin(2 * np.pi * t) * np.linspace(1, 0.3, t.size)
    y = hystcomp.stages.shan_leang_hysteresis().simulate(u)
    fit = identify.fit_pi(u, y, n=8, form="free")
    assert np.isfinite(fit.e_max) and fit.e_max < 1.0


def test_cli_saves_nothing_for_a_degenerate_record(tmp_path):
    rec = tmp_path / "step.csv"
    np.savetxt(rec, np.column_stack([STEP, STEP]), delimiter=",", header="u,y", comments="")
    out = tmp_path / "m.json"
    proc = subprocess.run(
        [sys.executable, "-m", "hystcomp", "fit", str(rec), "-o", str(out)],
        capture_output=True,
        text=True,
        check=False,
    )
    assert proc.returncode != 0
    # a step holds each extreme for half the record: refused as a clipped sensor
    # (before the fit would find it constant after its warm-up)
    assert "constant" in proc.stderr or "clipped sensor" in proc.stderr
    assert not out.exists()


def test_a_recording_too_large_to_square_is_refused_with_a_clear_error():
    """Values around 1e300 would overflow inside scipy's least squares: they are
    refused before the fit, with an error that says so."""
    t = np.linspace(0, 4, 2000)
    u = 1e300 * np.sin(2 * np.pi * t)
    for fit in (
        lambda: identify.fit_pi(u, 0.5 * u, n=4),
        lambda: identify.fit_preisach(u, 0.5 * u, levels=4),
        lambda: identify.fit_dynamics(u, 0.5 * u, 1e-3),
    ):
        with pytest.raises(hystcomp.ParameterError, match="^u: values up to 1e"):
            fit()
    # the same record in sensible units fits, and the errors (percent of range) do not
    # depend on the units
    a = identify.fit_dynamics(u * 1e-300, 0.5 * u * 1e-300, 1e-3)
    b = identify.fit_dynamics(u * 1e-290, 0.5 * u * 1e-290, 1e-3)
    assert np.isfinite(a.e_max) and a.e_max == pytest.approx(b.e_max, rel=1e-9)
