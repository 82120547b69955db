"""Reading recordings: CSV (header detected), whitespace-separated text, MATLAB
.mat (v7.3 too), numpy .npz and Parquet, into a :class:`Recording` of input,
output and time. The readers of each format live in ``_recording_text`` and
``_recording_binary``; the column and variable selection, the NaN policy and
the sample time, common to all, live here."""

from __future__ import annotations

from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, NoReturn

import numpy as np

from .._errors import ParameterError
from .._validate import as_1d, as_float, as_int, first_nonfinite
from ._io import regular_file
from ._recording_binary import load_variables, read_parquet, too_large
from ._recording_text import read_text, sniff_delimiter

MAX_RECORDING_BYTES: int = 256 * 2**20
"""The default of :func:`load_recording`'s ``max_bytes`` (256 MiB): a larger
file is refused unread unless ``max_bytes`` allows it. A .npz, MATLAB v7.3 or
Parquet file's arrays may hold no more than the limit once read."""

FORMATS = ("csv", "text", "mat", "npz", "parquet")
_SUFFIXES = {".csv": "csv", ".mat": "mat", ".npz": "npz", ".parquet": "parquet", ".pq": "parquet"}


@dataclass(eq=False)
class Recording:
    """An input/output record: ``u`` (command), ``y`` (measured output), ``dt``
    (sample time in s, or ``None`` when unknown), ``t`` (time stamps, or
    ``None``) and ``metadata`` (path, format, columns, dropped rows, ...).
    ``len(recording)`` is the number of samples.

    Attributes
    ----------
    u : numpy.ndarray
        The command (1-D), command units; ``(n, m)`` for ``m`` inputs.
    y : numpy.ndarray
        The measured output, one sample per command sample, output units;
        ``(n, p)`` for ``p`` outputs.
    dt : float or None
        Sample time in seconds, or ``None`` when unknown.
    t : numpy.ndarray or None
        Time stamps in seconds, or ``None``.
    metadata : dict
        Where the samples came from: path, format, columns, dropped rows, ...
    """

    u: np.ndarray
    y: np.ndarray
    dt: float | None = None
    t: np.ndarray | None = None
    metadata: dict[str, Any] = field(default_factory=dict)

    def __post_init__(self) -> None:
        # Built by hand as well as by load_recording: the same checks either way.
        self.u = _signal("u", self.u)
        self.y = _signal("y", self.y)
        if len(self.y) != len(self.u):
            raise ParameterError(
                f"y: expected {len(self.u)} samples (as many as u), got {len(self.y)}"
            )
        if self.dt is not None:
            self.dt = as_float("dt", self.dt)
            if self.dt <= 0:
                raise ParameterError(f"dt: expected a sample time > 0 s, got {self.dt}")
        if self.t is not None:
            self.t = as_1d("t", self.t)
            if self.t.size != len(self.u):
                raise ParameterError(
                    f"t: expected {len(self.u)} time stamps (as many as u), got {self.t.size}"
                )

    def __len__(self) -> int:
        return int(self.u.shape[0])

    def slice(self, start: int | None = None, stop: int | None = None) -> Recording:
        """The samples ``start:stop`` as a new recording (same ``dt``).

        Parameters
        ----------
        start, stop : int or None, optional
            Sample indices, as in ``u[start:stop]``.

        Returns
        -------
        Recording
            Copies of the samples; ``metadata["slice"]`` records the bounds.
        """
        s = slice(start, stop)
        t = None if self.t is None else self.t[s]
        meta = dict(self.metadata, slice=(start, stop))
        return Recording(self.u[s].copy(), self.y[s].copy(), self.dt, t, meta)

    def __repr__(self) -> str:
        return f"Recording({len(self)} samples, dt={self.dt}, path={self.metadata.get('path')!r})"


def _signal(name: str, x) -> np.ndarray:
    """A 1-D signal (:func:`as_1d`), or a finite 2-D array ``(n, channels)`` of
    several (a recording with lists of columns)."""
    if np.ndim(x) != 2:
        return as_1d(name, x)
    a = np.ascontiguousarray(x, dtype=float)
    if a.shape[1] < 1 or not np.isfinite(a).all():
        raise ParameterError(
            f"{name}: expected finite samples (n, channels) with a channel, got shape {a.shape}"
        )
    return a


