"""hystcomp excite --inputs and hystcomp fit --inputs/--outputs: the multisine
files, a MIMO fit of their recordings whose table agrees with fit_mimo's, and the
refusals (both --columns and --inputs, a one-axis model with --inputs)."""

from __future__ import annotations

import json

import numpy as np
import pytest
from scipy.signal import dlsim

import hystcomp
from hystcomp.cli import main
from hystcomp.identify import fit_mimo, load_recording

DT = 1e-3


def _system():
    rng = np.random.default_rng(2)
    A = np.diag([0.9, -0.5, 0.7, 0.3])
    return A, rng.normal(size=(4, 2)), rng.normal(size=(2, 4)), np.zeros((2, 2))


def _stage():
    """A coupled 2 x 2 stage: two modes (40 and 120 Hz, damping 0.05), each
    pushed by both inputs and seen by both outputs, sampled by zero-order hold."""
    from scipy.signal import cont2discrete

    A = np.zeros((4, 4))
    for k, f in enumerate((40.0, 120.0)):
        w = 2 * np.pi * f
        A[2 * k : 2 * k + 2, 2 * k : 2 * k + 2] = [[0.0, 1.0], [-(w**2), -0.1 * w]]
    B = np.array([[0.0, 0.0], [1.0, 0.4], [0.0, 0.0], [0.3, -1.0]]) * (2 * np.pi * 40.0) ** 2
    C = np.array([[1.0, 0.0, 0.2, 0.0], [0.5, 0.0, -1.0, 0.0]])
    a, b, c, d, _ = cont2discrete((A, B, C, np.zeros((2, 2))), DT)
    return a, b, c, d


@pytest.fixture
def recordings(tmp_path, capsys):
    return _record(tmp_path, capsys, _system())


@pytest.fixture
def stage_recordings(tmp_path, capsys):
    return _record(tmp_path, capsys, _stage())


@pytest.fixture
def offset_recordings(tmp_path, capsys):
    """The 4-state system's recordings about an operating point away from zero:
    inputs from 1 to 3, sensors reading 5 and -2 at rest."""
    return _record(tmp_path, capsys, _system(), lo=1.0, hi=3.0, rest=(5.0, -2.0))


def _record(tmp_path, capsys, sys, lo=-1.0, hi=1.0, rest=(0.0, 0.0)):
    out = tmp_path / "ex.csv"
    argv = ["excite", "--dt", str(DT), "--u-min", str(lo), "--u-max", str(hi), "--inputs", "2"]
    argv += ["--period", "256", "--periods", "3", "-o", str(out)]
    assert main(argv) == 0
    capsys.readouterr()
    paths = sorted(tmp_path.glob("ex-*.csv"))
    assert len(paths) == 4  # two realisations of two experiments
    recs = []
    for k, p in enumerate(paths):
        r = load_recording(p, u=["u1", "u2"], y=["u1"])  # y read only to get u and t
        y = dlsim((*sys, DT), r.u)[1] + 1e-3 * np.random.default_rng(k).normal(size=(len(r), 2))
        y += rest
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


def test_fit_saves_the_mimo_model_about_its_operating_point(offset_recordings, capsys, tmp_path):
    """--out writes fit_mimo's deployable model with the single-axis meta block;
    the file predicts the recordings as the fit does; a write-protected file is
    refused before the fit and replaced with --force."""
    from hystcomp import load

    recordings = offset_recordings
    out = tmp_path / "m.json"
    argv = ["fit", *map(str, recordings), "--inputs", "u1", "u2", "--outputs", "y1", "y2"]
    argv += ["--order", "4", "--out", str(out)]
    assert main([*argv, "--units", "V", "um", "--json"]) == 0
    data = json.loads(capsys.readouterr().out)
    assert data["saved"] == str(out)
    recs = [load_recording(p, u=["u1", "u2"], y=["y1", "y2"]) for p in recordings]
    fit = fit_mimo(recs, recs[0].dt, order=4)
    saved = load(out)
    assert saved.kind == "StateSpace" and saved.order == 4
    np.testing.assert_allclose(saved.input_offset, fit.u0, rtol=1e-9)
    np.testing.assert_allclose(saved.output_offset, fit.y0, rtol=1e-9)
    for r in recs:
        want = fit.predict(r.u)
        np.testing.assert_allclose(saved.simulate(r.u), want, rtol=1e-6, atol=1e-9)
        steady = slice(256, None)  # after the first period (the stage starts at u = 0)
        assert np.sqrt(np.mean((want - r.y)[steady] ** 2)) < 0.05 * np.std(r.y[steady])
    meta = saved.meta
    assert meta["dt"] == pytest.approx(DT) and "delay" not in meta
    assert (meta["input_units"], meta["output_units"]) == ("V", "um")
    prov = meta["provenance"]
    assert prov["method"] == "hystcomp fit --model linear (fit_mimo, order 4)"
    assert prov["source"] == ", ".join(p.name for p in recordings)
    assert prov["samples"] == sum(len(r) for r in recs)
    assert prov["e_rms"] == pytest.approx(np.mean(fit.e_rms), rel=1e-6)
    assert prov["validation"] == fit.validation
    # without --units the file says "none", as a single-axis fit's does
    assert main(argv) == 0
    assert load(out).meta["input_units"] == "none"
    capsys.readouterr()
    out.chmod(0o444)
    before = out.read_bytes()
    assert main(argv) != 0
    err = capsys.readouterr().err
    assert "m.json" in err and "write-protected" in err
    assert out.read_bytes() == before
    assert main([*argv, "--force", "--model", "hammerstein"]) == 0
    assert load(out).kind == "Hammerstein"


