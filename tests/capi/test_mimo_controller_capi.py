"""hystcomp.control.MimoController through the C ABI: the file Python saves loads
through the one controller handle, hystcomp_controller_step_vec gives Python's
commands and state, the scalar functions refuse it naming "controller" (and a
single-axis controller steps on vectors of one), NULL and bad vectors are
refused by name; and examples/c/realtime_loop_mimo.c builds and tracks a scan
on a plant file as the same loop written in Python does."""

from __future__ import annotations

import ctypes
import subprocess

import numpy as np
import pytest

import hystcomp
import test_capi
from hystcomp.control import PID, Controller, MimoController
from hystcomp.models import Hammerstein, Play, PrandtlIshlinskii, StateSpace
from test_capi import ROOT, build_c

# The C library and compiler fixtures of test_capi, shared.
cc = test_capi.cc
capi_lib = test_capi.capi_lib
capi_so = test_capi.capi_so

DT = 1e-4
DP = ctypes.POINTER(ctypes.c_double)
INVALID, NULL, WRONG_KIND = 2, 1, 7


def _bind(lib):
    f = lib.hystcomp_controller_load_path
    f.restype, f.argtypes = ctypes.c_int, [ctypes.c_char_p, ctypes.POINTER(ctypes.c_void_p)]
    f = lib.hystcomp_controller_step_vec
    f.restype, f.argtypes = ctypes.c_int, [ctypes.c_void_p, DP, DP, DP, DP]
    f = lib.hystcomp_controller_step
    f.restype = ctypes.c_int
    f.argtypes = [ctypes.c_void_p, ctypes.c_double, ctypes.c_double, ctypes.c_double, DP]
    f = lib.hystcomp_controller_block
    f.restype, f.argtypes = ctypes.c_int, [ctypes.c_void_p, DP, DP, DP, ctypes.c_size_t]
    f = lib.hystcomp_controller_step_window
    f.restype = ctypes.c_int
    f.argtypes = [ctypes.c_void_p, DP, ctypes.c_size_t, ctypes.c_double, DP]
    f = lib.hystcomp_controller_rezero
    f.restype, f.argtypes = ctypes.c_int, [ctypes.c_void_p, ctypes.c_double]
    for name in ("get_state", "set_state"):
        f = getattr(lib, f"hystcomp_controller_{name}")
        f.restype, f.argtypes = ctypes.c_int, [ctypes.c_void_p, DP, ctypes.c_size_t]
    for name in ("state_len", "inputs", "outputs", "delay", "window_len", "feedforward_len"):
        f = getattr(lib, f"hystcomp_controller_{name}")
        f.restype, f.argtypes = ctypes.c_size_t, [ctypes.c_void_p]
    lib.hystcomp_controller_reset.argtypes = [ctypes.c_void_p]
    lib.hystcomp_controller_free.argtypes = [ctypes.c_void_p]
    lib.hystcomp_last_error_parameter.restype = ctypes.c_char_p
    lib.hystcomp_last_error_message.restype = ctypes.c_char_p
    return lib


def axes() -> list[Controller]:
    H = PrandtlIshlinskii([0.0, 0.05, 0.15], [0.6, 0.2, 0.1])
    return [
        Controller(PID(0.3, 0.05, 0.0, DT), None, H.inverse(), dt=DT, delay=2),
        Controller(PID(0.2, 0.04, 0.01, DT), dt=DT, delay=1, u_min=-2.0, u_max=2.0),
    ]


def _load(lib, path):
    h = ctypes.c_void_p()
    assert lib.hystcomp_controller_load_path(str(path).encode(), ctypes.byref(h)) == 0
    return h


def _ptr(a):
    return None if a is None else a.ctypes.data_as(DP)


def _step_vec(lib, h, r, y, ahead, m):
    u = np.full(m, 7.0)
    code = lib.hystcomp_controller_step_vec(h, _ptr(r), _ptr(y), _ptr(ahead), _ptr(u))
    return code, u