def _specs(name: str, spec) -> list[tuple[str, Any]]:
    """``[(label, column)]`` of a column argument: one column, or a list of them
    labelled ``name[i]``."""
    if isinstance(spec, list | tuple):
        if not spec:
            raise ParameterError(f"{name}: expected a column or a non-empty list of columns")
        return [(f"{name}[{i}]", s) for i, s in enumerate(spec)]
    return [(name, spec)]


def _gather(name: str, spec, pick) -> np.ndarray:
    """The column(s) of ``spec``: ``pick(label, column)`` of each, side by side for
    a list (``(n, k)``), the one array otherwise."""
    parts = [pick(label, s) for label, s in _specs(name, spec)]
    return parts[0] if not isinstance(spec, list | tuple) else np.column_stack(parts)


def _column_index(name: str, spec, header, ncol: int) -> int:
    """The 0-based, non-negative index of column ``spec`` (a name in ``header``,
    or an index, negative from the end) among ``ncol`` columns."""
    if isinstance(spec, str):
        if header is None:
            raise ParameterError(
                f"{name}: column {spec!r} requested by name, but the file has no header; "
                f"give a 0-based column index (0..{ncol - 1})"
            )
        if spec not in header:
            raise ParameterError(f"{name}: no column named {spec!r}; the header has {header}")
        return header.index(spec)
    if isinstance(spec, bool) or not isinstance(spec, int | np.integer):
        raise ParameterError(f"{name}: expected a column name or 0-based index, got {spec!r}")
    if not -ncol <= spec < ncol:
        raise ParameterError(
            f"{name}: column {spec} does not exist; the file has {ncol} columns "
            f"(0-based indices 0..{ncol - 1})"
        )
    return int(spec) % ncol


def _default(spec, header, names, fallback):
    if spec is not None:
        return spec
    if header is not None:
        for nm in names:
            if nm in header:
                return nm
    return fallback


def _vector(name: str, spec, variables: dict, matrix_name) -> np.ndarray:
    """A variable of a .mat/.npz file, or a column of its data matrix."""
    if isinstance(spec, str):
        if spec not in variables:
            raise ParameterError(
                f"{name}: no variable {spec!r} in the file; it holds {sorted(variables)}"
            )
        a = np.asarray(variables[spec])
        if a.dtype.kind not in "biuf":
            raise ParameterError(f"{name}: variable {spec!r} is not numeric ({a.dtype})")
        if a.ndim > 2 or (a.ndim == 2 and min(a.shape) != 1):
            raise ParameterError(
                f"{name}: variable {spec!r} has shape {a.shape}; expected a vector "
                "(or select a column of a matrix with matrix=... and an integer index)"
            )
        return a.astype(float).ravel()
    mats = {k: v for k, v in variables.items() if np.ndim(v) == 2 and min(np.shape(v)) > 1}
    if matrix_name is None:
        if len(mats) != 1:
            raise ParameterError(
                f"{name}: a column index needs one data matrix; the file has "
                f"{sorted(mats) or 'none'}; name it with matrix=..."
            )
        matrix_name = next(iter(mats))
    if matrix_name not in variables:
        raise ParameterError(
            f"matrix: no variable {matrix_name!r}; the file holds {sorted(variables)}"
        )
    m = np.asarray(variables[matrix_name])
    if m.dtype.kind not in "biuf" or m.ndim != 2:
        raise ParameterError(
            f"matrix: variable {matrix_name!r} is not a numeric matrix ({m.dtype}, shape {m.shape})"
        )
    return m[:, _column_index(name, spec, None, m.shape[1])].astype(float)


