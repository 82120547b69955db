"""Model files are untrusted input: every malformed, truncated,
oversized or hostile file raises hystcomp.ModelFileError (a ValueError) and
nothing else; valid files survive save/load unchanged.

The corpus in tests/corpus/model_files is replayed file by file
(tests/corpus/generate.py rebuilds it; ``valid_*`` must load, everything else
must be refused). The fuzz harness at the bottom mutates the valid seeds at the
byte level and at the JSON level for a bounded number of examples.
"""

from __future__ import annotations

import inspect
import json
import os
from pathlib import Path

import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

import hystcomp
from hystcomp import HystcompError, Model, ModelFileError
from hystcomp.io._io import MAX_DEPTH, MAX_FILE_BYTES, MAX_STRUCTURES

CORPUS = Path(__file__).parents[1] / "corpus" / "model_files"
VALID = sorted(CORPUS.glob("valid_*.json"))
OTHERS = sorted(p for p in CORPUS.glob("*.json") if not p.name.startswith("valid_"))
SEED_TEXT = {p.name: p.read_bytes() for p in VALID}
SEED_DICT = {k: json.loads(v) for k, v in SEED_TEXT.items()}


def _panic(exc: BaseException) -> bool:
    return type(exc).__name__ == "PanicException"


def outcome(data: str | bytes) -> Model | None:
    """Load ``data``: the model, or None for a ModelFileError. Anything else fails
    the test (and a Rust panic is named as such)."""
    try:
        return hystcomp.loads(data)
    except ModelFileError as exc:
        assert isinstance(exc, ValueError)
        assert str(exc), "an empty error message"
        return None
    except BaseException as exc:
        if _panic(exc):
            raise AssertionError(f"a Rust panic reached Python: {exc}") from exc
        raise AssertionError(f"{type(exc).__name__} instead of ModelFileError: {exc}") from exc


def check_model(m: Model, tmp: Path) -> None:
    """A loaded model is a working one: it round-trips and (operators) simulates."""
    path = hystcomp.save(m, tmp / "again.json")
    again = hystcomp.load(path)
    assert again == m
    assert json.loads(path.read_text()) == m.to_dict()
    if isinstance(m, hystcomp.Cascade | hystcomp.DiscreteTF):
        y = m.simulate(np.ones(5))
        assert y.shape == (5,)
    elif isinstance(m, hystcomp.Operator) and not m.rate_independent:
        try:  # linear blocks: an unstable one (junk coefficients) may overflow, and says so
            assert m.simulate(np.ones(5)).shape == (5,)
        except hystcomp.ParameterError as exc:
            assert "overflows" in str(exc)
    elif isinstance(m, hystcomp.Operator):
        lo, hi = (m.u_min, m.u_max) if isinstance(m, hystcomp.Preisach) else (-1.0, 1.0)
        u = np.linspace(lo, hi, 7)
        if isinstance(m, hystcomp.PreisachInverse):
            w = 0.5 * m.forward.output_range
            u = np.linspace(-w, w, 7)
        if isinstance(m, hystcomp.Duhem) and m.u_range is not None:  # inputs it takes
            u = np.linspace(*m.u_range, 7)
            if m.mode == "inverse":
                u = m.inverse().simulate(u)
        y = m.simulate(u)
        assert y.shape == u.shape
        assert np.isfinite(y).all()


# ------------------------------------------------------------------ the corpus
def test_corpus_is_complete():
    """Every savable kind has a valid seed; the hostile set is not empty."""
    kinds = {d["kind"] for d in SEED_DICT.values()}
    assert kinds == set(hystcomp.io._model.registry()), kinds
    assert len(OTHERS) >= 80


def test_every_core_kind_has_a_python_class():
    """The core's registry of kinds (also the C header's enum) and the Python
    classes agree: each core kind loads into a class of that kind, numbered 1..n."""
    from hystcomp.io._model import CORE_KINDS, registry

    classes = registry()
    for name, number in CORE_KINDS.items():
        assert classes[name].kind == name
        assert number >= 1
    assert sorted(CORE_KINDS.values()) == list(range(1, len(CORE_KINDS) + 1))


@pytest.mark.parametrize("path", VALID, ids=lambda p: p.name)
def test_valid_seed_loads_and_round_trips(path, tmp_path):
    m = hystcomp.load(path)
    assert m.to_dict() == json.loads(path.read_text())
    check_model(m, tmp_path)


