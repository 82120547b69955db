"""The Rust suite, formatting and lints, run from pytest so that one command
(``pytest``) checks everything. Skipped (with the reason shown) only where cargo
is absent, e.g. when testing an installed wheel."""

from __future__ import annotations

import os
import shutil
import subprocess

import pytest

from conftest import REPO

needs_cargo = pytest.mark.skipif(shutil.which("cargo") is None, reason="cargo not on PATH")


def _run(*cmd: str, timeout: float = 1800) -> subprocess.CompletedProcess:
    env = dict(os.environ)
    env.setdefault("CARGO_TERM_COLOR", "never")
    return subprocess.run(
        cmd, cwd=REPO, env=env, capture_output=True, text=True, timeout=timeout, check=False
    )


def _check(proc: subprocess.CompletedProcess) -> None:
    assert proc.returncode == 0, (
        f"{' '.join(proc.args)} failed:\n{proc.stdout[-4000:]}\n{proc.stderr[-6000:]}"
    )


@needs_cargo
def test_cargo_test_workspace():
    _check(_run("cargo", "test", "--workspace", "--quiet"))


@needs_cargo
def test_cargo_fmt_clean():
    _check(_run("cargo", "fmt", "--all", "--check"))


@needs_cargo
def test_cargo_clippy_clean():
    _check(
        _run("cargo", "clippy", "--workspace", "--all-targets", "--quiet", "--", "-D", "warnings")
    )


@pytest.mark.skipif(
    shutil.which("ruff") is None, reason="ruff not installed (pip install '.[test]')"
)
def test_ruff_clean():
    _check(_run("ruff", "check", "python", "tests", "benchmarks"))
    _check(_run("ruff", "format", "--check", "python", "tests", "benchmarks"))