def test_c_steps_a_multi_axis_controller_as_python_does(capi_so, tmp_path):
    lib = _bind(capi_so)
    c = MimoController([[0.9, -0.2, 0.1], [0.3, 1.1, -0.4]], axes())  # p = 3, m = 2
    h = _load(lib, hystcomp.save(c, tmp_path / "mimo.json"))
    try:
        assert (lib.hystcomp_controller_inputs(h), lib.hystcomp_controller_outputs(h)) == (3, 2)
        assert lib.hystcomp_controller_delay(h) == 2  # the largest axis delay
        rng = np.random.default_rng(1)
        r = 0.5 + 0.3 * np.sin(np.arange(2000)[:, None] * [0.01, 0.02, 0.015])
        y = r + 0.02 * rng.standard_normal(r.shape)
        ahead = np.roll(r, -2, axis=0)
        for k in range(len(r)):
            a = ahead[k] if k % 2 else None  # with and without a preview
            code, u = _step_vec(lib, h, r[k], y[k], a, 2)
            assert code == 0, lib.hystcomp_last_error_message()
            np.testing.assert_array_equal(u, c.step(r[k], y[k], a))
        n = lib.hystcomp_controller_state_len(h)
        assert n == c.state_len
        s = np.empty(n)
        assert lib.hystcomp_controller_get_state(h, _ptr(s), n) == 0
        np.testing.assert_array_equal(s, c.state)
        # a state from Python restores in C
        c.reset()
        assert lib.hystcomp_controller_set_state(h, _ptr(c.state), n) == 0
        code, u = _step_vec(lib, h, r[0], y[0], None, 2)
        np.testing.assert_array_equal(u, c.step(r[0], y[0]))
    finally:
        lib.hystcomp_controller_free(h)


def test_c_refuses_misuse_and_bad_vectors_by_name(capi_so, tmp_path):
    lib = _bind(capi_so)
    c = MimoController(np.eye(2), axes())
    h = _load(lib, hystcomp.save(c, tmp_path / "mimo.json"))
    try:
        r, y = np.array([0.1, 0.2]), np.zeros(2)
        assert _step_vec(lib, h, r, y, None, 2)[0] == 0
        before = np.empty(c.state_len)
        assert lib.hystcomp_controller_get_state(h, _ptr(before), c.state_len) == 0

        def state():
            s = np.empty(c.state_len)
            assert lib.hystcomp_controller_get_state(h, _ptr(s), c.state_len) == 0
            return s

        out = ctypes.c_double(5.0)
        buf = np.zeros(4)
        for code in (
            lib.hystcomp_controller_step(h, 0.1, 0.0, float("nan"), ctypes.byref(out)),
            lib.hystcomp_controller_block(h, _ptr(buf), _ptr(buf), _ptr(np.zeros(4)), 4),
            lib.hystcomp_controller_step_window(h, _ptr(buf), 4, 0.0, ctypes.byref(out)),
            lib.hystcomp_controller_rezero(h, 0.0),
        ):
            assert code == INVALID
            assert lib.hystcomp_last_error_parameter() == b"controller"
        assert out.value == 5.0
        assert lib.hystcomp_controller_window_len(h) == 0
        assert lib.hystcomp_controller_feedforward_len(h) == 0
        nan = np.array([np.nan, 0.2])
        for args, code, name in [
            ((None, y, None), NULL, b"r"),
            ((r, None, None), NULL, b"y"),
            ((nan, y, None), INVALID, b"reference"),
            ((r, nan, None), INVALID, b"measurement"),
            ((r, y, nan), INVALID, b"reference_ahead"),
            ((np.array([1e308, 0.0]), np.array([-1e308, 0.0]), None), INVALID, b"error"),
        ]:
            got, u = _step_vec(lib, h, *args, 2)
            assert got == code and lib.hystcomp_last_error_parameter() == name
            assert (u == 7.0).all()
            np.testing.assert_array_equal(state(), before)
        assert lib.hystcomp_controller_step_vec(h, _ptr(r), _ptr(y), None, None) == NULL
        assert lib.hystcomp_last_error_parameter() == b"u"
        assert lib.hystcomp_controller_step_vec(None, _ptr(r), _ptr(y), None, _ptr(buf)) == NULL
        assert lib.hystcomp_last_error_parameter() == b"controller"
        # u overlapping r is refused
        both = np.array([0.1, 0.2])
        assert lib.hystcomp_controller_step_vec(h, _ptr(both), _ptr(y), None, _ptr(both)) == 2
        assert lib.hystcomp_last_error_parameter() == b"u"
        assert (lib.hystcomp_controller_inputs(None), lib.hystcomp_controller_outputs(None)) == (
            0,
            0,
        )
    finally:
        lib.hystcomp_controller_free(h)


