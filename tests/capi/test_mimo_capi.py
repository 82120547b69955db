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


@pytest.mark.parametrize("kind", ["linear", "hammerstein"])
def test_c_runs_a_saved_mimo_fit_as_it_predicts(mimo_step, tmp_path, kind):
    """A fit_mimo fit about an operating point away from zero, saved
    (MimoFit.deployable) and stepped from C: the fit's predict()."""
    from scipy.signal import dlsim

    from hystcomp.commissioning import mimo_multisine
    from hystcomp.identify import fit_mimo

    dt = 1e-3
    a = 0.97 * np.array([[np.cos(0.4), -np.sin(0.4)], [np.sin(0.4), np.cos(0.4)]])
    b, c = np.array([[1.0, 0.3], [0.2, -0.5]]), np.array([[0.4, 0.1], [-0.2, 0.6]])
    exps = []
    for seed in (1, 2):
        ex = mimo_multisine(dt, 1.0, 3.0, 2, realisations=2, periods=3, period=256, seed=seed)
        exps += [(u, dlsim((a, b, c, np.zeros((2, 2)), dt), u)[1] + [7.0, -3.0])
                 for u in ex.experiments]  # fmt: skip
    fit = fit_mimo(exps, dt, order=2, model=kind)
    path = tmp_path / "fit.json"
    hystcomp.save(fit.deployable, path)
    u = exps[0][0][:600]
    text = "\n".join(" ".join(f"{v:.17g}" for v in row) for row in u)
    proc = subprocess.run(
        [str(mimo_step), str(path)], input=text, capture_output=True, text=True, timeout=60
    )
    assert proc.returncode == 0, proc.stderr
    got = np.loadtxt(proc.stdout.splitlines(), ndmin=2)
    want = fit.predict(u)
    assert np.abs(got - want).max() <= 1e-12 * np.abs(want).max()
    assert np.abs(fit.y0).max() > 1.0  # the operating point is in the file
