"""Every bad input raises a hystcomp exception that names the parameter."""

from __future__ import annotations

import json

import pytest
from hypothesis import given
from hypothesis import strategies as st

import hystcomp
from hystcomp import (
    HystcompError,
    InversePlay,
    ModelFileError,
    NoInverseError,
    ParameterError,
    Play,
    PrandtlIshlinskii,
)

try:
    from pyo3_runtime import PanicException
except ImportError:  # older PyO3 exposes it only through raised instances
    PanicException = None

GOOD = dict(thresholds=[0.1, 0.2], weights=[0.5, 0.5])


def _pi(**kw):
    return PrandtlIshlinskii(**{**GOOD, **kw})


@pytest.mark.parametrize(
    ("make", "name"),
    [
        (lambda: Play(-0.1), "r"),
        (lambda: Play(float("nan")), "r"),
        (lambda: Play(0.1, initial=float("inf")), "initial"),
        (lambda: _pi(thresholds=[0.2, 0.1]), "thresholds"),
        (lambda: _pi(thresholds=[-0.1, 0.2]), "thresholds"),
        (lambda: _pi(thresholds=[0.1, 0.1]), "thresholds"),
        (lambda: _pi(thresholds=[]), "thresholds"),
        (lambda: _pi(thresholds=[[0.1, 0.2]]), "thresholds"),
        (lambda: _pi(weights=[1.0]), "weights"),
        (lambda: _pi(weights=[1.0, float("nan")]), "weights"),
        (lambda: _pi(weights="ab"), "weights"),
        (lambda: _pi(k=float("nan")), "k"),
        (lambda: _pi(g0=0.0), "g0"),
        (lambda: _pi(g1=None), "g1"),
        (lambda: _pi(initial=[0.0]), "initial"),
        (lambda: PrandtlIshlinskii.exponential(0, 0.1, 1, 1), "n"),
        (lambda: PrandtlIshlinskii.exponential(8, -0.1, 1, 1), "rho"),
        (lambda: PrandtlIshlinskii.exponential(8, 0.1, 1, -1e5), "delta"),
        (lambda: InversePlay([0.1], [0.1, 0.2]), "weights"),
        (lambda: _pi().simulate([]), "u"),
        (lambda: _pi().simulate([[1.0, 2.0]]), "u"),
        (lambda: _pi().simulate([0.0, float("nan")]), "u"),
        (lambda: _pi().stepper().step(float("inf")), "x"),
        (lambda: _pi().describing_function(0.0), "A"),
    ],
)
def test_bad_parameters_name_themselves(make, name):
    with pytest.raises(ParameterError) as info:
        make()
    assert isinstance(info.value, ValueError)
    assert isinstance(info.value, HystcompError)
    assert str(info.value).startswith(name + ":"), str(info.value)


def test_inverse_that_does_not_exist():
    with pytest.raises(NoInverseError, match="slopes"):
        PrandtlIshlinskii([0.1, 0.5], [-1.5, 0.2], k=1.0).inverse()
    with pytest.raises(NoInverseError, match="slopes"):
        PrandtlIshlinskii([0.1], [1.0], k=0.0).inverse()
    with pytest.raises(NoInverseError, match="initial"):
        PrandtlIshlinskii([0.1], [1.0], initial=[0.05]).inverse()
    with pytest.raises(NoInverseError, match="dead band"):
        Play(0.1).inverse()
    assert issubclass(NoInverseError, ValueError)


def test_bad_state_is_refused():
    s = _pi().stepper()
    with pytest.raises(hystcomp.StateError, match="state"):
        s.state = [0.0]
    with pytest.raises(ParameterError, match="state"):
        s.state = [0.0, float("nan")]


def _write(tmp_path, text):
    p = tmp_path / "m.json"
    p.write_text(text)
    return p


def _good_dict():
    return _pi().to_dict()


@pytest.mark.parametrize(
    ("mutate", "match"),
    [
        (lambda d: d.pop("schema"), "missing field 'schema'"),
        (lambda d: d.update(schema=2), "schema"),
        (lambda d: d.update(schema="1"), "schema"),
        (lambda d: d.update(kind="Bogus"), "kind"),
        (lambda d: d.update(extra=1), "unknown top-level"),
        (lambda d: d["params"].update(colour="red"), "unknown key"),
        (lambda d: d["params"].pop("weights"), "missing field"),
        (lambda d: d["params"].update(weights=[1.0]), "weights"),
        (lambda d: d["params"].update(thresholds="x"), "thresholds"),
        (lambda d: d.update(params=[1, 2]), "params"),
    ],
)
def test_bad_model_files(tmp_path, mutate, match):
    d = _good_dict()
    mutate(d)
    with pytest.raises(ModelFileError, match=match):
        hystcomp.load(_write(tmp_path, json.dumps(d)))


@pytest.mark.parametrize(
    ("text", "match"),
    [
        ("not json at all", "not valid JSON"),
        ("", "not valid JSON"),
        ('{"schema": 1, "schema": 1, "kind": "Play", "params": {"r": 1}}', "duplicated key"),
        ('{"schema": 1, "kind": "Play", "params": {"r": NaN}}', "non-finite"),
        ('{"schema": 1, "kind": "Play", "params": {"r": Infinity}}', "non-finite"),
        ("[" * 10000 + "]" * 10000, "nesting"),
        ("[1, 2, 3]", "expected a dict"),
    ],
)
def test_malformed_model_text(tmp_path, text, match):
    with pytest.raises(ModelFileError, match=match):
        hystcomp.load(_write(tmp_path, text))


def test_missing_model_file_is_oserror(tmp_path):
    with pytest.raises(OSError):
        hystcomp.load(tmp_path / "nope.json")


def test_save_refuses_non_models(tmp_path):
    with pytest.raises(ModelFileError):
        hystcomp.save({"a": 1}, tmp_path / "x.json")
    assert not any(tmp_path.iterdir())  # nothing half-written left behind


junk = st.one_of(
    st.none(),
    st.booleans(),
    st.floats(allow_nan=True, allow_infinity=True),
    st.text(max_size=3),
    st.lists(st.floats(allow_nan=True, allow_infinity=True), max_size=4),
    st.lists(st.lists(st.floats(-1, 1), max_size=2), max_size=2),
)


@given(junk, junk, junk, junk, junk)
def test_no_panic_reaches_python(thr, w, k, g0, u):
    """Random junk through every constructor and simulate: only hystcomp errors."""
    for call in (
        lambda: PrandtlIshlinskii(thr, w, k=k if k is not None else 1.0, g0=g0 or 1.0),
        lambda: InversePlay(thr, w),
        lambda: Play(k),
        lambda: _pi().simulate(u),
        lambda: PrandtlIshlinskii.exponential(3, k, 1.0, g0 or 0.0),
        lambda: hystcomp.Model.from_dict(
            {"schema": 1, "kind": "PrandtlIshlinskii", "params": {"thresholds": thr, "weights": w}}
        ),
    ):
        try:
            call()
        except HystcompError:
            pass
        except BaseException as exc:  # noqa: BLE001 - anything else is a bug
            if PanicException is not None and isinstance(exc, PanicException):
                raise AssertionError("a Rust panic reached Python") from exc
            assert type(exc).__name__ != "PanicException", exc
            raise
