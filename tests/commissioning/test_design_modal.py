"""``design`` on the lightly damped simulated stages (hystcomp.stages), which no
default here was tuned for, with several noise draws: the figures it reports
against the true stage's, computed here from the true stage's own parts."""

from __future__ import annotations

import numpy as np
import pytest

import hystcomp
from helpers import run_true
from hystcomp.commissioning._frf import measured_frf
from hystcomp.stages import lightly_damped_stage, off_axis_stage

F = 25.0
CASES = [(lightly_damped_stage, 1), (lightly_damped_stage, 2), (off_axis_stage, 1)]


@pytest.fixture(scope="module")
def designs():
    out = []
    for make, seed in CASES:
        stage = make()
        ex = hystcomp.excitation(stage.dt, *stage.input_range)
        y = stage.record(ex.u, seed=seed)
        out.append((stage, ex, y, hystcomp.design(ex.u, y, stage.dt, F)))
    return out


def true_slopes(stage, ex):
    """Smallest (1st percentile), nominal (range over range) and largest (99th)
    local slope of the true H over the hysteresis segment."""
    a, b = ex.segments["hysteresis"]
    x = stage.H.simulate(ex.u[:b])[a:b]
    du, dx = np.diff(ex.u[a:b]), np.diff(x)
    s = dx[du != 0] / du[du != 0]
    lo, hi = np.percentile(s, [1.0, 99.0])
    return lo, np.ptp(x) / np.ptp(ex.u[a:b]), hi


def true_gain_margin(stage, pid, k):
    """1 / |L| where the true loop ``L = k C(z) G_true(z)`` crosses the negative
    real axis, the least over a dense grid."""
    w = np.linspace(1e-5, np.pi, 400_001)[:-1]
    z = np.exp(1j * w)
    C = pid.kp + pid.ki * z / (z - 1) + pid.kd * (z - 1) / z
    num, den = np.asarray(stage.linear.num), np.asarray(stage.linear.den)
    zi = 1 / z
    G = np.polyval(num[::-1], zi) / np.polyval(den[::-1], zi)
    L = k * C * G
    cross = np.flatnonzero((np.diff(np.sign(L.imag)) != 0) & (L.real[:-1] < 0))
    return float(np.min(1 / np.abs(L[cross]))) if cross.size else np.inf


def test_measured_noise_within_a_factor_2(designs):
    for stage, _, _, d in designs:
        print(
            f"\n{stage.name}: noise_rms {d.noise_rms:.4g} (true {stage.noise_rms:g}), "
            f"model error {d.settings['model_error_rms']:.4g}"
        )
        assert d.settings["noise_rms"] == d.noise_rms
        assert 0.5 * stage.noise_rms <= d.noise_rms <= 2 * stage.noise_rms
        # the model error is G's validation residual, not the noise
        assert d.settings["model_error_rms"] > d.noise_rms


def test_g_holds_the_first_mode(designs):
    for stage, _, _, d in designs:
        f = np.linspace(100.0, 0.45 / stage.dt, 50_000)
        _, g_true = stage.G.freqresp(2 * np.pi * f)
        _, g = d.G.freqresp(2 * np.pi * f)
        i, j = np.argmax(np.abs(g_true)), np.argmax(np.abs(g))
        print(
            f"\n{stage.name}: G's peak {abs(g[j]):.3g} at {f[j]:.0f} Hz "
            f"(true {abs(g_true[i]):.3g} at {f[i]:.0f} Hz), {d.dynamics.method}"
        )
        assert f[j] == pytest.approx(f[i], rel=0.02)
        assert abs(g[j]) == pytest.approx(abs(g_true[i]), rel=0.2)


def test_reported_gain_margins_within_20_percent_of_the_true(designs):
    """Both rows of margins, on G and on the measured FRF, against the true loop's;
    the design meets the stated margins (2, 45 degrees) on both."""
    for stage, ex, _, d in designs:
        assert len(d.margins) == len(d.frf_margins) == 3
        for on, rows in (("G", d.margins), ("the measured FRF", d.frf_margins)):
            for row, k in zip(rows, true_slopes(stage, ex), strict=True):
                true = true_gain_margin(stage, d.pid, k)
                print(
                    f"\n{stage.name}: {row['slope']} slope: gain margin on {on} "
                    f"{row['gain_margin']:.3f}, true {true:.3f}"
                )
                assert row["gain_margin"] == pytest.approx(true, rel=0.2)
                assert row["gain_margin"] >= 2.0 and row["phase_margin"] >= 45.0


def test_frf_and_its_standard_deviation(designs):
    for stage, ex, y, d in designs:
        f = d.frf.frequency_hz
        assert f[0] == pytest.approx(10.0) and np.allclose(np.diff(f), 10.0)
        assert f[-1] <= 0.25 / stage.dt  # the multisine's band, half of Nyquist
        _, g = stage.linear.freqresp(2 * np.pi * f)
        # through the fitted H: the hysteresis model's small-signal gain included
        err = np.abs(d.frf.response - g) / np.abs(g)
        assert np.median(err) < 0.1
        # the estimator itself, through the true H: within its standard deviation
        x = stage.H.simulate(ex.u)
        frf = measured_frf(ex.u, x, y, ex.segments["dynamics"], stage.dt)
        z = np.abs(frf.response - g) / frf.std
        print(
            f"\n{stage.name}: the design's FRF against the true G: median error "
            f"{100 * np.median(err):.2f} %; through the true H: median "
            f"{np.median(z):.2f} standard deviations"
        )
        assert np.median(z) < 2.0 and np.mean(z < 4.0) > 0.95
        # white noise of sd sigma gives E|N_k|^2 = P sigma^2 in a period's FFT; the
        # mean of n periods has sd sigma sqrt(P / n); G's over |X_k|
        P = int(round(0.1 / stage.dt))
        a = ex.segments["dynamics"][0] + 2 * P
        X = np.fft.rfft(x[a : a + P])
        lines = np.rint(f * P * stage.dt).astype(int)
        expected = stage.noise_rms * np.sqrt(P / frf.periods) / np.abs(X[lines])
        assert np.median(frf.std / expected) == pytest.approx(1.0, rel=0.2)


