"""The C ABI from C: build the library, compile examples/c/compensate.c with the
system C compiler, run it on models saved by Python and compare with Python;
and every model kind through the shared library (ctypes), against Python.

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
from hystcomp.io._model import CORE_KINDS, registry

ROOT = Path(__file__).resolve().parents[2]
INCLUDE = ROOT / "crates" / "hystcomp-capi" / "include"
EXAMPLE = ROOT / "examples" / "c" / "compensate.c"
CORPUS = ROOT / "tests" / "corpus" / "model_files"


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
        "shan_leang_n8",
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
    # A play has no inverse; a PID is not an operator at all.
    play = hystcomp.save(hystcomp.Play(0.2), tmp_path / "play.json")
    proc = run(compensate, play, [0.1], tmp_path)
    assert proc.returncode == 1
    assert "inverse of the Play model: HYSTCOMP_RESULT_NO_INVERSE (kind:" in proc.stderr
    pid = hystcomp.save(hystcomp.PID(1.0, 0.0, 0.0, dt=0.1), tmp_path / "pid.json")
    proc = run(compensate, pid, [0.1], tmp_path)
    assert proc.returncode == 1 and "HYSTCOMP_RESULT_WRONG_KIND" in proc.stderr
    # Garbage in the trajectory.
    good = hystcomp.save(hystcomp.PrandtlIshlinskii([0.1], [0.5]), tmp_path / "good.json")
    proc = subprocess.run(
        [str(compensate), str(good)], input="0.5\nabc\n", capture_output=True, text=True
    )
    assert proc.returncode == 1 and "line 2" in proc.stderr


def test_compensate_preisach_matches_python(compensate, tmp_path):
    """Any operator compensates through the generic handle: a Preisach model by
    its numerical inverse, a Preisach inverse by its forward model."""
    P = hystcomp.Preisach.gaussian(
        levels=24, u_min=-1.0, u_max=1.0, output_range=2.0, hysteresis_percent=12.0
    )
    v = P.simulate(trajectory(2000) * 0.5) * 0.9
    for model, want in ((P, P.inverse().simulate(v)), (P.inverse(), P.simulate(v))):
        proc = run(compensate, hystcomp.save(model, tmp_path / "p.json"), v, tmp_path)
        assert proc.returncode == 0, proc.stderr
        got = np.array([float(x) for x in proc.stdout.split()])
        np.testing.assert_array_equal(got, want)


@pytest.mark.parametrize("lang", ["c", "c++"])
def test_header_compiles_cleanly(cc, lang, tmp_path):
    compiler = cc if lang == "c" else (shutil.which("c++") or shutil.which("g++"))
    if compiler is None:
        pytest.skip("no C++ compiler found")
    src = tmp_path / ("h.c" if lang == "c" else "h.cpp")
    # Enum-typed values go to the int32_t enum arguments without a cast.
    src.write_text(
        '#include "hystcomp.h"\n'
        "int main(void) {\n"
        "    hystcomp_result r = HYSTCOMP_RESULT_OK;\n"
        "    hystcomp_preisach_density d = HYSTCOMP_PREISACH_DENSITY_RELAY;\n"
        "    hystcomp_preisach_initial i = HYSTCOMP_PREISACH_INITIAL_DEMAGNETIZED;\n"
        "    hystcomp_preisach *p = NULL;\n"
        "    const double w[1] = {1.0};\n"
        "    const char *name = hystcomp_result_name(r);\n"
        "    r = hystcomp_preisach_new(w, 1, -1.0, 1.0, d, i, &p);\n"
        "    r = hystcomp_preisach_new(w, 1, -1.0, 1.0, HYSTCOMP_PREISACH_DENSITY_CELL,\n"
        "                              HYSTCOMP_PREISACH_INITIAL_NEGATIVE, &p);\n"
        "    hystcomp_preisach_free(p);\n"
        "    return name[0] == 'H' && r == HYSTCOMP_RESULT_OK ? 0 : 1;\n"
        "}\n"
    )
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


# --- every model kind through the shared library (ctypes), against Python ----


@pytest.fixture(scope="session")
def capi_so(capi_lib):
    import ctypes

    so = capi_lib.with_suffix(".so")
    if sys.platform != "linux" or not so.is_file():
        pytest.skip("the ctypes checks load the Linux shared library")
    return ctypes.CDLL(str(so))


def _c_block(lib, fn, handle, x):
    import ctypes

    x = np.ascontiguousarray(x, dtype=np.float64)
    out = np.empty_like(x)
    dp = ctypes.POINTER(ctypes.c_double)
    f = getattr(lib, fn)
    f.restype = ctypes.c_int
    f.argtypes = [ctypes.c_void_p, dp, dp, ctypes.c_size_t]
    r = f(handle, x.ctypes.data_as(dp), out.ctypes.data_as(dp), x.size)
    assert r == 0, fn
    return out


def _c_load(lib, fn, path):
    import ctypes

    h = ctypes.c_void_p()
    f = getattr(lib, fn)
    f.restype = ctypes.c_int
    f.argtypes = [ctypes.c_char_p, ctypes.POINTER(ctypes.c_void_p)]
    r = f(str(path).encode(), ctypes.byref(h))
    if r != 0:
        lib.hystcomp_last_error_message.restype = ctypes.c_char_p
        raise AssertionError(f"{fn}: {r}: {lib.hystcomp_last_error_message().decode()}")
    return h


def test_c_preisach_and_inverse_match_python(capi_so, tmp_path):
    import ctypes

    lib = capi_so
    P = hystcomp.Preisach.gaussian(
        levels=24, u_min=-1.0, u_max=1.0, output_range=2.0, hysteresis_percent=12.0
    )
    path = hystcomp.save(P, tmp_path / "p.json")
    u = trajectory(3000) * 0.5
    h = _c_load(lib, "hystcomp_preisach_load_path", path)
    try:
        np.testing.assert_allclose(
            _c_block(lib, "hystcomp_preisach_block", h, u), P.simulate(u), rtol=0, atol=1e-12
        )
        inv = ctypes.c_void_p()
        lib.hystcomp_preisach_inverse_new.argtypes = [ctypes.c_void_p, ctypes.c_void_p]
        assert lib.hystcomp_preisach_inverse_new(h, ctypes.byref(inv)) == 0
        v = P.simulate(u) * 0.8
        got = _c_block(lib, "hystcomp_preisach_inverse_block", inv, v)
        np.testing.assert_allclose(got, P.inverse().simulate(v), rtol=0, atol=1e-12)
        lib.hystcomp_preisach_inverse_free.argtypes = [ctypes.c_void_p]
        lib.hystcomp_preisach_inverse_free(inv)
    finally:
        lib.hystcomp_preisach_free.argtypes = [ctypes.c_void_p]
        lib.hystcomp_preisach_free(h)
    # A PreisachInverse file loads its forward model.
    ipath = hystcomp.save(P.inverse(), tmp_path / "pi.json")
    h = _c_load(lib, "hystcomp_preisach_load_path", ipath)
    np.testing.assert_allclose(
        _c_block(lib, "hystcomp_preisach_block", h, u), P.simulate(u), rtol=0, atol=1e-12
    )
    lib.hystcomp_preisach_free(h)


def test_c_controllers_match_python(capi_so, tmp_path):
    import ctypes

    lib = capi_so
    rng = np.random.default_rng(3)
    e = rng.normal(size=2500)
    tf = hystcomp.DiscreteTF([0.0, 0.02, 0.01], [1.0, -1.6, 0.64], dt=1e-4)
    h = _c_load(lib, "hystcomp_tf_load_path", hystcomp.save(tf, tmp_path / "tf.json"))
    np.testing.assert_allclose(
        _c_block(lib, "hystcomp_tf_block", h, e), tf.simulate(e), rtol=0, atol=1e-12
    )
    lib.hystcomp_tf_free.argtypes = [ctypes.c_void_p]
    lib.hystcomp_tf_free(h)

    rc = hystcomp.RepetitiveControl(period=100, k_rc=0.5, q=(0.2, -0.8), m1=6, m2=3, dt=1e-4)
    h = _c_load(lib, "hystcomp_rc_load_path", hystcomp.save(rc, tmp_path / "rc.json"))
    np.testing.assert_allclose(
        _c_block(lib, "hystcomp_rc_block", h, e), rc.simulate(e), rtol=0, atol=1e-12
    )
    lib.hystcomp_rc_free.argtypes = [ctypes.c_void_p]
    lib.hystcomp_rc_free(h)

    class PidParams(ctypes.Structure):
        _fields_ = [(n, ctypes.c_double) for n in ("kp", "ki", "kd", "lo", "hi", "dt")]

    class PidState(ctypes.Structure):
        _fields_ = [("integral", ctypes.c_double), ("prev_error", ctypes.c_double)]

    for limits in (None, (-1.0, 1.5), (None, 0.5)):
        pid = hystcomp.PID(0.3, 0.05, 0.1, dt=1e-4, limits=limits)
        p, s = PidParams(), PidState()
        lib.hystcomp_pid_load_path.argtypes = [ctypes.c_char_p, ctypes.POINTER(PidParams)]
        path = hystcomp.save(pid, tmp_path / "pid.json")
        assert lib.hystcomp_pid_load_path(str(path).encode(), ctypes.byref(p)) == 0
        dp = ctypes.POINTER(ctypes.c_double)
        lib.hystcomp_pid_block.argtypes = [
            ctypes.POINTER(PidParams),
            ctypes.POINTER(PidState),
            dp,
            dp,
            ctypes.c_size_t,
        ]
        out = np.empty_like(e)
        assert (
            lib.hystcomp_pid_block(
                ctypes.byref(p),
                ctypes.byref(s),
                e.ctypes.data_as(dp),
                out.ctypes.data_as(dp),
                e.size,
            )
            == 0
        )
        np.testing.assert_allclose(out, pid.simulate(e), rtol=0, atol=1e-12)


def test_c_loader_reports_kinds(capi_so, tmp_path):
    """The kind a C query reports is the kind Python saved, by the name the
    library gives the number (the numbers are the core's, defined once)."""
    import ctypes

    lib = capi_so
    lib.hystcomp_model_kind_path.argtypes = [ctypes.c_char_p, ctypes.POINTER(ctypes.c_int)]
    lib.hystcomp_model_kind_name.restype = ctypes.c_char_p
    lib.hystcomp_model_kind_name.argtypes = [ctypes.c_uint32]
    models = [
        hystcomp.Play(0.1),
        hystcomp.PrandtlIshlinskii([0.1], [0.5]),
        hystcomp.InversePlay([0.1], [0.5]),
        hystcomp.Preisach.gaussian(
            levels=8, u_min=-1.0, u_max=1.0, output_range=1.0, hysteresis_percent=20.0
        ),
        hystcomp.DiscreteTF([1.0], [1.0, -0.5], dt=0.1),
        hystcomp.PID(1.0, 0.0, 0.0, dt=0.1),
        hystcomp.RepetitiveControl(period=10, k_rc=0.1, q=(0.5, 0.0)),
    ]
    models.append(models[3].inverse())
    seen = set()
    for i, m in enumerate(models):
        k = ctypes.c_int(-1)
        path = hystcomp.save(m, tmp_path / f"{i}.json")
        assert lib.hystcomp_model_kind_path(str(path).encode(), ctypes.byref(k)) == 0
        assert lib.hystcomp_model_kind_name(k.value).decode() == m.kind
        seen.add(k.value)
    assert len(seen) == len(models), "each kind has its own number"
    assert lib.hystcomp_model_kind_name(0) == b"" and lib.hystcomp_model_kind_name(999) == b""


def test_c_result_name_takes_any_integer(capi_so):
    """Any number gives a static name, "unknown result" for one that is no
    code (as a newer header's code reaches an older library). Run in a child
    process, so that a crash is a failure and not the end of the session."""
    script = f"""
import ctypes
lib = ctypes.CDLL({capi_so._name!r})
lib.hystcomp_result_name.restype = ctypes.c_char_p
lib.hystcomp_result_name.argtypes = [ctypes.c_int32]
for code in (0, 2, 9, 10, 11, 42, -1, -(2**31), 2**31 - 1):
    print(code, lib.hystcomp_result_name(code).decode())
"""
    proc = subprocess.run([sys.executable, "-c", script], capture_output=True, text=True)
    assert proc.returncode == 0, f"exit {proc.returncode}: {proc.stderr}"
    names = dict(line.split(" ", 1) for line in proc.stdout.splitlines())
    assert names == {
        "0": "HYSTCOMP_RESULT_OK",
        "2": "HYSTCOMP_RESULT_INVALID_PARAMETER",
        "9": "HYSTCOMP_RESULT_PANIC",
        **{k: "unknown result" for k in ("10", "11", "42", "-1", "-2147483648", "2147483647")},
    }


def test_c_preisach_new_refuses_unknown_enums(capi_so):
    """density and initial are range-checked: another number is
    INVALID_PARAMETER naming the argument, and the output is not written."""
    import ctypes

    lib = capi_so
    dp = ctypes.POINTER(ctypes.c_double)
    f = lib.hystcomp_preisach_new
    f.restype = ctypes.c_int
    f.argtypes = [dp, ctypes.c_size_t, ctypes.c_double, ctypes.c_double]
    f.argtypes += [ctypes.c_int32, ctypes.c_int32, ctypes.POINTER(ctypes.c_void_p)]
    lib.hystcomp_last_error_parameter.restype = ctypes.c_char_p
    lib.hystcomp_last_error_message.restype = ctypes.c_char_p
    lib.hystcomp_preisach_free.argtypes = [ctypes.c_void_p]
    w = np.tril(np.ones((4, 4))).ravel()
    wp = w.ctypes.data_as(dp)
    for density, initial, param in [
        (7, 0, "density"),
        (-1, 0, "density"),
        (0, 99, "initial"),
        (1, -5, "initial"),
        (7, 99, "density"),
    ]:
        out = ctypes.c_void_p(0x1234)
        r = f(wp, 4, -1.0, 1.0, density, initial, ctypes.byref(out))
        assert r == 2, (density, initial, r)  # HYSTCOMP_RESULT_INVALID_PARAMETER
        assert lib.hystcomp_last_error_parameter().decode() == param
        bad = density if param == "density" else initial
        assert str(bad) in lib.hystcomp_last_error_message().decode()
        assert out.value == 0x1234, "*out untouched"
    # The known values still work.
    out = ctypes.c_void_p()
    assert f(wp, 4, -1.0, 1.0, 1, 2, ctypes.byref(out)) == 0 and out.value
    lib.hystcomp_preisach_free(out)


class _Operator:
    """A generic C operator handle (hystcomp_operator_*) through ctypes."""

    def __init__(self, lib, handle):
        import ctypes

        self.lib, self.h = lib, handle
        dp = ctypes.POINTER(ctypes.c_double)
        lib.hystcomp_operator_block.argtypes = [ctypes.c_void_p, dp, dp, ctypes.c_size_t]
        lib.hystcomp_operator_step.argtypes = [ctypes.c_void_p, ctypes.c_double]
        lib.hystcomp_operator_step.restype = ctypes.c_double
        lib.hystcomp_operator_reset.argtypes = [ctypes.c_void_p]
        lib.hystcomp_operator_free.argtypes = [ctypes.c_void_p]
        lib.hystcomp_operator_kind.argtypes = [ctypes.c_void_p]
        lib.hystcomp_operator_inverse.argtypes = [ctypes.c_void_p, ctypes.c_void_p]
        lib.hystcomp_model_kind_name.restype = ctypes.c_char_p
        lib.hystcomp_model_kind_name.argtypes = [ctypes.c_uint32]

    @classmethod
    def load(cls, lib, path):
        return cls(lib, _c_load(lib, "hystcomp_operator_load_path", path))

    def kind(self) -> str:
        return self.lib.hystcomp_model_kind_name(self.lib.hystcomp_operator_kind(self.h)).decode()

    def block(self, x):
        assert self.lib.hystcomp_operator_reset(self.h) == 0
        return _c_block(self.lib, "hystcomp_operator_block", self.h, x)

    def steps(self, x):
        assert self.lib.hystcomp_operator_reset(self.h) == 0
        return np.array([self.lib.hystcomp_operator_step(self.h, float(v)) for v in x])

    def inverse(self):
        import ctypes

        h = ctypes.c_void_p()
        r = self.lib.hystcomp_operator_inverse(self.h, ctypes.byref(h))
        return _Operator(self.lib, h) if r == 0 else r

    def free(self):
        self.lib.hystcomp_operator_free(self.h)


def _drive(model, n=3000):
    """An input that exercises `model` within its range: Preisach models
    saturate at theirs, and a Preisach inverse takes the forward's outputs."""
    u = trajectory(n)
    if model.kind == "PreisachInverse":
        return model.forward.simulate(_drive(model.forward, n))
    if model.kind == "Preisach":
        mid, half = (model.u_min + model.u_max) / 2, (model.u_max - model.u_min) / 2
        return mid + 0.6 * half * u / np.abs(u).max()
    return u


# The operators the core runs (a Cascade is an operator that only Python builds).
OPERATOR_FILES = sorted(
    p
    for p in CORPUS.glob("valid_*.json")
    if isinstance(m := hystcomp.load(p), hystcomp.Operator) and m.kind in CORE_KINDS
)


def test_every_operator_kind_has_a_corpus_file():
    kinds = {hystcomp.load(p).kind for p in OPERATOR_FILES}
    operator = hystcomp.Operator
    operators = {k for k, c in registry().items() if issubclass(c, operator) and k in CORE_KINDS}
    assert "PreisachInverse" in operators  # the registry lists the core's operators
    assert kinds == operators


@pytest.mark.parametrize("path", OPERATOR_FILES, ids=lambda p: p.name)
def test_c_operator_matches_python(capi_so, path):
    """The generic handle runs every operator file as Python runs it, bit for
    bit, step by step and in blocks; its inverse is Python's inverse."""
    from hystcomp import NoInverseError

    model = hystcomp.load(path)
    op = _Operator.load(capi_so, path)
    try:
        assert op.kind() == model.kind
        u = _drive(model)
        want = model.simulate(u)
        np.testing.assert_array_equal(op.block(u), want)
        np.testing.assert_array_equal(op.steps(u[:500]), want[:500])
        inv = op.inverse()
        try:
            py_inv = model.inverse()
        except NoInverseError:
            assert inv == 3, "HYSTCOMP_RESULT_NO_INVERSE"
            return
        try:
            assert inv.kind() == py_inv.kind
            v = _drive(py_inv)
            np.testing.assert_array_equal(inv.block(v), py_inv.simulate(v))
        finally:
            inv.free()
    finally:
        op.free()


def test_c_operator_refuses_what_is_not_an_operator(capi_so, tmp_path):
    import ctypes

    lib = capi_so
    lib.hystcomp_last_error_parameter.restype = ctypes.c_char_p
    f = lib.hystcomp_operator_load_path
    f.argtypes = [ctypes.c_char_p, ctypes.POINTER(ctypes.c_void_p)]
    for p in sorted(CORPUS.glob("valid_*.json")):
        if p in OPERATOR_FILES or isinstance(hystcomp.load(p), hystcomp.MimoModel):
            continue  # multi-input models load too: tests/capi/test_mimo_capi.py
        h = ctypes.c_void_p()
        assert f(str(p).encode(), ctypes.byref(h)) == 7, p.name  # WRONG_KIND
        assert h.value is None and lib.hystcomp_last_error_parameter() == b"kind"


def test_bench_step_builds_and_reports(cc, capi_lib, tmp_path):
    """examples/c/bench_step.c (run by ``python benchmarks/suite.py``) builds without
    warnings and prints one line per step function, Preisach included."""
    exe = build_c(cc, capi_lib, ROOT / "examples" / "c" / "bench_step.c", tmp_path / "bench")
    model = hystcomp.save(
        hystcomp.Preisach.gaussian(
            levels=20, u_min=-2.5, u_max=2.5, output_range=1.0, hysteresis_percent=10.0
        ),
        tmp_path / "p.json",
    )
    proc = subprocess.run([str(exe), "20", "4", str(model)], capture_output=True, text=True)
    assert proc.returncode == 0, proc.stderr
    lines = proc.stdout.splitlines()
    assert lines[0].split("\t") == ["name", "median_ns", "p999_ns", "block_samples_per_s"]
    rows = {ln.split("\t")[0]: [float(x) for x in ln.split("\t")[1:]] for ln in lines[1:]}
    assert set(rows) >= {
        "play",
        "pi_n8",
        "pi_inverse_n8",
        "inverse_play_n8",
        "pid",
        "discrete_tf_order2",
        "repetitive_n1000",
        "preisach",
        "preisach_inverse",
        "controller_pid_rc_ip8",
    }
    for med, p999, blk in rows.values():
        assert 0 < med <= p999 and blk > 0


def test_c_loads_a_creep_file_as_a_linear_block(capi_so, tmp_path):
    """hystcomp_tf_load_path takes a Creep file (and its inverse's) as the one
    transfer function it is: the C handle's output is the sections' output."""
    import ctypes

    c = hystcomp.Creep([0.3, 3.0, 30.0], [0.01, 0.01, 0.01], 1.0, 0.01)
    rng = np.random.default_rng(9)
    u = np.cumsum(rng.normal(size=2500))
    capi_so.hystcomp_tf_free.argtypes = [ctypes.c_void_p]
    capi_so.hystcomp_tf_dt.restype = ctypes.c_double
    capi_so.hystcomp_tf_dt.argtypes = [ctypes.c_void_p]
    for m in (c, c.inverse()):
        h = _c_load(capi_so, "hystcomp_tf_load_path", hystcomp.save(m, tmp_path / "c.json", True))
        try:
            got = _c_block(capi_so, "hystcomp_tf_block", h, u)
            np.testing.assert_allclose(got, m.simulate(u), atol=1e-9 * np.abs(got).max())
            assert capi_so.hystcomp_tf_dt(h) == 0.01
        finally:
            capi_so.hystcomp_tf_free(h)
