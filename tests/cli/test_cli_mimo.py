"""hystcomp excite --inputs and hystcomp fit --inputs/--outputs: the multisine
files, a MIMO fit of their recordings whose table agrees with fit_mimo's, and the
refusals (both --columns and --inputs, a one-axis model with --inputs)."""

from __future__ import annotations

import json

import numpy as np
import pytest
from scipy.signal import dlsim

from hystcomp.cli import main
from hystcomp.identify import fit_mimo, load_recording

DT = 1e-3


def _system():
    rng = np.random.default_rng(2)
    A = np.diag([0.9, -0.5, 0.7, 0.3])
    return A, rng.normal(size=(4, 2)), rng.normal(size=(2, 4)), np.zeros((2, 2))


@pytest.fixture
def recordings(tmp_path, capsys):
    out = tmp_path / "ex.csv"
    argv = ["excite", "--dt", str(DT), "--u-min", "-1", "--u-max", "1", "--inputs", "2"]
    argv += ["--period", "256", "--periods", "3", "-o", str(out)]
    assert main(argv) == 0
    capsys.readouterr()
    paths = sorted(tmp_path.glob("ex-*.csv"))
    assert len(paths) == 4  # two realisations of two experiments
    sys = _system()
    recs = []
    for k, p in enumerate(paths):
        r = load_recording(p, u=["u1", "u2"], y=["u1"])  # y read only to get u and t
        y = dlsim((*sys, DT), r.u)[1] + 1e-3 * np.random.default_rng(k).normal(size=(len(r), 2))
        rows = [",".join(repr(float(v)) for v in [ti, *ui, *yi]) for ti, ui, yi in
                zip(r.t, r.u, y, strict=True)]  # fmt: skip
        rec = tmp_path / f"rec-{k + 1}.csv"
        rec.write_text("t,u1,u2,y1,y2\n" + "\n".join(rows) + "\n")
        recs.append(rec)
    return recs


def test_excite_and_fit_a_mimo_stage(recordings, capsys):
    argv = ["fit", *map(str, recordings), "--inputs", "u1", "u2", "--outputs", "y1", "y2"]
    assert main([*argv, "--model", "linear", "--json"]) == 0
    data = json.loads(capsys.readouterr().out)
    recs = [load_recording(p, u=["u1", "u2"], y=["y1", "y2"]) for p in recordings]
    fit = fit_mimo(recs)
    assert data["order"] == fit.order
    assert np.allclose(data["nrmse"], fit.nrmse)
    assert max(data["nrmse"]) < 1.0  # a 4-state linear system, 0.1 % noise
    assert main(argv) == 0  # --model linear is the default with --inputs
    assert "NRMSE %" in capsys.readouterr().out


def test_fit_plots_the_frf_matrix_and_reports_the_coupling(recordings, capsys, tmp_path):
    argv = ["fit", *map(str, recordings), "--inputs", "u1", "u2", "--outputs", "y1", "y2"]
    png = tmp_path / "frf.png"
    assert main([*argv, "--order", "4", "--plot", str(png), "--json"]) == 0
    data = json.loads(capsys.readouterr().out)
    assert png.read_bytes().startswith(b"\x89PNG")
    recs = [load_recording(p, u=["u1", "u2"], y=["y1", "y2"]) for p in recordings]
    dc = fit_mimo(recs, order=4).coupling()[0]
    assert data["coupling"][0]["frequency_hz"] == 0.0
    assert np.allclose(data["coupling"][0]["ratio"], dc["ratio"])
    png.chmod(0o444)  # write-protected: refused before the fit, replaced with --force
    assert main([*argv, "--order", "4", "--plot", str(png)]) != 0
    assert "frf.png" in capsys.readouterr().err
    assert main([*argv, "--order", "4", "--plot", str(png), "--force"]) == 0


def test_fit_a_nonlinear_mimo_model(recordings, capsys):
    """--model hammerstein fits fit_mimo's Hammerstein model: the table agrees."""
    argv = ["fit", *map(str, recordings), "--inputs", "u1", "u2", "--outputs", "y1", "y2"]
    assert main([*argv, "--model", "hammerstein", "--order", "4", "--json"]) == 0
    data = json.loads(capsys.readouterr().out)
    recs = [load_recording(p, u=["u1", "u2"], y=["y1", "y2"]) for p in recordings]
    fit = fit_mimo(recs, order=4, model="hammerstein")
    assert data["model"] == "hammerstein" and fit.info["method"] == "hammerstein"
    assert np.allclose(data["nrmse"], fit.nrmse)
    assert main([*argv, "--model", "hammerstein", "--order", "4"]) == 0
    assert "MIMO hammerstein fit" in capsys.readouterr().out


def test_mimo_refusals(recordings, capsys):
    base = ["fit", str(recordings[0])]
    for extra, says in (
        (["--inputs", "u1", "--outputs", "y1", "--columns", "u1", "y1"], "not both"),
        (["--inputs", "u1", "u2", "--outputs", "y1", "--model", "pi"], "pi fits one input"),
        (["--model", "linear"], "give --inputs and --outputs"),
        (["--inputs", "u1", "u2"], "needs both --inputs and --outputs"),
    ):
        assert main(base + extra) != 0
        assert says in capsys.readouterr().err
    assert main(["excite", "--dt", "1e-3", "--u-min", "0", "--u-max", "1", "--inputs", "2"]) != 0
    assert "one CSV an experiment" in capsys.readouterr().err
