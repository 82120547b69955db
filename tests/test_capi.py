"""The C ABI from C: build the library, compile examples/c/compensate.c with the
system C compiler, run it on models saved by Python and compare with Python.

Needs cargo (the library is built with ``cargo build --release -p hystcomp-capi``
into ``$CARGO_TARGET_DIR``, default ``<repo>/target``) and a C compiler (``$CC``,
``cc``, ``gcc`` or ``clang``); without a C compiler the tests are skipped.
"""

from __future__ import annotations

import os
import shutil
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

import hystcomp

ROOT = Path(__file__).resolve().parents[1]
INCLUDE = ROOT / "crates" / "hystcomp-capi" / "include"
EXAMPLE = ROOT / "examples" / "c" / "compensate.c"


def c_compiler() -> str | None:
    for cand in (os.environ.get("CC"), "cc", "gcc", "clang"):
        if cand and shutil.which(cand):
            return shutil.which(cand)
    return None


def target_dir() -> Path:
    return Path(os.environ.get("CARGO_TARGET_DIR", ROOT / "target"))


@pytest.fixture(scope="session")
def cc() -> str:
    path = c_compiler()
    if path is None:
        pytest.skip("no C compiler found ($CC, cc, gcc or clang): the C example cannot be built")
    return path


@pytest.fixture(scope="session")
def capi_lib() -> Path:
    """Build the static library once per session and return its path."""
    subprocess.run(
        ["cargo", "build", "--release", "-q", "-p", "hystcomp-capi"],
        cwd=ROOT,
        check=True,
    )
    lib = target_dir() / "release" / "libhystcomp_capi.a"
    assert lib.is_file(), f"cargo did not produce {lib}"
    return lib


def build_c(cc: str, lib: Path, source: Path, out: Path) -> Path:
    cmd = [
        cc,
        "-std=c99",
        "-O2",
        "-Wall",
        "-Wextra",
        "-Werror",
        f"-I{INCLUDE}",
        str(source),
        str(lib),
        "-lpthread",
        "-ldl",
        "-lm",
        "-o",
        str(out),
    ]
    proc = subprocess.run(cmd, capture_output=True, text=True)
    assert proc.returncode == 0, f"{' '.join(cmd)}\n{proc.stderr}"
    return out


@pytest.fixture(scope="session")
def compensate(cc, capi_lib, tmp_path_factory) -> Path:
    out = tmp_path_factory.mktemp("capi") / "compensate"
    return build_c(cc, capi_lib, EXAMPLE, out)


def trajectory(n: int = 4000) -> np.ndarray:
    t = np.linspace(0.0, 1.0, n)
    # A decaying, offset sine: every play switches, amplitudes shrink and grow.
    return 1.5 * np.sin(2 * np.pi * 7 * t) * (1.2 - t) + 0.3 * np.sin(2 * np.pi * 31 * t) + 0.2


def run(exe: Path, model: Path, v: np.ndarray, tmp_path: Path, via_stdin: bool = False):
    text = "# desired trajectory\n" + "\n".join(repr(float(x)) for x in v) + "\n"
    if via_stdin:
        return subprocess.run([str(exe), str(model)], input=text, capture_output=True, text=True)
    traj = tmp_path / "trajectory.txt"
    traj.write_text(text)
    return subprocess.run([str(exe), str(model), str(traj)], capture_output=True, text=True)


def seed_models():
    yield (
        "seed002_n8",
        hystcomp.PrandtlIshlinskii.exponential(
            n=8, rho=0.0919, lam=0.0211, delta=-6.2904, g0=0.7938, g1=0.0295
        ),
    )
    rng = np.random.default_rng(7)
    thr = np.concatenate([[0.0], np.cumsum(rng.uniform(0.05, 0.3, 4))])
    yield (
        "free_n5_negative_g0",
        hystcomp.PrandtlIshlinskii(
            thr, rng.uniform(0.05, 0.6, 5), k=0.7, g0=-1.3, g1=0.1, offset=-0.25
        ),
    )
    yield (
        "n32",
        hystcomp.PrandtlIshlinskii.exponential(
            n=32, rho=0.05, lam=0.3, delta=1.0, k=0.9, g0=1.1, g1=-0.05
        ),
    )


