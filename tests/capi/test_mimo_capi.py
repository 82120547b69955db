"""Multi-input models from C: tests/capi/mimo_step.c, compiled with the system
C compiler, loads each multi-input file of the corpus (a Hammerstein model
among them), steps it vector by vector and by blocks and refuses the scalar
step; its outputs are those of the Python model."""

from __future__ import annotations

import subprocess
from pathlib import Path

import numpy as np
import pytest

import hystcomp
import test_capi
from test_capi import CORPUS, build_c

# The C library and compiler fixtures of test_capi, shared.
cc = test_capi.cc
capi_lib = test_capi.capi_lib

SOURCE = Path(__file__).with_name("mimo_step.c")
MIMO_FILES = sorted(
    p for p in CORPUS.glob("valid_*.json") if isinstance(hystcomp.load(p), hystcomp.MimoModel)
)


@pytest.fixture(scope="module")
def mimo_step(cc, capi_lib, tmp_path_factory) -> Path:
    return build_c(cc, capi_lib, SOURCE, tmp_path_factory.mktemp("mimo") / "mimo_step")


def test_the_corpus_has_every_multi_input_kind():
    assert {hystcomp.load(p).kind for p in MIMO_FILES} == {"StateSpace", "Hammerstein", "LFR"}


@pytest.mark.parametrize("path", MIMO_FILES, ids=lambda p: p.stem)
def test_c_steps_multi_input_models_as_python_does(mimo_step, path):
    model = hystcomp.load(path)
    t = np.arange(500) * 0.02
    u = np.column_stack([np.sin((1 + i) * t) * (1.0 - 0.3 * i) for i in range(model.inputs)])
    text = "\n".join(" ".join(f"{v:.17g}" for v in row) for row in u)
    proc = subprocess.run(
        [str(mimo_step), str(path)], input=text, capture_output=True, text=True, timeout=60
    )
    assert proc.returncode == 0, proc.stderr
    got = np.loadtxt(proc.stdout.splitlines(), ndmin=2)
    np.testing.assert_array_equal(got, model.simulate(u))
    assert np.ptp(got) > 0.1  # the model moved


def test_c_reports_a_missing_file(mimo_step, tmp_path):
    proc = subprocess.run(
        [str(mimo_step), str(tmp_path / "none.json")], input="", capture_output=True, text=True
    )
    assert proc.returncode == 1 and "load: path" in proc.stderr
