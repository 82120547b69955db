"""CSV and whitespace-separated text recordings: pandas' C reader, on pieces of
the file, for the common file, and a line reader for every other one and for
the messages that name the line at fault.

Both readers take the same files to the same numbers: lines that are blank or
start with ``#``, ``%`` or ``//`` are skipped, the first other line is the
header when one of its fields is not a number, an empty field is missing (NaN),
and every data row has as many fields as the first. The fast reader takes what
it can verify cheaply (comment lines and the header only before the first data
row); any file it cannot read the same way goes to the line reader, which then
reads it or raises the message naming the line.
"""

from __future__ import annotations

import io
import os
from collections import deque
from collections.abc import Callable, Iterable, Iterator
from concurrent.futures import ThreadPoolExecutor
from pathlib import Path

import numpy as np

from .._errors import ParameterError

COMMENTS = ("#", "%", "//")

_CHUNK_ROWS = 1 << 16
"""Rows the line reader holds as Python floats before it packs them into an
array: its memory stays near the array's size."""

Select = Callable[[list[str] | None, int], dict[str, int]]
"""``select(header, ncol) -> {parameter: column index}``: the columns a caller
reads (0-based, non-negative), from the header (``None`` without one) and the
number of fields of the first data row; it raises the column-selection errors."""


def read_text(path: Path, delimiter: str | None, select: Select):
    """``(columns, header, line_of)`` of a text recording: the selected columns
    (a dict from index to a float64 array), the header (or ``None``) and
    ``line_of(i)``, the 1-based file line of data row ``i`` (found by a scan of
    the file, only when a message needs it)."""
    fast = read_text_fast(path, delimiter, select)
    if fast is None:
        with _open_text(path) as fh:
            data, header = read_text_lines(path, fh, delimiter)
        wanted = set(select(header, data.shape[1]).values())
        cols = {j: np.ascontiguousarray(data[:, j]) for j in wanted}
        del data
    else:
        cols, header = fast
    return cols, header, lambda i: _line_of_row(path, i, header is not None)


def sniff_delimiter(path: Path) -> str:
    """The CSV delimiter: the first of ``,`` ``;`` tab in the first line that is
    neither blank nor a comment (``,`` when none is)."""
    with open(path, encoding="utf-8-sig", errors="replace") as fh:
        for _, s in _content(fh):
            return next((d for d in (",", ";", "\t") if d in s), ",")
    return ","


def fields(s: str, delimiter: str | None) -> list[str]:
    """The fields of a stripped line: whitespace-separated, or split at
    ``delimiter`` and each stripped."""
    return s.split() if delimiter is None else [x.strip() for x in s.split(delimiter)]


def _numbers(parts: list[str]) -> list[float] | None:
    """The fields as floats (an empty one is NaN), or ``None`` when one is not a
    number."""
    try:
        return [float(x) if x else np.nan for x in parts]
    except ValueError:
        return None


def _header(parts: list[str]) -> list[str]:
    return [x.strip().strip("\"'") for x in parts]


def _content(lines: Iterable[str]) -> Iterator[tuple[int, str]]:
    """``(line number, stripped line)`` of every line that is neither blank nor a
    comment; line numbers as ``str.splitlines`` of the whole text counts them."""
    ln = 0
    for chunk in lines:
        for raw in chunk.splitlines():
            ln += 1
            s = raw.strip()
            if s and not s.startswith(COMMENTS):
                yield ln, s


def _open_text(path: Path):
    # universal newlines, then splitlines per line: the same line breaks as
    # splitlines of the whole text; a spreadsheet's byte-order mark is not data
    return open(path, encoding="utf-8-sig", newline=None)


def _not_text(path) -> ParameterError:
    return ParameterError(f"path: {path} is not a text file (not UTF-8)")


