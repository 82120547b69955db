"""Rules that hold at every entry point (docs/reliability.md, "Inputs"), checked
over the tables of tests/entry_points.py:

- a signal that is not an array of plain real numbers (a masked array with
  masked elements, datetime64, timedelta64, booleans, complex) is refused with a
  ParameterError that says what it got, never converted silently; a masked array
  with nothing masked is its data;
- a count (an integer setting) is an int or a numpy integer: booleans, floats
  (even integral ones) and strings are refused with a ParameterError;
- a controller (in Python and through the C ABI) never returns NaN or
  infinity as a command, and a sample or block it refuses leaves its whole
  state as it was: it then runs as a twin that never saw it, bit for bit;
- files carry no invisible prefix that changes their meaning: a recording whose
  CSV header starts with a UTF-8 byte-order mark reads like one without, and a
  model file with one is refused with what to do (JSON carries none) in Python
  and in C alike.
"""

from __future__ import annotations

import numpy as np
import pytest
from hypothesis import given
from hypothesis import strategies as st

import hystcomp as hc
from entry_points import (
    CONTROLLER_ENTRY_POINTS,
    CORPUS,
    COUNT_ENTRY_POINTS,
    corpus_models,
    hostile_controllers,
    signal_entry_points,
)
from hystcomp import ParameterError
from test_capi import capi_lib, capi_so  # noqa: F401 (fixtures: the C ABI's library)

SIGNALS = signal_entry_points()
N = 64
GOOD = 0.5 * np.sin(np.linspace(0.0, 4.0 * np.pi, N))

NOT_REAL = {
    "masked": (np.ma.masked_array(GOOD, mask=np.arange(N) == 3), "masked"),
    "datetime64": (np.datetime64("2026-01-01") + np.arange(N), "datetime64"),
    "timedelta64": (np.arange(N).astype("timedelta64[ms]"), "timedelta64"),
    "bool": (GOOD > 0, "booleans"),
    "complex": (GOOD + 1j, "complex"),
}


def test_the_table_covers_every_kind_of_the_corpus():
    """Every valid corpus file (one per savable kind and variant) gives at least
    one signal entry point, so a new kind is checked as soon as it is saved."""
    ids = {i.split(":")[0] for i, _ in SIGNALS}
    files = {p.name for p in CORPUS.glob("valid_*.json")}
    covered = {f for f in files if f in ids}
    # Models without simulate (a PID, an RC alone) are covered by their classes' own
    # tests; every operator kind and the controller must be here.
    assert len(covered) >= len(files) - 4, sorted(files - covered)


@pytest.mark.parametrize("bad", sorted(NOT_REAL))
@pytest.mark.parametrize("entry", SIGNALS, ids=[i for i, _ in SIGNALS])
def test_signals_that_are_not_plain_real_numbers_are_refused(entry, bad):
    _, call = entry
    value, word = NOT_REAL[bad]
    with pytest.raises(ParameterError, match=word):
        call(value)


@pytest.mark.parametrize("entry", SIGNALS, ids=[i for i, _ in SIGNALS])
def test_a_masked_array_with_nothing_masked_is_its_data(entry):
    _, call = entry
    try:
        plain = call(GOOD.copy())
    except hc.HystcompError:
        pytest.skip("the entry point refuses this signal for its own reasons")
    masked = call(np.ma.masked_array(GOOD.copy(), mask=np.zeros(N, bool)))
    if isinstance(plain, np.ndarray):
        np.testing.assert_array_equal(np.asarray(masked), plain)
    else:  # a fit: the same model
        assert repr(getattr(masked, "model", masked)) == repr(getattr(plain, "model", plain))


BAD_COUNTS = [2.0, True, np.bool_(True), "2", 2.5]


@pytest.mark.parametrize("bad", BAD_COUNTS, ids=repr)
@pytest.mark.parametrize("entry", COUNT_ENTRY_POINTS, ids=[i for i, _ in COUNT_ENTRY_POINTS])
def test_counts_refuse_everything_but_integers(entry, bad):
    _, call = entry
    with pytest.raises(ParameterError):
        call(bad)


@pytest.mark.parametrize("entry", COUNT_ENTRY_POINTS, ids=[i for i, _ in COUNT_ENTRY_POINTS])
def test_counts_take_python_and_numpy_integers_alike(entry):
    _, call = entry
    a, b = call(2), call(np.int64(2))
    if a is not None:
        assert type(a) is type(b)
        if hasattr(a, "to_dict"):
            assert a.to_dict() == b.to_dict()
    hc.models.set_threads(hc._core.get_threads())


def test_a_csv_header_with_a_byte_order_mark_reads_as_without(tmp_path):
    text = "t,u,y\n" + "".join(f"{k * 1e-3},{np.sin(k)},{np.cos(k)}\n" for k in range(20))
    plain, bom = tmp_path / "plain.csv", tmp_path / "bom.csv"
    plain.write_text(text, encoding="utf-8")
    bom.write_text(text, encoding="utf-8-sig")
    assert bom.read_bytes()[:3] == b"\xef\xbb\xbf"
    a, b = hc.load_recording(plain), hc.load_recording(bom)
    np.testing.assert_array_equal(a.u, b.u)
    np.testing.assert_array_equal(a.y, b.y)
    assert a.dt == b.dt


def test_a_model_file_with_a_byte_order_mark_is_refused_with_what_to_do(tmp_path):
    path = tmp_path / "bom.json"
    for valid in sorted(CORPUS.glob("valid_*.json"))[:5]:
        path.write_bytes(b"\xef\xbb\xbf" + valid.read_bytes())
        with pytest.raises(hc.ModelFileError, match="byte-order mark.*without BOM"):
            hc.load(path)


