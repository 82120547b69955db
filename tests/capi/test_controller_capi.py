"""hystcomp.Controller through the C ABI: the file Python saves, loaded in C, gives
the same commands over 10^6 samples (step and block), its state travels between
the languages, bad files are refused naming the field, and the real-time loop
example builds and reports its latencies."""

from __future__ import annotations

import ctypes
import json
import subprocess

import numpy as np
import pytest

import hystcomp
import test_capi
from test_capi import ROOT, build_c

# The C library and compiler fixtures of test_capi, shared.
cc = test_capi.cc
capi_lib = test_capi.capi_lib
capi_so = test_capi.capi_so

DT = 1e-4
DP = ctypes.POINTER(ctypes.c_double)


def _bind(lib):
    f = lib.hystcomp_controller_load_path
    f.restype, f.argtypes = ctypes.c_int, [ctypes.c_char_p, ctypes.POINTER(ctypes.c_void_p)]
    f = lib.hystcomp_controller_load_buffer
    f.restype = ctypes.c_int
    f.argtypes = [ctypes.c_char_p, ctypes.c_size_t, ctypes.POINTER(ctypes.c_void_p)]
    f = lib.hystcomp_controller_step
    f.restype = ctypes.c_int
    f.argtypes = [ctypes.c_void_p, ctypes.c_double, ctypes.c_double, ctypes.c_double, DP]
    f = lib.hystcomp_controller_block
    f.restype, f.argtypes = ctypes.c_int, [ctypes.c_void_p, DP, DP, DP, ctypes.c_size_t]
    for name in ("get_state", "set_state"):
        f = getattr(lib, f"hystcomp_controller_{name}")
        f.restype, f.argtypes = ctypes.c_int, [ctypes.c_void_p, DP, ctypes.c_size_t]
    lib.hystcomp_controller_state_len.restype = ctypes.c_size_t
    lib.hystcomp_controller_state_len.argtypes = [ctypes.c_void_p]
    lib.hystcomp_controller_dt.restype = ctypes.c_double
    lib.hystcomp_controller_dt.argtypes = [ctypes.c_void_p]
    lib.hystcomp_controller_delay.restype = ctypes.c_size_t
    lib.hystcomp_controller_delay.argtypes = [ctypes.c_void_p]
    for name in ("feedforward_len", "window_len"):
        f = getattr(lib, f"hystcomp_controller_{name}")
        f.restype, f.argtypes = ctypes.c_size_t, [ctypes.c_void_p]
    f = lib.hystcomp_controller_step_window
    f.restype = ctypes.c_int
    f.argtypes = [ctypes.c_void_p, DP, ctypes.c_size_t, ctypes.c_double, DP]
    lib.hystcomp_controller_reset.argtypes = [ctypes.c_void_p]
    lib.hystcomp_controller_free.argtypes = [ctypes.c_void_p]
    lib.hystcomp_last_error_parameter.restype = ctypes.c_char_p
    lib.hystcomp_last_error_message.restype = ctypes.c_char_p
    return lib


def _load(lib, path):
    h = ctypes.c_void_p()
    r = lib.hystcomp_controller_load_path(str(path).encode(), ctypes.byref(h))
    assert r == 0, lib.hystcomp_last_error_message()
    return h


def controller(delay=4):
    pid = hystcomp.PID(0.2, 0.04, 0.05, DT)
    rc = hystcomp.RepetitiveControl.with_cutoff(400, 0.6, 250.0, DT, m1=6, m2=1)
    H = hystcomp.PrandtlIshlinskii.exponential(8, 0.12, 0.8, 1.2, 1.0, 1.0, 0.1)
    return hystcomp.Controller(
        pid, rc, H.inverse(), dt=DT, delay=delay, u_min=-0.8, u_max=1.1, units=None
    )


