"""Re-zeroing a deployed model, compensator and controller at start-up
(docs/feedback.md, "Re-zeroing at start-up"): a stage whose sensor zero has
drifted by ``d`` since the model was fitted, simulated here from the play
operator's own equation (Shan & Leang eq. (8)-(9)), not through hystcomp.

After re-zeroing with the position measured at rest, the model's prediction
error and the controller's tracking error are what they were with no drift; a
non-finite rest position is refused naming ``y_rest``, in Python and in C."""

from __future__ import annotations

import copy
import ctypes
import json

import numpy as np
import pytest

import hystcomp as hc
from entry_points import CController
from hystcomp import ParameterError
from hystcomp.cli import main
from hystcomp.models import rezero, rezero_compensator
from test_capi import capi_lib, capi_so  # noqa: F401 (fixtures: the C ABI's library)

R = [0.0, 0.15, 0.35, 0.6]
W = [0.9, 0.3, 0.2, 0.1]
GAIN, OFFSET, DRIFT = 2.5, 0.4, 0.173
DT = 1e-4


def stage(u, drift=0.0):
    """The true stage: the input plus weighted plays from zero (``y = max(u - r,
    min(u + r, y_prev))``), then the sensor's gain, zero and drift."""
    plays = np.zeros(len(R))
    out = []
    for x in u:
        plays = np.maximum(x - np.array(R), np.minimum(x + np.array(R), plays))
        out.append(GAIN * (x + float(np.dot(W, plays))) + OFFSET + drift)
    return np.array(out)


def fitted():
    """The model fitted before the drift: ``Series(H, Affine(gain, offset))``,
    as :attr:`Fit.deployable` saves it."""
    return hc.Series(hc.PrandtlIshlinskii(R, W), hc.Affine(GAIN, OFFSET))


U = 0.8 * np.sin(np.linspace(0.0, 6.0 * np.pi, 600)) * np.linspace(1.0, 0.4, 600)


def test_a_rezeroed_model_predicts_the_drifted_stage_as_the_model_did_before():
    model = fitted()
    assert np.abs(model.simulate(U) - stage(U)).max() < 1e-12  # the model, before
    drifted = stage(U, DRIFT)
    assert np.abs(model.simulate(U) - drifted).max() == pytest.approx(DRIFT)
    y_rest = stage([0.0], DRIFT)[0]  # the sensor at rest, zero command
    again = rezero(model, y_rest)
    assert np.abs(again.simulate(U) - drifted).max() < 1e-12
    # The offset lives in the Affine block: moved, not a block added.
    assert len(again.blocks) == 2 and again.blocks[1].offset == pytest.approx(OFFSET + DRIFT)
    # A rest command other than zero: the model's rest output there.
    u_rest = 0.3
    assert (
        np.abs(rezero(model, stage([u_rest], DRIFT)[0], u_rest).simulate(U) - drifted).max() < 1e-12
    )


def test_a_model_without_an_affine_block_gets_one_appended():
    H = hc.PrandtlIshlinskii(R, W)
    again = rezero(H, 0.25)
    assert isinstance(again, hc.Series) and isinstance(again.blocks[-1], hc.Affine)
    np.testing.assert_allclose(again.simulate(U), H.simulate(U) + 0.25, atol=1e-15)
    # A model with linear blocks is taken at its steady state (DC gain 2 here).
    G = hc.DiscreteTF([0.0, 0.4], [1.0, -0.8], DT)
    slow = hc.Series(hc.Affine(1.0, 0.0), G)
    settled = rezero(slow, 1.0, u_rest=0.5)
    assert settled.blocks[-1].offset == pytest.approx(1.0 - 2.0 * 0.5, abs=1e-12)


def test_a_rezeroed_compensator_inverts_the_rezeroed_model():
    model = fitted()
    y_rest = stage([0.0], DRIFT)[0]
    comp = rezero_compensator(model.inverse(), y_rest)
    # Its first block is the inverse's Affine, moved; no block added.
    assert len(comp.blocks) == 2 and isinstance(comp.blocks[0], hc.Affine)
    # The wanted positions, measured from the new zero, are reached on the stage.
    want = stage(U, DRIFT)
    np.testing.assert_allclose(stage(comp.simulate(want), DRIFT), want, atol=1e-11)
    np.testing.assert_allclose(
        comp.simulate(want), rezero(model, y_rest).inverse().simulate(want), atol=1e-12
    )


def _track(controller, reference, drift):
    """The controller on the true stage, the measurement one sample late: the
    tracking error r - y, measured."""
    y, e = stage([0.0], drift)[0], []
    played = []
    for r in reference:
        u = controller.step(r, y)
        played.append(u)
        y = stage(played, drift)[-1]
        e.append(r - y)
    return np.array(e)


