"""Reading recordings: CSV (header detected), whitespace-separated text, MATLAB
.mat and numpy .npz, into a :class:`Recording` of input, output and time."""

from __future__ import annotations

from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from .._errors import ParameterError
from .._validate import as_1d, as_float
from ._io import regular_file

_TEXT_COMMENTS = ("#", "%", "//")

MAX_RECORDING_BYTES: int = 256 * 2**20
"""Largest recording :func:`load_recording` reads (256 MiB): a larger file is
refused unread. A text recording takes about eight times its size in memory
while it is parsed (a 38 MiB CSV: 330 MB and 4.5 s; about 2 GB and 30 s at the
limit); a .npz file's arrays may hold no more than this uncompressed."""


def _too_large(path, size: str) -> ParameterError:
    return ParameterError(
        f"path: {path} is {size}; a recording may have at most {MAX_RECORDING_BYTES} "
        f"bytes ({MAX_RECORDING_BYTES >> 20} MiB)"
    )


@dataclass(eq=False)
class Recording:
    """An input/output record: ``u`` (command), ``y`` (measured output), ``dt``
    (sample time in s, or ``None`` when unknown), ``t`` (time stamps, or
    ``None``) and ``metadata`` (path, format, columns, dropped rows, ...).
    ``len(recording)`` is the number of samples.

    Attributes
    ----------
    u : numpy.ndarray
        The command (1-D), command units.
    y : numpy.ndarray
        The measured output, one sample per command sample, output units.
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
        self.u = as_1d("u", self.u)
        self.y = as_1d("y", self.y)
        if self.y.size != self.u.size:
            raise ParameterError(
                f"y: expected {self.u.size} samples (as many as u), got {self.y.size}"
            )
        if self.dt is not None:
            self.dt = as_float("dt", self.dt)
            if self.dt <= 0:
                raise ParameterError(f"dt: expected a sample time > 0 s, got {self.dt}")
        if self.t is not None:
            self.t = as_1d("t", self.t)
            if self.t.size != self.u.size:
                raise ParameterError(
                    f"t: expected {self.u.size} time stamps (as many as u), got {self.t.size}"
                )

    def __len__(self) -> int:
        return int(self.u.size)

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


def _read_text(path: Path, delimiter):
    """Rows of floats, the header (or None) and each row's 1-based line number."""
    with open(path, "rb") as fh:
        raw_bytes = fh.read(MAX_RECORDING_BYTES + 1)  # a file that grew since stat()
    if len(raw_bytes) > MAX_RECORDING_BYTES:
        raise _too_large(path, "over the limit (it grew while it was read)")
    try:
        text = raw_bytes.decode("utf-8-sig")  # a spreadsheet's byte-order mark is not data
    except UnicodeDecodeError:
        raise ParameterError(f"path: {path} is not a text file (not UTF-8)") from None
    del raw_bytes
    lines = text.splitlines()
    del text
    header, rows, line_no = None, [], []
    for ln, raw in enumerate(lines, start=1):
        s = raw.strip()
        if not s or s.startswith(_TEXT_COMMENTS):
            continue
        if delimiter is None:
            fields = s.split()
        else:
            fields = [x.strip() for x in s.split(delimiter)]
        try:
            vals = [float(x) if x else np.nan for x in fields]
        except ValueError:
            if header is None and not rows:
                header = [x.strip().strip("\"'") for x in fields]
                continue
            bad = next(x for x in fields if not _is_number(x))
            raise ParameterError(
                f"path: line {ln} of {path}: cannot read {bad!r} as a number"
            ) from None
        if rows and len(vals) != len(rows[0]):
            raise ParameterError(
                f"path: line {ln} of {path} has {len(vals)} columns, "
                f"expected {len(rows[0])} as in the first data line"
            )
        rows.append(vals)
        line_no.append(ln)
    if not rows:
        raise ParameterError(f"path: {path} holds no data rows")
    return np.array(rows, dtype=float), header, np.array(line_no)


def _is_number(x: str) -> bool:
    try:
        float(x)
    except ValueError:
        return x == ""
    return True


def _sniff_delimiter(path: Path) -> str:
    with open(path, encoding="utf-8-sig", errors="replace") as fh:
        for raw in fh:
            s = raw.strip()
            if s and not s.startswith(_TEXT_COMMENTS):
                for d in (",", ";", "\t"):
                    if d in s:
                        return d
                return ","
    return ","


