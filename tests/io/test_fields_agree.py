"""A file's fields agree with each other, or it is refused, the same way in
Python and C: a controller's nested PID, RC, compensator and filters run at the
controller's sample time, and a meta block's ``dt`` and ``delay`` do not
contradict the params' own."""

from __future__ import annotations

import ctypes
import json
from pathlib import Path

import pytest

import hystcomp
from hystcomp import ModelFileError
from test_capi import capi_lib, capi_so, cc  # noqa: F401  (the fixtures)

CORPUS = Path(__file__).parents[1] / "corpus" / "model_files"


def _c_loads(lib, text: str) -> tuple[int, str, str]:
    """``(result, parameter, message)`` of loading the controller file ``text``
    in C."""
    data = text.encode()
    f = lib.hystcomp_controller_load_buffer
    f.restype = ctypes.c_int
    f.argtypes = [ctypes.c_char_p, ctypes.c_size_t, ctypes.POINTER(ctypes.c_void_p)]
    h = ctypes.c_void_p()
    r = f(data, len(data), ctypes.byref(h))
    if r == 0:
        lib.hystcomp_controller_free(h)
        return 0, "", ""
    lib.hystcomp_last_error_parameter.restype = ctypes.c_char_p
    lib.hystcomp_last_error_message.restype = ctypes.c_char_p
    return (
        r,
        lib.hystcomp_last_error_parameter().decode(),
        lib.hystcomp_last_error_message().decode(),
    )


def _controller(**changes) -> dict:
    doc = json.loads((CORPUS / "valid_controller_full.json").read_text())
    for path, value in changes.items():
        node = doc
        keys = path.split(".")
        for k in keys[:-1]:
            node = node[k]
        node[keys[-1]] = value
    return doc


CASES = {
    "nested PID dt": (_controller(**{"params.pid.params.dt": 1e-2}), "pid"),
    "nested RC dt": (_controller(**{"params.rc.params.dt": 2e-4}), "rc"),
    "meta dt of a controller": (
        {**_controller(), "meta": {"dt": 1e-3, "delay": 3}},
        "meta",
    ),
    "meta delay of a controller": ({**_controller(), "meta": {"delay": 5}}, "meta"),
    "a timed compensator": (
        _controller(
            **{
                "params.compensator": hystcomp.RatePrandtlIshlinskii(
                    [0.0, 0.3], [0.5, 0.2], 1.0, 1e-4, 1e-3, dt=1e-3
                ).to_dict()
            }
        ),
        "compensator",
    ),
    "a series compensator with a timed block": (
        _controller(
            **{
                "params.compensator": hystcomp.Series(
                    hystcomp.Creep([0.1], [0.2], 1.0, 1e-3), hystcomp.Affine(2.0, 0.5)
                ).to_dict()
            }
        ),
        "compensator",
    ),
    "a series compensator with a transfer function": (
        _controller(
            **{
                "params.compensator": hystcomp.Series(
                    hystcomp.Affine(2.0, 0.5), hystcomp.DiscreteTF([0.5], [1.0, -0.5], 2e-4)
                ).to_dict()
            }
        ),
        "compensator",
    ),
    "a filter": (
        _controller(
            **{"params.filters": [hystcomp.Biquad(1.0, 0.0, 0.0, 0.0, 0.0, 1e-3).to_dict()]}
        ),
        "filters",
    ),
}


@pytest.mark.parametrize("case", sorted(CASES))
def test_contradicting_fields_are_refused_in_python_and_c(case, capi_so):  # noqa: F811
    doc, field = CASES[case]
    text = json.dumps(doc)
    with pytest.raises(ModelFileError, match=field):
        hystcomp.loads(text)
    r, param, message = _c_loads(capi_so, text)
    assert r != 0, f"C loaded it: {case}"
    assert field in param or field in message, (param, message)


def test_agreeing_fields_load_in_both(capi_so):  # noqa: F811
    doc = {**_controller(), "meta": {"dt": 1e-4, "delay": 3}}
    text = json.dumps(doc)
    assert hystcomp.loads(text).delay == 3
    assert _c_loads(capi_so, text)[0] == 0
    timed = hystcomp.Series(
        hystcomp.Affine(2.0, 0.5), hystcomp.DiscreteTF([0.5], [1.0, -0.5], 1e-4)
    )
    text = json.dumps(_controller(**{"params.compensator": timed.to_dict()}))
    assert hystcomp.loads(text).compensator.to_dict() == timed.to_dict()
    assert _c_loads(capi_so, text)[0] == 0


def test_the_python_controller_refuses_a_series_at_another_sample_time():
    series = hystcomp.Series(hystcomp.Creep([0.1], [0.2], 1.0, 1e-3), hystcomp.Affine(2.0, 0.5))
    pid = hystcomp.PID(0.1, 0.1, 0.0, dt=1e-4)
    with pytest.raises(hystcomp.ParameterError, match="compensator"):
        hystcomp.Controller(pid, compensator=series, dt=1e-4)
    assert (
        hystcomp.Controller(
            hystcomp.PID(0.1, 0.1, 0.0, dt=1e-3), compensator=series, dt=1e-3
        ).compensator
        is series
    )