def read_text_lines(path, lines: Iterable[str], delimiter: str | None):
    """``(data, header)`` of any text file, line by line (``lines``: its text in
    pieces that end at line breaks), with a message naming the line at fault."""
    header, ncol, chunks, rows = None, None, [], []
    try:
        for ln, s in _content(lines):
            parts = fields(s, delimiter)
            vals = _numbers(parts)
            if vals is None:
                if header is None and ncol is None:
                    header = _header(parts)
                    continue
                bad = next(x for x in parts if _numbers([x]) is None)
                raise ParameterError(f"path: line {ln} of {path}: cannot read {bad!r} as a number")
            if ncol is None:
                ncol = len(vals)
            elif len(vals) != ncol:
                raise ParameterError(
                    f"path: line {ln} of {path} has {len(vals)} columns, "
                    f"expected {ncol} as in the first data line"
                )
            rows.append(vals)
            if len(rows) == _CHUNK_ROWS:
                chunks.append(np.array(rows, dtype=float))
                rows = []
    except UnicodeDecodeError:
        raise _not_text(path) from None
    if ncol is None:
        raise ParameterError(f"path: {path} holds no data rows")
    if rows or not chunks:
        chunks.append(np.array(rows, dtype=float).reshape(-1, ncol))
    return (chunks[0] if len(chunks) == 1 else np.concatenate(chunks)), header


def _line_of_row(path: Path, i: int, has_header: bool) -> int | None:
    """The file line of data row ``i`` (``None`` if the file has changed)."""
    with _open_text(path) as fh:
        for k, (ln, _) in enumerate(_content(fh)):
            if k == i + has_header:
                return ln
    return None


def _head(path: Path, delimiter: str | None):
    """``(header, ncol, offset)`` from the lines before the first data row: the
    header (or None), the first data row's field count and its byte offset;
    ``None`` when those lines hold what only the line reader takes (a line
    break other than LF or CRLF, text that is not UTF-8, no data row)."""
    header, offset = None, 0
    with open(path, "rb") as fh:
        for raw in fh:
            try:
                line = raw.decode("utf-8-sig" if offset == 0 else "utf-8")
            except UnicodeDecodeError:
                return None
            line = line.removesuffix("\n").removesuffix("\r")
            if line and line.splitlines() != [line]:
                return None  # a line break pandas and the line reader may count apart
            s = line.strip()
            if s and not s.startswith(COMMENTS):
                parts = fields(s, delimiter)
                if _numbers(parts) is not None:
                    bom = raw.startswith(b"\xef\xbb\xbf") and offset == 0
                    return header, len(parts), offset + 3 * bom
                if header is not None:
                    return None  # a second line of text: the line reader names it
                header = _header(parts)
            offset += len(raw)
    return None


_PIECE_BYTES = 1 << 22
"""How much of the file one pandas read takes: pieces are parsed on a few
threads (pandas' parser releases the GIL) and copied into the result in file
order, so the memory beyond the result is a few pieces' worth."""


def _workers() -> int:
    return max(1, min(os.cpu_count() or 1, 4))


def _rows_estimate(path: Path, offset: int, size: int) -> int:
    """The data rows from byte ``offset`` to the end, estimated a little over
    from the line length of the first MiB."""
    with open(path, "rb") as fh:
        fh.seek(offset)
        sample = fh.read(1 << 20)
    per_line = max(len(sample) / max(sample.count(b"\n"), 1), 1.0)
    return int((size - offset) / per_line * 1.02) + 16


def _pieces(path: Path, offset: int) -> Iterator[bytes]:
    """The file from byte ``offset`` on, in pieces of about ``_PIECE_BYTES`` that
    end at a line feed (the last at the end of the file). Each piece is read
    once into its own buffer, which pandas then reads without a copy."""
    with open(path, "rb") as fh:
        fd, size = fh.fileno(), os.fstat(fh.fileno()).st_size
        start = offset
        while start < size:
            end = min(start + _PIECE_BYTES, size)
            while end < size:  # move the end past the next line feed
                tail = os.pread(fd, 4096, end - 1)
                cut = tail.find(b"\n")
                if cut >= 0:
                    end += cut
                    break
                end += len(tail)
            yield os.pread(fd, end - start, start)
            start = end


