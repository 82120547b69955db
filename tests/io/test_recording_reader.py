"""The text recording reader's fast path (pandas' C reader, in chunks) against
the line reader it stands in for, and both against ``numpy.loadtxt``: the same
numbers bit for bit, the same header and line numbers, on random tables; every
file the fast path does not take (comments among the data, short rows, ragged
rows, text) left to the line reader and its messages; and the fast path's
contract with the caller: it never reads a file the line reader would refuse,
and the common file never runs the line reader."""

from __future__ import annotations

import io
import sys

import numpy as np
import pytest
from hypothesis import given
from hypothesis import strategies as st

import hystcomp
from hystcomp import ParameterError
from hystcomp.io import _recording_text as T

finite = st.floats(allow_nan=False, allow_infinity=False, width=64)
cell = st.one_of(finite, st.integers(-(10**6), 10**6))


def _text(rows, header, delimiter, newline, lead=""):
    sep = " " if delimiter is None else delimiter
    lines = [sep.join(header)] if header else []
    lines += [sep.join(repr(float(v)) if isinstance(v, float) else str(v) for v in r) for r in rows]
    return lead + newline.join(lines) + newline


def _every(header, ncol):
    return {f"c{j}": j for j in range(ncol)}


ENGINES = ("pyarrow", "pandas")
"""The fast path's parsers: pyarrow's CSV reader (when installed, for a
one-character delimiter) and pandas' C reader (whitespace-separated files,
and every file without pyarrow)."""


def _engine(monkeypatch, engine):
    """Make the fast path use ``engine``: without pyarrow, pandas' reader."""
    if engine == "pandas":
        monkeypatch.setattr(T, "_arrow_parser", lambda *args: None)
    else:
        pytest.importorskip("pyarrow")


def _fast(path, delimiter, engine):
    """``read_text_fast`` by ``engine`` (as :func:`_engine`, without a fixture,
    for hypothesis)."""
    real = T._arrow_parser
    if engine == "pandas":
        T._arrow_parser = lambda *args: None
    try:
        return T.read_text_fast(path, delimiter, _every)
    finally:
        T._arrow_parser = real


def _slow(path, delimiter):
    with T._open_text(path) as fh:
        return T.read_text_lines(path, fh, delimiter)


@given(
    cols=st.integers(1, 4),
    data=st.data(),
    header=st.booleans(),
    delimiter=st.sampled_from([",", ";", "\t", None]),
    newline=st.sampled_from(["\n", "\r\n"]),
    bom=st.booleans(),
    lead=st.sampled_from(["", "\n", "# a note\n\n", "% units: V, um\r\n  \n"]),
    piece=st.sampled_from([T._PIECE_BYTES, 40]),
)
def test_fast_path_reads_what_the_line_reader_reads(
    tmp_path_factory, cols, data, header, delimiter, newline, bom, lead, piece
):
    rows = data.draw(
        st.lists(st.lists(cell, min_size=cols, max_size=cols), min_size=1, max_size=30)
    )
    names = [f"c{i}" for i in range(cols)] if header else None
    text = _text(rows, names, delimiter, newline, lead)
    path = tmp_path_factory.mktemp("rec") / "r.txt"
    path.write_bytes(("\ufeff" if bom else "").encode() + text.encode())
    slow, slow_header = _slow(path, delimiter)
    # and both as numpy parses the same numbers (Python's float(), correctly rounded)
    want = np.array([[float(v) for v in r] for r in rows]).reshape(-1, cols)
    assert slow.tobytes() == want.tobytes()
    default, T._PIECE_BYTES = T._PIECE_BYTES, piece  # 40 bytes: a piece of a line or two
    try:
        for engine in ENGINES:
            fast = _fast(path, delimiter, engine)
            assert fast is not None, engine
            got = np.column_stack([np.asarray(fast[0][j]) for j in range(cols)])
            assert got.tobytes() == want.tobytes(), engine  # bit for bit, signed zeros too
            assert fast[1] == slow_header == names
    finally:
        T._PIECE_BYTES = default
    lines = text.splitlines()
    first = len(lines) - len(rows)  # data rows are the last lines
    for i in (0, len(rows) - 1):
        assert T._line_of_row(path, i, header) == first + i + 1


def test_both_readers_agree_with_numpy_loadtxt(tmp_path):
    rng = np.random.default_rng(3)
    data = rng.standard_normal((500, 3)) * 10.0 ** rng.integers(-5, 5, (500, 3))
    path = tmp_path / "r.csv"
    text = io.StringIO()
    np.savetxt(text, data, delimiter=",", header="a,u,y", comments="", fmt="%.17g")
    path.write_text(text.getvalue())
    rec = hystcomp.load_recording(path)
    ref = np.loadtxt(path, delimiter=",", skiprows=1)
    assert rec.u.tobytes() == ref[:, 1].tobytes() and rec.y.tobytes() == ref[:, 2].tobytes()
    assert rec.u.flags.writeable and rec.u.flags.owndata
    sel = hystcomp.load_recording(path, u="y", y=0)
    np.testing.assert_array_equal(sel.u, ref[:, 2])
    np.testing.assert_array_equal(sel.y, ref[:, 0])


