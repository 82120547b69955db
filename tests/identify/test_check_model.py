"""identify.check_model and `hystcomp check`: a saved model on a session it was
not fitted on, raw, re-zeroed at start-up and with the session offset removed,
against the same figures computed in the test."""

from __future__ import annotations

import json

import numpy as np
import pytest

import hystcomp
from helpers import pi_ref
from hystcomp import ParameterError, identify
from hystcomp.cli import main
from hystcomp.identify._common import auto_warmup

THR, W = [0.0, 0.4, 0.9], [0.5, 0.3, 0.15]


def session(offset: float, sigma: float, seed: int = 0):
    """The stage (a P-I written in the test) on a sine whose amplitude steps,
    its sensor zero moved by ``offset``, with white noise."""
    t = np.linspace(0.0, 1.0, 4000)
    u = 0.5 + (0.5 - 0.2 * (t > 0.5)) * np.sin(2 * np.pi * 8 * t)
    y = pi_ref(THR, W, 1.0, 1.0, -0.5, u) + offset
    return u, y + np.random.default_rng(seed).normal(0.0, sigma, u.size)


MODEL = hystcomp.PrandtlIshlinskii(THR, W, k=1.0, g0=1.0, g1=-0.5)


def rms_pct(e, y):
    return 100 * np.sqrt(np.mean(e**2)) / np.ptp(y)


def test_raw_rezeroed_and_offset_removed_against_the_test_s_own():
    u, y = session(offset=0.07, sigma=2e-3)
    c = identify.check_model(MODEL, u, y, rezero_samples=500)
    w = auto_warmup(u)
    e = MODEL.simulate(u) - y
    assert c.warmup == w and c.delay == 0 and c.samples == u.size - w
    assert c.e_rms == pytest.approx(rms_pct(e[w:], y[w:]), rel=1e-12)
    assert c.offset == pytest.approx(-0.07, abs=5e-4)
    ez = e - e[:500].mean()
    assert c.rezeroed_e_rms == pytest.approx(rms_pct(ez[500:], y[500:]), rel=1e-12)
    assert c.offset_e_rms == pytest.approx(rms_pct(e[w:] - e[w:].mean(), y[w:]), rel=1e-12)
    # the right model, re-zeroed: only the sensor's noise is left
    assert c.rezeroed_e_rms == pytest.approx(100 * 2e-3 / np.ptp(y[500:]), rel=0.1)
    assert c.at_floor and c.e_rms > 10 * c.rezeroed_e_rms
    assert "re-zeroed (500 samples)" in c.table()


def test_the_file_s_delay_is_applied():
    u, y = session(offset=0.0, sigma=1e-3)
    y_late = np.concatenate([np.full(3, y[0]), y[:-3]])
    late = MODEL.with_meta(delay=3)
    assert identify.check_model(late, u, y_late).offset_e_rms < 0.2
    assert identify.check_model(MODEL, u, y_late).offset_e_rms > 0.5
    assert identify.check_model(MODEL, u, y_late, delay=3).offset_e_rms < 0.2


@pytest.mark.parametrize(
    ("args", "kwargs", "match"),
    [
        (("nope",), {}, "model: expected a hystcomp operator"),
        ((MODEL,), {"delay": 5000}, "delay"),
        ((MODEL,), {"rezero_samples": 0}, "rezero_samples"),
        ((MODEL,), {"delay": 1.5}, "delay"),
    ],
)
def test_bad_arguments_name_the_parameter(args, kwargs, match):
    u, y = session(0.0, 1e-3)
    with pytest.raises(ParameterError, match=match):
        identify.check_model(*args, u, y, **kwargs)


def test_cli_check_prints_what_python_measures(tmp_path, capsys):
    u, y = session(offset=0.05, sigma=2e-3, seed=3)
    rec = tmp_path / "s.csv"
    rec.write_text(
        "u,y\n" + "\n".join(f"{float(a)!r},{float(b)!r}" for a, b in zip(u, y, strict=True))
    )
    model = tmp_path / "m.json"
    hystcomp.save(MODEL, model)
    assert main(["check", str(model), str(rec), "--rezero", "400", "--json"]) == 0
    out = json.loads(capsys.readouterr().out)["recordings"][0]
    c = identify.check_model(MODEL, u, y, rezero_samples=400)
    assert out["rezeroed_e_rms"] == pytest.approx(c.rezeroed_e_rms, rel=1e-12)
    assert out["e_rms"] == pytest.approx(c.e_rms, rel=1e-12)
    assert main(["check", str(model), str(rec)]) == 0
    assert "whole offset removed" in capsys.readouterr().out
    assert main(["check", str(model), str(rec), "--rezero", "0"]) == 2
    assert "rezero_samples" in capsys.readouterr().err