class _NotFast(Exception):
    """A piece that pandas reads otherwise than the line reader would."""


def read_text_fast(path: Path, delimiter: str | None, select: Select):
    """``(columns, header)`` as :func:`read_text`, by pandas' C reader, or
    ``None`` for a file it does not read as the line reader does (comment or
    header lines after the first data row, ragged rows, fields that are not
    numbers). The file is read in pieces, parsed on a few threads and copied in
    order into arrays of the selected columns sized from the file's size, so
    the memory beyond the result stays a few pieces' worth. (pandas' pyarrow
    engine reads a whole file at once, holding its table beside the result.)"""
    head = _head(path, delimiter)
    if head is None:
        return None
    header, ncol, offset = head
    wanted = sorted(set(select(header, ncol).values()))
    import pandas as pd  # deferred: pandas is slow to import

    options = dict(
        sep=r"\s+" if delimiter is None else delimiter,
        header=None,
        dtype=np.float64,
        keep_default_na=False,
        na_values=[""],
        engine="c",
    )
    if int(pd.__version__.split(".")[0]) < 3:
        # pandas 3 reads every number as Python's float() does; the C engine of
        # earlier ones does with "round_trip" (its default is within an ulp)
        options["float_precision"] = "round_trip"

    def parse(piece: bytes):
        """The selected columns of a piece and its rows with a NaN in any column."""
        if not piece.strip():
            return {j: np.empty(0) for j in wanted}, np.empty(0, dtype=np.intp)
        # every column, as the line reader reads every field: a field that is
        # not a number is refused wherever it is
        df = pd.read_csv(io.BytesIO(piece), **options)
        if df.shape[1] != ncol:
            raise _NotFast
        missing = np.zeros(df.shape[0], dtype=bool)
        for j in range(ncol):
            missing |= np.isnan(df.iloc[:, j].to_numpy())
        return {j: df.iloc[:, j].to_numpy() for j in wanted}, np.flatnonzero(missing)

    rows = _rows_estimate(path, offset, path.stat().st_size)
    cols = {j: np.empty(rows) for j in wanted}
    n, nan_rows = 0, []

    def take(result) -> None:
        nonlocal n, rows
        got, missing = result
        k = got[wanted[0]].size
        if n + k > rows:  # longer than estimated: grow by half
            rows = max(n + k, rows + rows // 2)
            for a in cols.values():
                a.resize(rows, refcheck=False)
        for j, a in cols.items():
            a[n : n + k] = got[j]
        nan_rows.extend((missing + n).tolist())
        n += k

    workers = _workers()
    try:
        with ThreadPoolExecutor(workers) as pool:
            pending: deque = deque()
            for piece in _pieces(path, offset):
                pending.append(pool.submit(parse, piece))
                if len(pending) > workers:
                    take(pending.popleft().result())
            while pending:
                take(pending.popleft().result())
    except (_NotFast, ValueError, TypeError, OverflowError):  # pandas' parse errors
        return None
    if n == 0:
        return None
    # the C engine fills a short row with NaN: a row with a NaN is a missing
    # value only if it has every field; if not, the line reader names the line
    if nan_rows and not _all_fields(path, delimiter, ncol, header is not None, nan_rows):
        return None
    for a in cols.values():
        a.resize(n, refcheck=False)
    return cols, header


def _all_fields(path: Path, delimiter, ncol: int, has_header: bool, rows: list[int]) -> bool:
    """Whether each of the data rows ``rows`` (increasing) has ``ncol`` fields."""
    todo = iter(rows)
    want = next(todo) + has_header
    with _open_text(path) as fh:
        for k, (_, s) in enumerate(_content(fh)):
            if k == want:
                if len(fields(s, delimiter)) != ncol:
                    return False
                nxt = next(todo, None)
                if nxt is None:
                    return True
                want = nxt + has_header
    return False