def test_check_a_saved_mimo_model_on_other_recordings(offset_recordings, capsys, tmp_path):
    """hystcomp check MODEL REC... --inputs ... --outputs ...: check_mimo's
    errors of the saved file on recordings it was not fitted on."""
    from hystcomp import load
    from hystcomp.identify import check_mimo

    recordings = offset_recordings
    out = tmp_path / "m.json"
    axes = ["--inputs", "u1", "u2", "--outputs", "y1", "y2"]
    assert main(["fit", *map(str, recordings[:2]), *axes, "--order", "4", "-o", str(out)]) == 0
    capsys.readouterr()
    held = list(map(str, recordings[2:]))
    assert main(["check", str(out), *held, *axes, "--json"]) == 0
    data = json.loads(capsys.readouterr().out)
    recs = [load_recording(p, u=["u1", "u2"], y=["y1", "y2"]) for p in held]
    c = check_mimo(load(out), recs)
    np.testing.assert_allclose(data["nrmse"], c.nrmse, rtol=1e-12)
    np.testing.assert_allclose(data["offset"], c.offset, rtol=1e-12)
    assert max(data["nrmse"]) < 1.0  # the held-out recordings of the same system
    assert main(["check", str(out), *held, *axes]) == 0
    assert "offset removed" in capsys.readouterr().out
    # the wrong axes for the model, and a multi-axis model without them
    assert main(["check", str(out), *held]) != 0
    assert "needs both --inputs and --outputs" in capsys.readouterr().err
    assert main(["check", str(out), *held, "--inputs", "u1", "--outputs", "y1", "y2"]) != 0
    assert "experiments: 1 inputs and 2 outputs; expected" in capsys.readouterr().err
    play = tmp_path / "play.json"
    hystcomp.save(hystcomp.Play(0.1), play)
    assert main(["check", str(play), *held, *axes]) != 0
    assert "is a model of one input and one output; give --columns" in capsys.readouterr().err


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


def test_design_a_mimo_stage(stage_recordings, capsys, tmp_path):
    """hystcomp design with --inputs/--outputs: the multi-axis design of the
    recordings, the same as design_mimo's on fits of them, its controller saved
    as one model file that steps as the design's own."""
    from hystcomp import load
    from hystcomp.commissioning import design_mimo

    recordings = stage_recordings
    out = tmp_path / "c.json"
    argv = ["design", *map(str, recordings), "--inputs", "u1", "u2", "--outputs", "y1", "y2"]
    assert main([*argv, "--frequency", "10", "-o", str(out), "--json"]) == 0
    data = json.loads(capsys.readouterr().out)
    recs = [load_recording(p, u=["u1", "u2"], y=["y1", "y2"]) for p in recordings]
    dt = recs[0].dt  # the CLI's: the recordings' time column
    ham = fit_mimo(recs, dt, model="hammerstein", feedthrough=False)
    lfr = fit_mimo(recs, dt, model="lfr", feedthrough=False)
    d = design_mimo(recs, 10.0, fit=ham, check=lfr)
    # the same design (a multi-threaded BLAS moves the fits' last digits)
    for got, want in zip(data["pids"], d.pids, strict=True):
        assert got["ki"] == pytest.approx(want.ki, rel=1e-2)
        assert got["kd"] == pytest.approx(want.kd, rel=1e-2)
    np.testing.assert_allclose(data["decoupler"], d.decoupler, rtol=1e-2)
    assert [r["controller"] for r in data["table"]] == ["PID+RC+H^-1", "PID+RC+FF"]
    assert data["margins"]["stable"] and data["saved"] == str(out)
    saved = load(out)  # the file holds the printed design, and runs as d's does
    assert [a.pid.params() for a in saved.axes] == data["pids"]
    np.testing.assert_array_equal(saved.decoupler, data["decoupler"])
    r = np.tile(d.reference, (3, 1))
    y = r + 0.01 * np.sin(np.arange(len(r)))[:, None]
    np.testing.assert_allclose(saved.run(r, y), d.controller.run(r, y), rtol=0.05, atol=1e-3)


def test_mimo_design_refusals(recordings, capsys):
    files = list(map(str, recordings))
    axes = ["--inputs", "u1", "u2", "--outputs", "y1", "y2", "--frequency", "10"]
    assert main(["design", *files, *axes, "--feedforward"]) != 0
    assert "--feedforward: not available for a stage with several axes" in capsys.readouterr().err
    assert main(["design", *files, "--frequency", "10"]) != 0
    assert "recording: a single-axis design takes one recording" in capsys.readouterr().err
    assert main(["design", *files, *axes, "--columns", "u1", "y1"]) != 0
    assert "--columns" in capsys.readouterr().err
