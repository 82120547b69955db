"""fit_mimo: the MIMO FRF against the true system's response, McKelvey's subspace
fit against known poles, the fitted model against scipy.signal.dlsim, the order
choice, the coupled stage at three levels, and the refusals."""

from __future__ import annotations

import numpy as np
import pytest
from scipy.signal import dlsim

from hystcomp import ParameterError
from hystcomp.commissioning import mimo_multisine
from hystcomp.identify import MimoStateSpace, Recording, fit_mimo
from hystcomp.stages import COUPLED_LEVELS, coupled_stage

DT = 1e-3


def random_system(n=6, m=3, p=3, seed=1, feedthrough=0.1):
    """A random stable discrete system of ``n // 2`` lightly damped pole pairs."""
    rng = np.random.default_rng(seed)
    blocks = np.zeros((n, n))
    for k in range(n // 2):
        r, th = rng.uniform(0.85, 0.97), rng.uniform(0.2, 2.8)
        blocks[2 * k : 2 * k + 2, 2 * k : 2 * k + 2] = [
            [r * np.cos(th), r * np.sin(th)],
            [-r * np.sin(th), r * np.cos(th)],
        ]
    T = rng.normal(size=(n, n))
    A = T @ blocks @ np.linalg.inv(T)
    B, C = rng.normal(size=(n, m)), rng.normal(size=(p, n))
    D = feedthrough * rng.normal(size=(p, m))
    return A, B, C, D


def true_frf(A, B, C, D, f, dt=DT):
    """``C (z I - A)^-1 B + D`` at ``z = exp(j 2 pi f dt)``, one line at a time."""
    z = np.exp(2j * np.pi * np.asarray(f) * dt)
    return np.stack([C @ np.linalg.solve(zk * np.eye(A.shape[0]) - A, B) + D for zk in z])


def experiments_of(sys, noise=0.0, realisations=2, seed=0, period=512, periods=4):
    A, B, C, D = sys
    ex = mimo_multisine(
        DT, -1.0, 1.0, B.shape[1], realisations=realisations, periods=periods,
        period=period, bandwidth=0.9, seed=seed,
    )  # fmt: skip
    rng = np.random.default_rng(seed + 100)
    out = []
    for u in ex.experiments:
        y = dlsim((A, B, C, D, DT), u)[1]
        out.append((u, y + noise * rng.normal(size=y.shape)))
    return out


def test_periodic_frf_matches_the_true_response_and_its_variance_the_error():
    sys = random_system()
    noise_free = fit_mimo(experiments_of(sys), DT, order=6)
    G = true_frf(*sys, noise_free.frf.f)
    assert np.max(np.abs(noise_free.frf.G - G)) < 1e-9 * np.max(np.abs(G))
    noisy = fit_mimo(experiments_of(sys, noise=0.05, realisations=4), DT, order=6)
    err = np.abs(noisy.frf.G - true_frf(*sys, noisy.frf.f)) ** 2
    ratio = float(np.mean(err / noisy.frf.variance))
    assert 0.7 < ratio < 1.4, ratio  # the variance is the error's, from the spread
    # a linear system: the realisations scatter by the noise alone
    spread = float(np.mean(noisy.frf.total_variance / noisy.frf.variance))
    assert 0.8 < spread < 1.25, spread


def test_subspace_fit_recovers_the_poles_and_the_response():
    sys = random_system(seed=4)
    fit = fit_mimo(experiments_of(sys), DT, order=6, refine=False)
    true_poles = np.sort_complex(np.linalg.eigvals(sys[0]))
    assert np.allclose(np.sort_complex(fit.model.poles), true_poles, atol=1e-7)
    f = np.linspace(1.0, 450.0, 97)  # also between the fitted lines
    G = true_frf(*sys, f)
    assert np.max(np.abs(fit.model.freqresp(f) - G)) < 1e-6 * np.max(np.abs(G))


def test_refined_fit_with_noise_keeps_the_poles():
    sys = random_system(seed=7)
    fit = fit_mimo(experiments_of(sys, noise=0.02, realisations=3), DT, order=6)
    true_poles = np.sort_complex(np.linalg.eigvals(sys[0]))
    assert np.allclose(np.sort_complex(fit.model.poles), true_poles, atol=5e-3)
    assert fit.info["cost"] < 1.3  # at the noise: the weighted FRF error is ~1


def test_simulate_agrees_with_dlsim_and_the_errors_with_their_definition():
    sys = random_system(seed=2)
    exps = experiments_of(sys, noise=0.01)
    fit = fit_mimo(exps, DT, order=6)
    m = fit.model
    u = np.random.default_rng(3).normal(size=(700, 3))
    assert np.allclose(m.simulate(u), dlsim((m.a, m.b, m.c, m.d, m.dt), u)[1], atol=1e-10)
    u, y = exps[0]
    rows = slice(512, 2048)  # the first period is the transient
    r = (fit.predict(u) - y)[rows]
    nrmse = 100 * np.sqrt(np.mean(r**2, axis=0)) / np.std(y[rows], axis=0)
    assert np.allclose(fit.experiment_nrmse[0], nrmse)
    assert fit.noise_floor == pytest.approx([0.01] * 3, rel=0.1)


def test_order_is_chosen_by_held_out_experiments():
    sys = random_system(seed=5)
    fit = fit_mimo(experiments_of(sys, noise=0.02), DT, order=[2, 4, 6, 8, 10])
    assert fit.validation == "experiments"
    scores = {r["order"]: r["validation"] for r in fit.orders}
    assert fit.order >= 6
    assert scores[6] < 0.3 * scores[4]
    lines = fit_mimo(experiments_of(sys, noise=0.02), DT, order=[4, 6], validation="lines")
    assert lines.validation == "lines" and lines.order == 6


def test_recordings_and_a_held_out_list():
    sys = random_system(seed=8)
    exps = experiments_of(sys, noise=0.01)
    recs = [Recording(u, y, DT) for u, y in exps[:3]]
    fit = fit_mimo(recs, order=[4, 6], validation=exps[3:])  # dt from the Recordings
    assert fit.validation == "experiments" and fit.order == 6
    assert fit.model.dt == DT and fit.experiment_nrmse.shape == (3, 3)
    with pytest.raises(ParameterError, match="dt: 0.002 disagrees"):
        fit_mimo(recs, 2 * DT, order=6)


def test_arbitrary_experiments_use_the_h1_estimate():
    sys = random_system(seed=6)
    rng = np.random.default_rng(0)
    u = rng.normal(size=(40_000, 3))
    y = dlsim((*sys, DT), u)[1] + 0.01 * rng.normal(size=(40_000, 3))
    fit = fit_mimo([(u, y)], DT, order=6)
    assert fit.frf.method == "H1"
    G = true_frf(*sys, fit.frf.f)
    rel = np.abs(fit.frf.G - G) / np.max(np.abs(G))
    assert np.median(rel) < 0.02
    assert np.allclose(
        np.sort_complex(fit.model.poles), np.sort_complex(np.linalg.eigvals(sys[0])), atol=0.02
    )


def test_model_checks_its_arrays():
    with pytest.raises(ParameterError, match="b: expected shape"):
        MimoStateSpace(np.eye(2), np.ones((3, 1)), np.ones((1, 2)), np.zeros((1, 1)), DT)
    m = MimoStateSpace(0.5 * np.eye(2), np.ones((2, 2)), np.ones((1, 2)), np.zeros((1, 2)), DT)
    with pytest.raises(ParameterError, match=r"u: expected an array \(n, 2\)"):
        m.simulate(np.ones((10, 3)))


def test_bad_experiments_are_refused_by_name():
    sys = random_system()
    exps = experiments_of(sys)
    with pytest.raises(ParameterError, match="experiments: expected a list"):
        fit_mimo("nope", DT)
    with pytest.raises(ParameterError, match=r"experiments\[1\].y: expected 2048 samples"):
        fit_mimo([exps[0], (exps[1][0], exps[1][1][:-5])], DT)
    with pytest.raises(ParameterError, match=r"experiments\[1\]: 2 inputs and 3 outputs"):
        fit_mimo([exps[0], (exps[1][0][:, :2], exps[1][1])], DT)
    with pytest.raises(ParameterError, match="2 periodic experiment.*for 3 inputs"):
        fit_mimo(exps[:2], DT)
    same = [exps[0], exps[0], exps[0]]
    with pytest.raises(ParameterError, match="do not span the 3 inputs"):
        fit_mimo(same, DT)
    with pytest.raises(ParameterError, match="dt: expected the sample time"):
        fit_mimo(exps)
    with pytest.raises(ParameterError, match="validation: expected None"):
        fit_mimo(exps, DT, validation="folds")
    with pytest.raises(ParameterError, match=r"experiments\[0\].u: expected finite"):
        fit_mimo([(np.full((64, 3), np.nan), np.zeros((64, 3)))], DT)


@pytest.mark.slow
def test_coupled_stage_at_three_levels():
    """The linear part on the coupled stage: per level and one model for all
    levels, each measured on a fresh realisation of its level (docs/
    mimo_identification.md prints the table)."""
    stage = coupled_stage()
    train, test = {}, {}
    for i, level in enumerate(COUPLED_LEVELS):
        for store, seed, reps in ((train, 10 + i, 2), (test, 50 + i, 1)):
            ex = mimo_multisine(
                stage.dt, -100, 100, 3, realisations=reps, periods=3, rms=level, seed=seed
            )
            store[level] = [
                (u, stage.record(u, seed=100 * seed + k)) for k, u in enumerate(ex.experiments)
            ]
    one = fit_mimo([x for lv in COUPLED_LEVELS for x in train[lv]], stage.dt)
    # the realisations scatter by the nonlinear distortions, far above the noise
    assert np.median(one.frf.total_variance / one.frf.variance) > 10
    for level in COUPLED_LEVELS:
        own = fit_mimo(train[level], stage.dt)
        held = fit_mimo(test[level], stage.dt, order=own.order, refine=False)
        scored_own = _nrmse(own, test[level])
        scored_one = _nrmse(one, test[level])
        assert scored_own <= scored_one * 1.05  # a level's own model is no worse there
        assert scored_own < 25.0
        assert held.noise_nrmse.max() < 0.5  # the noise is far below these errors
    assert _nrmse(one, test[COUPLED_LEVELS[0]]) < 25.0


def _nrmse(fit, experiments) -> float:
    """Mean NRMSE (percent) of ``fit`` on ``experiments`` after their first period."""
    out = []
    for u, y in experiments:
        rows = slice(4096, None)
        r = (fit.predict(u) - y)[rows]
        out.append(np.mean(np.sqrt(np.mean(r**2, axis=0)) / np.std(y[rows], axis=0)))
    return 100 * float(np.mean(out))


def test_coupling_is_the_true_response_at_dc_and_at_the_resonances():
    """A system with one lightly damped pair (damping 0.01) and one heavily damped:
    the coupling rows are at DC and at the light pair's frequency only, and their
    ratios those of the true response there (computed in the test)."""
    light, heavy = (0.99, 0.8), (0.6, 1.9)
    A = np.zeros((4, 4))
    for k, (r, th) in enumerate((light, heavy)):
        A[2 * k : 2 * k + 2, 2 * k : 2 * k + 2] = r * np.array(
            [[np.cos(th), -np.sin(th)], [np.sin(th), np.cos(th)]]
        )
    rng = np.random.default_rng(7)
    sys = (A, rng.normal(size=(4, 2)), rng.normal(size=(2, 4)), np.zeros((2, 2)))
    fit = fit_mimo(experiments_of(sys, realisations=3), DT, order=4)
    rows = fit.coupling()
    f_light = light[1] / (2 * np.pi * DT)
    assert [r["frequency_hz"] for r in rows] == [0.0, pytest.approx(f_light, rel=1e-3)]
    for row in rows:
        g = np.abs(true_frf(*sys, [row["frequency_hz"]])[0])
        want = g / np.diag(g)[:, None]
        np.testing.assert_allclose(row["ratio"], want, rtol=1e-3)
        assert row["largest"] == pytest.approx(max(want[0, 1], want[1, 0]), rel=1e-3)
    assert "coupling (largest |G_ij| / |G_ii|): DC" in fit.summary()


def test_plot_draws_the_frf_matrix_and_refuses_to_replace_a_file(tmp_path):
    import matplotlib

    matplotlib.use("Agg", force=True)
    fit = fit_mimo(experiments_of(random_system(4, 2, 3)), DT, order=4)
    path = tmp_path / "frf.png"
    fig = fit.plot(path)
    assert len(fig.axes) == 6 and path.read_bytes().startswith(b"\x89PNG")
    line = fig.axes[5].lines[1]  # the fit's |G_32|
    np.testing.assert_allclose(line.get_ydata(), np.abs(fit.linear.freqresp(fit.frf.f)[:, 2, 1]))
    path.chmod(0o444)  # write-protected: replaced only with force
    with pytest.raises(PermissionError, match="frf.png"):
        fit.plot(path)
    fit.plot(path, force=True)
    assert path.read_bytes().startswith(b"\x89PNG")
