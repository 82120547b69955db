"""Every file hystcomp writes goes through hystcomp.io.atomic_write:
an interrupted write — an exception at any step, a full disk, Ctrl-C, a killed
process — leaves the old file intact and (except for a kill) no temporary file.
"""

from __future__ import annotations

import errno
import os
import re
import signal
import stat
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pytest

import hystcomp
from conftest import REPO, load_script
from hystcomp._report import Report
from hystcomp.io import _io

PACKAGE = Path(hystcomp.__file__).parent
SCRIPTS = REPO / "benchmarks"
OLD = hystcomp.Play(0.1)
NEW = hystcomp.PrandtlIshlinskii.exponential(8, 0.1, 0.2, 0.3)


def _leftovers(folder: Path) -> list[str]:
    return sorted(p.name for p in folder.iterdir() if p.name.endswith(".tmp"))


# ------------------------------------------------------------ the source scan
WRITES = re.compile(
    r"""open\([^)]*["'][wax]b?\+?["']|\.write_text\(|\.write_bytes\(|savefig\(|np\.savetxt\(|"""
    r"""savemat\(|\.to_csv\(|json\.dump\(|pickle\.dump\(|np\.save\(|shutil\.copy"""
)
ALLOWED = {
    # (file, what): the one place that really opens files for writing, and the
    # kernel control file the soak script writes (not a data file).
    ("_io.py", 'os.fdopen(fd, "wb")'),
    ("soak.py", 'open("/proc/self/clear_refs", "w")'),
    # figures rendered into memory, then written with atomic_write
    ("_report.py", 'fig.savefig(buf, format="png"'),
    ("_plot.py", "fig.savefig(buf, format="),
    # a CSV rendered into memory, then written with atomic_write
    ("recording.py", "np.savetxt(text, "),
    # a sweep's table rendered into memory, then written with atomic_write
    ("_table.py", "atomic_write(path, df.to_csv(index=False))"),
}


def test_every_writer_in_the_package_goes_through_atomic_write():
    """A scan of python/hystcomp and the benchmark scripts for file-writing
    calls: each is atomic_write or one of the listed exceptions (which this file
    checks are themselves safe)."""
    found = []
    for src in sorted(PACKAGE.rglob("*.py")) + sorted(SCRIPTS.glob("*.py")):
        for no, line in enumerate(src.read_text().splitlines(), 1):
            if WRITES.search(line) and not line.lstrip().startswith("#"):
                found.append((src.name, no, line.strip()))
    unexplained = [
        f for f in found if not any(f[0] == name and what in f[2] for name, what in ALLOWED)
    ]
    assert not unexplained, f"writes that bypass atomic_write: {unexplained}"
    # and the writers that exist use it
    for name in ("_report.py", "cli.py", "identify/_common.py", "identify/_mimo.py"):
        assert "atomic_write" in (PACKAGE / name).read_text()
    for name in ("suite.py", "soak.py", "recording.py"):
        assert "atomic_write" in (SCRIPTS / name).read_text()


# ------------------------------------------------------------- interruptions
@pytest.fixture
def old_file(tmp_path):
    p = hystcomp.save(OLD, tmp_path / "model.json")
    return p, p.read_bytes()


def _fail_replace(*a, **k):
    raise OSError(errno.EXDEV, "simulated failure of the rename")


def _fail_fsync(fd):
    raise OSError(errno.EIO, "simulated I/O error at fsync")


@pytest.mark.parametrize(
    ("target", "fake", "exc"),
    [
        ("os.replace", _fail_replace, OSError),
        ("os.fsync", _fail_fsync, OSError),
    ],
    ids=["rename_fails", "fsync_fails"],
)
def test_failure_at_a_step_leaves_the_old_file(old_file, monkeypatch, target, fake, exc):
    path, before = old_file
    monkeypatch.setattr(target, fake)
    with pytest.raises(exc):
        hystcomp.save(NEW, path)
    monkeypatch.undo()
    assert path.read_bytes() == before
    assert hystcomp.load(path) == OLD
    assert _leftovers(path.parent) == []


