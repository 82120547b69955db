"""Files hystcomp must not replace, and files it must not read.

- An output that is a character device, a FIFO or standard output is written
  into (a rename means nothing there); any other non-regular file (a folder, a
  socket) is refused, and neither is ever replaced by a regular file.
- A write-protected output (no write bit in its mode, root included) is refused,
  naming the file, unless ``force=True`` / ``--force``.
- A model file or recording that is a FIFO or a device is refused before
  ``open`` (which blocks on a FIFO); a recording over the size limit is refused
  unread.

Each case runs through the Python API and through ``python -m hystcomp``.
"""

from __future__ import annotations

import contextlib
import os
import socket
import stat
import subprocess
import sys
import threading

import numpy as np
import pytest

import hystcomp
from hystcomp.io import _recording

MODEL = hystcomp.Play(0.1)
OTHER = hystcomp.PrandtlIshlinskii.exponential(8, 0.1, 0.2, 0.3)
TIMEOUT = 60


def _cli(*args, **kw):
    return subprocess.run(
        [sys.executable, "-m", "hystcomp", *map(str, args)],
        capture_output=True,
        text=True,
        timeout=TIMEOUT,
        check=False,
        **kw,
    )


@pytest.fixture
def files(tmp_path):
    model = hystcomp.save(MODEL, tmp_path / "m.json")
    sig = tmp_path / "u.csv"
    u = np.sin(np.linspace(0, 4 * np.pi, 200))
    sig.write_text("u\n" + "\n".join(repr(float(x)) for x in u) + "\n")
    return model, sig, tmp_path


def _fake_null(path):
    """A character device with /dev/null's numbers (root only)."""
    try:
        os.mknod(path, 0o600 | stat.S_IFCHR, os.makedev(1, 3))
    except PermissionError:
        pytest.skip("mknod needs root (CI runs as root)")
    return path


@contextlib.contextmanager
def _fifo_reader(path):
    """A FIFO with a reader already attached, so a writer's open returns at once;
    yields a function returning what was written (b"" if no writer ever came)."""
    os.mkfifo(path)
    fd = os.open(path, os.O_RDONLY | os.O_NONBLOCK)
    try:

        def read():
            os.set_blocking(fd, True)
            chunks = []
            while chunk := os.read(fd, 1 << 16):
                chunks.append(chunk)
            return b"".join(chunks)

        yield read
    finally:
        os.close(fd)


@contextlib.contextmanager
def _unblocked(path):
    """If a reader hangs in open() on the FIFO ``path``, a writer comes after 2 s
    and leaves at once, so the reader sees an empty file instead of hanging."""
    stop = threading.Event()

    def writer():
        while not stop.wait(2.0):
            try:
                os.close(os.open(path, os.O_WRONLY | os.O_NONBLOCK))
            except OSError:
                pass  # no reader waiting (the loader did not open it)

    t = threading.Thread(target=writer, daemon=True)
    t.start()
    try:
        yield
    finally:
        stop.set()
        t.join()


# ------------------------------------------------ non-regular outputs: API
def test_save_into_a_fifo_streams_and_keeps_the_fifo(tmp_path):
    fifo = tmp_path / "out.fifo"
    with _fifo_reader(fifo) as read:
        hystcomp.save(OTHER, fifo)
        got = read()
    assert stat.S_ISFIFO(os.stat(fifo).st_mode), "the FIFO was replaced"
    assert hystcomp.loads(got) == OTHER


def test_save_into_a_character_device_keeps_the_device(tmp_path):
    dev = _fake_null(tmp_path / "fakenull")
    hystcomp.save(OTHER, dev)
    hystcomp.io.atomic_write(dev, b"x" * 100_000)
    st = os.stat(dev)
    assert stat.S_ISCHR(st.st_mode) and st.st_rdev == os.makedev(1, 3)
    assert [p.name for p in tmp_path.iterdir()] == ["fakenull"]  # no temporary file


def test_dev_null_is_written_into():
    """The real /dev/null, as any user: streamed into (never renamed over)."""
    before = os.stat("/dev/null")
    assert stat.S_ISCHR(before.st_mode)
    hystcomp.save(MODEL, "/dev/null")
    after = os.stat("/dev/null")
    assert stat.S_ISCHR(after.st_mode) and after.st_ino == before.st_ino


