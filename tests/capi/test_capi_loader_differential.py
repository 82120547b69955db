"""The C model-file loader against the Python one on the same hostile inputs,
through the shared library with ctypes: the corpus and the fuzz
mutants of tests/io/test_model_files.py. The C loader must never be more lenient:
whatever it loads, Python loads as the same kind (the generic operator loader
included: what it loads, Python loads as an operator); and it never crashes
the process or reports a caught panic. The kinds' numbers are the library's
(``hystcomp_model_kind_name``), never written here.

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

ROOT = Path(__file__).resolve().parents[2]
OPERATOR = ("hystcomp_operator_load_buffer", "hystcomp_operator_free")


def loader(name: str):
    """The kind's own loader, or the generic operator handle for a kind with none
    (every operator kind added since the handle)."""
    return LOADERS.get(name, OPERATOR)


# The struct or handle loader of each kind, by its name in model files, with the
# function that frees the handle (False: a caller-allocated struct); a kind with
# no loader of its own loads through the generic operator handle.
LOADERS = {
    "Play": ("hystcomp_play_load_buffer", False),
    "PrandtlIshlinskii": ("hystcomp_pi_load_buffer", False),
    "InversePlay": ("hystcomp_pi_load_buffer", False),
    "Preisach": ("hystcomp_preisach_load_buffer", "hystcomp_preisach_free"),
    "PreisachInverse": ("hystcomp_preisach_load_buffer", "hystcomp_preisach_free"),
    "DiscreteTF": ("hystcomp_tf_load_buffer", "hystcomp_tf_free"),
    "PID": ("hystcomp_pid_load_buffer", False),
    "RepetitiveControl": ("hystcomp_rc_load_buffer", "hystcomp_rc_free"),
    "Controller": ("hystcomp_controller_load_buffer", "hystcomp_controller_free"),
    "MimoController": ("hystcomp_controller_load_buffer", "hystcomp_controller_free"),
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
    lib = ctypes.CDLL(str(so))
    lib.hystcomp_model_kind_name.restype = ctypes.c_char_p
    lib.hystcomp_model_kind_name.argtypes = [ctypes.c_uint32]
    return lib


@pytest.fixture(scope="module")
def kinds(lib) -> dict[int, str]:
    """The library's kinds: number -> name (0, a kind it does not run, has none)."""
    names = {n: lib.hystcomp_model_kind_name(n).decode() for n in range(1, 256)}
    names = {n: name for n, name in names.items() if name}
    assert set(LOADERS) <= set(names.values()), "a loader here for a kind the library lacks"
    return names


def c_load(lib, loader, buf, n: int) -> int:
    load, free = loader
    if free:
        handle = ctypes.c_void_p()
        res = getattr(lib, load)(buf, ctypes.c_size_t(n), ctypes.byref(handle))
        assert (res == OK) == (handle.value is not None)
        getattr(lib, free)(handle)
    else:
        out = ctypes.create_string_buffer(1 << 16)  # larger than any params struct
        res = getattr(lib, load)(buf, ctypes.c_size_t(n), out)
    assert res != PANIC
    return res


def c_outcome(lib, kinds, data: bytes) -> tuple[int, str | None, int | None, int]:
    """(kind query result, kind name, result of that kind's loader or None,
    result of the generic operator loader)."""
    buf = ctypes.create_string_buffer(data, len(data))
    kind = ctypes.c_int(0)
    r = lib.hystcomp_model_kind_buffer(buf, ctypes.c_size_t(len(data)), ctypes.byref(kind))
    assert r != PANIC
    op = c_load(lib, OPERATOR, buf, len(data))
    name = kinds.get(kind.value) if r == OK else None
    if name is None:
        return r, None, None, op
    return r, name, c_load(lib, loader(name), buf, len(data)), op


def py_model(data: bytes):
    try:
        return hystcomp.loads(data)
    except hystcomp.ModelFileError:
        return None


def check(lib, kinds, data: bytes) -> None:
    r, name, res, op = c_outcome(lib, kinds, data)
    py = py_model(data)
    if res == OK:
        assert py is not None and py.kind == name, "the C loader accepted what Python refuses"
    if op == OK:  # the generic handle holds operators and multi-input models
        assert isinstance(py, hystcomp.Operator | hystcomp.MimoModel), (
            "the C operator loader accepted what Python does not load as an operator"
        )
        assert py.kind == name


@pytest.mark.parametrize("path", sorted(CORPUS.glob("*.json")), ids=lambda p: p.name)
def test_corpus_agrees(lib, kinds, path):
    data = path.read_bytes()
    r, name, res, op = c_outcome(lib, kinds, data)
    py = py_model(data)
    if path.name.startswith("valid_") and py.kind in kinds.values():
        assert res == OK and name == py.kind, (r, name, res)
        is_op = isinstance(py, hystcomp.Operator | hystcomp.MimoModel)
        assert (op == OK) == is_op, (name, op)
    if not path.name.startswith("valid_"):
        assert res != OK and op != OK
    check(lib, kinds, data)


DIFF = settings(
    max_examples=int(os.environ.get("HYSTCOMP_DIFF_EXAMPLES", "600")),
    deadline=None,
    suppress_health_check=list(HealthCheck),
)


@DIFF
@given(data=byte_mutants())
def test_byte_mutants_agree(lib, kinds, data):
    check(lib, kinds, data)


@DIFF
@given(text=tree_mutants())
def test_tree_mutants_agree(lib, kinds, text):
    check(lib, kinds, text.encode())
