"""The hand-written stub of the compiled core matches the built module.

``python -m mypy.stubtest hystcomp._core`` imports ``hystcomp._core`` and checks
``python/hystcomp/_core.pyi`` against it: every runtime name is in the stub and the
reverse, and each function's and constructor's parameters (PyO3 gives every
function and class a text signature) match by name, kind and default. Entries that
cannot be fixed go in ``tests/stubtest_allowlist.txt``, each with its reason.
Skipped only where mypy is not installed (``pip install '.[test]'`` brings it).
"""

from __future__ import annotations

import importlib.util
import os
import subprocess
import sys

import pytest

from conftest import REPO

ALLOWLIST = REPO / "tests" / "stubtest_allowlist.txt"


@pytest.mark.skipif(
    importlib.util.find_spec("mypy") is None, reason="mypy not installed (pip install '.[test]')"
)
def test_core_stub_matches_the_built_module(tmp_path):
    cmd = [sys.executable, "-m", "mypy.stubtest", "hystcomp._core", "--allowlist", str(ALLOWLIST)]
    env = dict(os.environ, MYPY_CACHE_DIR=str(tmp_path / "mypy_cache"))
    proc = subprocess.run(
        cmd, cwd=tmp_path, env=env, capture_output=True, text=True, timeout=600, check=False
    )
    assert proc.returncode == 0, (
        f"{' '.join(cmd[1:])} found differences between python/hystcomp/_core.pyi and "
        f"the built module (rebuild with `pip install -e .` after changing the Rust):\n"
        f"{proc.stdout[-12000:]}\n{proc.stderr[-4000:]}"
    )
