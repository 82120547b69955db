"""The Rust suite, formatting and lints, run from pytest so that one command
(``pytest``) checks everything. Skipped (with the reason shown) only where cargo
is absent, e.g. when testing an installed wheel."""

from __future__ import annotations

import os
import re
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


# The core without std (docs/development.md, "no_std"): with no feature it is
# `#![no_std]` and heap-free; `alloc` adds the heap types, still without std.
NO_STD = {
    "core": ("--no-default-features",),
    "alloc": ("--no-default-features", "--features", "alloc"),
}
# Modules whose unit tests must run in each feature set (heap-free code runs
# everywhere; the heap types only with `alloc`).
HEAP_FREE_TESTS = (
    "play::",
    "pid::",
    "prandtl_ishlinskii::view_tests::",
    "inverse_play::",
    "discrete_tf::fixed_tests::",
    "repetitive::ref_tests::",
    "papers::",
    "math::",
    "time_parallel::",
    "bouc_wen::",
    "duhem::",
    "monotone_root::",
)
ALLOC_TESTS = (
    "prandtl_ishlinskii::tests::",
    "discrete_tf::tests::",
    "repetitive::tests::",
    "closed_loop::",
    "controller::",
    "preisach::",
    "rate_prandtl_ishlinskii::",
    "mimo::",
)
# Normal (non-dev) dependencies the no_std builds may have: each is no_std
# itself in the configuration the core uses. A new one must be checked first.
NO_STD_DEPENDENCIES = {"hystcomp", "libm"}


def _core(subcommand: str, features: tuple[str, ...], *args: str) -> subprocess.CompletedProcess:
    """`cargo SUBCOMMAND -p hystcomp FEATURES ARGS`."""
    return _run("cargo", subcommand, "-p", "hystcomp", *features, *args)


@needs_cargo
@pytest.mark.parametrize("features", NO_STD.values(), ids=NO_STD.keys())
def test_core_builds_without_std(features):
    _check(_core("build", features, "--quiet"))


@needs_cargo
@pytest.mark.parametrize("features", NO_STD.values(), ids=NO_STD.keys())
def test_core_unit_tests_without_std(features):
    proc = _core("test", features, "--lib", "--quiet")
    _check(proc)
    passed = re.findall(r"test result: ok\. (\d+) passed; 0 failed", proc.stdout)
    assert passed and int(passed[0]) > 0, proc.stdout[-2000:]
    listing = _core("test", features, "--lib", "--quiet", "--", "--list")
    _check(listing)
    names = [line.split(": ")[0] for line in listing.stdout.splitlines() if line.endswith(": test")]
    with_alloc = "alloc" in features
    for prefix in HEAP_FREE_TESTS + ALLOC_TESTS:
        ran = any(name.startswith(prefix) for name in names)
        want = with_alloc or prefix in HEAP_FREE_TESTS
        assert ran == want, f"{prefix} tests {'missing' if want else 'present without alloc'}"


@needs_cargo
@pytest.mark.parametrize("features", NO_STD.values(), ids=NO_STD.keys())
def test_core_clippy_clean_without_std(features):
    _check(_core("clippy", features, "--all-targets", "--quiet", "--", "-D", "warnings"))


@needs_cargo
@pytest.mark.parametrize("features", NO_STD.values(), ids=NO_STD.keys())
def test_core_dependencies_without_std(features):
    """`#![no_std]` holds for the core itself; this keeps a dependency that
    needs std (which a host build would not notice) out of the no_std builds."""
    proc = _core("tree", features, "-e", "normal", "--prefix", "none", "--format", "{p}")
    _check(proc)
    crates = {line.split()[0] for line in proc.stdout.splitlines() if line.strip()}
    assert crates == NO_STD_DEPENDENCIES, crates
