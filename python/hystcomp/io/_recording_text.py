"""CSV and whitespace-separated text recordings: pyarrow's CSV reader (when
installed, for a CSV file) or pandas' C reader, on pieces of the file, for the
common file, and a line reader for every other one and for the messages that
name the line at fault.

Both readers take the same files to the same numbers: lines that are blank or
start with ``#``, ``%`` or ``//`` are skipped, the first other line is the
header when one of its fields is not a number, an empty field is missing (NaN),
and every data row has as many fields as the first. The fast reader takes what
it can verify cheaply (comment lines and the header only before the first data
row); any file it cannot read the same way goes to the line reader, which then
reads it or raises the message naming the line.
"""

from __future__ import annotations

import ctypes
import functools
import io
import mmap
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
"""The most of the file one parse takes: pieces are parsed on a few threads
(both parsers release the GIL) and copied into the result in file order, so
the memory beyond the result is a few pieces' worth."""

_PIECES_PER_FILE = 32
"""A smaller file is cut into about this many pieces (of at least
``_MIN_PIECE_BYTES``), so that its pieces in flight stay small beside it."""

_MIN_PIECE_BYTES = 1 << 18

_SMALL_FILE_BYTES = 1 << 26
"""Below this size (64 MiB) pyarrow's pieces are parsed into memory that goes
back to the system when freed (see :func:`_arrow_parser`)."""