def test_a_rezeroed_controller_tracks_as_it_did_with_no_drift():
    model = fitted()
    c = hc.Controller(hc.PID(0.05, 0.0, 0.0, DT), compensator=model.inverse(), dt=DT)
    r = stage(U[:200], 0.0)
    clean = _track(copy.copy(c), r, 0.0)
    drifted = _track(copy.copy(c), r + DRIFT, DRIFT)  # the same positions, in today's sensor frame
    assert np.sqrt(np.mean(drifted**2)) > 5 * np.sqrt(np.mean(clean**2))
    again = c.rezero(stage([0.0], DRIFT)[0])
    np.testing.assert_allclose(_track(again, r + DRIFT, DRIFT), clean, atol=1e-9)
    assert c.compensator.to_dict() == model.inverse().to_dict(), "the original is unchanged"


def test_non_finite_rest_positions_are_refused_naming_them():
    model = fitted()
    c = hc.Controller(hc.PID(0.05, 0.0, 0.0, DT), compensator=model.inverse(), dt=DT)
    for bad in (np.nan, np.inf, -np.inf, "1"):
        for call in (lambda b: rezero(model, b), lambda b: rezero_compensator(model, b), c.rezero):
            with pytest.raises(ParameterError, match="^y_rest:"):
                call(bad)
    with pytest.raises(ParameterError, match="^u_rest:"):
        rezero(model, 0.0, u_rest=np.nan)
    with pytest.raises(ParameterError, match="^compensator:"):
        hc.Controller(hc.PID(0.05, 0.0, 0.0, DT), dt=DT).rezero(0.1)


def _c_rezero(lib, c: CController, y_rest: float) -> int:
    f = lib.hystcomp_controller_rezero
    f.restype, f.argtypes = ctypes.c_int, [ctypes.c_void_p, ctypes.c_double]
    return f(c.h, y_rest)


def test_c_rezeroes_as_python_does_and_refuses_what_python_refuses(request):
    lib = request.getfixturevalue("capi_so")
    pid = hc.PID(0.05, 0.01, 0.0, DT)
    rc = hc.RepetitiveControl(50, 0.5, (0.5, 0.0))
    c = hc.Controller(pid, rc, fitted().inverse(), dt=DT, delay=2, u_min=-2.0, u_max=2.0)
    r, y = stage(U, DRIFT), stage(np.roll(U, 1), DRIFT)
    y_rest = stage([0.0], DRIFT)[0]
    h = CController(lib, c)
    h.run(r[:50], y[:50])  # a running state carries over
    assert _c_rezero(lib, h, y_rest) == 0
    py = copy.copy(c)
    py.run(r[:50], y[:50])
    np.testing.assert_allclose(
        h.run(r[50:], y[50:]), py.rezero(y_rest).run(r[50:], y[50:]), atol=1e-12
    )
    before = h.state
    for bad in (np.nan, np.inf):
        assert _c_rezero(lib, h, bad) == 2
        assert lib.hystcomp_last_error_parameter() == b"y_rest"
    np.testing.assert_array_equal(h.state, before)
    plain = CController(lib, hc.Controller(pid, dt=DT))
    assert _c_rezero(lib, plain, 0.1) == 2
    assert lib.hystcomp_last_error_parameter() == b"compensator"


def test_the_cli_rezeroes_a_model_before_it_runs(tmp_path, capsys):
    path = hc.save(fitted(), tmp_path / "model.json")
    sig = tmp_path / "u.csv"
    sig.write_text("u\n" + "\n".join(repr(float(x)) for x in U) + "\n")
    y_rest = stage([0.0], -DRIFT)[0]
    out = tmp_path / "y.csv"
    assert (
        main(["simulate", str(path), str(sig), "-o", str(out), "--rezero", repr(float(y_rest))])
        == 0
    )
    data = np.loadtxt(out, delimiter=",", skiprows=1)
    np.testing.assert_allclose(data[:, 1], stage(U, -DRIFT), atol=1e-12)
    want = stage(U, -DRIFT)
    ref = tmp_path / "r.csv"
    ref.write_text("r\n" + "\n".join(repr(float(x)) for x in want) + "\n")
    reached = tmp_path / "c.csv"
    args = ["compensate", str(path), str(ref), "--json", "-o", str(reached)]
    assert main([*args, "--rezero", repr(float(y_rest))]) == 0
    u = np.loadtxt(reached, delimiter=",", skiprows=1)[:, 1]
    np.testing.assert_allclose(stage(u, -DRIFT), want, atol=1e-10)
    with pytest.raises(SystemExit) as exc:
        main(["simulate", str(path), str(sig), "--rezero", "nan"])
    assert exc.value.code == 2
    assert "--rezero: expected a finite number" in capsys.readouterr().err
    assert json.loads(path.read_text())["kind"] == "Series"
