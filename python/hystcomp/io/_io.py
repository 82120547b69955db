"""Model files: JSON with a schema version and a kind, read as untrusted input,
written atomically."""

from __future__ import annotations

import json
import os
import tempfile
from pathlib import Path

from .. import _core
from .._errors import ModelFileError
from ._model import Model

MAX_FILE_BYTES: int = _core.MODEL_MAX_BYTES
"""Largest model file :func:`load` reads (64 MiB, the core's limit); larger files
are refused unread."""

MAX_DEPTH: int = _core.MODEL_MAX_DEPTH
"""Deepest JSON nesting :func:`load` accepts (the core's limit)."""

MAX_STRUCTURES: int = _core.MODEL_MAX_STRUCTURES
"""Most arrays, objects and keys (``[``, ``{`` and ``:`` together) a model file
may hold (the core's limit). The largest model (a 4096-level Preisach grid) needs
about 4 100; the limit stops files of millions of tiny containers."""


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

    Parameters
    ----------
    path : str or pathlib.Path
        The file to write.
    data : str or bytes
        The content (a str is written as UTF-8).

    Returns
    -------
    pathlib.Path
        ``path``, as given.

    Raises
    ------
    FileNotFoundError
        The folder of ``path`` does not exist.
    OSError
        The write or the rename failed (the old content is kept).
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
    """Save a hystcomp model to a JSON file (atomically); returns the path.

    Parameters
    ----------
    obj : Model
        Any hystcomp model (an operator, a controller, a stage, ...).
    path : str or pathlib.Path
        The file to write (see :func:`atomic_write`).

    Returns
    -------
    pathlib.Path
        What :func:`atomic_write` returns.

    Raises
    ------
    ModelFileError
        ``obj`` is not a hystcomp model.
    """
    if not isinstance(obj, Model):
        raise ModelFileError(f"obj: expected a hystcomp model, got {type(obj).__name__}")
    text = json.dumps(obj.to_dict(), allow_nan=False, indent=1)
    return atomic_write(path, text + "\n")


def loads(text: str | bytes) -> Model:
    """Rebuild a model from the text of a model file (see :func:`load`).

    Parameters
    ----------
    text : str or bytes
        The file's content (UTF-8; a bytearray or memoryview is read as bytes).

    Returns
    -------
    Model
        The model, of the class its ``"kind"`` names.

    Raises
    ------
    ModelFileError
        Text over the size limit, not UTF-8, or not a well-formed hystcomp model
        of the current schema.
    """
    if isinstance(text, bytearray | memoryview):
        text = bytes(text)
    if not isinstance(text, str | bytes):
        raise ModelFileError(f"text: expected str or bytes, got {type(text).__name__}")
    # A str counts characters: a non-ASCII one may be up to 4 bytes each.
    size = len(text) if isinstance(text, bytes) or text.isascii() else len(text.encode())
    if size > MAX_FILE_BYTES:
        raise ModelFileError(f"model file larger than {MAX_FILE_BYTES} bytes ({size})")
    if isinstance(text, str):
        try:
            text = text.encode("utf-8")
        except UnicodeEncodeError as exc:  # lone surrogates
            raise ModelFileError(f"not UTF-8 text: {exc}") from None
    # The core reads it: limits, strict JSON, envelope, typed params (linear time).
    return Model.from_dict(_core.read_model(text))


def load(path) -> Model:
    """Load a model file written by :func:`save`.

    Files are untrusted input: anything but a well-formed hystcomp model of the
    current schema raises :class:`~hystcomp.ModelFileError` (a ValueError) with
    the reason; a missing file raises FileNotFoundError (an OSError). At most
    ``MAX_FILE_BYTES`` + 1 bytes (64 MiB, the core's limit) are ever read, so a
    file that grows while it is read, a pipe or a device (``/dev/zero``) is
    refused, not slurped.

    Parameters
    ----------
    path : str or pathlib.Path
        The model file.

    Returns
    -------
    Model
        As :func:`loads` returns it.

    Raises
    ------
    ModelFileError
        The file is too large or not a well-formed model (the message starts with
        the path).
    FileNotFoundError
        The file does not exist.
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