def test_predicted_e_max_within_a_factor_1_5_of_the_measured(designs):
    for stage, _, _, d in designs:
        assert d.settings["preview"] is True
        r = d.reference
        N = d.settings["period"]
        e = run_true(stage, d.controller, r, seed=7)
        measured = 100 * float(np.abs(e[-N:]).max()) / float(np.ptp(r))
        predicted = d.predicted["e_max"]
        print(
            f"\n{stage.name}: {d.name} at {F:g} Hz: predicted e_max {predicted:.3f} %, "
            f"on the true stage {measured:.3f} %"
        )
        assert measured / 1.5 <= predicted <= 1.5 * measured


def test_moved_modes_moves_the_poles_as_the_stage_would():
    """The modes of G moved by frequency and damping scales have the poles of the
    same stage built with its modes moved (ZOH of the continuous modes, written
    in the stage), the static gain kept."""
    from hystcomp.commissioning._robust import moved_modes

    stage = lightly_damped_stage()
    G = stage.linear
    for kf, kd in ((0.8, 0.5), (1.2, 2.0)):
        moved = lightly_damped_stage(modes=tuple((f * kf, z * kd, g) for f, z, g in stage.modes))
        got = np.sort_complex(np.roots(moved_modes(G, kf, kd).den))
        want = np.sort_complex(np.roots(moved.linear.den))
        np.testing.assert_allclose(got, want, rtol=0, atol=1e-7)  # roots of degree 8
        assert moved_modes(G, kf, kd).dcgain() == pytest.approx(G.dcgain(), rel=1e-6)


def test_robustness_predicts_the_stage_with_its_modes_moved(designs):
    """Design.robustness on the identified model against the true stage rebuilt
    with its modes moved, the same deployed controller run on it: the predicted
    e_max within a factor 1.5 (a runaway included), and a loop it calls unstable
    does worse there than the nominal."""
    for stage, _, _, d in (designs[0], designs[2]):
        r, N = d.reference, d.settings["period"]
        rows = d.robustness((0.8, 1.2), (1.0, 0.5))
        nominal = rows[0]
        assert (nominal["frequency_scale"], nominal["damping_scale"]) == (1.0, 1.0)
        assert nominal["e_max"] == pytest.approx(d.predicted["e_max"], rel=1e-9)
        for row in rows[1:]:
            kf, kd = row["frequency_scale"], row["damping_scale"]
            true = type(stage)(
                **{
                    **stage.__dict__,
                    "modes": tuple((f * kf, z * kd, g) for f, z, g in stage.modes),
                }
            )
            with np.errstate(all="ignore"):
                e = run_true(true, d.controller, r, seed=7)
            measured = 100 * float(np.abs(e[-N:]).max()) / float(np.ptp(r))
            print(
                f"\n{stage.name}: modes f x{kf:g}, damping x{kd:g}: predicted e_max "
                f"{row['e_max']:.3f} % (stable: {row['stable']}), true stage {measured:.3f} %"
            )
            assert measured / 1.5 <= row["e_max"] <= 1.5 * measured
            if not row["stable"]:  # a loop it calls unstable is worse there than nominal
                assert measured > nominal["e_max"]


@pytest.fixture(scope="module")
def robust_designs():
    out = []
    for make in (lightly_damped_stage, off_axis_stage):
        stage = make()
        ex = hystcomp.excitation(stage.dt, *stage.input_range)
        y = stage.record(ex.u, seed=1)
        out.append((stage, hystcomp.design(ex.u, y, stage.dt, F, robust=True)))
    return out


def test_a_robust_design_holds_on_the_true_stage_with_its_modes_moved(robust_designs):
    """design(robust=True): the margins hold at every vertex of the moved modes
    (the stated 2 and 45 degrees, python-control's figures), and the deployed
    controller on the true stage rebuilt with its modes 20 % off and half their
    damping stays within 3x the nominal predicted e_max."""
    for stage, d in robust_designs:
        assert d.settings["robust"] is True
        rows = d.robustness()
        assert all(r["stable"] for r in rows)
        assert min(r["gain_margin"] for r in rows) >= 0.98 * d.settings["gain_margin"]
        assert min(r["phase_margin"] for r in rows) >= d.settings["phase_margin"]
        nominal = rows[0]["e_max"]
        r, N = d.reference, d.settings["period"]
        for kf in (0.8, 1.2):
            true = type(stage)(
                **{
                    **stage.__dict__,
                    "modes": tuple((f * kf, z * 0.5, g) for f, z, g in stage.modes),
                }
            )
            e = run_true(true, d.controller, r, seed=7)
            measured = 100 * float(np.abs(e[-N:]).max()) / float(np.ptp(r))
            print(
                f"\n{stage.name}, robust design: nominal e_max {nominal:.3f} %; true stage with "
                f"modes x{kf:g}, damping x0.5: {measured:.3f} %"
            )
            assert measured <= 3 * nominal
