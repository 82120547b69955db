"""The package's entry points, as tables that the tests of a class of inputs run
over (tests/project/test_entry_points.py), so that a rule is checked at every
entry point and a new feature joins the checks by adding a row here.

- :func:`signal_entry_points`: every call that takes a signal (an array of
  samples): ``simulate`` of every model kind of the corpus (so every kind the
  package saves, forward and inverse, whole and through a stepper), the
  controller's block run, the fits and the recording builder.
- :data:`COUNT_ENTRY_POINTS`: every call that takes a count (an integer
  setting): threads, delays, periods, orders, numbers of plays and levels.
- :func:`hostile_controllers` and :data:`CONTROLLER_ENTRY_POINTS`: the
  controllers whose every block can refuse a sample, and the ways a controller
  is stepped (the Python object, the C ABI's handle), each with ``step``,
  ``run``, ``state`` and ``reset``.
"""

from __future__ import annotations

import ctypes
import json
from collections.abc import Callable
from pathlib import Path

import numpy as np

import hystcomp as hc
from hystcomp import identify

CORPUS = Path(__file__).parent / "corpus" / "model_files"
DT = 1e-4


def corpus_models() -> dict[str, object]:
    """Every valid model file of the corpus, loaded (file name -> model)."""
    out = {}
    for path in sorted(CORPUS.glob("valid_*.json")):
        out[path.name] = hc.load(path)
    return out


def _run(controller, r, y):
    """A controller's block run from rest (it keeps its state between runs)."""
    controller.reset()
    return controller.run(r, y)


def _signal(n: int = 64) -> np.ndarray:
    """A small input inside every corpus model's range (+-0.5)."""
    return 0.5 * np.sin(np.linspace(0.0, 4.0 * np.pi, n))


def signal_entry_points() -> list[tuple[str, Callable[[object], object]]]:
    """``(id, call)``: ``call(u)`` passes the signal ``u`` to one entry point."""
    rows: list[tuple[str, Callable[[object], object]]] = []
    for name, model in corpus_models().items():
        if isinstance(model, hc.Controller):  # reference and measurement; its closed loop
            rows.append((f"{name}:run(r)", lambda r, m=model: _run(m, r, np.zeros(64))))
            rows.append((f"{name}:run(y)", lambda y, m=model: _run(m, np.zeros(64), y)))
            rows.append(
                (f"{name}:simulate(plant, r)", lambda r, m=model: m.simulate(_plant(m.dt), r))
            )
            continue
        if callable(getattr(model, "simulate", None)):
            rows.append((f"{name}:simulate", model.simulate))
        if callable(getattr(model, "stepper", None)):
            rows.append((f"{name}:stepper.simulate", lambda u, m=model: m.stepper().simulate(u)))
    x = _signal()
    rows += [
        ("identify.fit_pi(u)", lambda u: identify.fit_pi(u, x, 4)),
        ("identify.fit_pi(y)", lambda y: identify.fit_pi(x, y, 4)),
        ("identify.fit_dynamics(u)", lambda u: identify.fit_dynamics(u, x, DT, order=1)),
        ("identify.fit_rate_pi(u)", lambda u: identify.fit_rate_pi(u, x, DT, 4)),
        ("identify.fit_rate_pi(y)", lambda y: identify.fit_rate_pi(x, y, DT, 4)),
        ("io.Recording(u)", lambda u: hc.io.Recording(u, x, DT)),
        ("IterativeControl.run(v_d)", lambda v: hc.IterativeControl(0.5).run(lambda u: u, v, 2)),
        ("simulate_loop(reference)", lambda r: hc.simulate_loop(_plant(), r, _pid())),
        ("PID.simulate(e)", lambda e: hc.PID(1.0, 1.0, 0.0, DT).simulate(e)),
        ("RepetitiveControl.simulate(e)", lambda e: _rc().simulate(e)),
    ]
    return rows


def _plant(dt=DT):
    return hc.DiscreteTF([0.0, 0.5], [1.0, -0.5], dt)


def _pid():
    return hc.PID(0.1, 0.01, 0.0, DT)


def _rc():
    return hc.RepetitiveControl(12, 1.0, (1.0, 0.0), m1=2)


def _controller(delay):
    return hc.Controller(_pid(), dt=DT, delay=delay)


COUNT_ENTRY_POINTS: list[tuple[str, Callable[[object], object]]] = [
    ("models.set_threads(n)", hc.models.set_threads),
    ("Controller(delay=)", _controller),
    ("RepetitiveControl(period=)", lambda n: hc.RepetitiveControl(n, 0.1, (0.5, -0.5))),
    ("RepetitiveControl(m1=)", lambda n: hc.RepetitiveControl(100, 0.1, (0.5, -0.5), m1=n)),
    (
        "PrandtlIshlinskii.exponential(n=)",
        lambda n: hc.PrandtlIshlinskii.exponential(n, 0.1, 0.02, 6.0),
    ),
    ("identify.fit_pi(n=)", lambda n: identify.fit_pi(_signal(), _signal(), n)),
    ("identify.fit_rate_pi(n=)", lambda n: identify.fit_rate_pi(_signal(), _signal(), DT, n)),
    (
        "identify.fit_dynamics(order=)",
        lambda n: identify.fit_dynamics(_signal(), _signal(), DT, order=n),
    ),
    (
        "identify.fit_preisach(levels=)",
        lambda n: identify.fit_preisach(_signal(), _signal(), levels=n),
    ),
    ("stages.flexure(delay=)", lambda n: hc.stages.flexure(delay=n)),
    ("stages.decaying_sinusoid(cycles=)", lambda n: hc.stages.decaying_sinusoid(1.0, cycles=n)),
]