def test_a_single_axis_controller_steps_on_vectors_of_one(capi_so, tmp_path):
    lib = _bind(capi_so)
    c = axes()[0]
    h = _load(lib, hystcomp.save(c, tmp_path / "one.json"))
    try:
        assert (lib.hystcomp_controller_inputs(h), lib.hystcomp_controller_outputs(h)) == (1, 1)
        for k in range(200):
            r, y = 0.5 + 0.3 * np.sin(0.02 * k), 0.5 + 0.3 * np.sin(0.02 * k - 0.1)
            ahead = 0.5 + 0.3 * np.sin(0.02 * (k + 2))
            code, u = _step_vec(lib, h, np.array([r]), np.array([y]), np.array([ahead]), 1)
            assert code == 0
            assert u[0] == c.step(r, y, ahead)
    finally:
        lib.hystcomp_controller_free(h)


def test_a_multi_axis_file_is_not_an_operator(capi_so, tmp_path):
    lib = capi_so
    f = lib.hystcomp_operator_load_path
    f.restype, f.argtypes = ctypes.c_int, [ctypes.c_char_p, ctypes.POINTER(ctypes.c_void_p)]
    path = hystcomp.save(MimoController(np.eye(2), axes()), tmp_path / "mimo.json")
    h = ctypes.c_void_p()
    assert lib.hystcomp_operator_load_path(str(path).encode(), ctypes.byref(h)) == WRONG_KIND
    assert h.value is None


def stage() -> Hammerstein:
    """A coupled two-axis stage with a play and a P-I actuator."""
    pi = PrandtlIshlinskii([0.0, 0.1, 0.3], [0.6, 0.2, 0.1])
    linear = StateSpace(
        [[0.8, 0.1], [-0.1, 0.85]],
        [[0.2, 0.05], [0.04, 0.15]],
        [[1.0, 0.2], [0.1, 1.0]],
        np.zeros((2, 2)),
        DT,
        delays=[0, 1],
    )
    return Hammerstein([Play(0.02), pi], linear)


def test_realtime_loop_mimo_tracks_as_the_loop_written_in_python(cc, capi_lib, tmp_path):
    """examples/c/realtime_loop_mimo.c builds without warnings, scans both axes on
    the plant file and prints per axis the last period's e_max, which equals the
    same loop written here in Python (the controller's vector step, the plant's
    stepper, the commands one sample late, as the example applies them)."""
    src = ROOT / "examples" / "c" / "realtime_loop_mimo.c"
    exe = build_c(cc, capi_lib, src, tmp_path / "rtm")
    G = stage()
    gain = G.linear.c @ np.linalg.solve(np.eye(2) - G.linear.a, G.linear.b)
    c = MimoController(np.linalg.pinv(gain), axes())
    cpath = hystcomp.save(c, tmp_path / "c.json")
    ppath = hystcomp.save(G, tmp_path / "plant.json")
    n, f = 1200, 50.0
    proc = subprocess.run(
        [str(exe), str(cpath), str(ppath), str(n), str(f)], capture_output=True, text=True
    )
    assert proc.returncode == 0, proc.stderr
    lines = [line.split("\t") for line in proc.stdout.splitlines()]
    rows = {v[0]: v[1] for v in lines if len(v) == 2}
    e_c = {int(v[1]): float(v[2]) for v in lines if v[0] == "e_max_percent"}
    assert int(rows["samples"]) == n and float(rows["scan_hz"]) == f
    assert 0 < float(rows["step_p50_ns"]) <= float(rows["step_max_ns"])

    lo, hi, p = 0.1, 0.9, 2

    def scan(k):  # output i: from its middle, rising, i / (2 p) of a period late
        phase = (k * DT * f + 0.25 - np.arange(p) / (2 * p) + 1.0) % 1.0
        return lo + (hi - lo) * np.where(phase < 0.5, 2 * phase, 2 - 2 * phase)

    st, ctl = G.stepper(), hystcomp.load(cpath)
    y, late, err = st.step(np.zeros(2)), np.zeros(2), []
    for k in range(n):
        u = ctl.step(scan(k), y, scan(k + 2))
        err.append(scan(k) - y)
        y, late = st.step(late), u
    per = round(1 / (f * DT))
    want = np.abs(np.array(err[-per:])).max(axis=0) / (hi - lo) * 100
    for i in range(p):
        assert e_c[i] == pytest.approx(want[i], abs=2e-4)  # printed to 4 places
    assert max(want) < 50.0  # it tracks
    # a plant of other shape is refused, saying so
    other = hystcomp.save(StateSpace([[0.5]], [[1.0]], [[1.0]], [[0.0]], DT), tmp_path / "o.json")
    bad = subprocess.run([str(exe), str(cpath), str(other), "10"], capture_output=True, text=True)
    assert bad.returncode == 1 and "inputs" in bad.stderr
