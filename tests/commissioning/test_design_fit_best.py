"""identify.fit_best and `hystcomp fit --model auto`: every candidate of the
method table that suits the recording is fitted on the same split, the best by
validation error is kept, and the table says why the others were left out."""

from __future__ import annotations

import dataclasses
import json

import numpy as np
import pytest

import hystcomp
from hystcomp import identify
from hystcomp.cli import main
from hystcomp.identify import _methods


@pytest.fixture(scope="module")
def record():
    """A P-I stage (its own parameters, an offset) under the excitation's decaying
    sine, with sensor noise."""
    H = hystcomp.PrandtlIshlinskii(
        [0.0, 0.4, 0.9, 1.5], [0.5, 0.3, 0.15, 0.08], k=1.0, g0=1.2, g1=-0.6, offset=2.0
    )
    ex = hystcomp.excitation(2e-3, 0.0, 1.0, hysteresis_s=6.0)
    u = ex.u[ex.segment("hysteresis")]
    y = H.simulate(u) + np.random.default_rng(0).normal(0.0, 1e-3, u.size)
    return u, y


@pytest.fixture(scope="module")
def best(record):
    u, y = record
    return identify.fit_best(u, y, validation=0.25, n=6, levels=6)


def test_every_candidate_fitted_and_the_best_kept(record, best):
    u, y = record
    candidates = [m.name for m in identify.METHODS.values() if m.is_candidate]
    assert [r["method"] for r in best.rows] == candidates
    assert "inverse-play" not in candidates and "dynamics" not in candidates
    # each row is what the method gives on its own, on the same split (a
    # candidate that needs the sample time is skipped without one)
    fitted = [r for r in best.rows if r["status"] == "ok"]
    assert {r["method"] for r in best.rows if r["status"] != "ok"} == {
        m.name for m in identify.METHODS.values() if m.is_candidate and m.needs_dt
    }
    for r in fitted:
        alone = identify.fit(r["method"], u, y, validation=0.25, n=6, levels=6)
        assert r["val_e_rms"] == pytest.approx(alone.val_e_rms, rel=1e-9)
        assert r["val_e_max"] == pytest.approx(alone.val_e_max, rel=1e-9)
    assert best.fit.val_e_rms == min(r["val_e_rms"] for r in fitted)
    assert best.method.startswith("pi")  # the stage is a P-I model
    assert best.fit.val_e_max < 1.0
    assert "*" in best.table().splitlines()[[r["method"] for r in best.rows].index(best.method) + 1]
    by_max = identify.fit_best(
        u, y, validation=0.25, by="e_max", methods=["pi-free", "preisach"], n=6, levels=6
    )
    assert by_max.fit.val_e_max == min(r["val_e_max"] for r in by_max.rows)


def test_the_table_is_generic(record, monkeypatch):
    """A method marked as a candidate with a ``suits`` check that refuses is skipped
    with its reason; one that needs dt is skipped without it; a failing one is
    listed as failed; a non-candidate is left out."""
    u, y = record
    table = dict(_methods.METHODS)
    pi = table["pi-free"]
    table["needs-steps"] = dataclasses.replace(
        pi, name="needs-steps", suits="_refuse_for_test", candidate=True
    )
    table["timed"] = dataclasses.replace(table["dynamics"], name="timed", candidate=True)
    table["broken"] = dataclasses.replace(pi, name="broken", fixed={"form": "nonsense"})
    table["off"] = dataclasses.replace(pi, name="off", candidate=False)
    monkeypatch.setattr(_methods, "METHODS", table)
    monkeypatch.setattr(identify, "METHODS", table)
    monkeypatch.setattr(
        identify, "_refuse_for_test", lambda u, y, dt: "no steps held 60 s", raising=False
    )
    monkeypatch.setattr(hystcomp.identify._best, "METHODS", table)
    best = identify.fit_best(u, y, validation=0.25, n=4, methods=None, levels=6)
    rows = {r["method"]: r for r in best.rows}
    assert "off" not in rows
    assert rows["needs-steps"]["status"] == "skipped"
    assert "no steps held 60 s" in rows["needs-steps"]["note"]
    assert rows["timed"]["status"] == "skipped" and "dt" in rows["timed"]["note"]
    assert rows["broken"]["status"] == "failed" and "form" in rows["broken"]["note"]
    with_dt = identify.fit_best(u, y, 2e-3, validation=0.25, methods=["timed"])
    assert with_dt.method == "timed" and with_dt.rows[0]["status"] == "ok"


@pytest.mark.parametrize(
    ("kwargs", "name"),
    [
        (dict(folds=1), "folds"),
        (dict(folds=2.5), "folds"),
        (dict(by="median"), "by"),
        (dict(methods=["nope"]), "methods"),
    ],
)
def test_bad_arguments(record, kwargs, name):
    u, y = record
    with pytest.raises(hystcomp.ParameterError, match=f"^{name}:"):
        identify.fit_best(u, y, **kwargs)


def test_cli_fit_auto_prints_the_table_and_saves_the_best(record, best, tmp_path, capsys):
    u, y = record
    path = tmp_path / "rec.csv"
    path.write_text(
        "u,y\n" + "\n".join(f"{float(a)!r},{float(b)!r}" for a, b in zip(u, y, strict=True))
    )
    out = tmp_path / "h.json"
    args = ["fit", str(path), "--model", "auto", "--n", "6", "--levels", "6", "-o", str(out)]
    args += ["--validation", "0.25"]  # the fixture's split (cross-validation: test_best_cv.py)
    assert main([*args, "--json"]) == 0
    data = json.loads(capsys.readouterr().out)
    assert data["model"] == best.method
    assert [r["method"] for r in data["candidates"]] == [r["method"] for r in best.rows]
    model = hystcomp.load(out)
    np.testing.assert_allclose(model.simulate(u), best.model.simulate(u), rtol=0, atol=1e-9)
    assert "best:" in model.meta["provenance"]["method"]
    # the text form prints the table (the fits are not repeated: the same function)
    assert best.table().splitlines()[0].split() == [
        "method",
        "e_max",
        "e_rms",
        "val",
        "e_max",
        "val",
        "e_rms",
        "params",
        "s",
        "note",
    ]