def test_a_matlab_v73_file_is_refused_saying_so(tmp_path):
    # MATLAB v7.3 writes HDF5 after a 512-byte text header.
    path = tmp_path / "rec.mat"
    path.write_bytes(b"MATLAB 7.3 MAT-file".ljust(512, b" ") + b"\x89HDF\r\n\x1a\n" + bytes(64))
    with pytest.raises(ParameterError, match=r"v7\.3.*HDF5.*-v7"):
        hc.load_recording(path)


HUGE = [np.nan, np.inf, -np.inf, 1e308, -1e308, 1e300]
STEPPERS = [
    (name, m) for name, m in corpus_models().items() if callable(getattr(m, "stepper", None))
]


@pytest.mark.parametrize(("name", "model"), STEPPERS, ids=[n for n, _ in STEPPERS])
def test_a_refused_step_leaves_the_state_as_it_was(name, model):
    """No step returns NaN or infinity with success: a sample that is not finite,
    or whose output would not be, raises ParameterError naming ``x`` (``u`` for
    a multi-input model's vector), and the
    stepper then continues as if it had never come."""
    s = model.stepper()
    # a multi-input model steps vectors (named "u"): the same sample on every input
    mimo = isinstance(model, hc.MimoModel)
    signal = np.tile(GOOD[:, None], (1, model.inputs)) if mimo else GOOD
    sample = (lambda v: [v] * model.inputs) if mimo else (lambda v: v)
    s.simulate(signal[:20])
    before = np.array(s.state, copy=True)
    for bad in HUGE:
        try:
            y = s.step(sample(bad))
        except ParameterError as exc:
            assert str(exc).startswith("u:" if mimo else "x:"), exc
            np.testing.assert_array_equal(np.asarray(s.state), before)
            continue
        assert np.all(np.isfinite(y)), (name, bad, y)  # accepted: a finite answer
        s.state = before
    fresh = model.stepper()
    np.testing.assert_array_equal(s.simulate(signal[20:40]), fresh.simulate(signal[:40])[20:])


@pytest.mark.parametrize("entry", SIGNALS, ids=[i for i, _ in SIGNALS])
def test_no_simulate_returns_nan_or_infinity_with_success(entry):
    _, call = entry
    x = GOOD.copy()
    x[10] = 1e308
    try:
        out = call(x)
    except hc.HystcompError:
        return
    if isinstance(out, np.ndarray):
        assert np.isfinite(out).all()


HOSTILE_CONTROLLERS = hostile_controllers()
HOSTILE_VALUE = st.one_of(
    st.floats(-2.0, 2.0),
    st.floats(-2.0, 2.0),
    st.floats(-2.0, 2.0),
    st.sampled_from([np.nan, np.inf, -np.inf, 1e308, -1e308, 1.7e308, -1.7e308, 1e300]),
)
# Calls: a run of one block, or the same samples stepped one by one.
CALLS = st.lists(
    st.tuples(
        st.booleans(), st.lists(st.tuples(HOSTILE_VALUE, HOSTILE_VALUE), min_size=1, max_size=40)
    ),
    min_size=1,
    max_size=8,
)
REFUSAL_NAMES = {"reference", "measurement", "error", "filters", "rc", "compensator", "pid"}


@pytest.fixture(
    scope="module", params=CONTROLLER_ENTRY_POINTS, ids=[i for i, _ in CONTROLLER_ENTRY_POINTS]
)
def make_controller(request):
    name, make = request.param
    lib = request.getfixturevalue("capi_so") if name == "c" else None
    return lambda model: make(model, lib)


@pytest.mark.parametrize("name", sorted(HOSTILE_CONTROLLERS))
@given(calls=CALLS)
def test_a_controller_refuses_what_it_cannot_answer_and_keeps_its_state(
    make_controller, name, calls
):
    model = HOSTILE_CONTROLLERS[name]
    a, twin = make_controller(model), make_controller(model)
    for stepped, pairs in calls:
        r, y = (np.array(v) for v in zip(*pairs, strict=True))
        if stepped:
            got, want = [], []
            for rk, yk in pairs:
                try:
                    got.append(a.step(rk, yk))
                except ParameterError as exc:
                    assert str(exc).split(":")[0] in REFUSAL_NAMES, exc
                    np.testing.assert_array_equal(a.state, twin.state)
                    continue
                want.append(twin.step(rk, yk))
        else:
            try:
                got = list(a.run(r, y))
            except ParameterError as exc:
                assert str(exc).split(":")[0] in REFUSAL_NAMES, exc
                got = want = []
            else:
                want = list(twin.run(r, y))
        assert np.isfinite(got).all(), (name, got)
        np.testing.assert_array_equal(got, want)
        state = a.state
        np.testing.assert_array_equal(state, twin.state)
        assert np.isfinite(state).all()
        a.state = state  # what get_state returns, set_state takes
    # Back at rest it answers a plain sample as a fresh one does.
    a.reset()
    assert a.step(0.01, 0.0) == make_controller(model).step(0.01, 0.0)


@pytest.mark.parametrize("name", sorted(HOSTILE_CONTROLLERS))
def test_each_refusing_block_names_itself(make_controller, name):
    """The cases the rule was written for, named: a reference outside the
    compensator's range names it; r - y that overflows names the error."""
    c = make_controller(HOSTILE_CONTROLLERS[name])
    c.step(0.1, 0.0)
    before = c.state
    with pytest.raises(ParameterError) as exc:
        c.step(1e308, -1e308)
    assert str(exc.value).startswith("error:"), exc.value
    if name == "duhem_compensator":
        with pytest.raises(ParameterError, match="^compensator:.*input range"):
            c.step(5.0, 0.0)
    np.testing.assert_array_equal(c.state, before)
