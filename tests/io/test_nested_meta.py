"""A model nested in another (a Series' blocks, the forward model of a Preisach
inverse, a controller's PID, RC and compensator) keeps its ``meta`` block (units,
provenance) through a file, as a whole model does: every nested envelope of
every valid corpus file, given a meta block, loads and saves back to the same
dict."""

from __future__ import annotations

import json

import pytest

import hystcomp
from entry_points import CORPUS

META = {"input_units": "V", "output_units": "um", "provenance": {"source": "bench.csv"}}


def _with_nested_meta(d, depth=0):
    """``d`` with a meta block on every nested model envelope; how many there are."""
    count = 0
    if isinstance(d, dict):
        out = {}
        for k, v in d.items():
            v, n = _with_nested_meta(v, depth + 1)
            out[k], count = v, count + n
        if depth > 0 and {"schema", "kind", "params"} <= set(out):
            out["meta"] = META
            count += 1
        return out, count
    if isinstance(d, list):
        items = [_with_nested_meta(v, depth + 1) for v in d]
        return [v for v, _ in items], sum(n for _, n in items)
    return d, 0


NESTED = []
for path in sorted(CORPUS.glob("valid_*.json")):
    doc = json.loads(path.read_text())
    if doc["kind"] in ("Series", "PreisachInverse", "Controller") and _with_nested_meta(doc)[1]:
        NESTED.append(path)


def test_the_corpus_has_nested_models():
    assert len(NESTED) >= 5
    assert any(json.loads(p.read_text())["kind"] == "Controller" for p in NESTED)


@pytest.mark.parametrize("path", NESTED, ids=lambda p: p.name)
def test_nested_meta_survives_a_file(path, tmp_path):
    doc, count = _with_nested_meta(json.loads(path.read_text()))
    assert count >= 1
    model = hystcomp.loads(json.dumps(doc))
    assert json.loads(json.dumps(model.to_dict())) == doc
    out = tmp_path / "m.json"
    hystcomp.save(model, out)
    assert json.loads(out.read_text()) == doc
