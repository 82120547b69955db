"""Model files: JSON with a schema version and a kind, read as untrusted input,
written atomically."""

from __future__ import annotations

import json
import os
import stat
import sys
import tempfile
from pathlib import Path

from .. import _core
from .._errors import FileTypeError, ModelFileError, ReadOnlyFileError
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


def _what(mode: int) -> str:
    """What a non-regular file is, for messages."""
    for test, name in (
        (stat.S_ISDIR, "a folder"),
        (stat.S_ISFIFO, "a FIFO (named pipe)"),
        (stat.S_ISCHR, "a character device"),
        (stat.S_ISBLK, "a block device"),
        (stat.S_ISSOCK, "a socket"),
    ):
        if test(mode):
            return name
    return "not a regular file"


def regular_file(path, what: str) -> os.stat_result:
    """``os.stat(path)`` of a file to read, refused unless it is a regular file (a
    FIFO would block ``open``, a device would be read without end)."""
    st = os.stat(path)  # FileNotFoundError for a missing file
    if not stat.S_ISREG(st.st_mode):
        raise FileTypeError(
            f"{path}: is {_what(st.st_mode)}, not a regular file; {what} is read "
            "from a regular file only"
        )
    return st


def _std_stream(st: os.stat_result) -> int | None:
    """The descriptor (1 or 2) of standard output or error when ``st`` is the file
    it writes to (``/dev/stdout``, ``/proc/self/fd/1``, or its very file)."""
    for fd in (1, 2):
        try:
            own = os.fstat(fd)
        except OSError:
            continue
        if (own.st_dev, own.st_ino) == (st.st_dev, st.st_ino):
            return fd
    return None


def check_target(path, force: bool = False) -> os.stat_result | None:
    """Refuse a write :func:`atomic_write` would refuse, before the work that
    produces the data.

    Parameters
    ----------
    path : str or os.PathLike
        The file to be written.
    force : bool, optional
        Whether a write-protected regular file may be replaced.

    Returns
    -------
    os.stat_result or None
        ``os.stat`` of the existing target (through a symbolic link), or
        ``None`` for a new file.

    Raises
    ------
    ReadOnlyFileError
        A write-protected regular file, without ``force``.
    FileTypeError
        A target that is neither a regular file nor a stream (a directory, a
        socket).
    """
    try:
        st = os.stat(path)
    except FileNotFoundError:
        return None  # a new file (or a dangling link: its target is created)
    mode = st.st_mode
    if _std_stream(st) is not None:
        return st  # standard output (or error), whatever it is: streamed into
    if stat.S_ISREG(mode):
        if mode & 0o222 == 0 and not force:
            raise ReadOnlyFileError(
                f"{path}: the file is write-protected (mode {stat.filemode(mode)}); "
                "not replaced (force=True or --force replaces it)"
            )
        return st
    if stat.S_ISCHR(mode) or stat.S_ISFIFO(mode):
        return st  # streamed into
    raise FileTypeError(
        f"{path}: is {_what(mode)}, not a regular file; hystcomp writes into a "
        "character device, a FIFO or standard output, and never replaces anything else"
    )


def _stream(path: Path, st: os.stat_result, data: bytes) -> None:
    """Write ``data`` into standard output, a character device or a FIFO (opened
    without creating or truncating anything; a FIFO waits for its reader)."""
    fd = _std_stream(st)
    own = fd is None
    if own:
        fd = os.open(path, os.O_WRONLY | getattr(os, "O_NOCTTY", 0))
    else:
        for f in (sys.stdout, sys.stderr):
            try:
                f.flush()  # what print() buffered goes first
            except (OSError, ValueError):
                pass
    try:
        if own:
            now = os.fstat(fd).st_mode
            if not (stat.S_ISCHR(now) or stat.S_ISFIFO(now)):  # swapped since the check
                raise FileTypeError(f"{path}: is no longer a character device or a FIFO")
        view = memoryview(data)
        while view:
            view = view[os.write(fd, view) :]
    finally:
        if own:
            os.close(fd)


