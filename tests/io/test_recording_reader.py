"""The text recording reader's fast path (pandas' C reader) against the line
reader it stands in for: the same numbers bit for bit, the same header and line
numbers, on random tables; and every file it does not take (comments, blank
lines, missing values, ragged rows) left to the line reader and its messages."""

from __future__ import annotations

import numpy as np
import pytest
from hypothesis import given
from hypothesis import strategies as st

import hystcomp
from hystcomp import ParameterError
from hystcomp.io import _recording as R

finite = st.floats(allow_nan=False, allow_infinity=False, width=64)
cell = st.one_of(finite, st.integers(-(10**6), 10**6))


def _text(rows, header, delimiter, newline):
    sep = " " if delimiter is None else delimiter
    lines = [sep.join(header)] if header else []
    lines += [sep.join(repr(float(v)) if isinstance(v, float) else str(v) for v in r) for r in rows]
    return newline.join(lines) + newline


@given(
    cols=st.integers(1, 4),
    data=st.data(),
    header=st.booleans(),
    delimiter=st.sampled_from([",", ";", "\t", None]),
    newline=st.sampled_from(["\n", "\r\n"]),
    bom=st.booleans(),
)
def test_fast_path_reads_what_the_line_reader_reads(cols, data, header, delimiter, newline, bom):
    rows = data.draw(
        st.lists(st.lists(cell, min_size=cols, max_size=cols), min_size=1, max_size=30)
    )
    names = [f"c{i}" for i in range(cols)] if header else None
    text = _text(rows, names, delimiter, newline)
    raw = ("\ufeff" if bom else "").encode() + text.encode()
    fast = R._read_text_fast(raw, raw.decode("utf-8-sig"), delimiter)
    slow = R._read_text_lines("x", raw.decode("utf-8-sig"), delimiter)
    assert fast is not None
    np.testing.assert_array_equal(fast[0], slow[0])  # bit for bit (signed zeros aside)
    assert fast[0].tobytes() == slow[0].tobytes()
    assert fast[1] == slow[1]
    np.testing.assert_array_equal(fast[2], slow[2])


@pytest.mark.parametrize(
    ("text", "match"),
    [
        ("u,y\n1,2\n# a note\n3,4\n", None),  # a comment line
        ("u,y\n1,2\n\n3,4\n", None),  # a blank line among the data
        ("u,y\n1,2\n3,\n4,5\n", "nan: .*line 3"),  # a missing value, named by its line
        ("u,y\n1,2\n3\n4,5\n", "line 3 .* has 1 columns"),  # a short row
        ("u,y\n1,2\n3,4,5\n", "line 3 .* has 3 columns"),  # a long row
        ("u,y\n1,2\n3,abc\n", "line 3 .*'abc'"),  # not a number
    ],
)
def test_files_the_fast_path_leaves_to_the_line_reader(tmp_path, text, match):
    raw = text.encode()
    assert R._read_text_fast(raw, text, ",") is None
    path = tmp_path / "r.csv"
    path.write_text(text)
    if match is None:
        rec = hystcomp.load_recording(path)
        assert len(rec) >= 2
    else:
        with pytest.raises(ParameterError, match=match):
            hystcomp.load_recording(path)