class _HalfWriter:
    """A file whose write puts half the data down, then fails (disk full) or is
    interrupted (Ctrl-C)."""

    def __init__(self, f, exc):
        self._f, self._exc = f, exc

    def write(self, data):
        self._f.write(data[: len(data) // 2])
        self._f.flush()
        raise self._exc

    def __getattr__(self, name):
        return getattr(self._f, name)

    def __enter__(self):
        return self

    def __exit__(self, *a):
        self._f.close()


@pytest.mark.parametrize(
    "exc",
    [OSError(errno.ENOSPC, "No space left on device"), KeyboardInterrupt()],
    ids=["disk_full", "ctrl_c"],
)
def test_write_interrupted_midway_leaves_the_old_file(old_file, monkeypatch, exc):
    path, before = old_file
    real = os.fdopen
    monkeypatch.setattr(_io.os, "fdopen", lambda fd, *a, **k: _HalfWriter(real(fd, *a, **k), exc))
    with pytest.raises(type(exc)):
        hystcomp.save(NEW, path)
    monkeypatch.undo()
    assert path.read_bytes() == before
    assert _leftovers(path.parent) == []


def test_killed_writer_leaves_the_old_file(old_file):
    """A process killed (SIGKILL) in the middle of writing a large model: the
    target still loads as the old model; only a hidden temporary file remains."""
    path, before = old_file
    code = f"""
import os, sys, time
import numpy as np
import hystcomp
from hystcomp.io import _io
real = os.fdopen
class Slow:
    def __init__(self, f): self.f = f
    def write(self, data):
        self.f.write(data[: len(data) // 2]); self.f.flush()
        print("half", flush=True); time.sleep(60)
    def __getattr__(self, n): return getattr(self.f, n)
    def __enter__(self): return self
    def __exit__(self, *a): self.f.close()
_io.os.fdopen = lambda fd, *a, **k: Slow(real(fd, *a, **k))
big = hystcomp.PrandtlIshlinskii(np.arange(20000) * 1e-4, np.full(20000, 1e-3))
hystcomp.save(big, {str(path)!r})
"""
    with subprocess.Popen([sys.executable, "-c", code], stdout=subprocess.PIPE, text=True) as proc:
        try:
            assert proc.stdout.readline().strip() == "half"
            proc.send_signal(signal.SIGKILL)
            proc.wait(timeout=30)
        finally:
            if proc.poll() is None:
                proc.kill()
    assert path.read_bytes() == before
    assert hystcomp.load(path) == OLD
    left = _leftovers(path.parent)
    assert len(left) == 1 and left[0].startswith(".model.json.")  # hidden, never the target


def test_report_files_are_atomic(tmp_path, monkeypatch):
    rep = Report("t", tmp_path / "rep")
    rep.table(["a"], [[1.0]])
    rep.write()
    md = (tmp_path / "rep" / "report.md").read_bytes()
    rep.paragraph("more")
    monkeypatch.setattr("os.replace", _fail_replace)
    with pytest.raises(OSError):
        rep.write()
    monkeypatch.undo()
    assert (tmp_path / "rep" / "report.md").read_bytes() == md
    assert _leftovers(tmp_path / "rep") == []


def test_fit_plot_file_is_atomic(tmp_path, monkeypatch):
    """Fit.plot(path) renders in memory and writes through atomic_write: a failed
    rename leaves an existing figure untouched."""
    import matplotlib

    matplotlib.use("Agg", force=True)
    from hystcomp import identify

    u = 2 * np.sin(np.linspace(0, 6 * np.pi, 600)) * np.linspace(1, 0.3, 600)
    fit = identify.fit_pi(u, NEW.simulate(u), n=4)
    png = tmp_path / "fit.png"
    fit.plot(path=png)
    before = png.read_bytes()
    assert before[:8] == b"\x89PNG\r\n\x1a\n"
    monkeypatch.setattr("os.replace", _fail_replace)
    with pytest.raises(OSError):
        fit.plot(path=png)
    monkeypatch.undo()
    assert png.read_bytes() == before and _leftovers(tmp_path) == []


def test_soak_json_is_atomic(tmp_path, monkeypatch):
    reliability = load_script("benchmarks/soak.py")
    calls = []
    real = _io.atomic_write
    monkeypatch.setattr(reliability, "atomic_write", lambda p, d: calls.append(p) or real(p, d))
    monkeypatch.setattr(reliability, "cases", lambda *a: [])
    out = tmp_path / "rows.json"
    assert (
        reliability.main(
            [
                "--quiet",
                "--no-file",
                "--json",
                str(out),
                "--samples",
                "1e3",
                "--chunk",
                "1e3",
                "--check",
                "1e3",
            ]
        )
        == 0
    )
    assert calls == [str(out)] and out.read_text().strip() == "[]"


# ------------------------------------------------------------ what it writes
def test_modes_and_symlinks(tmp_path):
    """A new file gets 0o666 less the umask (mkstemp's 0o600 would hide it from
    other users); an existing file keeps its mode; a link is written through."""
    mask = os.umask(0o022)
    os.umask(mask)
    p = hystcomp.save(OLD, tmp_path / "a.json")
    assert stat.S_IMODE(p.stat().st_mode) == 0o666 & ~mask
    os.chmod(p, 0o640)
    hystcomp.save(NEW, p)
    assert stat.S_IMODE(p.stat().st_mode) == 0o640
    link = tmp_path / "link.json"
    link.symlink_to(p)
    hystcomp.save(OLD, link)
    assert link.is_symlink() and hystcomp.load(p) == OLD


def test_bytes_and_text_are_written_exactly(tmp_path):
    blob = bytes(range(256)) * 3
    _io.atomic_write(tmp_path / "b.bin", blob)
    assert (tmp_path / "b.bin").read_bytes() == blob
    _io.atomic_write(tmp_path / "t.txt", "é\nü\r\n")
    assert (tmp_path / "t.txt").read_bytes() == "é\nü\r\n".encode()
    assert _leftovers(tmp_path) == []


def test_concurrent_readers_never_see_a_partial_file(tmp_path):
    """A reader polling while a writer rewrites a model 50 times only ever
    loads a complete model (one of the two)."""
    import threading

    path = hystcomp.save(OLD, tmp_path / "m.json")
    big = hystcomp.PrandtlIshlinskii(np.arange(5000) * 1e-4, np.full(5000, 1e-3))
    stop = threading.Event()
    seen = set()

    def reader():
        while True:  # at least one load, however the threads are scheduled
            seen.add(type(hystcomp.load(path)).__name__)
            if stop.is_set():
                break

    t = threading.Thread(target=reader)
    t.start()
    try:
        for i in range(50):
            hystcomp.save(big if i % 2 == 0 else OLD, path)
            time.sleep(0.001)
    finally:
        stop.set()
        t.join()
    assert seen <= {"Play", "PrandtlIshlinskii"} and seen