def load_recording(
    path,
    u=None,
    y=None,
    *,
    t=None,
    dt: float | None = None,
    format: str | None = None,
    delimiter: str | None = None,
    matrix: str | None = None,
    nan: str = "raise",
    max_bytes: int | None = None,
) -> Recording:
    """Read a recording of input ``u`` and output ``y``.

    Parameters
    ----------
    path : str or pathlib.Path
        The file. Its format comes from the suffix (``.csv``; ``.mat``;
        ``.npz``; ``.parquet`` or ``.pq``; anything else is
        whitespace-separated text such as aye2018's ``.dat``) or from
        ``format``.
    u, y, t : int or str, optional
        Columns (text formats, Parquet) or variables (.mat, .npz); ``u`` and ``y``
        may be lists of them, for a stage with several inputs or outputs (the
        recording's ``u`` and ``y`` are then ``(n, m)`` and ``(n, p)``). A column is
        a **0-based** index or, when the file has a header line (a Parquet
        file always has one), a name; a variable is a name, or a 0-based
        column of the file's one data matrix (or of ``matrix``). Defaults:
        ``u``/``y`` by name if present, else columns 0 and 1; ``t`` by name
        ``t``/``time`` if present, else none. aye2018's ``Model_Vi_Do.dat``:
        ``u=0, y=4`` (columns 1 and 5 of its README, which counts from 1).
    dt : float, optional
        Sample time in seconds. Without it, it is read from the time column
        (median step) or a ``dt``/``Ts`` variable, else left ``None``.
    format : {"csv", "text", "mat", "npz", "parquet"}, optional
        The format, when the suffix does not say it.
    delimiter : str, optional
        CSV delimiter; sniffed from the first data line if not given.
    matrix : str, optional
        The variable of a .mat or .npz file whose columns integer ``u``, ``y``,
        ``t`` select (needed when the file holds more than one matrix).
    nan : {"raise", "drop"}, optional
        ``"raise"`` (a ParameterError naming the first bad row and its line)
        or ``"drop"`` (rows with a non-finite ``u``, ``y`` or ``t`` are
        dropped and listed in ``metadata["dropped_rows"]``).
    max_bytes : int, optional
        The largest file read, in bytes (default ``MAX_RECORDING_BYTES``,
        256 MiB); for a .npz, MATLAB v7.3 or Parquet file also the largest its
        arrays may be once read. A larger file is refused unread.

    Returns
    -------
    Recording
        ``u`` and ``y`` as recorded (float64), ``dt`` and ``t`` when known.

    Raises
    ------
    FileNotFoundError
        The file does not exist.
    FileTypeError
        ``path`` is not a regular file (a FIFO, a device, a socket, a folder): it
        is refused unopened (a FIFO would block ``open``).
    ParameterError
        An unreadable file, a file larger than ``max_bytes``, a missing column
        or variable, NaN rows, a MATLAB v7.3 file without h5py or a Parquet
        file without pyarrow (the message says what to install).

    Notes
    -----
    CSV files are read by pyarrow's CSV reader when pyarrow is installed
    (``hystcomp[parquet]``), else by pandas' C reader (as whitespace-separated
    text always is), on pieces of the file parsed on a few threads, into
    arrays of the selected columns: with a peak memory of about the result's
    size (``python benchmarks/recording.py`` measures it and the time against
    ``pandas.read_csv``). A file that reader
    cannot take as described (comment lines among the data, ragged rows, a
    field that is not a number) is read line by line instead, which is
    several times slower and names the line at fault. Every column is read,
    so a field that is not a number is refused in any column.
    MATLAB v7.3 files need h5py (``pip install "hystcomp[mat]"``), Parquet
    files pyarrow (``pip install "hystcomp[parquet]"``).
    """
    path = Path(path)
    try:
        size = regular_file(path, "a recording").st_size
    except FileNotFoundError:
        raise FileNotFoundError(f"path: no such recording file: {path}") from None
    limit = MAX_RECORDING_BYTES if max_bytes is None else as_int("max_bytes", max_bytes, minimum=1)
    if size > limit:
        raise too_large(path, f"{size} bytes", limit)
    if not isinstance(nan, str) or nan not in ("raise", "drop"):
        raise ParameterError(f"nan: expected 'raise' or 'drop', got {nan!r}")
    if format is None:
        format = _SUFFIXES.get(path.suffix.lower(), "text")
    if not isinstance(format, str) or format not in FORMATS:
        raise ParameterError(f"format: expected one of {', '.join(FORMATS)}, got {format!r}")
    meta: dict[str, Any] = {"path": str(path), "format": format}
    line_of, dt_var = None, None
    if format in ("mat", "npz"):
        uu, yy, tt, dt_var = _binary_columns(path, format, u, y, t, matrix, limit, meta)
    else:
        uu, yy, tt, line_of = _table_columns(path, format, delimiter, u, y, t, limit, meta)
    if len(uu) != len(yy) or (tt is not None and tt.size != len(uu)):
        raise ParameterError(
            f"y: {len(yy)} samples, u: {len(uu)}"
            + ("" if tt is None else f", t: {tt.size}")
            + "; expected equal lengths"
        )
    signals = [a for a in (uu, yy, tt) if a is not None]
    # the mask of bad rows only when there is one: a clean recording costs one
    # read of each column
    bad = None
    if any(first_nonfinite(a) is not None for a in signals):
        bad = np.zeros(len(uu), bool)
        for a in signals:
            bad |= ~np.isfinite(a) if a.ndim == 1 else ~np.isfinite(a).all(axis=1)
    if bad is not None:
        rows = np.flatnonzero(bad)
        if nan == "raise":
            i = int(rows[0])
            line = None if line_of is None else line_of(i)
            where = "" if line is None else f" (line {line} of {path})"
            raise ParameterError(
                f"nan: {rows.size} row(s) with NaN or missing values; the first is data "
                f"row {i}{where}; pass nan='drop' to drop them"
            )
        keep = ~bad
        uu, yy = uu[keep], yy[keep]
        tt = None if tt is None else tt[keep]
        meta["dropped_rows"] = rows.tolist()
    del bad
    if len(uu) < 2:
        raise ParameterError(f"path: {path} holds {len(uu)} usable samples; expected at least 2")
    dt = _sample_time(dt, tt, dt_var, meta)
    if tt is None and dt is not None:
        tt = np.arange(len(uu), dtype=float)  # scaled in place: one array, not two
        tt *= dt
    return Recording(np.ascontiguousarray(uu, float), np.ascontiguousarray(yy, float), dt, tt, meta)


