"""Selection that generalizes: every fit's ``train=`` (the cost on the training
rows only, the model simulated over the whole record), fit_best's blocked
cross-validation and leave-one-recording-out, the one-standard-error rule, the
noise floor and what is left, the progress bar and the CLI."""

from __future__ import annotations

import json
import math

import numpy as np
import pytest
from scipy.optimize import lsq_linear
from scipy.signal import lfilter

import hystcomp
from conftest import AYE
from helpers import pi_ref, play_ref
from hystcomp import ParameterError, identify
from hystcomp._progress import NO_PROGRESS_ENV, use_progress
from hystcomp.cli import main
from hystcomp.identify._best import _blocked_folds, _pick
from hystcomp.identify._common import auto_warmup

THR = [0.0, 0.4, 0.9, 1.5]
W = [0.5, 0.3, 0.15, 0.08]
SIGMA = 2e-3


def stage_output(u, *, lag: float = 0.0, drift: float = 0.0, seed: int = 0):
    """A P-I stage (Shan & Leang eq. (10), written in the test), optionally
    followed by a first-order lag ``y[k] = (1-a) v[k] + a y[k-1]`` and a linear
    drift, with white sensor noise of SIGMA."""
    v = pi_ref(THR, W, 1.0, 1.2, -0.6, u, offset=2.0)
    if lag:
        v = lfilter([1.0 - lag], [1.0, -lag], v, zi=[lag * v[0]])[0]
    v = v + drift * np.linspace(0.0, 1.0, u.size)
    return v + np.random.default_rng(seed).normal(0.0, SIGMA, u.size)


def scan(n: int = 3000, periods: float = 6.0, phase: float = 0.0):
    """A decaying sine between 0 and 1: loops of every size."""
    t = np.linspace(0.0, 1.0, n)
    return 0.5 + 0.5 * np.exp(-1.2 * t) * np.sin(2 * np.pi * periods * t + phase)


@pytest.fixture(scope="module")
def record():
    u = scan()
    return u, stage_output(u)