def _column(name: str, spec, data: np.ndarray, header) -> np.ndarray:
    ncol = data.shape[1]
    if isinstance(spec, str):
        if header is None:
            raise ParameterError(
                f"{name}: column {spec!r} requested by name, but the file has no header; "
                f"give a 0-based column index (0..{ncol - 1})"
            )
        if spec not in header:
            raise ParameterError(f"{name}: no column named {spec!r}; the header has {header}")
        return data[:, header.index(spec)]
    if isinstance(spec, bool) or not isinstance(spec, int | np.integer):
        raise ParameterError(f"{name}: expected a column name or 0-based index, got {spec!r}")
    if not -ncol <= spec < ncol:
        raise ParameterError(
            f"{name}: column {spec} does not exist; the file has {ncol} columns "
            f"(0-based indices 0..{ncol - 1})"
        )
    return data[:, spec]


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
    m = np.asarray(variables[matrix_name], dtype=float)
    return _column(name, spec, m, None)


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
) -> Recording:
    """Read a recording of input ``u`` and output ``y``.

    Parameters
    ----------
    path : str or pathlib.Path
        The file. Its format comes from the suffix (``.csv``; ``.mat``;
        ``.npz``; anything else is whitespace-separated text such as
        aye2018's ``.dat``) or from ``format`` ("csv", "text", "mat", "npz").
    u, y, t : int or str, optional
        Columns (text formats) or variables (.mat, .npz). A column is a
        **0-based** index or, when the file has a header line, a name; a
        variable is a name, or a 0-based column of the file's one data matrix
        (or of ``matrix``). Defaults: ``u``/``y`` by name if present, else
        columns 0 and 1; ``t`` by name ``t``/``time`` if present, else none.
        aye2018's ``Model_Vi_Do.dat``: ``u=0, y=4`` (columns 1 and 5 of its
        README, which counts from 1).
    dt : float, optional
        Sample time in seconds. Without it, it is read from the time column
        (median step) or a ``dt``/``Ts`` variable, else left ``None``.
    format : {"csv", "text", "mat", "npz"}, optional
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
        An unreadable file, a file larger than ``MAX_RECORDING_BYTES`` (256 MiB),
        a missing column or variable, NaN rows.

    Notes
    -----
    A recording is at most ``MAX_RECORDING_BYTES`` (256 MiB) on disk, checked
    before it is read (and a .npz file's arrays at most as much uncompressed);
    a text recording needs about eight times its size in memory while it is
    read (about 2 GB at the limit).
    """
    path = Path(path)
    try:
        size = regular_file(path, "a recording").st_size
    except FileNotFoundError:
        raise FileNotFoundError(f"path: no such recording file: {path}") from None
    if size > MAX_RECORDING_BYTES:
        raise _too_large(path, f"{size} bytes")
    if not isinstance(nan, str) or nan not in ("raise", "drop"):
        raise ParameterError(f"nan: expected 'raise' or 'drop', got {nan!r}")
    suffix = path.suffix.lower()
    if format is None:
        format = {".csv": "csv", ".mat": "mat", ".npz": "npz"}.get(suffix, "text")
    if not isinstance(format, str) or format not in ("csv", "text", "mat", "npz"):
        raise ParameterError(f"format: expected csv, text, mat or npz, got {format!r}")
    meta: dict[str, Any] = {"path": str(path), "format": format}
    line_no = None
    dt_var = None
    if format in ("csv", "text"):
        uu, yy, tt, line_no = _text_columns(path, format, delimiter, u, y, t, meta)
    else:
        uu, yy, tt, dt_var = _binary_columns(path, format, u, y, t, matrix, meta)
    if uu.size != yy.size or (tt is not None and tt.size != uu.size):
        raise ParameterError(
            f"y: {yy.size} samples, u: {uu.size}"
            + ("" if tt is None else f", t: {tt.size}")
            + "; expected equal lengths"
        )
    stack = [uu, yy] + ([] if tt is None else [tt])
    bad = ~np.isfinite(np.vstack(stack)).all(axis=0)
    if bad.any():
        rows = np.flatnonzero(bad)
        if nan == "raise":
            i = int(rows[0])
            where = f" (line {line_no[i]} of {path})" if line_no is not None else ""
            raise ParameterError(
                f"nan: {rows.size} row(s) with NaN or missing values; the first is data "
                f"row {i}{where}; pass nan='drop' to drop them"
            )
        keep = ~bad
        uu, yy = uu[keep], yy[keep]
        tt = None if tt is None else tt[keep]
        meta["dropped_rows"] = rows.tolist()
    if uu.size < 2:
        raise ParameterError(f"path: {path} holds {uu.size} usable samples; expected at least 2")
    dt = _sample_time(dt, tt, dt_var, meta)
    if tt is None and dt is not None:
        tt = np.arange(uu.size) * dt
    return Recording(np.ascontiguousarray(uu, float), np.ascontiguousarray(yy, float), dt, tt, meta)