def _table_columns(path: Path, format: str, delimiter, u, y, t, limit: int, meta: dict):
    """``(u, y, t, line_of)`` of a CSV, text or Parquet recording (``t`` None
    without a time column; ``line_of(i)`` the file line of data row ``i``, or
    None for Parquet); the header and the columns used go into ``meta``."""
    specs: dict[str, Any] = {}
    chosen: dict[str, int] = {}

    def select(header, ncol: int) -> dict[str, int]:
        specs.update(
            u=_default(u, header, ("u",), 0),
            y=_default(y, header, ("y",), 1),
            t=_default(t, header, ("t", "time"), None),
        )
        for k, spec in specs.items():
            if spec is not None:
                chosen.update({lb: _column_index(lb, s, header, ncol) for lb, s in _specs(k, spec)})
        return dict(chosen)

    if format == "parquet":
        cols, header = read_parquet(path, select, limit)
        line_of = None
    else:
        delim = None if format == "text" else (delimiter or sniff_delimiter(path))
        cols, header, line_of = read_text(path, delim, select)
    meta.update(header=header, columns=dict(specs))
    uu = _gather("u", specs["u"], lambda lb, _: cols[chosen[lb]])
    yy = _gather("y", specs["y"], lambda lb, _: cols[chosen[lb]])
    tt = cols[chosen["t"]] if "t" in chosen else None
    return uu, yy, tt, line_of


def _binary_columns(path: Path, format: str, u, y, t, matrix, limit: int, meta: dict):
    """``(u, y, t, dt)`` of a .mat or .npz recording (``t`` None without a time
    variable, ``dt`` None without a scalar ``dt`` or ``Ts``); the variables and
    the ones used go into ``meta``."""
    variables = load_variables(path, format, limit)
    uspec = "u" if u is None else u
    yspec = "y" if y is None else y
    tspec = t if t is not None else next((k for k in ("t", "time") if k in variables), None)
    uu = _gather("u", uspec, lambda lb, s: _vector(lb, s, variables, matrix))
    yy = _gather("y", yspec, lambda lb, s: _vector(lb, s, variables, matrix))
    tt = None if tspec is None else _vector("t", tspec, variables, matrix)
    dt_var = None
    for k in ("dt", "Ts"):
        if (
            k in variables
            and np.size(variables[k]) == 1
            and np.asarray(variables[k]).dtype.kind in "biuf"
        ):
            dt_var = float(np.asarray(variables[k]).ravel()[0])
    meta.update(columns={"u": uspec, "y": yspec, "t": tspec}, variables=sorted(variables))
    return uu, yy, tt, dt_var


