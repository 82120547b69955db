"""The recording benchmark (benchmarks/recording.py) at a small size: every
reader runs in its own process on the same file and reads the same numbers as
``load_recording`` (the run checks it and stops on a disagreement), and the
table reports each with its time against ``pandas.read_csv``'s."""

from __future__ import annotations

import pytest

from conftest import load_script

bench = load_script("benchmarks/recording.py")


def test_small_run_reports_every_reader_with_the_same_rows():
    rows = bench.run([0.05])
    assert [r["reader"] for r in rows] == list(bench.READERS)
    assert len({r["rows"] for r in rows}) == 1 and rows[0]["rows"] > 1000
    pandas_row = rows[bench.READERS.index("pandas.read_csv")]
    assert pandas_row["x_pandas"] == pytest.approx(1.0)
    for r in rows:
        assert r["s"] > 0 and r["x_pandas"] == pytest.approx(r["s"] / pandas_row["s"])
    text = bench.report(rows)
    assert "load_recording" in text.splitlines()[1] and "target" in text.splitlines()[0]


def test_a_reader_that_disagrees_stops_the_run(monkeypatch):
    real = bench._measure

    def off_by_one(reader, path, repeats):
        r = real(reader, path, repeats)
        if reader == "numpy.loadtxt":
            r["sum"][1] += 1.0
        return r

    monkeypatch.setattr(bench, "_measure", off_by_one)
    with pytest.raises(RuntimeError, match="numpy.loadtxt read .* load_recording read"):
        bench.run([0.02])
