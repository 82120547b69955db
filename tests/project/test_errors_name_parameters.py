"""Inputs of the wrong type, out of range or meaningless give a right answer or a
HystcompError that names the parameter and what was expected: never a raw Python
error from deep inside, and never a silent wrong result."""

from __future__ import annotations

import math
from decimal import Decimal, getcontext

import numpy as np
import pytest

import hystcomp
from hystcomp import ParameterError, identify, stages, studies


def test_ilc_bound_with_a_tiny_delta_is_finite_and_right():
    """eq. (39) of Leang & Devasia, K = ln(K1 delta) / ln(K2), in exact decimal
    arithmetic: K1 delta underflows in floats, its logarithm does not."""
    b = hystcomp.ilc_bound(1, 1, 0.5, 0, 2, 0.1, delta=5e-324)
    getcontext().prec = 50
    k1_delta = Decimal(5e-324) / Decimal(2)
    k2 = Decimal(1) - Decimal(2) * Decimal(0.1) * Decimal(1) * Decimal(0.5)
    K = float(k1_delta.ln() / k2.ln())
    assert b.iterations == math.floor(K) + 1


def _moving():
    u = np.sin(np.linspace(0, 20, 3000))
    return u, u**3


@pytest.mark.parametrize(
    ("make", "name"),
    [
        (lambda: identify.fit_preisach(*_moving(), levels=4, validation=0.9999), "validation"),
        (lambda: identify.fit_pi(*_moving(), n=4, validation=1e-5), "validation"),
        (lambda: studies.repetitive(frequencies=(0,)), "frequencies"),
        (lambda: studies.repetitive(frequencies=(float("nan"),)), "frequencies"),
        (lambda: studies.repetitive(frequencies=(1e6,)), "frequencies"),
        (lambda: studies.repetitive(duration=1e9), "duration"),
        (lambda: studies.repetitive(duration=-1.0), "duration"),
        (lambda: stages.repetitive_stage(foo=1), "foo"),
        (lambda: studies.stability(margin=float("nan")), "margin"),
        (lambda: studies.stability(margin=1e9), "margin"),
        (lambda: studies.stability(margin=-1.0), "margin"),
        (lambda: studies.desired_trajectories(dt=0), "dt"),
        (lambda: studies.desired_trajectories(dt=float("inf")), "dt"),
    ],
)
def test_bad_study_and_fit_arguments_name_themselves(make, name):
    with pytest.raises(ParameterError) as info:
        make()
    assert str(info.value).startswith(name + ":"), str(info.value)


def test_a_duration_that_is_too_long_is_refused_before_allocating():
    # 1e9 s at 5 Hz and 10 kHz would be 10^13 samples (72.8 TiB); refused at once
    with pytest.raises(ParameterError, match="at most 100000000"):
        studies.repetitive(frequencies=(5,), duration=1e9)


def test_a_study_row_that_did_not_converge_prints():
    from hystcomp.studies._repetitive import RepetitiveStudy

    row = dict(
        controller="PID+RC",
        frequency_hz=25.0,
        e_max=161.2,
        e_rms=40.0,
        paper_e_max=1.0,
        paper_e_rms=0.5,
        converge_s=None,
    )
    text = RepetitiveStudy(rows=[row]).table()
    assert text.splitlines()[1].endswith("never")


@pytest.mark.parametrize(
    ("argv", "name"),
    [
        (["rc", "--frequency", "1e-9"], "--frequency"),
        (["example", "--amplitude", "0"], "--amplitude"),
        (["example", "--amplitude", "1e308"], "--amplitude"),
        (["rc", "--amplitude", "0"], "--amplitude"),
        (["rc", "--amplitude", "nan"], "--amplitude"),
    ],
)
def test_cli_names_the_option_at_fault(argv, name):
    import subprocess
    import sys

    proc = subprocess.run(
        [sys.executable, "-m", "hystcomp", *argv], capture_output=True, text=True, check=False
    )
    assert proc.returncode == 2, proc.stdout
    assert f"error: {name}:" in proc.stderr, proc.stderr
    assert "Warning" not in proc.stderr