def _sample_time(dt, tt, dt_var, meta: dict) -> float | None:
    """The recording's sample time: ``dt`` when given, else the median step of the
    time stamps ``tt`` (their jitter into ``meta``), else the file's ``dt_var``."""
    if dt is not None:
        dt = as_float("dt", dt)
        if dt <= 0:
            raise ParameterError(f"dt: expected a sample time > 0, got {dt}")
    elif tt is not None:
        lo, hi, dt = _step_stats(tt)
        meta["dt_jitter"] = max(hi - dt, dt - lo) / dt
    elif dt_var is not None:
        dt = dt_var
    return dt


_STEP_BLOCK = 1 << 16
"""Steps of the time stamps computed at a time (into one reused buffer): a
long recording's steps are never held whole, so they cost no fresh memory."""

_STEP_SAMPLE = 1 << 16
"""Steps sampled to bracket the median before the pass that counts."""


def _step_stats(tt: np.ndarray) -> tuple[float, float, float]:
    """``(lo, hi, median)`` of the steps ``tt[i + 1] - tt[i]`` of time stamps,
    refusing stamps that do not increase (naming the first such row). A long
    recording's steps are computed a block at a time: a sample of them
    brackets the median between two steps ``a <= b``, and one pass counts the
    steps below ``a``, equal to ``a`` and to ``b``, and keeps those strictly
    between, from which the exact median follows (the same as
    ``numpy.median`` of all the steps). When the bracket misses the median, the
    steps are computed whole."""
    n = tt.size - 1
    if n <= 4 * _STEP_BLOCK:
        return _step_stats_whole(tt)
    sample = np.linspace(0, n - 1, _STEP_SAMPLE).astype(np.intp)
    sample = np.sort(tt[sample + 1] - tt[sample])
    margin = 6 * int(np.sqrt(_STEP_SAMPLE) / 2)  # six standard errors of the sample's median rank
    a = float(sample[_STEP_SAMPLE // 2 - margin])
    b = float(sample[_STEP_SAMPLE // 2 + margin])
    lo, hi = np.inf, -np.inf
    below = at_a = at_b = kept = 0
    between: list[np.ndarray] | None = []
    buf = np.empty(_STEP_BLOCK)
    for i in range(0, n, _STEP_BLOCK):
        m = min(_STEP_BLOCK, n - i)
        s = np.subtract(tt[i + 1 : i + 1 + m], tt[i : i + m], out=buf[:m])
        smin = float(s.min())
        if not smin > 0:
            _not_increasing(i + int(np.flatnonzero(~(s > 0))[0]))
        lo, hi = min(lo, smin), max(hi, float(s.max()))
        below += int(np.count_nonzero(s < a))
        at_a += int(np.count_nonzero(s == a))
        if b > a:
            at_b += int(np.count_nonzero(s == b))
            if between is not None:
                inside = s[(s > a) & (s < b)]
                kept += inside.size
                between.append(inside)
                if kept > n // 8:
                    between = None  # more than an eighth of the steps: too wide to keep
    if between is None:
        return _step_stats_whole(tt)
    mid = np.concatenate(between) if between else np.empty(0)

    def rank(r: int) -> float | None:
        """The step of rank ``r`` (0-based, in increasing order), when bracketed."""
        r -= below
        if r < 0:
            return None
        if r < at_a:
            return a
        r -= at_a
        if r < mid.size:
            return float(np.partition(mid, r)[r])
        r -= mid.size
        return b if r < at_b else None

    k1, k2 = rank((n - 1) // 2), rank(n // 2)
    if k1 is None or k2 is None:
        return _step_stats_whole(tt)
    return lo, hi, (k1 + k2) / 2


def _step_stats_whole(tt: np.ndarray) -> tuple[float, float, float]:
    """:func:`_step_stats` from all the steps at once."""
    steps = np.subtract(tt[1:], tt[:-1])
    lo, hi = float(steps.min()), float(steps.max())
    if not lo > 0:
        _not_increasing(int(np.flatnonzero(~(steps > 0))[0]))
    # the median in place (steps is ours): no copy of a long recording's steps
    k = (steps.size - 1) // 2
    steps.partition([k, steps.size // 2])
    return lo, hi, float((steps[k] + steps[steps.size // 2]) / 2)


def _not_increasing(i: int) -> NoReturn:
    raise ParameterError(f"t: time stamps must increase; row {i + 1} does not")
