"""Rules that hold at every entry point (docs/reliability.md, "Inputs"), checked
over the tables of tests/entry_points.py:

- a signal that is not an array of plain real numbers (a masked array with
  masked elements, datetime64, timedelta64, booleans, complex) is refused with a
  ParameterError that says what it got, never converted silently; a masked array
  with nothing masked is its data;
- a count (an integer setting) is an int or a numpy integer: booleans, floats
  (even integral ones) and strings are refused with a ParameterError;
- files carry no invisible prefix that changes their meaning: a recording whose
  CSV header starts with a UTF-8 byte-order mark reads like one without, and a
  model file with one is refused with what to do (JSON carries none) in Python
  and in C alike.
"""

from __future__ import annotations

import numpy as np
import pytest

import hystcomp as hc
from entry_points import CORPUS, COUNT_ENTRY_POINTS, signal_entry_points
from hystcomp import ParameterError

SIGNALS = signal_entry_points()
N = 64
GOOD = 0.5 * np.sin(np.linspace(0.0, 4.0 * np.pi, N))

NOT_REAL = {
    "masked": (np.ma.masked_array(GOOD, mask=np.arange(N) == 3), "masked"),
    "datetime64": (np.datetime64("2026-01-01") + np.arange(N), "datetime64"),
    "timedelta64": (np.arange(N).astype("timedelta64[ms]"), "timedelta64"),
    "bool": (GOOD > 0, "booleans"),
    "complex": (GOOD + 1j, "complex"),
}


def test_the_table_covers_every_kind_of_the_corpus():
    """Every valid corpus file (one per savable kind and variant) gives at least
    one signal entry point, so a new kind is checked as soon as it is saved."""
    ids = {i.split(":")[0] for i, _ in SIGNALS}
    files = {p.name for p in CORPUS.glob("valid_*.json")}
    covered = {f for f in files if f in ids}
    # Models without simulate (a PID, an RC alone) are covered by their classes' own
    # tests; every operator kind and the controller must be here.
    assert len(covered) >= len(files) - 4, sorted(files - covered)


@pytest.mark.parametrize("bad", sorted(NOT_REAL))
@pytest.mark.parametrize("entry", SIGNALS, ids=[i for i, _ in SIGNALS])
def test_signals_that_are_not_plain_real_numbers_are_refused(entry, bad):
    _, call = entry
    value, word = NOT_REAL[bad]
    with pytest.raises(ParameterError, match=word):
        call(value)


@pytest.mark.parametrize("entry", SIGNALS, ids=[i for i, _ in SIGNALS])
def test_a_masked_array_with_nothing_masked_is_its_data(entry):
    _, call = entry
    try:
        plain = call(GOOD.copy())
    except hc.HystcompError:
        pytest.skip("the entry point refuses this signal for its own reasons")
    masked = call(np.ma.masked_array(GOOD.copy(), mask=np.zeros(N, bool)))
    if isinstance(plain, np.ndarray):
        np.testing.assert_array_equal(np.asarray(masked), plain)
    else:  # a fit: the same model
        assert repr(getattr(masked, "model", masked)) == repr(getattr(plain, "model", plain))


BAD_COUNTS = [2.0, True, np.bool_(True), "2", 2.5]


@pytest.mark.parametrize("bad", BAD_COUNTS, ids=repr)
@pytest.mark.parametrize("entry", COUNT_ENTRY_POINTS, ids=[i for i, _ in COUNT_ENTRY_POINTS])
def test_counts_refuse_everything_but_integers(entry, bad):
    _, call = entry
    with pytest.raises(ParameterError):
        call(bad)


@pytest.mark.parametrize("entry", COUNT_ENTRY_POINTS, ids=[i for i, _ in COUNT_ENTRY_POINTS])
def test_counts_take_python_and_numpy_integers_alike(entry):
    _, call = entry
    a, b = call(2), call(np.int64(2))
    if a is not None:
        assert type(a) is type(b)
        if hasattr(a, "to_dict"):
            assert a.to_dict() == b.to_dict()
    hc.models.set_threads(hc._core.get_threads())


def test_a_csv_header_with_a_byte_order_mark_reads_as_without(tmp_path):
    text = "t,u,y\n" + "".join(f"{k * 1e-3},{np.sin(k)},{np.cos(k)}\n" for k in range(20))
    plain, bom = tmp_path / "plain.csv", tmp_path / "bom.csv"
    plain.write_text(text, encoding="utf-8")
    bom.write_text(text, encoding="utf-8-sig")
    assert bom.read_bytes()[:3] == b"\xef\xbb\xbf"
    a, b = hc.load_recording(plain), hc.load_recording(bom)
    np.testing.assert_array_equal(a.u, b.u)
    np.testing.assert_array_equal(a.y, b.y)
    assert a.dt == b.dt


def test_a_model_file_with_a_byte_order_mark_is_refused_with_what_to_do(tmp_path):
    path = tmp_path / "bom.json"
    for valid in sorted(CORPUS.glob("valid_*.json"))[:5]:
        path.write_bytes(b"\xef\xbb\xbf" + valid.read_bytes())
        with pytest.raises(hc.ModelFileError, match="byte-order mark.*without BOM"):
            hc.load(path)


def test_a_matlab_v73_file_is_refused_saying_so(tmp_path):
    # MATLAB v7.3 writes HDF5 after a 512-byte text header.
    path = tmp_path / "rec.mat"
    path.write_bytes(b"MATLAB 7.3 MAT-file".ljust(512, b" ") + b"\x89HDF\r\n\x1a\n" + bytes(64))
    with pytest.raises(ParameterError, match=r"v7\.3.*HDF5.*-v7"):
        hc.load_recording(path)
