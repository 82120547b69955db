"""The benchmark suite (benchmarks/suite.py) runs end to end (quick mode) and
reports every operator; its alternatives are checked against hystcomp inside
the run (a disagreement raises), so a passing run also cross-checks numpy,
numba and python-control."""

from __future__ import annotations

import datetime
import json
import os
import platform

import hystcomp
from conftest import load_script

bench = load_script("benchmarks/suite.py")


def test_quick_bench_reports_every_operator():
    today = [datetime.datetime.now(datetime.UTC).date().isoformat()]
    res = bench.run(quick=True, with_c=False, repeats=1)
    today.append(datetime.datetime.now(datetime.UTC).date().isoformat())
    names = [row["name"] for row in res["rows"]]
    for want in ("play", "P-I n=8", "P-I exact inverse n=8", "inverse-play n=8"):
        assert any(n.startswith(want) for n in names), want
    if hasattr(hystcomp, "Preisach"):
        assert any(n.startswith("Preisach L=1000") for n in names)
    if hasattr(hystcomp, "simulate_loop"):
        assert any(n.startswith("loop PID + RC") for n in names)
    assert res["streaming"] > 0
    for row in res["rows"]:
        assert row["hystcomp"] > 0
        assert all(r > 0 for r in row["peers"].values())
    m = json.loads(json.dumps(res))["machine"]  # what --json writes
    assert m["cores"] == os.cpu_count() and m["cpu"]
    assert m["date"] in today
    assert m["versions"]["hystcomp"] == hystcomp.__version__
    assert m["versions"]["python"] == platform.python_version()
    text = bench.report(res)
    assert f"hystcomp {hystcomp.__version__} benchmark, {m['date']}" in text
    assert "| P-I n=8 |" in text and "streaming baseline" in text
    assert "C latency skipped (--no-c)" in text
