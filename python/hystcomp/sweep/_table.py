"""The results table: rows to a DataFrame with fixed column types, and the
results file (Parquet, or CSV without pyarrow) written atomically."""

from __future__ import annotations

import io
import math
import warnings
from pathlib import Path
from typing import Any

from .._errors import ParameterError

TAIL = ("status", "error", "elapsed_s", "worker")
"""The last columns, in this order."""

STRINGS = ("case", "task", "status", "error", "worker")
"""The columns that are strings whatever their values look like."""

VARYING = ("elapsed_s", "worker")
"""The only columns allowed to differ between engines and reruns."""


def _dtype(values: list[Any]) -> str:
    """The column type of these values (None is missing): ``boolean``,
    ``Int64`` (nullable), ``float64`` (None is NaN) or ``string``; a column
    mixing numbers and strings is ``string``, a column of None ``float64``."""
    kinds = {type(v) for v in values if v is not None}
    if not kinds:
        return "float64"
    if kinds == {bool}:
        return "boolean"
    if kinds == {int}:
        return "Int64"
    if kinds <= {int, float}:
        return "float64"
    return "string"


def _convert(values: list[Any], dtype: str) -> list[Any]:
    if dtype == "float64":
        return [math.nan if v is None else float(v) for v in values]
    if dtype == "string":
        return [None if v is None else str(v) for v in values]
    return values


def frame(rows: list[dict[str, Any]], params: list[str]):
    """The table of ``rows`` (dicts keyed by column), sorted by case id.

    Columns: ``case``, ``task``, the parameters (``params`` first, then any other row
    parameters), ``seed``, the metrics in order of first appearance over the
    sorted rows, then ``status``, ``error``, ``elapsed_s``, ``worker``.

    Parameters
    ----------
    rows : list of dict
        One per case; each has ``case``, its parameters, ``seed``, its metrics
        and the tail columns.
    params : list of str
        The parameter names, in order.

    Returns
    -------
    pandas.DataFrame
        The table, index 0..n-1; each column's type follows from its values
        alone (see :func:`_dtype`), so the same rows give the same table.
    """
    import pandas as pd  # deferred: pandas is slow to import

    rows = sorted(rows, key=lambda r: r["case"])
    head = ["case", "task", *params, "seed"]
    metrics = [k for r in rows for k in r if k not in head and k not in TAIL]
    columns = list(dict.fromkeys([*head, *metrics, *TAIL]))
    data = {}
    for c in columns:
        values = [r.get(c) for r in rows]
        dtype = "string" if c in STRINGS else _dtype(values)
        if c == "elapsed_s":
            dtype = "float64"
        data[c] = pd.array(_convert(values, dtype), dtype=dtype)
    return pd.DataFrame(data, columns=columns)


def records(df) -> list[dict[str, Any]]:
    """The rows of a table read back (missing values as None, numbers as
    Python scalars).

    Parameters
    ----------
    df : pandas.DataFrame
        A table :func:`frame` made (or read from a results file).

    Returns
    -------
    list of dict
        One dict per row; missing values left out.
    """
    import pandas as pd  # deferred: pandas is slow to import

    out = []
    for row in df.to_dict("records"):
        r = {}
        for k, v in row.items():
            if v is None or v is pd.NA or (isinstance(v, float) and math.isnan(v)):
                continue
            r[k] = v.item() if hasattr(v, "item") else v
        out.append(r)
    return out


def has_pyarrow() -> bool:
    """True when pyarrow can be imported (Parquet files need it)."""
    try:
        import pyarrow  # noqa: F401  # deferred: optional
    except ImportError:
        return False
    return True


def results_path(path) -> tuple[Path, str]:
    """The file to write and its format: ``.csv`` is CSV; anything else is
    Parquet, or, without pyarrow, CSV beside it (same name, ``.csv``), with a
    warning.

    Parameters
    ----------
    path : str or pathlib.Path
        The ``results`` argument.

    Returns
    -------
    tuple
        ``(path, "parquet" | "csv")``.

    Raises
    ------
    ParameterError
        ``path`` is not a path.
    """
    if not isinstance(path, str | Path) or not str(path):
        raise ParameterError(f"results: expected a file path, got {path!r}")
    p = Path(path)
    if p.suffix.lower() == ".csv":
        return p, "csv"
    if has_pyarrow():
        return p, "parquet"
    csv = p.with_suffix(".csv")
    warnings.warn(
        f"results: pyarrow is not installed; writing CSV to {csv} instead of Parquet "
        "(pip install 'hystcomp[dask]' for Parquet)",
        RuntimeWarning,
        stacklevel=3,
    )
    return csv, "csv"


def read(path: Path, fmt: str) -> list[dict[str, Any]]:
    """The rows of an existing results file (none if it does not exist).

    Parameters
    ----------
    path : pathlib.Path
        The file.
    fmt : str
        ``"parquet"`` or ``"csv"``.

    Returns
    -------
    list of dict
        Its rows.

    Raises
    ------
    ParameterError
        The file exists but is not a sweep's results table.
    """
    import pandas as pd  # deferred: pandas is slow to import

    if not path.exists():
        return []
    try:
        if fmt == "parquet":
            df = pd.read_parquet(path)
        else:  # a case id of digits (or "1e5...") must stay a string
            df = pd.read_csv(path, dtype={c: "string" for c in STRINGS})
    except Exception as exc:  # any reader failure: not a table we wrote
        raise ParameterError(
            f"results: {path} exists and is not a readable {fmt} table ({exc}); "
            "expected a sweep's results file (remove it or choose another name)"
        ) from exc
    missing = [c for c in ("case", "seed", "status") if c not in df.columns]
    if missing:
        raise ParameterError(
            f"results: {path} exists and is not a sweep's results table (no "
            f"{', '.join(missing)} column); remove it or choose another name"
        )
    if "task" not in df.columns:
        raise ParameterError(
            f"results: {path} was written by an earlier hystcomp, whose case ids did not "
            "name the task and whose grid seeds came from the cases' positions: its rows "
            "cannot be matched to this sweep's cases; choose another results file (or "
            "remove this one) to run the sweep again"
        )
    return records(df)


def write(df, path: Path, fmt: str) -> None:
    """Write the table through :func:`hystcomp.io.atomic_write` (a reader sees
    the old file or the new one, never half of one).

    Parameters
    ----------
    df : pandas.DataFrame
        The table.
    path : pathlib.Path
        The file.
    fmt : str
        ``"parquet"`` or ``"csv"``.
    """
    from ..io import atomic_write  # deferred: keeps import hystcomp.sweep light

    if fmt == "parquet":
        buf = io.BytesIO()
        df.to_parquet(buf, index=False)
        atomic_write(path, buf.getvalue())
    else:
        atomic_write(path, df.to_csv(index=False))
