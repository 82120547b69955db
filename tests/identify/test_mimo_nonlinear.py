"""The nonlinear multi-axis models of fit_mimo, checked against stages
simulated independently: a Hammerstein stage written in the test with scipy,
and the coupled stage (its own modal integrator), whose modes soften with
amplitude."""

import numpy as np
import pytest
from scipy import signal

from hystcomp import ParameterError, PrandtlIshlinskii
from hystcomp.commissioning import mimo_multisine
from hystcomp.identify import fit_mimo
from hystcomp.models import LFR, Hammerstein
from hystcomp.stages import COUPLED_LEVELS, coupled_stage

DT = 1e-3


def _hammerstein_stage(u):
    """Three P-I actuators (thresholds unlike the fit's) then a coupled
    second-order structure, simulated by scipy."""
    acts = [
        PrandtlIshlinskii([0.3, 0.9, 1.6], [0.25, 0.15, 0.1], k=0.7),
        PrandtlIshlinskii([0.2, 0.7, 1.4], [0.1, 0.3, 0.05], k=0.9),
        PrandtlIshlinskii([0.4, 1.0, 1.8], [0.3, 0.1, 0.1], k=0.6),
    ]
    z = np.column_stack([h.simulate(u[:, i]) for i, h in enumerate(acts)])
    r, th = 0.97, 0.5
    a = np.zeros((4, 4))
    a[:2, :2] = r * np.array([[np.cos(th), -np.sin(th)], [np.sin(th), np.cos(th)]])
    a[2:, 2:] = 0.9 * np.array([[np.cos(1.3), -np.sin(1.3)], [np.sin(1.3), np.cos(1.3)]])
    b = np.array([[1.0, 0.5, -0.3], [0.2, 0.4, 0.1], [0.3, -0.6, 0.8], [0.1, 0.2, 0.5]])
    c = np.array([[0.5, 0.1, 0.3, 0.0], [0.2, 0.6, -0.1, 0.3], [0.0, 0.2, 0.4, 0.5]])
    _, y, _ = signal.dlsim((a, b, c, np.zeros((3, 3)), DT), z)
    return y


def _nrmse(fit, experiments, skip):
    out = []
    for u, y in experiments:
        r = (fit.predict(u) - y)[skip:]
        out.append(np.mean(np.sqrt(np.mean(r**2, axis=0)) / np.std(y[skip:], axis=0)))
    return 100 * float(np.mean(out))


def test_hammerstein_fits_hysteretic_actuators_the_linear_model_cannot():
    ex = mimo_multisine(DT, -2, 2, 3, realisations=3, periods=3, period=512, seed=1)
    exps = [(u, _hammerstein_stage(u)) for u in ex.experiments]
    train, held = exps[:6], exps[6:]
    lin = fit_mimo(train, DT, order=4)
    ham = fit_mimo(train, DT, order=4, model="hammerstein")
    assert isinstance(ham.model, Hammerstein)
    e_lin, e_ham = _nrmse(lin, held, 512), _nrmse(ham, held, 512)
    print(f"held-out NRMSE: linear {e_lin:.2f} %, Hammerstein {e_ham:.2f} %")
    assert e_ham < 0.25 * e_lin
    assert e_ham < 1.5
    # its reported errors are its own predictions' (recomputed here)
    u, y = train[0]
    r = (ham.predict(u) - y)[512:]
    np.testing.assert_allclose(
        ham.experiment_nrmse[0], 100 * np.sqrt(np.mean(r**2, axis=0)) / np.std(y[512:], axis=0)
    )


@pytest.fixture(scope="module")
def coupled():
    stage = coupled_stage()
    train, test = [], {}
    for i, level in enumerate(COUPLED_LEVELS):
        for seed, reps in ((10 + i, 2), (50 + i, 1)):
            ex = mimo_multisine(
                stage.dt, -100, 100, 3, realisations=reps, periods=3, rms=level, seed=seed
            )
            got = [(u, stage.record(u, seed=100 * seed + k)) for k, u in enumerate(ex.experiments)]
            if reps == 2:
                train += got
            else:
                test[level] = got
    return stage, train, test


@pytest.mark.slow
def test_lfr_moves_the_resonances_with_amplitude(coupled):
    """One model for all levels: the LFR's error on fresh realisations of each
    level is a fraction of the one linear model's (whose resonances cannot
    move), and its simulation stays finite everywhere."""
    stage, train, test = coupled
    lfr = fit_mimo(train, stage.dt, model="lfr")
    lin = fit_mimo(train, stage.dt)
    assert isinstance(lfr.model, LFR)
    rows = []
    for level in COUPLED_LEVELS:
        e_lfr, e_lin = _nrmse(lfr, test[level], 4096), _nrmse(lin, test[level], 4096)
        rows.append((level, e_lin, e_lfr))
        assert e_lfr < 0.5 * e_lin
        assert e_lfr < 5.0
    print("level V rms, NRMSE % linear, LFR (held-out realisations):")
    for level, a, b in rows:
        print(f"  {level:5.1f}  {a:6.2f}  {b:6.2f}")
    its = lfr.info["iterations"]
    assert its[-1]["nrmse"] <= its[0]["nrmse"]


def test_bad_model_names_the_parameter():
    ex = mimo_multisine(DT, -2, 2, 3, realisations=1, periods=3, period=256, seed=2)
    exps = [(u, _hammerstein_stage(u)) for u in ex.experiments]
    with pytest.raises(ParameterError, match="model: expected"):
        fit_mimo(exps, DT, model="volterra")
    with pytest.raises(ParameterError, match="plays"):
        fit_mimo(exps, DT, order=4, model="hammerstein", plays=0)