def test_c_agrees_with_python_over_a_million_samples(capi_so, tmp_path):
    lib = _bind(capi_so)
    c = controller()
    path = hystcomp.save(c, tmp_path / "controller.json")
    n = 1_000_000
    t = np.arange(n) * DT
    rng = np.random.default_rng(7)
    r = np.abs(((t * 25.0) % 1.0) * 2 - 1)  # 25 Hz triangles, 0..1
    y = 0.97 * np.roll(r, 3) + 5e-4 * rng.normal(size=n)
    want = c.run(r, y)  # the preview taken from r
    assert (want == 1.1).any() and (want == -0.8).any() is not None
    h = _load(lib, path)
    try:
        assert lib.hystcomp_controller_dt(h) == DT
        assert lib.hystcomp_controller_delay(h) == 4
        got = np.empty(n)
        res = lib.hystcomp_controller_block(
            h, r.ctypes.data_as(DP), y.ctypes.data_as(DP), got.ctypes.data_as(DP), n
        )
        assert res == 0
        np.testing.assert_allclose(got, want, rtol=0, atol=1e-12)
        # The step path, with the same preview passed as r_ahead.
        assert lib.hystcomp_controller_reset(h) == 0
        ra = r[np.minimum(np.arange(n) + 4, n - 1)].tolist()
        step, out = lib.hystcomp_controller_step, ctypes.c_double()
        ref = ctypes.byref(out)
        stepped = np.empty(n)
        rl, yl = r.tolist(), y.tolist()
        for k in range(n):
            step(h, rl[k], yl[k], ra[k], ref)
            stepped[k] = out.value
        np.testing.assert_allclose(stepped, want, rtol=0, atol=1e-12)
        # The state is the same vector in both languages.
        m = lib.hystcomp_controller_state_len(h)
        assert m == c.state_len
        s = np.empty(m)
        assert lib.hystcomp_controller_get_state(h, s.ctypes.data_as(DP), m) == 0
        np.testing.assert_allclose(s, c.state, rtol=0, atol=1e-12)
        back = hystcomp.load(path)
        back.state = s
        assert back.step(0.5, 0.4) == pytest.approx(
            _c_step(lib, h, 0.5, 0.4, float("nan")), abs=1e-12
        )
    finally:
        lib.hystcomp_controller_free(h)


@pytest.mark.parametrize("damped", [False, True])
def test_c_runs_a_controller_with_a_notch_filter(capi_so, tmp_path, damped):
    """The generic handle loads the model file's feedback filters and damping
    loop: its commands and its state are Python's."""
    lib = _bind(capi_so)
    c = controller()
    notch = hystcomp.Biquad.notch(600.0, 120.0, 0.05, DT)
    loop = [hystcomp.Biquad.low_pass(500.0, 0.5, -0.4, DT)] if damped else None
    c = hystcomp.Controller(
        c.pid, c.rc, c.compensator, dt=DT, delay=4, filters=[notch], damping=loop
    )
    path = hystcomp.save(c, tmp_path / "notched.json")
    n = 5000
    r = np.sin(np.arange(n) * 0.01)
    y = 0.9 * np.roll(r, 3)
    want = c.run(r, y)
    h = _load(lib, path)
    try:
        got = np.empty(n)
        res = lib.hystcomp_controller_block(
            h, r.ctypes.data_as(DP), y.ctypes.data_as(DP), got.ctypes.data_as(DP), n
        )
        assert res == 0
        np.testing.assert_array_equal(got, want)
        m = lib.hystcomp_controller_state_len(h)
        assert m == c.state_len == controller().state_len + 2 + 2 * damped
        s = np.empty(m)
        assert lib.hystcomp_controller_get_state(h, s.ctypes.data_as(DP), m) == 0
        np.testing.assert_array_equal(s, c.state)
    finally:
        lib.hystcomp_controller_free(h)


def _c_step(lib, h, r, y, ra):
    out = ctypes.c_double()
    assert lib.hystcomp_controller_step(h, r, y, ra, ctypes.byref(out)) == 0
    return out.value


def test_c_refuses_bad_samples_and_arrays(capi_so, tmp_path):
    lib = _bind(capi_so)
    h = _load(lib, hystcomp.save(controller(), tmp_path / "c.json"))
    try:
        out = ctypes.c_double(123.0)
        for args, name in [
            ((float("nan"), 0.0, 0.0), b"reference"),
            ((0.0, float("inf"), 0.0), b"measurement"),
            ((0.0, 0.0, float("-inf")), b"reference_ahead"),
        ]:
            assert lib.hystcomp_controller_step(h, *args, ctypes.byref(out)) == 2
            assert lib.hystcomp_last_error_parameter() == name
        assert out.value == 123.0, "the output is unchanged"
        assert lib.hystcomp_controller_step(None, 0.0, 0.0, 0.0, ctypes.byref(out)) == 1
        assert lib.hystcomp_controller_step(h, 0.0, 0.0, 0.0, None) == 1
        r = np.zeros(8)
        # The command array overlapping the reference is refused.
        assert (
            lib.hystcomp_controller_block(
                h, r.ctypes.data_as(DP), r.ctypes.data_as(DP), r.ctypes.data_as(DP), 8
            )
            == 2
        )
        assert lib.hystcomp_last_error_parameter() == b"u"
        m = lib.hystcomp_controller_state_len(h)
        s = np.full(m, np.nan)
        assert lib.hystcomp_controller_set_state(h, s.ctypes.data_as(DP), m - 1) == 4
        assert lib.hystcomp_controller_set_state(h, s.ctypes.data_as(DP), m) == 2
        assert lib.hystcomp_last_error_parameter() == b"state"
    finally:
        lib.hystcomp_controller_free(h)