def _piece_bytes(size: int) -> int:
    """The length of the pieces of a file of ``size`` bytes."""
    return min(_PIECE_BYTES, max(size // _PIECES_PER_FILE, _MIN_PIECE_BYTES))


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


def _ranges(offset: int, size: int, find: Callable[[int], int]) -> Iterator[tuple[int, int]]:
    """``(start, end)`` of the pieces of a file of ``size`` bytes from byte
    ``offset`` on: about :func:`_piece_bytes` long, each ending after a line
    feed (the last at the end of the file); ``find(i)`` is the position of the
    first line feed at or after byte ``i`` (-1 for none)."""
    step = _piece_bytes(size)
    start = offset
    while start < size:
        end = min(start + step, size)
        if end < size:
            cut = find(end - 1)
            end = size if cut < 0 else cut + 1
        yield start, end
        start = end


def _pieces(path: Path, offset: int) -> Iterator[bytes]:
    """The pieces of :func:`_ranges`, each read once into its own buffer, which
    pandas then reads without a copy."""
    with open(path, "rb") as fh:
        fd = fh.fileno()

        def find(i: int) -> int:
            while tail := os.pread(fd, 4096, i):
                if (cut := tail.find(b"\n")) >= 0:
                    return i + cut
                i += len(tail)
            return -1

        for start, end in _ranges(offset, os.fstat(fd).st_size, find):
            yield os.pread(fd, end - start, start)


class _NotFast(Exception):
    """A piece that the fast reader reads otherwise than the line reader would."""


def _pandas_parser(delimiter: str | None, ncol: int, wanted: list[int]):
    """``parse(piece) -> (columns, rows with a NaN)`` of a piece by pandas' C
    reader (a short row reads as NaN there: the caller checks those rows)."""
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
            return {j: [] for j in wanted}, np.empty(0, dtype=np.intp)
        # every column, as the line reader reads every field: a field that is
        # not a number is refused wherever it is
        df = pd.read_csv(io.BytesIO(piece), **options)
        if df.shape[1] != ncol:
            raise _NotFast
        missing = np.zeros(df.shape[0], dtype=bool)
        for j in range(ncol):
            missing |= np.isnan(df.iloc[:, j].to_numpy())
        return {j: [df.iloc[:, j].to_numpy()] for j in wanted}, np.flatnonzero(missing)

    return parse


def _arrow_parser(path: Path, delimiter: str | None, ncol: int, wanted: list[int], offset: int):
    """``(parse, pieces)`` by pyarrow's CSV reader: ``pieces`` the ``(start,
    end)`` of :func:`_ranges` in the memory-mapped file, ``parse(piece)`` as
    :func:`_pandas_parser`'s ``parse`` of those bytes; ``None`` without
    pyarrow or for a delimiter it does not take (whitespace, more than one
    character). pyarrow reads the mapped bytes without a copy and without the
    GIL, in one call, so pieces on several threads run in parallel; a piece's
    pages then leave the process's memory (the page cache keeps them). Only an
    empty field is missing; a short or long row is an error here, so no row
    with a NaN needs a check."""
    if delimiter is None or len(delimiter) != 1 or not delimiter.isascii():
        return None
    try:
        import pyarrow as pa  # deferred: optional (hystcomp[parquet]), slow to import
        import pyarrow.csv as pcsv  # deferred: as pyarrow
    except ImportError:
        return None
    with open(path, "rb") as fh:
        mapped = mmap.mmap(fh.fileno(), 0, access=mmap.ACCESS_READ)
    whole = pa.py_buffer(mapped)
    names = [f"c{j}" for j in range(ncol)]
    parse_options = pcsv.ParseOptions(delimiter=delimiter)
    convert_options = pcsv.ConvertOptions(
        column_types={name: pa.float64() for name in names},
        null_values=[""],
        strings_can_be_null=False,
        quoted_strings_can_be_null=False,
    )
    # pyarrow's default pool keeps freed memory for reuse, which is fast but
    # tens of MiB, more than a small file itself; the system allocator gives
    # a piece's memory back, at the price of fresh pages for every piece
    small = len(mapped) < _SMALL_FILE_BYTES
    pool = pa.system_memory_pool() if small else pa.default_memory_pool()
    none = np.empty(0, dtype=np.intp)
    page = mmap.PAGESIZE

    def parse(piece: tuple[int, int]):
        start, end = piece
        if mapped.find(b"(", start, end) >= 0:
            raise _NotFast  # pyarrow takes "nan(...)", Python's float() does not
        read_options = pcsv.ReadOptions(
            column_names=names, use_threads=False, block_size=end - start + 1
        )
        table = pcsv.read_csv(
            pa.BufferReader(whole.slice(start, end - start)),
            read_options=read_options,
            parse_options=parse_options,
            convert_options=convert_options,
            memory_pool=pool,
        )
        if hasattr(mapped, "madvise"):
            low = start - start % page
            mapped.madvise(mmap.MADV_DONTNEED, low, end - low)
        return {j: _numpy(table.column(j)) for j in wanted}, none

    return parse, _ranges(offset, len(mapped), lambda i: mapped.find(b"\n", i))


def _numpy(column) -> list[np.ndarray]:
    """A pyarrow column of float64 as numpy arrays, one a chunk, each without a
    copy when it has no null."""
    return [c.to_numpy(zero_copy_only=False) for c in column.chunks]


def read_text_fast(path: Path, delimiter: str | None, select: Select):
    """``(columns, header)`` as :func:`read_text`, by pyarrow's CSV reader (when
    pyarrow is installed and the delimiter is one character) or pandas' C
    reader, or ``None`` for a file they do not read as the line reader does
    (comment or header lines after the first data row, ragged rows, fields
    that are not numbers). The file is read in pieces, parsed on a few threads
    and copied in order into arrays of the selected columns sized from the
    file's size, so the memory beyond the result stays a few pieces' worth.
    (A reader of the whole file at once holds its table beside the result.)"""
    head = _head(path, delimiter)
    if head is None:
        return None
    header, ncol, offset = head
    wanted = sorted(set(select(header, ncol).values()))
    arrow = _arrow_parser(path, delimiter, ncol, wanted, offset)
    if arrow is None:
        parse, pieces = _pandas_parser(delimiter, ncol, wanted), _pieces(path, offset)
    else:
        parse, pieces = arrow
    rows = _rows_estimate(path, offset, path.stat().st_size)
    cols = {j: _result_array(rows) for j in wanted}
    n, nan_rows = 0, []

    def take(result) -> None:
        nonlocal n, rows
        got, missing = result
        k = sum(c.size for c in got[wanted[0]])
        if n + k > rows:  # longer than estimated: grow by half
            rows = max(n + k, rows + rows // 2)
            for a in cols.values():
                a.resize(rows, refcheck=False)
        for j, a in cols.items():
            at = n
            for c in got[j]:
                a[at : at + c.size] = c
                at += c.size
        nan_rows.extend((missing + n).tolist())
        n += k

    workers = _workers()
    try:
        with ThreadPoolExecutor(workers) as pool:
            pending: deque = deque()
            for piece in pieces:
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


def _result_array(rows: int) -> np.ndarray:
    """An empty array of ``rows`` float64 for a result column, on pages of the
    system's small size: numpy asks for huge pages for a large array, and on a
    virtual machine that hands free memory back to its host each fresh huge
    page comes back from the host, at a cost that varies from read to read;
    small pages fault in at a steady cost as the copy of the pieces reaches
    them."""
    a = np.empty(rows)
    advice = getattr(mmap, "MADV_NOHUGEPAGE", None)  # Linux only
    page = mmap.PAGESIZE
    start = -(-a.ctypes.data // page) * page  # the whole pages inside the array
    end = (a.ctypes.data + a.nbytes) // page * page
    if advice is not None and end > start:
        _madvise()(start, end - start, advice)  # no harm if refused: only the page size
    return a


@functools.cache
def _madvise():
    """The C library's ``madvise`` (Python's only advises its own mappings)."""
    libc = ctypes.CDLL(None)
    fn = libc.madvise
    fn.argtypes = [ctypes.c_void_p, ctypes.c_size_t, ctypes.c_int]
    fn.restype = ctypes.c_int
    return fn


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