def test_a_folder_or_socket_is_never_replaced(tmp_path):
    folder = tmp_path / "dir"
    folder.mkdir()
    with pytest.raises(hystcomp.FileTypeError, match=r"dir: is a folder"):
        hystcomp.save(MODEL, folder)
    assert folder.is_dir()
    sock_path = tmp_path / "s.sock"
    with socket.socket(socket.AF_UNIX) as s:
        s.bind(str(sock_path))
        with pytest.raises(hystcomp.FileTypeError, match=r"s.sock: is a socket"):
            hystcomp.io.atomic_write(sock_path, "data")
        assert stat.S_ISSOCK(os.stat(sock_path).st_mode)
    assert isinstance(hystcomp.FileTypeError("x"), OSError)
    assert sorted(p.name for p in tmp_path.iterdir()) == ["dir", "s.sock"]


# ------------------------------------------------ non-regular outputs: CLI
def test_cli_output_into_a_fifo(files):
    model, sig, tmp = files
    fifo = tmp / "y.fifo"
    with _fifo_reader(fifo) as read:
        proc = _cli("simulate", model, sig, "-o", fifo)
        got = read().decode()
    assert proc.returncode == 0, proc.stderr
    assert stat.S_ISFIFO(os.stat(fifo).st_mode), "the FIFO was replaced"
    assert got.startswith("u,y\n") and len(got.splitlines()) == 201


def test_cli_output_into_a_fake_device(files):
    model, sig, tmp = files
    dev = _fake_null(tmp / "fakenull")
    proc = _cli("simulate", model, sig, "-o", dev)
    assert proc.returncode == 0, proc.stderr
    assert stat.S_ISCHR(os.stat(dev).st_mode), "the device was replaced"


def test_cli_output_to_dev_null_and_dev_stdout(files):
    model, sig, _ = files
    proc = _cli("simulate", model, sig, "-o", "/dev/null")
    assert proc.returncode == 0, proc.stderr
    assert stat.S_ISCHR(os.stat("/dev/null").st_mode)
    proc = _cli("simulate", model, sig, "-o", "/dev/stdout")  # stdout is a pipe here
    assert proc.returncode == 0, proc.stderr
    lines = proc.stdout.splitlines()
    assert lines[0] == "u,y" and len(lines) == 201
    pi = hystcomp.save(OTHER, files[2] / "pi.json")
    proc = _cli("compensate", pi, sig, "--json", "-o", "/dev/stdout")
    assert proc.returncode == 0, proc.stderr
    assert proc.stdout.startswith("reference,u,predicted\n")  # the CSV, then the JSON


def test_cli_refuses_a_folder_as_output(files):
    model, sig, tmp = files
    (tmp / "out").mkdir()
    proc = _cli("simulate", model, sig, "-o", tmp / "out")
    assert proc.returncode == 2
    assert "out: is a folder" in proc.stderr and len(proc.stderr.splitlines()) == 1
    assert (tmp / "out").is_dir()


# ------------------------------------------------ write-protected outputs
def test_save_refuses_a_write_protected_file(tmp_path):
    p = hystcomp.save(MODEL, tmp_path / "ro.json")
    os.chmod(p, 0o444)
    before = p.read_bytes()
    with pytest.raises(hystcomp.ReadOnlyFileError, match=r"ro\.json: the file is write-protected"):
        hystcomp.save(OTHER, p)
    with pytest.raises(PermissionError):  # also a PermissionError (an OSError)
        hystcomp.io.atomic_write(p, "text")
    assert p.read_bytes() == before
    assert sorted(x.name for x in tmp_path.iterdir()) == ["ro.json"]
    hystcomp.save(OTHER, p, force=True)
    assert hystcomp.load(p) == OTHER and stat.S_IMODE(p.stat().st_mode) == 0o444
    hystcomp.io.atomic_write(p, b"forced", force=True)
    assert p.read_bytes() == b"forced"


def test_a_link_to_a_write_protected_file_is_refused(tmp_path):
    target = hystcomp.save(MODEL, tmp_path / "target.json")
    os.chmod(target, 0o400)
    link = tmp_path / "link.json"
    link.symlink_to(target)
    with pytest.raises(hystcomp.ReadOnlyFileError, match="link.json"):
        hystcomp.save(OTHER, link)
    assert hystcomp.load(target) == MODEL
    hystcomp.save(OTHER, link, force=True)
    assert link.is_symlink() and hystcomp.load(target) == OTHER


def test_a_file_with_any_write_bit_is_replaced(tmp_path):
    p = hystcomp.save(MODEL, tmp_path / "g.json")
    os.chmod(p, 0o464)  # only the group may write: not write-protected
    hystcomp.save(OTHER, p)
    assert hystcomp.load(p) == OTHER and stat.S_IMODE(p.stat().st_mode) == 0o464