def test_selection_by_name_index_and_from_the_end(tmp_path):
    path = tmp_path / "r.csv"
    path.write_text(
        "a,u,b,y,time\n" + "".join(f"{k},{k + 1},x{k},{k * 2},{k / 10}\n" for k in range(5))
    )
    # column "b" is text: refused though no selected column is "b", as the line
    # reader refuses any field that is not a number
    with pytest.raises(ParameterError, match=r"line 2 of .*'x0'"):
        hystcomp.load_recording(path)
    path.write_text(
        "a,u,b,y,time\n" + "".join(f"{k},{k + 1},{-k},{k * 2},{k / 10}\n" for k in range(5))
    )
    rec = hystcomp.load_recording(path)
    np.testing.assert_array_equal(rec.u, [1, 2, 3, 4, 5])
    np.testing.assert_array_equal(rec.y, [0, 2, 4, 6, 8])
    assert rec.dt == pytest.approx(0.1) and rec.metadata["columns"]["t"] == "time"
    neg = hystcomp.load_recording(path, u=-3, y=-1, t=None)  # "b" and "time"
    np.testing.assert_array_equal(neg.u, [0, -1, -2, -3, -4])
    np.testing.assert_array_equal(neg.y, [0, 0.1, 0.2, 0.3, 0.4])


@pytest.mark.parametrize(
    ("text", "match"),
    [
        ("u,y\n1,2\n# a note\n3,4\n", None),  # a comment line among the data
        ("u,y\n1,2\n  \n3,4\n", None),  # a line of blanks among the data
        ("u,y\n1,2\n3,\n4,5\n", "nan: .*data row 1 .*line 3"),  # a missing value
        ("u,y\n1,2\n3\n4,5\n", "line 3 .* has 1 columns"),  # a short row
        ("u,y\n1,2\n3,4,5\n", "line 3 .* has 3 columns"),  # a long row
        ("u,y\n1,2\n3,abc\n", "line 3 .*'abc'"),  # not a number
        ("u,y\nV,um\n1,2\n", "line 2 .*'V'"),  # a second header line
        ("u,y\n1,2\r3,4\r5,6\r", None),  # old Mac line breaks
        ("u,y\n1,NA\n3,4\n", "line 2 .*'NA'"),  # pandas' NA words are not numbers here
        ("u,y\n1,nan\n3,4\n5,inf\n", "nan: 2 row.*data row 0 .*line 2"),  # Python's float() words
        ("u,y\n1,2\n3,nan(7)\n", "line 3 .*'nan\\(7\\)'"),  # a NaN word float() refuses
        ("u,y\n1,2\n3,1_000\n", None),  # float() takes digits grouped by "_"
        ("u,y\n1,2\n3, 4 \n5,+6\n", None),  # blanks around a field, a "+" sign
        ("1 2 3\n4 5 6\n7 8\n", "line 3 .* has 2 columns"),  # a short row of a .dat file
    ],
)
@pytest.mark.parametrize("engine", ENGINES)
def test_files_the_fast_path_leaves_to_the_line_reader(tmp_path, monkeypatch, text, match, engine):
    _engine(monkeypatch, engine)
    path = tmp_path / ("r.csv" if "," in text else "r.dat")
    path.write_bytes(text.encode())
    if match is None:
        rec = hystcomp.load_recording(path)
        slow, _ = _slow(path, ",")
        np.testing.assert_array_equal(rec.u, slow[:, 0])
        np.testing.assert_array_equal(rec.y, slow[:, 1])
    else:
        with pytest.raises(ParameterError, match=match):
            hystcomp.load_recording(path)


def test_a_bad_line_is_named_after_many_good_ones(tmp_path):
    path = tmp_path / "r.csv"
    good = "".join(f"{k},{k}\n" for k in range(20_000))
    path.write_text("# exported\nu,y\n" + good + "1,2,3\n" + good)
    with pytest.raises(ParameterError, match=r"line 20003 of .* has 3 columns"):
        hystcomp.load_recording(path)
    path.write_text("u,y\n" + good + "7,\n" + good)
    with pytest.raises(ParameterError, match=r"data row 20000 \(line 20002 of"):
        hystcomp.load_recording(path)
    rec = hystcomp.load_recording(path, nan="drop")
    assert rec.metadata["dropped_rows"] == [20_000] and len(rec) == 40_000


