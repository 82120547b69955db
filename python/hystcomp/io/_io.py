"""Model files: JSON with a schema version and a kind, read as untrusted input,
written atomically."""

from __future__ import annotations

import json
import math
import os
import re
import tempfile
from pathlib import Path
from typing import Any

from .._errors import ModelFileError
from ._model import Model

MAX_FILE_BYTES = 64 * 1024 * 1024
"""Largest model file :func:`load` reads (64 MiB); larger files are refused unread."""

MAX_DEPTH = 32
"""Deepest JSON nesting :func:`load` accepts."""


def _new_file_mode() -> int:
    """The mode an ordinary write gives a new file: 0o666 less the umask."""
    try:
        with open("/proc/self/status") as f:  # Linux: read the umask without changing it
            for line in f:
                if line.startswith("Umask:"):
                    return 0o666 & ~int(line.split()[1], 8)
    except (OSError, ValueError):
        pass
    mask = os.umask(0o022)  # elsewhere: the classic read-and-restore
    os.umask(mask)
    return 0o666 & ~mask


def atomic_write(path, data: str | bytes) -> Path:
    """Write ``data`` to ``path`` through a temporary file in the same folder and
    an atomic rename, so an interrupted write never leaves a half-written file.

    Whatever interrupts it (an exception, a full disk, Ctrl-C), ``path`` holds
    either its old content or the new one, and the temporary file is removed
    (only a killed process can leave one: ``.NAME.*.tmp`` beside the target).
    The data is fsynced before the rename and the folder after it. The file gets
    the mode an ordinary write would give it (an existing file's mode, else
    0o666 less the umask), and a symbolic link is written through, not replaced.
    Returns ``path``.
    """
    given = Path(path)
    target = Path(os.path.realpath(given))
    folder = target.parent
    try:
        mode = target.stat().st_mode & 0o7777
    except FileNotFoundError:
        mode = _new_file_mode()
    if not folder.is_dir():
        raise FileNotFoundError(f"{given}: the folder {given.parent} does not exist")
    fd, tmp = tempfile.mkstemp(prefix=f".{target.name}.", suffix=".tmp", dir=folder)
    try:
        with os.fdopen(fd, "wb") as f:
            if hasattr(os, "fchmod"):  # not on Windows
                os.fchmod(f.fileno(), mode)
            f.write(data if isinstance(data, bytes) else data.encode("utf-8"))
            f.flush()
            os.fsync(f.fileno())
        os.replace(tmp, target)
    except BaseException:
        try:
            os.unlink(tmp)
        except FileNotFoundError:
            pass
        raise
    try:  # make the rename itself durable (POSIX; not possible everywhere)
        dfd = os.open(folder, os.O_RDONLY)
    except OSError:
        return given
    try:
        os.fsync(dfd)
    except OSError:
        pass
    finally:
        os.close(dfd)
    return given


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


def _finite_float(text: str) -> float:
    v = float(text)
    if math.isinf(v):  # 1e999 and the like: as non-finite as Infinity
        raise ModelFileError(
            f"number {text[:40]} is beyond float range (not allowed in a model file)"
        )
    return v


def _no_constants(name: str):
    raise ModelFileError(f"non-finite number {name} is not allowed in a model file")


MAX_STRUCTURES = 100_000
"""Most arrays, objects and keys (``[``, ``{`` and ``:`` together) a model file
may hold. The largest model (a 4096-level Preisach grid) needs about 4 100;
the limit stops files of millions of tiny containers, which the JSON parser
would turn into gigabytes of Python objects."""

_BRACKETS = re.compile(r"[\[\]{}]")
_STRING = re.compile(r'"(?:[^"\\]|\\.)*"')


def _precheck(text: str) -> None:
    """Refuse pathological structure before the parser builds anything: too many
    containers or keys, or nesting deeper than MAX_DEPTH.

    Strings are blanked first with the JSON string grammar, so the brackets
    left are exactly the structure of a valid document (an invalid one fails in
    the parser, whose recursion is guarded too). Regex scans only: no Python
    loop over characters.
    """
    bare = _STRING.sub('""', text) if '"' in text else text
    n = bare.count("[") + bare.count("{") + bare.count(":")
    if n > MAX_STRUCTURES:
        raise ModelFileError(
            f"more than {MAX_STRUCTURES} arrays, objects and keys ({n}); not a hystcomp model file"
        )
    depth = 0
    for m in _BRACKETS.finditer(bare):  # at most ~2 MAX_STRUCTURES matches
        if m.group() in "[{":
            depth += 1
            if depth > MAX_DEPTH:
                raise ModelFileError(f"nesting deeper than {MAX_DEPTH} levels")
        else:
            depth -= 1


def loads(text: str | bytes) -> Model:
    """Rebuild a model from the text of a model file (see :func:`load`)."""
    if isinstance(text, bytearray | memoryview):
        text = bytes(text)
    if not isinstance(text, str | bytes):
        raise ModelFileError(f"text: expected str or bytes, got {type(text).__name__}")
    # A str counts characters: a non-ASCII one may be up to 4 bytes each.
    size = len(text) if isinstance(text, bytes) or text.isascii() else len(text.encode())
    if size > MAX_FILE_BYTES:
        raise ModelFileError(f"model file larger than {MAX_FILE_BYTES} bytes ({size})")
    if isinstance(text, bytes):
        try:
            text = text.decode("utf-8")
        except UnicodeDecodeError as exc:
            raise ModelFileError(f"not UTF-8 text: {exc}") from None
    _precheck(text)
    try:
        d = json.loads(
            text,
            object_pairs_hook=_no_duplicates,
            parse_constant=_no_constants,
            parse_float=_finite_float,
        )
    except json.JSONDecodeError as exc:
        raise ModelFileError(f"not valid JSON: {exc}") from None
    except RecursionError:
        raise ModelFileError(f"nesting deeper than {MAX_DEPTH} levels") from None
    except ModelFileError:  # duplicated key, NaN/Infinity: raised by the hooks
        raise
    except ValueError as exc:  # e.g. an integer of more than 4300 digits
        raise ModelFileError(f"not a valid model file: {exc}") from None
    return Model.from_dict(d)


def load(path) -> Model:
    """Load a model file written by :func:`save`.

    Files are untrusted input: anything but a well-formed hystcomp model of the
    current schema raises :class:`~hystcomp.ModelFileError` (a ValueError) with
    the reason; a missing file raises FileNotFoundError (an OSError). At most
    :data:`MAX_FILE_BYTES` + 1 bytes are ever read, so a file that grows while
    it is read, a pipe or a device (``/dev/zero``) is refused, not slurped.
    """
    path = Path(path)
    size = path.stat().st_size  # FileNotFoundError for a missing file
    if size > MAX_FILE_BYTES:
        raise ModelFileError(
            f"{path}: model file is {size} bytes, more than the {MAX_FILE_BYTES} allowed"
        )
    with open(path, "rb") as f:
        data = f.read(MAX_FILE_BYTES + 1)
    if len(data) > MAX_FILE_BYTES:
        raise ModelFileError(f"{path}: model file is more than {MAX_FILE_BYTES} bytes")
    try:
        return loads(data)
    except ModelFileError as exc:
        raise ModelFileError(f"{path}: {exc}") from None
