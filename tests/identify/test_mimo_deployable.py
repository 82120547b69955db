"""MimoFit.deployable: each kind of fit_mimo (linear, Hammerstein, LFR) on a
stage recorded about an operating point away from zero, folded into one model
whose simulate(u) is the fit's predict(u); its model file reads back the same;
check_mimo scores the saved file on held-out experiments."""

import numpy as np
import pytest
from scipy import signal

import hystcomp
from hystcomp import PrandtlIshlinskii
from hystcomp.commissioning import mimo_multisine
from hystcomp.identify import fit_mimo
from hystcomp.models import LFR, Hammerstein, StateSpace

DT = 1e-3
U_MID = np.array([3.0, -1.0])
"""The middle of the inputs' range: the operating point's input."""
Y_REST = np.array([12.0, -4.0])
"""The sensors' reading at rest."""


def _stage(u):
    """Two P-I actuators then a coupled, lightly damped mode (scipy), read by
    sensors with offsets: an operating point the fit must carry."""
    acts = [
        PrandtlIshlinskii([0.3, 0.9], [0.25, 0.15], k=0.7),
        PrandtlIshlinskii([0.2, 0.7], [0.1, 0.3], k=0.9),
    ]
    z = np.column_stack([h.simulate(u[:, i]) for i, h in enumerate(acts)])
    a = 0.99 * np.array([[np.cos(0.5), -np.sin(0.5)], [np.sin(0.5), np.cos(0.5)]])
    b = np.array([[1.0, 0.5], [0.2, -0.4]])
    c = np.array([[0.5, 0.1], [0.2, 0.6]])
    return signal.dlsim((a, b, c, np.zeros((2, 2)), DT), z)[1] + Y_REST


@pytest.fixture(scope="module")
def experiments():
    lo, hi = U_MID - 1.5, U_MID + 1.5
    out = []
    for seed in (1, 2):
        ex = mimo_multisine(DT, -1.5, 1.5, 2, realisations=2, periods=3, period=256, seed=seed)
        out += [(u + U_MID, _stage(u + U_MID)) for u in ex.experiments]
    assert all(((u >= lo) & (u <= hi)).all() for u, _ in out)
    return out


@pytest.mark.parametrize(
    ("model", "cls"), [("linear", StateSpace), ("hammerstein", Hammerstein), ("lfr", LFR)]
)
def test_deployable_is_the_fit_with_its_operating_point(experiments, model, cls, tmp_path):
    fit = fit_mimo(experiments, DT, order=2, model=model)
    dep = fit.deployable
    assert type(dep) is cls
    np.testing.assert_array_equal(dep.input_offset, fit.u0)
    np.testing.assert_array_equal(dep.output_offset, fit.y0)
    assert np.abs(fit.y0).max() > 1.0  # the operating point matters here
    path = tmp_path / "m.json"
    hystcomp.save(dep, path)
    back = hystcomp.load(path)
    assert back == dep
    for u, y in experiments:
        want = fit.predict(u)
        scale = np.abs(want).max()
        assert np.abs(dep.simulate(u) - want).max() <= 1e-12 * scale
        assert np.abs(back.simulate(u) - want).max() <= 1e-12 * scale
        # and it is a model of the stage, offsets included
        assert np.sqrt(np.mean((want - y) ** 2)) < 0.2 * np.std(y)
    # without the operating point the model is far off the recording
    u, y = experiments[0]
    assert np.sqrt(np.mean((dep.with_offsets().simulate(u) - y) ** 2)) > np.std(y)


def test_check_mimo_scores_a_saved_model_on_other_experiments(experiments, tmp_path):
    """check_mimo against the errors written out here: over whole periods after
    the first, pooled; a new session's sensor zero moves the raw error, not the
    one with the offset removed."""
    from hystcomp.identify import check_mimo

    fit = fit_mimo(experiments[:2], DT, order=2, model="hammerstein")
    path = tmp_path / "m.json"
    hystcomp.save(fit.deployable, path)
    model = hystcomp.load(path)
    held = experiments[2:]
    c = check_mimo(model, held, transient=1)
    rows = slice(256, 3 * 256)  # periods 2 and 3 of each experiment
    r = np.concatenate([(fit.predict(u) - y)[rows] for u, y in held])
    y = np.concatenate([y[rows] for _, y in held])
    rms = np.sqrt(np.mean(r**2, axis=0))
    np.testing.assert_allclose(c.nrmse, 100 * rms / np.std(y, axis=0), rtol=1e-9)
    np.testing.assert_allclose(c.e_rms, 100 * rms / np.ptp(y, axis=0), rtol=1e-9)
    assert c.experiment_nrmse.shape == (len(held), 2) and c.nrmse_mean < 20.0
    # another session: the sensors read 0.5 and -0.3 more
    moved = [(u, y + [0.5, -0.3]) for u, y in held]
    d = check_mimo(model, moved, transient=1)
    np.testing.assert_allclose(d.offset - c.offset, [[-0.5, 0.3]] * len(held), atol=1e-9)
    np.testing.assert_allclose(d.offset_nrmse, c.offset_nrmse, rtol=1e-9)
    assert (d.nrmse > c.nrmse).all() and (d.offset_nrmse < d.nrmse).all()
    assert "offset removed" in d.table()
    for bad, says in (
        (lambda: check_mimo(PrandtlIshlinskii([0.1], [1.0]), held), "^model: expected a multi"),
        (lambda: check_mimo(model, [(u[:, :1], y) for u, y in held]), "^experiments: 1 inputs"),
        (lambda: check_mimo(model, [(u, y[:, :1]) for u, y in held]), "and 1 outputs; expected"),
    ):
        with pytest.raises(hystcomp.ParameterError, match=says):
            bad()