def test_the_fast_path_does_not_run_the_line_reader(tmp_path, monkeypatch):
    """The common file costs one pandas read: the line reader, and the scan for a
    line number, run only for the files and messages that need them."""

    def refuse(*args, **kwargs):
        raise AssertionError("the line reader ran")

    monkeypatch.setattr(T, "read_text_lines", refuse)
    monkeypatch.setattr(T, "_line_of_row", refuse)
    path = tmp_path / "r.csv"
    path.write_text("% exported\n\nt,u,y\n" + "".join(f"{k / 100},{k},{-k}\n" for k in range(50)))
    rec = hystcomp.load_recording(path)
    assert len(rec) == 50 and rec.dt == pytest.approx(0.01)
    dat = tmp_path / "r.dat"
    dat.write_text("".join(f"  {k}\t{k * 3}  {k}\n" for k in range(50)))
    np.testing.assert_array_equal(hystcomp.load_recording(dat, y=1).y, np.arange(50) * 3)
    # a missing value: the fast read, then a scan of the rows with a NaN for
    # their field count (a short row reads as NaN too), not the line reader
    path.write_text("u,y\n1,2\n,4\n\n5,6\n7,\n")
    assert hystcomp.load_recording(path, nan="drop").metadata["dropped_rows"] == [1, 3]


def test_the_byte_order_mark_and_sniffed_delimiters(tmp_path):
    for sep in (",", ";", "\t"):
        path = tmp_path / "r.csv"
        path.write_bytes(b"\xef\xbb\xbf" + f"u{sep}y\n1{sep}2\n3{sep}4\n".encode())
        rec = hystcomp.load_recording(path)
        assert rec.metadata["header"] == ["u", "y"]
        np.testing.assert_array_equal(rec.y, [2, 4])
    path.write_bytes(b"\xef\xbb\xbf1,2\n3,4\n")  # no header: the mark before a number
    np.testing.assert_array_equal(hystcomp.load_recording(path).u, [1, 3])


def test_not_utf8_is_refused_as_not_text(tmp_path):
    path = tmp_path / "r.csv"
    path.write_bytes(b"u,y\n1,2\n3,\xff\n")
    with pytest.raises(ParameterError, match="not a text file"):
        hystcomp.load_recording(path)
    path.write_bytes(b"\xffu,y\n1,2\n")
    with pytest.raises(ParameterError, match="not a text file"):
        hystcomp.load_recording(path)


def test_pieces_and_a_row_estimate_that_falls_short(tmp_path, monkeypatch):
    """The arrays grow when the file holds more rows than its first lines
    suggested, pieces parsed on threads land in file order, and piece
    boundaries (one inside a run of blank lines) lose no row."""
    monkeypatch.setattr(T, "_rows_estimate", lambda path, offset, size: 10)
    monkeypatch.setattr(T, "_PIECE_BYTES", 333)  # pieces of a few lines, on threads
    rng = np.random.default_rng(5)
    data = rng.standard_normal((1000, 2))
    path = tmp_path / "r.csv"
    np.savetxt(path, data, delimiter=",", fmt="%.17g")
    rec = hystcomp.load_recording(path)
    assert rec.u.tobytes() == data[:, 0].tobytes() and rec.y.tobytes() == data[:, 1].tobytes()
    text = path.read_text().splitlines()
    blanks = tmp_path / "b.csv"
    blanks.write_text("\n".join(text[:300] + [""] * 400 + text[300:]) + "\n")
    rec = hystcomp.load_recording(blanks)
    assert rec.u.tobytes() == data[:, 0].tobytes()
    text[500] = "1,"  # a missing value past the first chunks
    path.write_text("\n".join(text) + "\n")
    with pytest.raises(ParameterError, match=r"data row 500 \(line 501 of"):
        hystcomp.load_recording(path)
    text[700] = "1"  # and a short row after it: the line reader names it
    path.write_text("\n".join(text) + "\n")
    with pytest.raises(ParameterError, match=r"line 701 of .* has 1 columns"):
        hystcomp.load_recording(path, nan="drop")


def test_csv_goes_to_pyarrow_when_installed_and_to_pandas_without(tmp_path, monkeypatch):
    """pyarrow's reader takes a CSV file when pyarrow is installed (pandas' is
    not called); without pyarrow, pandas' reader reads the same numbers."""
    pytest.importorskip("pyarrow")
    rng = np.random.default_rng(7)
    data = rng.standard_normal((3000, 3))
    path = tmp_path / "r.csv"
    np.savetxt(path, data, delimiter=",", header="a,u,y", comments="", fmt="%.17g")
    pandas_parser = T._pandas_parser

    def refuse(*args):
        raise AssertionError("pandas' reader ran")

    monkeypatch.setattr(T, "_pandas_parser", refuse)
    monkeypatch.setattr(T, "_PIECE_BYTES", 4096)  # several pieces, on threads
    rec = hystcomp.load_recording(path)
    assert rec.u.tobytes() == data[:, 1].tobytes() and rec.y.tobytes() == data[:, 2].tobytes()
    monkeypatch.setattr(T, "_pandas_parser", pandas_parser)
    monkeypatch.setitem(sys.modules, "pyarrow", None)  # import fails
    assert T._arrow_parser(path, ",", 3, [1, 2], 6) is None
    rec = hystcomp.load_recording(path)
    assert rec.u.tobytes() == data[:, 1].tobytes() and rec.y.tobytes() == data[:, 2].tobytes()