@pytest.mark.parametrize("name,model", list(seed_models()))
def test_compensate_matches_python(compensate, tmp_path, name, model):
    path = hystcomp.save(model, tmp_path / f"{name}.json")
    v = trajectory()
    proc = run(compensate, path, v, tmp_path)
    assert proc.returncode == 0, proc.stderr
    got = np.array([float(x) for x in proc.stdout.split()])
    want = model.inverse().simulate(v)
    assert got.shape == want.shape
    np.testing.assert_allclose(got, want, rtol=0, atol=1e-12)
    # And the compensation works: the model driven by it tracks v.
    np.testing.assert_allclose(model.simulate(got), v, rtol=0, atol=1e-9)


def test_compensate_reads_stdin_and_inverse_play(compensate, tmp_path):
    ip = hystcomp.InversePlay.exponential(n=8, rho=0.1, lam=0.2, delta=2.0, k=1.1, g0=0.9)
    path = hystcomp.save(ip, tmp_path / "ip.json")
    v = trajectory(1500)
    proc = run(compensate, path, v, tmp_path, via_stdin=True)
    assert proc.returncode == 0, proc.stderr
    got = np.array([float(x) for x in proc.stdout.split()])
    np.testing.assert_allclose(got, ip.inverse().simulate(v), rtol=0, atol=1e-12)


def test_compensate_reports_errors(compensate, tmp_path):
    # No exact inverse: the loading curve falls.
    bad = hystcomp.PrandtlIshlinskii([0.1, 0.2], [-1.5, 0.1], k=1.0)
    proc = run(compensate, hystcomp.save(bad, tmp_path / "bad.json"), [0.1], tmp_path)
    assert proc.returncode == 1
    assert "HYSTCOMP_RESULT_NO_INVERSE" in proc.stderr and "slopes" in proc.stderr
    # A duplicated key is refused, not silently resolved.
    dup = tmp_path / "dup.json"
    dup.write_text(
        '{"schema": 1, "kind": "PrandtlIshlinskii", "params": '
        '{"thresholds": [0.1], "weights": [1.0], "k": 1.0, "k": 2.0}}'
    )
    proc = run(compensate, dup, [0.1], tmp_path)
    assert proc.returncode == 1
    assert "HYSTCOMP_RESULT_PARSE_ERROR" in proc.stderr and "duplicated key" in proc.stderr
    # A Play model is the wrong kind for a P-I compensator.
    play = hystcomp.save(hystcomp.Play(0.2), tmp_path / "play.json")
    proc = run(compensate, play, [0.1], tmp_path)
    assert proc.returncode == 1 and "HYSTCOMP_RESULT_WRONG_KIND" in proc.stderr
    # Garbage in the trajectory.
    good = hystcomp.save(hystcomp.PrandtlIshlinskii([0.1], [0.5]), tmp_path / "good.json")
    proc = subprocess.run(
        [str(compensate), str(good)], input="0.5\nabc\n", capture_output=True, text=True
    )
    assert proc.returncode == 1 and "line 2" in proc.stderr


@pytest.mark.parametrize("lang", ["c", "c++"])
def test_header_compiles_cleanly(cc, lang, tmp_path):
    compiler = cc if lang == "c" else (shutil.which("c++") or shutil.which("g++"))
    if compiler is None:
        pytest.skip("no C++ compiler found")
    src = tmp_path / ("h.c" if lang == "c" else "h.cpp")
    src.write_text('#include "hystcomp.h"\nint main(void) { return HYSTCOMP_RESULT_OK; }\n')
    std = "-std=c99" if lang == "c" else "-std=c++11"
    proc = subprocess.run(
        [
            compiler,
            std,
            "-Wall",
            "-Wextra",
            "-pedantic",
            "-Werror",
            f"-I{INCLUDE}",
            "-fsyntax-only",
            str(src),
        ],
        capture_output=True,
        text=True,
    )
    assert proc.returncode == 0, proc.stderr


@pytest.mark.skipif(
    sys.platform != "linux" or shutil.which("valgrind") is None,
    reason="valgrind is only used on Linux when installed",
)
def test_compensate_is_clean_under_valgrind(compensate, tmp_path):
    model = hystcomp.PrandtlIshlinskii.exponential(n=8, rho=0.1, lam=0.2, delta=1.0)
    path = hystcomp.save(model, tmp_path / "m.json")
    traj = tmp_path / "t.txt"
    traj.write_text("\n".join(repr(float(x)) for x in trajectory(200)) + "\n")
    proc = subprocess.run(
        [
            "valgrind",
            "--error-exitcode=3",
            "--leak-check=full",
            "--errors-for-leak-kinds=definite",
            "-q",
            str(compensate),
            str(path),
            str(traj),
        ],
        capture_output=True,
        text=True,
    )
    assert proc.returncode == 0, proc.stderr