def middle_block(n: int) -> np.ndarray:
    train = np.ones(n, bool)
    train[n // 2 : n // 2 + n // 5] = False
    return train


METHOD_ARGS = {
    "pi": {},
    "pi-free": {},
    "preisach": {"levels": 6},
    "bouc-wen": {},
    "duhem": {},
    "modified-pi": {},
    "dynamics": {"dt": 1e-3},
    "rate-pi": {"dt": 1e-3},
    "creep": {"dt": 1e-3},
    "modified-pi-creep": {"dt": 1e-3},
}
"""Every forward method (the inverse-play fit's model is driven by the recorded
output, so held-out outputs move its memory; its own output is the recorded
input: :func:`test_the_inverse_fit_learns_nothing_from_held_out_inputs`)."""


@pytest.mark.parametrize("method", list(METHOD_ARGS))
def test_the_cost_uses_only_the_training_rows(record, method):
    """Held-out outputs moved to another range and centre (three times as large,
    beyond every training output) leave every method's fit unchanged: its
    ranges, centre, sign and thresholds come from the training samples; changing
    a training output changes it."""
    u, y = record
    kw = dict(METHOD_ARGS[method])
    dt = kw.pop("dt", None)
    train = middle_block(u.size)
    held = np.flatnonzero(~train)
    y2 = y.copy()
    y2[held] = 3.0 * y[held] + np.ptp(y)
    a = identify.fit(method, u, y, dt, train=train, check=False, n=6, **kw)
    b = identify.fit(method, u, y2, dt, train=train, check=False, n=6, **kw)
    probe = scan(800, 3.0, 0.3)
    np.testing.assert_allclose(a.predict(probe), b.predict(probe), rtol=1e-5, atol=1e-6)
    y3 = y.copy()
    y3[np.flatnonzero(train)[-200:]] += 0.3
    c = identify.fit(method, u, y3, dt, train=train, check=False, n=6, **kw)
    assert np.max(np.abs(c.predict(probe) - a.predict(probe))) > 1e-4


@pytest.mark.parametrize("method", list(METHOD_ARGS))
@pytest.mark.parametrize("signal", ["u", "y"])
def test_a_training_part_that_does_not_move_names_the_signal(record, method, signal):
    """The training samples of a mask held constant (the rest moving): every
    method refuses, naming the signal, before a range or a sign of nothing
    divides the fit."""
    u, y = record
    kw = dict(METHOD_ARGS[method])
    dt = kw.pop("dt", None)
    train = np.zeros(u.size, bool)
    train[1000:1400] = True
    u, y = u.copy(), y.copy()
    (u if signal == "u" else y)[train] = 3.0
    with pytest.raises(ParameterError, match=rf"^{signal}: constant"):
        identify.fit(method, u, y, dt, train=train, check=False, n=6, **kw)


@pytest.mark.parametrize("form", ["exponential", "free"])
def test_the_inverse_fit_learns_nothing_from_held_out_inputs(record, form):
    """The inverse-play model maps the recorded output to the recorded input:
    held-out inputs scaled and moved leave it unchanged (the delay and warm-up
    given: found, they are the forward fit's, which reads every input)."""
    u, y = record
    train = middle_block(u.size)
    u2 = u.copy()
    u2[~train] = 0.5 * u[~train] + np.ptp(u)
    kw = dict(n=6, form=form, train=train, delay=0, warmup=50)
    a = identify.fit_inverse_play(u, y, **kw)
    b = identify.fit_inverse_play(u2, y, **kw)
    probe = a.model.simulate(scan(800, 3.0, 0.3))
    np.testing.assert_allclose(probe, b.model.simulate(scan(800, 3.0, 0.3)), rtol=1e-9)


def test_a_masked_free_pi_is_the_bounded_least_squares_of_its_rows(record):
    """The free form with fixed thresholds and no delay, on a mask with two
    held-out blocks: the weights scipy's lsq_linear finds on the plays (written
    in the test) at the training rows after the warm-up."""
    u, y = record
    train = middle_block(u.size)
    train[300:500] = False
    thr = np.array([0.05, 0.15, 0.3])
    f = identify.fit_pi(u, y, form="free", thresholds=thr, delay=0, train=train)
    g0 = 1.0
    x = g0 * (u - 0.5 * (u.max() + u.min()))
    rows = np.flatnonzero(train & (np.arange(u.size) >= f.warmup))
    cols = np.column_stack([x, *[play_ref(r, x) for r in thr], np.ones(u.size)])[rows]
    k_lo = 1e-3 * np.ptp(y) / np.ptp(u)
    ref = lsq_linear(
        cols, y[rows], bounds=([k_lo, 0, 0, 0, -np.inf], np.inf), method="bvls", tol=1e-12
    )
    model = f.model
    np.testing.assert_allclose([model.k, *model.weights, model.offset], ref.x, rtol=1e-6, atol=1e-8)


def test_the_held_out_rows_are_the_validation(record):
    u, y = record
    train = middle_block(u.size)
    f = identify.fit("pi-free", u, y, train=train, n=6)
    held = np.flatnonzero(~train)
    e = f.predict(u)[held] - y[held]
    span = np.ptp(y[held])
    assert f.val_e_rms == pytest.approx(100 * np.sqrt(np.mean(e**2)) / span, rel=1e-12)
    assert f.val_e_max == pytest.approx(100 * np.max(np.abs(e)) / span, rel=1e-12)
    assert f.n_train == u.size  # simulated to the end: the last block trains
    # a mask that is every sample up to a point is the old tail split
    tail = np.arange(u.size) < 2250
    a = identify.fit("pi-free", u, y, train=tail, n=6)
    b = identify.fit("pi-free", u, y, validation=0.25, n=6)
    assert a.val_e_rms == pytest.approx(b.val_e_rms, rel=1e-12)
    # slices name the same samples as the mask
    c = identify.fit(
        "pi-free", u, y, train=[slice(0, u.size // 2), slice(u.size // 2 + u.size // 5, None)], n=6
    )
    assert c.val_e_rms == pytest.approx(f.val_e_rms, rel=1e-12)


@pytest.mark.parametrize(
    ("kwargs", "match"),
    [
        (dict(train=np.ones(10, bool)), "train: expected 3000 booleans"),
        (dict(train=np.arange(3000)), "train: expected 3000 booleans"),
        (dict(train=np.zeros(3000, bool)), "train: names no sample"),
        (dict(train=np.ones(3000, bool), validation=0.2), "validation: with train="),
    ],
)
def test_bad_train_names_the_parameter(record, kwargs, match):
    u, y = record
    with pytest.raises(ParameterError, match=match):
        identify.fit("pi-free", u, y, **kwargs)


@pytest.fixture(scope="module")
def best(record):
    u, y = record
    return identify.fit_best(u, y, n=6, levels=6)


def test_each_row_is_the_mean_over_five_contiguous_folds(record, best):
    """The pi-free row against the cross-validation written out in the test."""
    u, y = record
    w = auto_warmup(u)
    edges = np.linspace(w, u.size, 6).round().astype(int)
    span = np.ptp(y[w:])
    scores = []
    for a, b in zip(edges[:-1], edges[1:], strict=True):
        train = np.ones(u.size, bool)
        train[a:b] = False
        pred = identify.fit("pi-free", u, y, train=train, check=False, n=6).predict(u)
        scores.append(100 * np.sqrt(np.mean((pred[a:b] - y[a:b]) ** 2)) / span)
    row = next(r for r in best.rows if r["method"] == "pi-free")
    assert row["val_e_rms"] == pytest.approx(np.mean(scores), rel=1e-9)
    assert row["cv_se"] == pytest.approx(np.std(scores, ddof=1) / math.sqrt(5), rel=1e-9)
    assert best.scheme == "5-fold blocked cross-validation"


def test_the_families_side_by_side_are_the_families_one_by_one(record, best):
    """``fit_best`` fits its families on ``get_threads()`` threads: on one thread
    (as in a sweep's workers) every row, the winner and the fits' order are the
    same."""
    u, y = record
    threads = hystcomp.get_threads()
    if threads < 2:
        pytest.skip("one thread: the fixture's fit ran one by one too")
    hystcomp.set_threads(1)
    try:
        alone = identify.fit_best(u, y, n=6, levels=6)
    finally:
        hystcomp.set_threads(threads)
    assert alone.method == best.method and list(alone.fits) == list(best.fits)
    untimed = [{k: v for k, v in r.items() if k != "seconds"} for r in best.rows]
    assert [{k: v for k, v in r.items() if k != "seconds"} for r in alone.rows] == untimed
    for name, f in best.fits.items():
        np.testing.assert_array_equal(alone.fits[name].predict(u), f.predict(u))


def test_the_simplest_within_one_standard_error_wins_and_is_refit(record, best):
    u, y = record
    ok = [r for r in best.rows if r["status"] == "ok"]
    least = min(ok, key=lambda r: r["cv_mean"])
    within = [r for r in ok if r["cv_mean"] <= least["cv_mean"] + least["cv_se"]]
    assert best.method == min(within, key=lambda r: (r["params"], r["cv_mean"]))["method"]
    assert best.method != "preisach"  # the stage is a P-I of four plays
    refit = identify.fit(best.method, u, y, n=6, levels=6)
    np.testing.assert_allclose(best.fit.predict(u), refit.predict(u), rtol=0, atol=1e-12)
    row = next(r for r in best.rows if r["method"] == best.method)
    assert best.fit.val_e_rms == row["cv_mean"]
    assert best.method in best.reason and best.scheme in best.table()
    assert set(best.fits) == {r["method"] for r in ok}  # every family, fitted on all the data
    for r in ok:  # each carrying its cross-validation
        assert best.fits[r["method"]].val_e_rms == r["val_e_rms"]
        assert best.fits[r["method"]].info["cv_se"] == r["cv_se"]


def test_a_model_with_more_freedom_loses_when_it_is_no_better(record):
    """Preisach and pi-free alone: the free P-I's few weights win unless the
    grid's cross-validated error is better by more than a standard error."""
    u, y = record
    b = identify.fit_best(u, y, methods=["preisach", "pi-free"], n=6, levels=8)
    rows = {r["method"]: r for r in b.rows}
    assert rows["preisach"]["params"] > rows["pi-free"]["params"]
    if rows["pi-free"]["cv_mean"] <= rows["preisach"]["cv_mean"] + rows["preisach"]["cv_se"]:
        assert b.method == "pi-free"
    else:
        assert b.method == "preisach"


def test_leave_one_recording_out():
    """Three recordings of one stage: each held out in turn, the others fitted
    (each one's warm-up out of the cost); written out in the test for one row."""
    recs = []
    for i, (periods, phase) in enumerate([(5.0, 0.0), (7.0, 1.0), (4.0, 2.0)]):
        u = scan(1500, periods, phase)
        recs.append((u, stage_output(u, seed=10 + i)))
    b = identify.fit_best(recs, methods=["pi-free", "modified-pi"], n=6)
    assert b.scheme == "leave-one-recording-out (3 recordings)"
    u_all = np.concatenate([r[0] for r in recs])
    y_all = np.concatenate([r[1] for r in recs])
    starts = np.cumsum([0] + [r[0].size for r in recs])
    usable = np.zeros(u_all.size, bool)
    for (ui, _), a in zip(recs, starts, strict=False):
        usable[a + auto_warmup(ui) : a + ui.size] = True
    scores = []
    for (ui, _), a in zip(recs, starts, strict=False):
        lo, hi = a + auto_warmup(ui), a + ui.size
        train = usable.copy()
        train[lo:hi] = False
        pred = identify.fit("pi-free", u_all, y_all, train=train, check=False, n=6).predict(u_all)
        scores.append(
            100 * np.sqrt(np.mean((pred[lo:hi] - y_all[lo:hi]) ** 2)) / np.ptp(y_all[lo:hi])
        )
    row = next(r for r in b.rows if r["method"] == "pi-free")
    assert row["val_e_rms"] == pytest.approx(np.mean(scores), rel=1e-9)
    # Recording objects carry their sample time; different ones are refused
    r1 = hystcomp.io.Recording(recs[0][0], recs[0][1], dt=1e-3)
    r2 = hystcomp.io.Recording(recs[1][0], recs[1][1], dt=2e-3)
    with pytest.raises(ParameterError, match="dt: the recordings have different sample times"):
        identify.fit_best([r1, r2], methods=["pi-free"])
    with pytest.raises(ParameterError, match="validation: several recordings"):
        identify.fit_best(recs, validation=0.2)
    with pytest.raises(ParameterError, match=r"u\[1\]: expected a \(u, y\) pair"):
        identify.fit_best([recs[0], 3.0])


def test_the_noise_floor_and_what_is_left():
    """A P-I stage fitted by its own family is at the floor (the sensor's SIGMA,
    in percent of range); the same stage behind a lag leaves an error that
    follows the input's rate; with a drift, a slow trend."""
    u = scan()
    y = stage_output(u)
    f = identify.fit("pi-free", u, y, validation=0.25, n=6)
    assert f.noise_floor == pytest.approx(100 * SIGMA / np.ptp(y[f.warmup : f.n_train]), rel=0.25)
    assert f.at_floor and "at the floor" in f.floor_report()
    lagged = identify.fit("pi-free", u, stage_output(u, lag=0.9), validation=0.25, n=6)
    assert lagged.at_floor is False and lagged.left == "rate"
    assert "rate" in lagged.floor_report() and "rate" in lagged.summary()
    drifting = identify.fit("pi-free", u, stage_output(u, drift=0.05), validation=0.25, n=6)
    assert drifting.at_floor is False and drifting.left == "slow"


def test_progress_bar_on_stderr_only_when_asked(record, capsys, monkeypatch):
    u, y = record
    identify.fit_best(u, y, methods=["pi-free"], folds=2, progress=True)
    assert "fit_best" in capsys.readouterr().err
    identify.fit_best(u, y, methods=["pi-free"], folds=2)
    assert capsys.readouterr().err == ""  # pytest's stderr is not a terminal
    monkeypatch.setattr("sys.stderr.isatty", lambda: True, raising=False)
    monkeypatch.setenv(NO_PROGRESS_ENV, "1")
    assert use_progress(None) is False and use_progress(True) is True


def test_cli_fit_auto_several_recordings_keeps_the_table(tmp_path, capsys):
    paths = []
    for i, periods in enumerate([5.0, 7.0]):
        u = scan(1500, periods)
        y = stage_output(u, seed=20 + i)
        p = tmp_path / f"rec{i}.csv"
        p.write_text(
            "u,y\n" + "\n".join(f"{float(a)!r},{float(b)!r}" for a, b in zip(u, y, strict=True))
        )
        paths.append(str(p))
    out = tmp_path / "h.json"
    assert (
        main(
            [
                "fit",
                *paths,
                "--model",
                "auto",
                "--n",
                "6",
                "--levels",
                "6",
                "-o",
                str(out),
                "--json",
            ]
        )
        == 0
    )
    data = json.loads(capsys.readouterr().out)
    assert data["validation"] == "leave-one-recording-out (2 recordings)"
    assert data["noise_floor"] > 0 and isinstance(data["at_floor"], bool)
    prov = hystcomp.load(out).meta["provenance"]
    assert prov["validation"] == data["validation"]
    assert [c["method"] for c in prov["candidates"]] == [r["method"] for r in data["candidates"]]
    assert prov["noise_floor"] == pytest.approx(data["noise_floor"])
    assert main(["fit", *paths, "--model", "pi"]) == 2
    assert "recording: --model pi fits one recording" in capsys.readouterr().err


AYE_DT = 1 / 200
"""The aye2018 recordings' sample time, seconds (200 Hz)."""


def aye_sessions():
    """``(u1, y1, u2, y2)``: the identification run and the later session,
    command column 0 and sensor column 4, the first 100 samples skipped."""
    m = np.loadtxt(AYE / "Model_Vi_Do.dat")
    t = np.loadtxt(AYE / "Test_Vi_Do_Di.dat")
    return m[100:, 0], m[100:, 4], t[100:, 0], t[100:, 4]


@pytest.mark.skipif(not AYE.is_dir(), reason="the aye2018 recordings are not beside the checkout")
def test_aye2018_the_choice_generalizes_to_the_other_session():
    """Fitted on the identification run (first 100 samples skipped, as the
    data's own script does; 200 Hz), predicting the later session: fit_best
    picks the modified P-I with creep from rest (the stage creeps towards the
    sine's mean level over the whole run), whose cross-validated e_rms is within
    2x the recording's noise floor; it predicts the other session, offset
    removed, best of the families, and it is not the Preisach grid that the one
    tail split rewarded."""
    u1, y1, u2, y2 = aye_sessions()
    dt = AYE_DT
    b = identify.fit_best(u1, y1, dt)
    w = auto_warmup(u2)

    def session_error(model_fit):
        e = (model_fit.predict(u2) - y2)[w:]
        return 100 * np.std(e) / np.ptp(y2[w:])

    ours = session_error(b.fit)
    others = {
        r["method"]: session_error(identify.fit(r["method"], u1, y1, dt, check=False))
        for r in b.rows
        if r["status"] == "ok"
    }
    e = (b.fit.predict(u2) - y2)[w:]
    span = np.ptp(y2[w:])
    first = (b.fit.predict(u2) - y2)[:200].mean()  # re-zeroed from the first period
    raw, rezeroed = (100 * np.sqrt(np.mean(x**2)) / span for x in (e, e - first))
    print(b.table())
    print(f"{b.method} on the other session: raw {raw:.3f} %, re-zeroed {rezeroed:.3f} %")
    print("session e_rms, offset removed (% of range):")
    for name, err in others.items():
        print(f"  {name:<18} {err:6.3f}{'  <- fit_best' if name == b.method else ''}")
    assert b.method == "modified-pi-creep", b.reason
    # without dt the two families that need it are left out: the plain modified P-I
    untimed = [r for r in b.rows if not identify.METHODS[r["method"]].needs_dt]
    assert _pick(untimed, "e_rms")[0] == "modified-pi"
    # the floor, three ways: the smoothing residual fit_best reports, the
    # differences of consecutive periods (the 1 Hz sine repeats every 200
    # samples) and the quiet stretch of the other session (the input held)
    floor = b.fit.val_noise_floor
    periods = identify.noise_floor(y1[w : w + 7600], period=200) / np.ptp(y1[w:]) * 100
    quiet = identify.noise_floor(y2, quiet=(3950, 4450)) / np.ptp(y1[w:]) * 100
    assert periods == pytest.approx(floor, rel=0.1) and quiet == pytest.approx(floor, rel=0.1)
    assert b.fit.val_e_rms <= 2.0 * floor, (b.fit.val_e_rms, floor)
    assert b.fit.val_e_rms <= 0.30
    assert rezeroed <= 1.0
    assert ours <= 0.62
    assert ours <= 0.93 * others["modified-pi"]
    assert ours <= 1.1 * min(others.values()), (b.method, ours, others)


@pytest.mark.skipif(not AYE.is_dir(), reason="the aye2018 recordings are not beside the checkout")
def test_aye2018_what_the_errors_are_made_of():
    """The identification run creeps (its period means rise), so the best any
    model of the input alone can do on the folds, the mean period of the
    training folds, is above 2x the floor; the other session's error is the
    loops it extrapolates to and the delay one sine cannot determine."""
    u1, y1, u2, y2 = aye_sessions()
    w1, w2 = auto_warmup(u1), auto_warmup(u2)
    span1, span2 = np.ptp(y1[w1:]), np.ptp(y2[w2:])
    P = 200  # the 1 Hz sine's period, samples: the input repeats exactly
    assert np.array_equal(u1[w1 + P :], u1[w1:-P])
    means = y1[w1 : w1 + 38 * P].reshape(38, P).mean(axis=1)
    rise = means[-1] - means[0]
    folds = _blocked_folds(u1, y1, 5)
    phase = (np.arange(u1.size) - w1) % P
    periodic = []
    for f in folds:
        train = f.train.copy()
        train[:w1] = False
        mean = np.array([y1[train & (phase == k)].mean() for k in range(P)])
        e = mean[phase[f.held]] - y1[f.held]
        periodic.append(100 * np.sqrt(np.mean(e**2)) / f.span)
    floor = 100 * identify.noise_floor(y1) / span1
    print(
        f"period means rise by {rise:.3f} units; mean period on the folds {np.mean(periodic):.3f} %"
    )
    assert 0.45 < rise < 0.65
    assert 2.0 * floor < np.mean(periodic) < 0.40

    def other(fit):
        e = (fit.predict(u2) - y2)[w2:]
        return e - e.mean()

    chosen = identify.fit_modified_pi_creep(u1, y1, AYE_DT)
    e = other(chosen)
    slow = np.convolve(e, np.ones(P) / P, mode="same")
    own = identify.fit_modified_pi_creep(u2, y2, AYE_DT)
    rows = {}
    for d in (3, 4):
        cv = []
        for f in folds:
            fd = identify.fit_modified_pi_creep(u1, y1, AYE_DT, delay=d, train=f.train)
            held = fd.predict(u1)[f.held] - y1[f.held]
            cv.append(100 * np.sqrt(np.mean(held**2)) / f.span)
        e_d = other(identify.fit_modified_pi_creep(u1, y1, AYE_DT, delay=d))
        rows[d] = (np.mean(cv), 100 * np.std(e_d) / span2)
    print(
        f"other session {100 * np.std(e) / span2:.3f} %: slow {100 * np.std(slow) / span2:.3f}, "
        f"the rest {100 * np.std(e - slow) / span2:.3f}; fitted on itself "
        f"{100 * np.std(other(own)) / span2:.3f} %; delay 3: CV {rows[3][0]:.3f}, other "
        f"{rows[3][1]:.3f}; delay 4: CV {rows[4][0]:.3f}, other {rows[4][1]:.3f}"
    )
    assert chosen.delay == 4
    assert 100 * np.std(e - slow) / span2 > 0.45  # the loops, well above the floor
    assert 100 * np.std(other(own)) / span2 < 0.36
    assert abs(rows[3][0] - rows[4][0]) < 0.01  # the run barely tells the delays apart
    assert rows[3][1] < 0.52 < 0.57 < rows[4][1]  # the other session does
