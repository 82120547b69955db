"""Model files keep what a fit found: `hystcomp fit -o` saves the delay and the
units, and `hystcomp compensate` applies the delay as preview, exactly as a
Controller's feedforward path does."""

from __future__ import annotations

import json

import numpy as np
import pytest

import hystcomp
from hystcomp.cli import main

DT = 1e-4
DELAY = 4


def recording(tmp_path):
    """A stage that is a known P-I operator with a 4-sample delay, excited by a
    decaying sine (minor loops included)."""
    H = hystcomp.PrandtlIshlinskii(
        np.linspace(0.0, 0.7, 8), [0.6, 0.25, 0.15, 0.1, 0.07, 0.05, 0.03, 0.02], offset=0.3
    )
    n = 12000
    t = np.arange(n) * DT
    u = np.sin(2 * np.pi * 5 * t) * np.exp(-t / 0.6) * 1.5
    y = H.simulate(u)
    y = np.concatenate([np.full(DELAY, y[0]), y[:-DELAY]])
    path = tmp_path / "rec.csv"
    np.savetxt(path, np.column_stack([t, u, y]), delimiter=",", header="t,u,y", comments="")
    return path


def test_fit_saves_delay_and_units_and_compensate_previews(tmp_path, capsys):
    rec = recording(tmp_path)
    model_path = tmp_path / "h.json"
    assert (
        main(["fit", str(rec), "--model", "pi-free", "--units", "V", "um", "-o", str(model_path)])
        == 0
    )
    meta = json.loads(model_path.read_text())["meta"]
    assert meta["delay"] == DELAY
    assert (meta["input_units"], meta["output_units"]) == ("V", "um")
    assert meta["dt"] == pytest.approx(DT, rel=1e-9)
    # Without --units the file says it has none.
    bare = tmp_path / "bare.json"
    assert main(["fit", str(rec), "--model", "pi-free", "-o", str(bare)]) == 0
    meta = json.loads(bare.read_text())["meta"]
    assert (meta["input_units"], meta["output_units"]) == ("none", "none")
    capsys.readouterr()

    # A reference inside the fitted range: 25 Hz triangles.
    H = hystcomp.load(model_path)
    y = np.loadtxt(rec, delimiter=",", skiprows=1)[:, 2]
    k = np.arange(2000)
    tri = np.abs(((k * DT * 25.0) % 1.0) * 2 - 1)
    r = np.percentile(y, 20) + tri * (np.percentile(y, 80) - np.percentile(y, 20))
    ref = tmp_path / "r.csv"
    np.savetxt(ref, r)
    out = tmp_path / "u.csv"
    assert main(["compensate", str(model_path), str(ref), "-o", str(out), "--json"]) == 0
    data = json.loads(capsys.readouterr().out)
    assert data["delay"] == DELAY
    table = np.loadtxt(out, delimiter=",", skiprows=1)
    u = table[:, 1]
    # The command leads the reference by the delay: the model's output, shifted
    # by the delay as the stage shifts it, is the reference.
    np.testing.assert_allclose(H.simulate(u)[:-DELAY], r[DELAY:], rtol=0, atol=1e-9)
    # The same as a Controller's feedforward path (zero feedback gains).
    c = hystcomp.Controller(
        hystcomp.PID(0.0, 0.0, 0.0, DT), compensator=H.inverse(), dt=DT, delay=DELAY
    )
    np.testing.assert_allclose(u, c.run(r, r), rtol=0, atol=1e-12)
    # --delay overrides the file's.
    out0 = tmp_path / "u0.csv"
    assert main(["compensate", str(model_path), str(ref), "-o", str(out0), "--delay", "0"]) == 0
    u0 = np.loadtxt(out0, delimiter=",", skiprows=1)[:, 1]
    np.testing.assert_allclose(u0, H.inverse().simulate(r), rtol=0, atol=1e-12)