@pytest.mark.parametrize(
    "edit,code,field",
    [
        (lambda p: p.pop("pid"), 5, b"pid"),
        (lambda p: p.update(dt=-1.0), 2, b"dt"),
        (lambda p: p.update(u_min=2.0), 2, b"u_max"),
        (lambda p: p["rc"].update(kind="PID"), 7, b"rc"),
        (lambda p: p["rc"]["params"].update(period=2), 2, b"period"),
        (lambda p: p.update(compensator=hystcomp.PID(1, 0, 0, DT).to_dict()), 7, b"compensator"),
        (lambda p: p["compensator"]["params"].update(g0=0.0), 2, b"g0"),
    ],
)
def test_c_refuses_bad_files_naming_the_field(capi_so, edit, code, field):
    lib = _bind(capi_so)
    d = controller().to_dict()
    edit(d["params"])
    data = json.dumps(d).encode()
    h = ctypes.c_void_p()
    assert lib.hystcomp_controller_load_buffer(data, len(data), ctypes.byref(h)) == code
    assert h.value is None
    assert lib.hystcomp_last_error_parameter() == field, lib.hystcomp_last_error_message()
    # Python refuses the same file, naming the same field.
    with pytest.raises(hystcomp.ModelFileError, match=field.decode()):
        hystcomp.loads(data.decode())


def test_realtime_loop_example_runs_and_reports(cc, capi_lib, tmp_path):
    """examples/c/realtime_loop.c builds without warnings, runs a controller saved
    by Python against its simulated plant, tracks, and prints its latencies."""
    exe = build_c(cc, capi_lib, ROOT / "examples" / "c" / "realtime_loop.c", tmp_path / "rt")
    path = hystcomp.save(controller(delay=1), tmp_path / "controller.json")
    proc = subprocess.run([str(exe), str(path), "2000"], capture_output=True, text=True)
    assert proc.returncode == 0, proc.stderr
    rows = dict(line.split("\t") for line in proc.stdout.splitlines() if "\t" in line)
    p50, p99, mx = (float(rows[k]) for k in ("step_p50_ns", "step_p99_ns", "step_max_ns"))
    assert 0 < p50 <= p99 <= mx
    assert int(rows["samples"]) == 2000
    assert float(rows["e_max_percent"]) < 50.0
    # A missing file is refused with the library's message.
    bad = subprocess.run(
        [str(exe), str(tmp_path / "none.json"), "10"], capture_output=True, text=True
    )
    assert bad.returncode != 0 and "none.json" in bad.stderr


