"""The C model-file loader against the Python one on the same hostile inputs,
through the shared library with ctypes: the corpus and the fuzz
mutants of tests/test_model_files.py. The C loader must never be more lenient:
whatever it loads, Python loads as the same kind; and it never crashes the
process or reports a caught panic.

Needs cargo (the library is built with ``cargo build --release -p
hystcomp-capi`` into ``$CARGO_TARGET_DIR``); skipped without it.
"""

from __future__ import annotations

import ctypes
import os
import shutil
import subprocess
from pathlib import Path

import pytest
from hypothesis import HealthCheck, given, settings

import hystcomp
from test_model_files import CORPUS, byte_mutants, tree_mutants

ROOT = Path(__file__).resolve().parents[1]
KINDS = {
    1: ("Play", "hystcomp_play_load_buffer", False),
    2: ("PrandtlIshlinskii", "hystcomp_pi_load_buffer", False),
    3: ("InversePlay", "hystcomp_pi_load_buffer", False),
    4: ("Preisach", "hystcomp_preisach_load_buffer", "hystcomp_preisach_free"),
    5: ("PreisachInverse", "hystcomp_preisach_load_buffer", "hystcomp_preisach_free"),
    6: ("DiscreteTF", "hystcomp_tf_load_buffer", "hystcomp_tf_free"),
    7: ("PID", "hystcomp_pid_load_buffer", False),
    8: ("RepetitiveControl", "hystcomp_rc_load_buffer", "hystcomp_rc_free"),
}
OK, PANIC = 0, 9


@pytest.fixture(scope="module")
def lib():
    if shutil.which("cargo") is None:
        pytest.skip("cargo not on PATH: the C library cannot be built")
    subprocess.run(
        ["cargo", "build", "--release", "-q", "-p", "hystcomp-capi"], cwd=ROOT, check=True
    )
    target = Path(os.environ.get("CARGO_TARGET_DIR", ROOT / "target"))
    so = target / "release" / "libhystcomp_capi.so"
    if not so.is_file():
        pytest.skip(f"no shared library at {so}")
    return ctypes.CDLL(str(so))


def c_outcome(lib, data: bytes) -> tuple[int, int, int | None]:
    """(kind query result, kind, result of that kind's loader or None)."""
    buf = ctypes.create_string_buffer(data, len(data))
    kind = ctypes.c_int(0)
    r = lib.hystcomp_model_kind_buffer(buf, ctypes.c_size_t(len(data)), ctypes.byref(kind))
    assert r != PANIC
    if r != OK or kind.value not in KINDS:
        return r, kind.value, None
    _, load, free = KINDS[kind.value]
    if free:
        handle = ctypes.c_void_p()
        res = getattr(lib, load)(buf, ctypes.c_size_t(len(data)), ctypes.byref(handle))
        getattr(lib, free)(handle)
    else:
        out = ctypes.create_string_buffer(1 << 16)  # larger than any params struct
        res = getattr(lib, load)(buf, ctypes.c_size_t(len(data)), out)
    assert res != PANIC
    return r, kind.value, res


def py_kind(data: bytes) -> str | None:
    try:
        return hystcomp.loads(data).kind
    except hystcomp.ModelFileError:
        return None


def check(lib, data: bytes) -> None:
    r, kind, res = c_outcome(lib, data)
    if res == OK:
        assert py_kind(data) == KINDS[kind][0], "the C loader accepted what Python refuses"


@pytest.mark.parametrize("path", sorted(CORPUS.glob("*.json")), ids=lambda p: p.name)
def test_corpus_agrees(lib, path):
    data = path.read_bytes()
    r, kind, res = c_outcome(lib, data)
    py = py_kind(data)
    if path.name.startswith("valid_") and py in {v[0] for v in KINDS.values()}:
        assert res == OK and KINDS[kind][0] == py, (r, kind, res)
    if not path.name.startswith("valid_"):
        assert res != OK
    check(lib, data)


DIFF = settings(
    max_examples=int(os.environ.get("HYSTCOMP_DIFF_EXAMPLES", "600")),
    deadline=None,
    suppress_health_check=list(HealthCheck),
)


@DIFF
@given(data=byte_mutants())
def test_byte_mutants_agree(lib, data):
    check(lib, data)


@DIFF
@given(text=tree_mutants())
def test_tree_mutants_agree(lib, text):
    check(lib, text.encode())