def atomic_write(path, data: str | bytes, force: bool = False) -> Path:
    """Write ``data`` to ``path`` through a temporary file in the same folder and
    an atomic rename, so an interrupted write never leaves a half-written file.

    Whatever interrupts it (an exception, a full disk, Ctrl-C), ``path`` holds
    either its old content or the new one, and the temporary file is removed
    (only a killed process can leave one: ``.NAME.*.tmp`` beside the target).
    The data is fsynced before the rename and the folder after it. The file gets
    the mode an ordinary write would give it (an existing file's mode, else
    0o666 less the umask), and a symbolic link is written through, not replaced
    (the rules below then apply to its target).

    An existing file that is not a regular file is never replaced: a character
    device (``/dev/null``), a FIFO and standard output (``/dev/stdout``, whatever
    it is) are written into directly (a rename means nothing there); a folder, a
    block device or a socket is refused. A write-protected file (no write bit in
    its mode: checked from the mode bits, so root is refused too) is refused
    unless ``force`` is true.

    Parameters
    ----------
    path : str or pathlib.Path
        The file to write.
    data : str or bytes
        The content (a str is written as UTF-8).
    force : bool, optional
        Replace a write-protected file (default ``False``: refuse it).

    Returns
    -------
    pathlib.Path
        ``path``, as given.

    Raises
    ------
    ReadOnlyFileError
        ``path`` exists, is write-protected and ``force`` is false (a
        PermissionError; the file is untouched).
    FileTypeError
        ``path`` is a folder, a block device or a socket (an OSError; untouched).
    FileNotFoundError
        The folder of ``path`` does not exist.
    OSError
        The write or the rename failed (the old content is kept).
    """
    given = Path(path)
    payload = data if isinstance(data, bytes) else data.encode("utf-8")
    st = check_target(given, force)
    if st is not None and (not stat.S_ISREG(st.st_mode) or _std_stream(st) is not None):
        _stream(given, st, payload)
        return given
    target = Path(os.path.realpath(given))
    folder = target.parent
    mode = _new_file_mode() if st is None else st.st_mode & 0o7777
    if not folder.is_dir():
        raise FileNotFoundError(f"{given}: the folder {given.parent} does not exist")
    fd, tmp = tempfile.mkstemp(prefix=f".{target.name}.", suffix=".tmp", dir=folder)
    try:
        with os.fdopen(fd, "wb") as f:
            if hasattr(os, "fchmod"):  # not on Windows
                os.fchmod(f.fileno(), mode)
            f.write(payload)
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


def save(obj: Model, path, force: bool = False) -> Path:
    """Save a hystcomp model to a JSON file (atomically); returns the path.

    The file is written by :func:`atomic_write`, with its rules: a write-protected
    file is refused unless ``force`` is true, a character device or a FIFO is
    written into, and a folder, a block device or a socket is refused.

    Parameters
    ----------
    obj : Model
        Any hystcomp model (an operator, a controller, a stage, ...).
    path : str or pathlib.Path
        The file to write (see :func:`atomic_write`).
    force : bool, optional
        Replace a write-protected file (default ``False``: refuse it).

    Returns
    -------
    pathlib.Path
        What :func:`atomic_write` returns.

    Raises
    ------
    ModelFileError
        ``obj`` is not a hystcomp model.
    ReadOnlyFileError
        ``path`` is write-protected and ``force`` is false.
    FileTypeError
        ``path`` is a folder, a block device or a socket.
    """
    if not isinstance(obj, Model):
        raise ModelFileError(f"obj: expected a hystcomp model, got {type(obj).__name__}")
    text = json.dumps(obj.to_dict(), allow_nan=False, indent=1)
    return atomic_write(path, text + "\n", force=force)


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
    FileTypeError
        ``path`` is not a regular file (a FIFO, a device, a socket, a folder).
    FileNotFoundError
        The file does not exist.
    """
    path = Path(path)
    size = regular_file(path, "a model file").st_size  # FileNotFoundError if missing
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
