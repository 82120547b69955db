"""Model files: JSON with a schema version and a kind, read as untrusted input,
written atomically."""

from __future__ import annotations

import json
import os
import tempfile
from pathlib import Path
from typing import Any

from ._errors import ModelFileError
from ._model import Model

MAX_FILE_BYTES = 64 * 1024 * 1024
"""Largest model file :func:`load` reads (64 MiB); larger files are refused unread."""

MAX_DEPTH = 32
"""Deepest JSON nesting :func:`load` accepts."""


def atomic_write(path, data: str | bytes) -> Path:
    """Write ``data`` to ``path`` through a temporary file in the same folder and
    an atomic rename, so an interrupted write never leaves a half-written file."""
    path = Path(path)
    mode = "wb" if isinstance(data, bytes) else "w"
    fd, tmp = tempfile.mkstemp(prefix=f".{path.name}.", suffix=".tmp", dir=path.parent or ".")
    try:
        with os.fdopen(fd, mode, **({} if mode == "wb" else {"encoding": "utf-8"})) as f:
            f.write(data)
            f.flush()
            os.fsync(f.fileno())
        os.replace(tmp, path)
    except BaseException:
        try:
            os.unlink(tmp)
        except FileNotFoundError:
            pass
        raise
    return path


def save(obj: Model, path) -> Path:
    """Save a hystcomp model to a JSON file (atomically); returns the path."""
    if not isinstance(obj, Model):
        raise ModelFileError(f"obj: expected a hystcomp model, got {type(obj).__name__}")
    text = json.dumps(obj.to_dict(), allow_nan=False, indent=1)
    return atomic_write(path, text + "\n")


def _no_duplicates(pairs: list[tuple[str, Any]]) -> dict[str, Any]:
    d: dict[str, Any] = {}
    for k, v in pairs:
        if k in d:
            raise ModelFileError(f"duplicated key {k!r}")
        d[k] = v
    return d


def _no_constants(name: str):
    raise ModelFileError(f"non-finite number {name} is not allowed in a model file")


def _depth(x: Any, limit: int) -> None:
    stack = [(x, 1)]
    while stack:
        v, d = stack.pop()
        if d > limit:
            raise ModelFileError(f"nesting deeper than {limit} levels")
        if isinstance(v, dict):
            stack.extend((c, d + 1) for c in v.values())
        elif isinstance(v, list):
            stack.extend((c, d + 1) for c in v if isinstance(c, dict | list))


def loads(text: str | bytes) -> Model:
    """Rebuild a model from the text of a model file (see :func:`load`)."""
    if len(text) > MAX_FILE_BYTES:
        raise ModelFileError(f"model file larger than {MAX_FILE_BYTES} bytes")
    if isinstance(text, bytes):
        try:
            text = text.decode("utf-8")
        except UnicodeDecodeError as exc:
            raise ModelFileError(f"not UTF-8 text: {exc}") from None
    # Cheap pre-check against pathological nesting before the recursive parser runs.
    depth = 0
    for ch in text[:1_000_000] if len(text) < 1_000_000 else text:
        if ch in "[{":
            depth += 1
            if depth > MAX_DEPTH:
                raise ModelFileError(f"nesting deeper than {MAX_DEPTH} levels")
        elif ch in "]}":
            depth -= 1
    try:
        d = json.loads(text, object_pairs_hook=_no_duplicates, parse_constant=_no_constants)
    except json.JSONDecodeError as exc:
        raise ModelFileError(f"not valid JSON: {exc}") from None
    except RecursionError:
        raise ModelFileError(f"nesting deeper than {MAX_DEPTH} levels") from None
    _depth(d, MAX_DEPTH)
    return Model.from_dict(d)


def load(path) -> Model:
    """Load a model file written by :func:`save`.

    Files are untrusted input: anything but a well-formed hystcomp model of the
    current schema raises :class:`~hystcomp.ModelFileError` (a ValueError) with
    the reason; a missing file raises FileNotFoundError (an OSError).
    """
    path = Path(path)
    size = path.stat().st_size  # FileNotFoundError for a missing file
    if size > MAX_FILE_BYTES:
        raise ModelFileError(
            f"{path}: model file is {size} bytes, more than the {MAX_FILE_BYTES} allowed"
        )
    try:
        return loads(path.read_bytes())
    except ModelFileError as exc:
        raise ModelFileError(f"{path}: {exc}") from None