def test_cli_refuses_a_write_protected_output_and_force_replaces_it(files):
    model, sig, tmp = files
    before = model.read_bytes()
    os.chmod(model, 0o444)
    proc = _cli("simulate", model, sig, "-o", model)
    assert proc.returncode == 2
    assert f"{model}: the file is write-protected" in proc.stderr
    assert "--force" in proc.stderr and len(proc.stderr.splitlines()) == 1
    assert model.read_bytes() == before
    proc = _cli("simulate", model, sig, "-o", model, "--force")
    assert proc.returncode == 0, proc.stderr
    assert model.read_text().startswith("u,y\n") and stat.S_IMODE(model.stat().st_mode) == 0o444


def test_cli_fit_refuses_a_write_protected_model_before_fitting(files):
    _, _, tmp = files
    u = 2 * np.sin(np.linspace(0, 6 * np.pi, 600)) * np.linspace(1, 0.3, 600)
    rec = tmp / "rec.csv"
    rows = zip(u.tolist(), OTHER.simulate(u).tolist(), strict=True)
    rec.write_text("u,y\n" + "".join(f"{a!r},{b!r}\n" for a, b in rows))
    out = hystcomp.save(MODEL, tmp / "fitted.json")
    os.chmod(out, 0o444)
    proc = _cli("fit", rec, "--n", "3", "-o", out)
    assert proc.returncode == 2 and "fitted.json: the file is write-protected" in proc.stderr
    assert hystcomp.load(out) == MODEL
    proc = _cli("fit", rec, "--n", "3", "-o", out, "--force")
    assert proc.returncode == 0, proc.stderr
    assert isinstance(hystcomp.load(out), hystcomp.PrandtlIshlinskii)


def test_every_writing_command_takes_force():
    from hystcomp.cli import build_parser

    sub = next(a for a in build_parser()._actions if a.dest == "command")
    for name in ("demo", "simulate", "compensate", "ilc", "fit"):
        assert "--force" in sub.choices[name].format_help(), name
    assert "--force" not in sub.choices["rc"].format_help()


# ------------------------------------------------ inputs that are not files
@pytest.mark.parametrize(
    ("read", "name", "device_match"),
    [
        (hystcomp.load, "m.fifo", "is a character device"),
        (
            lambda p: hystcomp.load_recording(p, format="csv"),
            "rec.csv",
            "a recording is read from a regular",
        ),
    ],
    ids=["model", "recording"],
)
def test_a_fifo_or_device_input_is_refused_without_opening(tmp_path, read, name, device_match):
    fifo = tmp_path / name
    os.mkfifo(fifo)
    with _unblocked(fifo), pytest.raises(hystcomp.FileTypeError, match=rf"{name}: is a FIFO"):
        read(fifo)
    with pytest.raises(hystcomp.FileTypeError, match=device_match):
        read("/dev/zero")


def test_a_missing_recording_is_not_found(tmp_path):
    with pytest.raises(FileNotFoundError, match="no such recording"):
        hystcomp.load_recording(tmp_path / "missing.csv")


def test_cli_fifo_model_or_input_does_not_hang(files):
    model, sig, tmp = files
    fifo = tmp / "x.fifo"
    os.mkfifo(fifo)
    with _unblocked(fifo):
        for args in ((fifo, sig), (model, fifo)):
            proc = _cli("simulate", *args)
            assert proc.returncode == 2
            assert "x.fifo: is a FIFO (named pipe), not a regular file" in proc.stderr


# ------------------------------------------------ recording size
def test_recording_size_limit(tmp_path, monkeypatch):
    limit = _recording.MAX_RECORDING_BYTES
    assert limit == 256 * 2**20
    big = tmp_path / "big.csv"
    with open(big, "wb") as f:  # sparse: nothing is written, nothing may be read
        f.truncate(limit + 1)
    with pytest.raises(hystcomp.ParameterError, match=r"big\.csv is 268435457 bytes; .*268435456"):
        hystcomp.load_recording(big)
    proc = _cli("simulate", hystcomp.save(MODEL, tmp_path / "m.json"), big)
    assert proc.returncode == 2 and "at most 268435456 bytes (256 MiB)" in proc.stderr
    # a .npz file is limited by its arrays' uncompressed size too
    npz = tmp_path / "r.npz"
    np.savez_compressed(npz, u=np.zeros(10_000), y=np.zeros(10_000))
    monkeypatch.setattr(_recording, "MAX_RECORDING_BYTES", 50_000)
    with pytest.raises(hystcomp.ParameterError, match=r"r\.npz is \d+ bytes uncompressed"):
        hystcomp.load_recording(npz)
    # at the limit, a file loads
    ok = tmp_path / "ok.csv"
    ok.write_text("u,y\n" + "1,2\n" * 10)
    monkeypatch.setattr(_recording, "MAX_RECORDING_BYTES", ok.stat().st_size)
    assert len(hystcomp.load_recording(ok)) == 10