def _steps_reference(t):
    """``(lo, hi, median)`` of the steps by numpy over the whole array."""
    steps = np.diff(t)
    return float(steps.min()), float(steps.max()), float(np.median(steps))


_rng = np.random.default_rng(7)
_N = 300_001  # above the length whose steps are computed whole
STAMPS = {
    # a logger's "%.9g" stamps: a few dozen distinct steps, one of them most
    "logger": np.array([float(f"{x:.9g}") for x in np.arange(_N) * 1e-4]),
    "jitter": np.cumsum(1e-3 + _rng.normal(0, 1e-6, _N)),
    "two values": np.cumsum(np.where(_rng.random(_N) < 0.5, 1.0, 2.0)),
    "even count, halves apart": np.cumsum(np.r_[np.ones(_N // 2 + 1), np.full(_N // 2, 2.0)]),
    "two rates": np.r_[np.arange(_N // 2) * 1.0, _N // 2 + np.arange(_N - _N // 2) * 0.5],
    "heavy tail": np.cumsum(_rng.pareto(1.5, _N) + 1e-3),
    "short": np.cumsum(1 + _rng.random(1001)),
}


@pytest.mark.parametrize("name", STAMPS)
def test_time_steps_in_blocks_match_numpy_over_all_steps(name, monkeypatch):
    from hystcomp.io import _recording as R

    whole = []
    real = R._step_stats_whole
    monkeypatch.setattr(R, "_step_stats_whole", lambda tt: whole.append(1) or real(tt))
    assert R._step_stats(STAMPS[name]) == _steps_reference(STAMPS[name])
    # a long recording's steps in blocks, never whole
    assert whole == ([1] if name == "short" else [])


def test_time_steps_whose_sample_misses_the_median(monkeypatch):
    # the sampled steps are 2, every other one 1: the bracket from the sample
    # misses the median, which is then taken from all the steps
    from hystcomp.io import _recording as R

    n = _N - 1
    steps = np.ones(n)
    steps[np.linspace(0, n - 1, R._STEP_SAMPLE).astype(np.intp)] = 2.0
    t = np.r_[0.0, np.cumsum(steps)]
    whole = []
    real = R._step_stats_whole
    monkeypatch.setattr(R, "_step_stats_whole", lambda tt: whole.append(1) or real(tt))
    assert R._step_stats(t) == (1.0, 2.0, 1.0) == _steps_reference(t)
    assert whole == [1]


@pytest.mark.parametrize("n", [1001, _N])
def test_time_stamps_that_stop_increasing_name_the_first_row(tmp_path, n):
    t = np.arange(n) * 0.5
    t[n - 300] = t[n - 301]  # row n - 300 repeats its predecessor's stamp
    t[n - 100] = 0.0
    path = tmp_path / "r.csv"
    np.savetxt(path, np.column_stack([t, t, t]), delimiter=",", header="t,u,y", comments="")
    with pytest.raises(ParameterError, match=f"t: time stamps must increase; row {n - 300} does"):
        hystcomp.load_recording(path)


def _vm_flags(addr: int) -> list[str]:
    """The flags of the memory mapping that holds address ``addr``."""
    inside = False
    with open("/proc/self/smaps") as fh:
        for line in fh:
            head = line.split(maxsplit=1)[0]
            if "-" in head and not head.endswith(":"):
                lo, hi = (int(x, 16) for x in head.split("-"))
                inside = lo <= addr < hi
            elif inside and head == "VmFlags:":
                return line.split()[1:]
    raise AssertionError(f"no mapping holds {addr:#x}")


@pytest.mark.skipif(not sys.platform.startswith("linux"), reason="Linux's /proc and madvise")
def test_result_columns_ask_for_small_pages():
    # numpy asks for huge pages ("hg") for a large array; the result columns
    # ask for small ones ("nh") on every whole page, and own their memory
    a = T._result_array(1 << 22)
    assert a.flags.owndata and a.shape == (1 << 22,)
    page = 4096
    for addr in (
        a.ctypes.data + page,
        a.ctypes.data + a.nbytes // 2,
        a.ctypes.data + a.nbytes - 2 * page,
    ):
        assert "nh" in _vm_flags(addr) and "hg" not in _vm_flags(addr)