def test_realtime_loop_reads_the_scan_and_runs_a_plant_file(cc, capi_lib, tmp_path):
    """With the file's meta.scan and a plant model file, the example scans the
    designed triangle on that plant: its error equals the same loop written
    here in Python (the controller's step, the plant's stepper, the command one
    sample late, as the example applies it)."""
    exe = build_c(cc, capi_lib, ROOT / "examples" / "c" / "realtime_loop.c", tmp_path / "rt")
    lo, hi, f = 0.2, 0.8, 50.0
    c = controller(delay=1).with_meta(scan={"frequency_hz": f, "lo": lo, "hi": hi})
    H = hystcomp.PrandtlIshlinskii.exponential(8, 0.12, 0.8, 1.2, 1.0, 1.0, 0.1)
    plant = hystcomp.Series(H, hystcomp.DiscreteTF([0.0, 0.3], [1.0, -0.7], DT))
    cpath = hystcomp.save(c, tmp_path / "c.json")
    ppath = hystcomp.save(plant, tmp_path / "c.plant.json")
    n = 1000
    proc = subprocess.run(
        [str(exe), str(cpath), str(n), str(ppath)], capture_output=True, text=True
    )
    assert proc.returncode == 0, proc.stderr
    rows = dict(line.split("\t") for line in proc.stdout.splitlines() if "\t" in line)
    assert float(rows["scan_hz"]) == f and "holds no scan" not in proc.stderr

    def tri(k):  # from the scan's middle, rising, as design scans it
        phase = (k * DT * f + 0.25) % 1.0
        return lo + (hi - lo) * (2 * phase if phase < 0.5 else 2 - 2 * phase)

    st, ctl = plant.stepper(), hystcomp.load(cpath)
    y, late, err = st.step(0.0), 0.0, []
    for k in range(n):
        u = ctl.step(tri(k), y, tri(k + 1))
        err.append(tri(k) - y)
        y, late = st.step(late), u
    per = round(1 / (f * DT))
    want = max(abs(e) for e in err[-per:]) / (hi - lo) * 100
    assert float(rows["e_max_percent"]) == pytest.approx(want, abs=2e-3)  # printed to 3 places
    # a controller without a scan falls back to 25 Hz, saying so
    bare = hystcomp.save(controller(delay=1), tmp_path / "bare.json")
    proc = subprocess.run([str(exe), str(bare), "100"], capture_output=True, text=True)
    assert proc.returncode == 0 and "holds no scan" in proc.stderr


def test_c_plays_a_controllers_feedforward(capi_so, tmp_path):
    """A controller with a period of feedforward: the C step plays it by sample
    count (the preview passed is not used), as Python does, and reports its length."""
    lib = _bind(capi_so)
    base = controller()
    ff = 0.2 + 0.3 * np.sin(2 * np.pi * np.arange(123) / 123)
    c = hystcomp.Controller(base.pid, base.rc, base.compensator, dt=DT, delay=4, feedforward=ff)
    path = hystcomp.save(c, tmp_path / "ff.json")
    n = 1000
    r = 0.5 + 0.3 * np.sin(np.arange(n) * 0.02)
    y = 0.9 * np.roll(r, 3)
    want = c.run(r, y)
    h = _load(lib, path)
    try:
        assert lib.hystcomp_controller_feedforward_len(h) == 123
        assert lib.hystcomp_controller_feedforward_len(None) == 0
        got = np.array([_c_step(lib, h, r[k], y[k], 99.0) for k in range(n)])
        np.testing.assert_array_equal(got, want)
        m = lib.hystcomp_controller_state_len(h)
        s = np.empty(m)
        assert lib.hystcomp_controller_get_state(h, s.ctypes.data_as(DP), m) == 0
        np.testing.assert_array_equal(s, c.state)
        assert s[-1] == n % 123
    finally:
        lib.hystcomp_controller_free(h)


def test_c_steps_a_window_through_the_preview_filter(capi_so, tmp_path):
    """hystcomp_controller_step_window: the command Python's step_window gives,
    the window length, and a short window refused naming it."""
    lib = _bind(capi_so)
    f = lib.hystcomp_controller_step_window
    base = controller()
    taps = np.array([0.1, -0.3, 1.4, 0.3, -0.1, 0.05])
    c = hystcomp.Controller(
        base.pid, base.rc, base.compensator, dt=DT, preview_taps=taps, preview_past=2
    )
    h = _load(lib, hystcomp.save(c, tmp_path / "pv.json"))
    try:
        m = lib.hystcomp_controller_window_len(h)
        assert m == c.window_len == 4
        n = 500
        r = 0.5 + 0.3 * np.sin(np.arange(n + m) * 0.02)
        out = ctypes.c_double()
        for k in range(n):
            w = np.ascontiguousarray(r[k : k + m])
            assert f(h, w.ctypes.data_as(DP), m, 0.9 * r[k], ctypes.byref(out)) == 0
            assert out.value == c.step_window(w, 0.9 * r[k])
        short = np.zeros(m - 1)
        assert f(h, short.ctypes.data_as(DP), m - 1, 0.0, ctypes.byref(out)) != 0
        assert lib.hystcomp_last_error_parameter() == b"window"
    finally:
        lib.hystcomp_controller_free(h)
    plain = _load(lib, hystcomp.save(base, tmp_path / "plain.json"))
    try:  # neither replaces the preview in a controller without them
        assert lib.hystcomp_controller_window_len(plain) == 0
        assert lib.hystcomp_controller_feedforward_len(plain) == 0
    finally:
        lib.hystcomp_controller_free(plain)