def roundtrip_json(model) -> dict:
    """The model's file content as a dict (for comparing two loads)."""
    return json.loads(json.dumps(model.to_dict()))


def hostile_controllers() -> dict[str, hc.Controller]:
    """Controllers with a block that refuses a sample of its own: every
    controller of the corpus, one whose compensator has an input range (the
    inverse of a Duhem model limited to ``[-1, 1]``), a PID with output limits,
    and an RC whose delay line is shorter than a block."""
    out = {n: m for n, m in corpus_models().items() if isinstance(m, hc.Controller)}
    duhem = hc.Duhem(2.0, [0.0, 1.0], [0.8], u_range=(-1.0, 1.0)).inverse()
    out["duhem_compensator"] = hc.Controller(
        hc.PID(1.0, 1.0, 0.0, dt=1e-3), compensator=duhem, dt=1e-3
    )
    limited = hc.PID(1.0, 1.0, 0.0, dt=1e-3, limits=(-1.0, 1.0))
    out["limited_pid"] = hc.Controller(limited, dt=1e-3)
    rc = hc.RepetitiveControl(12, 0.8, (1.0, 0.0), m1=2)
    out["short_rc"] = hc.Controller(_pid(), rc, dt=DT, delay=2, u_min=-3.0, u_max=3.0)
    return out


_DP = ctypes.POINTER(ctypes.c_double)


class CController:
    """A controller's model file loaded by the C ABI
    (``hystcomp_controller_load_buffer``), stepped through its handle, with the
    Python :class:`~hystcomp.Controller`'s ``step``, ``run``, ``state`` and
    ``reset``; a refused call raises the ParameterError that Python raises, with
    the last error's message and parameter."""

    def __init__(self, lib, model: hc.Controller):
        self.lib = lib
        for name, res, args in [
            ("load_buffer", ctypes.c_int, [ctypes.c_char_p, ctypes.c_size_t, ctypes.c_void_p]),
            ("step", ctypes.c_int, [ctypes.c_void_p] + [ctypes.c_double] * 3 + [_DP]),
            ("block", ctypes.c_int, [ctypes.c_void_p, _DP, _DP, _DP, ctypes.c_size_t]),
            ("get_state", ctypes.c_int, [ctypes.c_void_p, _DP, ctypes.c_size_t]),
            ("set_state", ctypes.c_int, [ctypes.c_void_p, _DP, ctypes.c_size_t]),
            ("state_len", ctypes.c_size_t, [ctypes.c_void_p]),
            ("reset", ctypes.c_int, [ctypes.c_void_p]),
            ("free", None, [ctypes.c_void_p]),
        ]:
            f = getattr(lib, f"hystcomp_controller_{name}")
            f.restype, f.argtypes = res, args
        lib.hystcomp_last_error_parameter.restype = ctypes.c_char_p
        lib.hystcomp_last_error_message.restype = ctypes.c_char_p
        text = json.dumps(model.to_dict()).encode()
        self.h = ctypes.c_void_p()
        self._check(lib.hystcomp_controller_load_buffer(text, len(text), ctypes.byref(self.h)))

    def _check(self, code: int) -> None:
        if code != 0:
            err = hc.ParameterError(self.lib.hystcomp_last_error_message().decode())
            err.parameter = self.lib.hystcomp_last_error_parameter().decode()
            err.code = code
            raise err

    def step(self, r: float, y: float) -> float:
        out = ctypes.c_double()
        self._check(self.lib.hystcomp_controller_step(self.h, r, y, np.nan, ctypes.byref(out)))
        return out.value

    def run(self, r, y) -> np.ndarray:
        r, y = (np.ascontiguousarray(v, dtype=float) for v in (r, y))
        u = np.empty_like(r)
        self._check(
            self.lib.hystcomp_controller_block(
                self.h, r.ctypes.data_as(_DP), y.ctypes.data_as(_DP), u.ctypes.data_as(_DP), r.size
            )
        )
        return u

    @property
    def state(self) -> np.ndarray:
        s = np.empty(self.lib.hystcomp_controller_state_len(self.h))
        self._check(self.lib.hystcomp_controller_get_state(self.h, s.ctypes.data_as(_DP), s.size))
        return s

    @state.setter
    def state(self, value) -> None:
        v = np.ascontiguousarray(value, dtype=float)
        self._check(self.lib.hystcomp_controller_set_state(self.h, v.ctypes.data_as(_DP), v.size))

    def reset(self) -> None:
        self._check(self.lib.hystcomp_controller_reset(self.h))

    def __del__(self):
        if getattr(self, "h", None):
            self.lib.hystcomp_controller_free(self.h)


CONTROLLER_ENTRY_POINTS: list[tuple[str, Callable[[hc.Controller, object], object]]] = [
    ("python", lambda model, lib: hc.Controller.from_dict(model.to_dict())),
    ("c", lambda model, lib: CController(lib, model)),
]
"""``(id, make)``: ``make(controller, capi_lib)`` is a fresh stepper of the
controller's model file at rest (``capi_lib``, the C ABI's shared library, is
used by the C row only)."""