def _text_columns(path: Path, format: str, delimiter, u, y, t, meta: dict):
    """``(u, y, t, line numbers)`` of a CSV or text recording (``t`` None without a
    time column); the header and the columns used go into ``meta``."""
    delim = None if format == "text" else (delimiter or _sniff_delimiter(path))
    data, header, line_no = _read_text(path, delim)
    uspec = _default(u, header, ("u",), 0)
    yspec = _default(y, header, ("y",), 1)
    tspec = _default(t, header, ("t", "time"), None)
    uu = _column("u", uspec, data, header)
    yy = _column("y", yspec, data, header)
    tt = None if tspec is None else _column("t", tspec, data, header)
    meta.update(header=header, columns={"u": uspec, "y": yspec, "t": tspec})
    return uu, yy, tt, line_no


def _binary_columns(path: Path, format: str, u, y, t, matrix, meta: dict):
    """``(u, y, t, dt)`` of a .mat or .npz recording (``t`` None without a time
    variable, ``dt`` None without a scalar ``dt`` or ``Ts``); the variables and
    the ones used go into ``meta``."""
    variables = _load_binary(path, format)
    uspec = "u" if u is None else u
    yspec = "y" if y is None else y
    tspec = t if t is not None else next((k for k in ("t", "time") if k in variables), None)
    uu = _vector("u", uspec, variables, matrix)
    yy = _vector("y", yspec, variables, matrix)
    tt = None if tspec is None else _vector("t", tspec, variables, matrix)
    dt_var = None
    for k in ("dt", "Ts"):
        if k in variables and np.size(variables[k]) == 1:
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
        steps = np.diff(tt)
        if (steps <= 0).any():
            i = int(np.flatnonzero(steps <= 0)[0])
            raise ParameterError(f"t: time stamps must increase; row {i + 1} does not")
        dt = float(np.median(steps))
        meta["dt_jitter"] = float(np.max(np.abs(steps - dt)) / dt)
    elif dt_var is not None:
        dt = dt_var
    return dt


_HDF5_SIGNATURE = b"\x89HDF\r\n\x1a\n"


def _is_hdf5(path: Path) -> bool:
    """Whether the file is HDF5 (MATLAB v7.3 writes one): its signature sits at
    byte 0 or, after MATLAB's 512-byte text header, at byte 512."""
    with open(path, "rb") as fh:
        head = fh.read(520)
    return head[:8] == _HDF5_SIGNATURE or head[512:520] == _HDF5_SIGNATURE


def _load_binary(path: Path, format: str) -> dict:
    if format == "mat":
        from scipy.io import loadmat  # deferred: only for .mat files (slow import)

        if _is_hdf5(path):
            raise ParameterError(
                f"path: {path} is a MATLAB v7.3 file (HDF5), which scipy cannot read: "
                "save it from MATLAB with save(..., '-v7') or export the columns to CSV"
            )
        try:
            d = loadmat(str(path))
        except Exception as exc:  # scipy raises ValueError, TypeError, MatReadError...
            raise ParameterError(
                f"path: cannot read {path} as a MATLAB .mat file ({exc})"
            ) from None
        return {k: v for k, v in d.items() if not k.startswith("__")}
    try:
        with np.load(path, allow_pickle=False) as z:
            size = sum(i.file_size for i in z.zip.infolist())
            if size > MAX_RECORDING_BYTES:
                raise _too_large(path, f"{size} bytes uncompressed")
            return {k: z[k] for k in z.files}
    except ParameterError:
        raise
    except Exception as exc:
        raise ParameterError(f"path: cannot read {path} as a numpy .npz file ({exc})") from None