@pytest.mark.parametrize("path", OTHERS, ids=lambda p: p.name)
def test_hostile_corpus_file_is_refused(path):
    with pytest.raises(ModelFileError) as info:
        hystcomp.load(path)
    assert str(info.value).startswith(str(path)), "load names the file"


@pytest.mark.parametrize("name", sorted(SEED_TEXT))
def test_every_prefix_of_a_valid_file_is_refused(name):
    """Truncation anywhere (a copy cut short, a half-written file)."""
    text = SEED_TEXT[name].rstrip()  # the trailing newline is optional
    for k in range(len(text)):
        assert outcome(text[:k]) is None, f"prefix of {k} bytes loaded"
    assert outcome(text) is not None


# ------------------------------------------------------- wrong type everywhere
JUNK = [
    None,
    True,
    False,
    0,
    -1,
    0.5,
    -1e300,
    10**400,
    "x",
    "",
    [],
    [None],
    [[]],
    [1, "a"],
    {},
    {"schema": 1},
]


def _optional(cls, key) -> bool:
    """A key may go missing only where the constructor has a default for it (a key
    of a nested model is not the outer class's, and the core checked it)."""
    p = inspect.signature(cls.__init__).parameters.get(key)
    return p is None or p.default is not inspect.Parameter.empty


def _paths(x, path=()):
    """Every node below the top (array elements: first and last only)."""
    if isinstance(x, dict):
        for k, v in x.items():
            yield (*path, k)
            yield from _paths(v, (*path, k))
    elif isinstance(x, list) and x:
        for i in sorted({0, len(x) - 1}):
            yield (*path, i)
            yield from _paths(x[i], (*path, i))


def _replaced(d, path, value):
    d = json.loads(json.dumps(d))
    node = d
    for p in path[:-1]:
        node = node[p]
    node[path[-1]] = value
    return d


@pytest.mark.parametrize("name", sorted(SEED_DICT))
def test_wrong_type_at_every_field(name, tmp_path):
    """Each node of each seed replaced by each junk value: a ModelFileError, or a
    model that works (some junk is valid somewhere, e.g. 0 for an offset)."""
    d = SEED_DICT[name]
    loaded = refused = 0
    for path in _paths(d):
        for junk in JUNK:
            m = outcome(json.dumps(_replaced(d, path, junk)))
            if m is None:
                refused += 1
            else:
                loaded += 1
                check_model(m, tmp_path)
    assert refused > loaded  # most junk is junk


@pytest.mark.parametrize("name", sorted(SEED_DICT))
def test_missing_and_extra_fields(name):
    d = SEED_DICT[name]
    for path in _paths(d):
        if isinstance(path[-1], str):
            parent = d
            for p in path[:-1]:
                parent = parent[p]
            trimmed = json.loads(json.dumps(d))
            node = trimmed
            for p in path[:-1]:
                node = node[p]
            del node[path[-1]]
            m = outcome(json.dumps(trimmed))
            if m is not None:  # only optional parameters may go missing
                assert _optional(type(m), path[-1]), f"{name}: required {path[-1]} went missing"
    extra = json.loads(json.dumps(d))
    extra["params"]["surprise"] = 1
    assert outcome(json.dumps(extra)) is None


# ---------------------------------------------------------- size and structure
def test_oversized_file_is_refused_unread(tmp_path, monkeypatch):
    """Over MAX_FILE_BYTES: refused from its size, before a byte is read."""
    big = tmp_path / "big.json"
    with open(big, "wb") as f:  # sparse: costs no disk
        f.truncate(MAX_FILE_BYTES + 1)

    def boom(*a, **k):
        raise AssertionError("the oversized file was read or parsed")

    monkeypatch.setattr("hystcomp.io._io.open", boom, raising=False)
    monkeypatch.setattr("hystcomp.io._io.loads", boom)
    with pytest.raises(ModelFileError, match="more than the 67108864 allowed"):
        hystcomp.load(big)


def test_oversized_text_is_refused_unparsed(monkeypatch):
    def boom(*a, **k):
        raise AssertionError("the oversized text was parsed")

    monkeypatch.setattr("hystcomp.io._io._core.read_model", boom)
    with pytest.raises(ModelFileError, match="larger than"):
        hystcomp.loads(b" " * (MAX_FILE_BYTES + 1))
    # A str is measured in UTF-8 bytes, not characters.
    with pytest.raises(ModelFileError, match="larger than"):
        hystcomp.loads("\u00e9" * (MAX_FILE_BYTES // 2 + 1))


def test_file_at_the_limit_loads(tmp_path):
    """The limit is inclusive: a valid model padded to exactly MAX_FILE_BYTES."""
    text = SEED_TEXT["valid_play.json"]
    p = tmp_path / "padded.json"
    p.write_bytes(b" " * (MAX_FILE_BYTES - len(text)) + text)
    assert p.stat().st_size == MAX_FILE_BYTES
    assert isinstance(hystcomp.load(p), hystcomp.Play)


def test_devices_and_pipes_are_not_slurped(tmp_path):
    """A file whose size stat() does not tell (a device, a FIFO) is refused before
    it is opened (tests/io/test_file_safety.py has the FIFO); a folder too."""
    if os.path.exists("/dev/zero"):
        with pytest.raises(hystcomp.FileTypeError, match="character device"):
            hystcomp.load("/dev/zero")
    with pytest.raises(OSError, match="is a folder"):
        hystcomp.load(tmp_path)  # a directory


def _preisach_doc(weights_text: str) -> str:
    return (
        '{"schema": 1, "kind": "Preisach", "params": {"weights": '
        + weights_text
        + ', "u_min": 0, "u_max": 1}}'
    )


@pytest.mark.parametrize(
    ("text", "match"),
    [
        # A Preisach grid of 10^5 x 10^5 declared by its rows: refused by the row
        # count before numpy builds anything (the grid would be 80 GB).
        (_preisach_doc("[" + ",".join(["[0]"] * 100_000) + "]"), "arrays, objects and keys"),
        (
            _preisach_doc("[" + ",".join(["[0]"] * 5_000) + "]"),
            "at most 4096 levels, got 5000 rows",
        ),
        (_preisach_doc("[[" + ",".join(["0"] * 100_000) + "]]"), "square"),
        ("[" + ",".join(["[]"] * (MAX_STRUCTURES + 1)) + "]", "arrays, objects and keys"),
        ("{" + ",".join(f'"k{i}":0' for i in range(MAX_STRUCTURES + 1)) + "}", "and keys"),
        ("[" * (MAX_DEPTH + 1) + "]" * (MAX_DEPTH + 1), "nesting"),
        ('{"a": "' + "[" * 100 + '"}', "unknown top-level"),  # brackets in strings are text
        ('{"a": "\\"' + "]" * 100 + '", "b": ' + "[" * 40 + "]" * 40 + "}", "nesting"),
    ],
    ids=[
        "preisach_1e5_rows",
        "preisach_5000_rows",
        "preisach_1e5_columns",
        "many_lists",
        "many_keys",
        "deep",
        "brackets_in_strings",
        "escaped_quote_hides_nothing",
    ],
)
def test_hostile_structure(text, match):
    with pytest.raises(ModelFileError, match=match):
        hystcomp.loads(text)


def test_large_valid_model_loads():
    """Large is not hostile: 65 536 plays (the most allowed) load and simulate;
    one more is refused with the limit named."""
    n = 1 << 16
    m = hystcomp.PrandtlIshlinskii(np.arange(n) * 1e-5, np.full(n, 1e-6))
    again = hystcomp.loads(json.dumps(m.to_dict()))
    assert again == m
    assert again.simulate([0.0, 0.5, 0.2]).shape == (3,)
    d = m.to_dict()
    d["params"]["thresholds"].append(1.0)
    d["params"]["weights"].append(0.0)
    with pytest.raises(ModelFileError, match="at most 65536 plays"):
        hystcomp.loads(json.dumps(d))


@pytest.mark.parametrize(
    "value",
    ["NaN", "Infinity", "-Infinity", "1e999", "-1e999", "1" + "0" * 400, "9" * 5000],
)
@pytest.mark.parametrize("name", sorted(SEED_DICT))
def test_non_finite_numbers_at_every_numeric_field(name, value):
    """Non-finite numbers (and integers beyond float range) wherever a seed has a
    number, substituted in the text."""
    d = SEED_DICT[name]
    marker = "__NUMBER__"
    for path in _paths(d):
        node = d
        for p in path:
            node = node[p]
        if isinstance(node, bool) or not isinstance(node, int | float):
            continue
        if path[-1] == "schema":
            continue
        text = json.dumps(_replaced(d, path, marker)).replace(f'"{marker}"', value)
        assert outcome(text) is None, (path, value)


# ------------------------------------------------------------------- the fuzzer
_json_leaf = st.one_of(
    st.none(),
    st.booleans(),
    st.integers(min_value=-(10**30), max_value=10**30),
    st.floats(allow_nan=False, allow_infinity=False),
    st.text(max_size=6),
)
_json_value = st.recursive(
    _json_leaf,
    lambda kids: st.one_of(
        st.lists(kids, max_size=5), st.dictionaries(st.text(max_size=5), kids, max_size=4)
    ),
    max_leaves=20,
)


@st.composite
def byte_mutants(draw) -> bytes:
    name = draw(st.sampled_from(sorted(SEED_TEXT)))
    data = bytearray(SEED_TEXT[name])
    for _ in range(draw(st.integers(1, 6))):
        op = draw(st.sampled_from(["flip", "delete", "insert", "duplicate", "splice", "token"]))
        n = len(data)
        i = draw(st.integers(0, max(n - 1, 0)))
        if op == "flip" and n:
            data[i] ^= 1 << draw(st.integers(0, 7))
        elif op == "delete" and n:
            del data[i : i + draw(st.integers(1, 16))]
        elif op == "insert":
            data[i:i] = draw(st.binary(min_size=1, max_size=8))
        elif op == "duplicate" and n:
            j = min(n, i + draw(st.integers(1, 64)))
            data[i:i] = data[i:j]
        elif op == "splice":
            other = SEED_TEXT[draw(st.sampled_from(sorted(SEED_TEXT)))]
            j = draw(st.integers(0, len(other)))
            data[i:] = other[j:]
        elif op == "token":
            tok = draw(
                st.sampled_from(
                    [
                        b"NaN",
                        b"-Infinity",
                        b"1e999",
                        b"[",
                        b"]",
                        b"{",
                        b"}",
                        b",",
                        b":",
                        b'"',
                        b"\\",
                        b"null",
                        b"true",
                        b"-0",
                        b"1e-400",
                        b"[[[[[[[[",
                        b"\xff",
                        b"\x00",
                    ]
                )
            )
            data[i:i] = tok
    return bytes(data)


@st.composite
def tree_mutants(draw) -> str:
    d = SEED_DICT[draw(st.sampled_from(sorted(SEED_DICT)))]
    for _ in range(draw(st.integers(1, 3))):
        paths = list(_paths(d))
        path = draw(st.sampled_from(paths))
        how = draw(st.sampled_from(["replace", "scale", "negate", "wrap", "drop"]))
        node = d
        for p in path:
            node = node[p]
        if how == "replace":
            new = draw(_json_value)
        elif how == "scale" and isinstance(node, int | float) and not isinstance(node, bool):
            new = node * draw(st.sampled_from([0, -1, 1e-300, 1e300, 10**20, 0.5]))
        elif how == "negate" and isinstance(node, list):
            new = [-x if isinstance(x, int | float) else x for x in node][::-1]
        elif how == "wrap":
            new = [node]
        else:
            new = None
        d = _replaced(d, path, new)
        if how == "drop" and isinstance(path[-1], str):
            parent = d
            for p in path[:-1]:
                parent = parent[p]
            parent.pop(path[-1], None)
    return json.dumps(d)


FUZZ = settings(
    max_examples=int(os.environ.get("HYSTCOMP_FUZZ_EXAMPLES", "2500")),
    deadline=None,
    suppress_health_check=[HealthCheck.too_slow, HealthCheck.function_scoped_fixture],
)


@FUZZ
@given(byte_mutants())
def test_fuzz_bytes(data):
    m = outcome(data)
    if m is not None:
        assert hystcomp.loads(json.dumps(m.to_dict())) == m


@FUZZ
@given(text=tree_mutants())
def test_fuzz_json_trees(text, tmp_path_factory):
    m = outcome(text)
    if m is not None:
        try:
            check_model(m, tmp_path_factory.mktemp("fuzz"))
        except HystcompError:  # e.g. a strict Preisach refusing the probe input
            pass
