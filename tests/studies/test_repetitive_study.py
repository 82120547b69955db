"""Shan & Leang's studies on the built-in stage, held to Table I."""

from __future__ import annotations

import numpy as np
import pytest

from hystcomp import studies
from hystcomp.stages import repetitive_stage
from hystcomp.studies import TABLE_I


@pytest.fixture(scope="module")
def table():
    return studies.repetitive()


def test_stage_uses_the_fitted_pi_parameters_and_static_gain(table):
    st = repetitive_stage()
    # H is the paper's P-I model: thresholds rho j, weights lam exp(-delta r) rho.
    r = 0.0919 * np.arange(1, 9)
    np.testing.assert_allclose(st.H.thresholds, r)
    np.testing.assert_allclose(st.H.weights, 0.0211 * np.exp(6.2904 * r) * 0.0919)
    assert (st.H.g0, st.H.g1, st.H.k) == (0.7938, 0.0295, 1.0)
    # +-2 V spans about 10 um (section IV-B), G has the documented static gain.
    u = 2 * np.sin(np.linspace(0, 4 * np.pi, 40000))
    y = st.simulate(u)
    assert 9.0 < np.ptp(y[20000:]) < 11.0
    assert st.G.dcgain() == pytest.approx(2.5, rel=1e-9)


def test_controllers_are_ordered_at_every_frequency(table):
    for f in (5, 10, 25):
        e = [table.row(c, f)["e_max"] for c in studies._repetitive.CONTROLLERS]
        assert e[0] > e[1] > e[2] > e[3], (f, e)


def test_pid_row_within_factor_1_5_of_table_i(table):
    for f in (5, 10, 25):
        ours, paper = table.row("PID", f)["e_max"], TABLE_I["PID"][f][0]
        assert paper / 1.5 <= ours <= paper * 1.5, (f, ours, paper)


def test_pid_rc_within_factor_2_and_compensated_25hz_at_most_paper(table):
    for f in (5, 10, 25):
        ours, paper = table.row("PID+RC", f)["e_max"], TABLE_I["PID+RC"][f][0]
        assert paper / 2 <= ours <= paper * 2, (f, ours, paper)
    assert table.row("PID+RC+H^-1", 25)["e_max"] <= 1.72


def test_inverse_makes_rc_converge_faster_at_25hz(table):
    assert table.row("PID+RC+H^-1", 25)["converge_s"] < table.row("PID+RC", 25)["converge_s"]


def test_rc_settings_satisfy_the_exact_condition(table):
    for f, verdict in table.stability.items():
        assert verdict.ok, f
        assert 1.5 < verdict.k_rc_max


def test_errors_are_steady_state_over_the_last_period(table):
    res = table.loops[("PID+RC", 25)]
    n = res.period
    last = res.e[-n:]
    assert table.row("PID+RC", 25)["e_max"] == pytest.approx(
        100 * np.abs(last).max() / np.ptp(res.r)
    )


def test_stability_study_inverse_restores_linear_behaviour():
    st = studies.stability()
    assert 1.0 < st.margin < 1.1
    g, hg, ihg = (st.cases[k] for k in ("G", "H+G", "H^-1+H+G"))
    np.testing.assert_allclose(ihg["result"].y, g["result"].y, atol=1e-9)
    assert hg["last"] > g["last"]  # hysteresis in the loop costs tracking accuracy


def test_describing_margin_of_a_linear_operator_equals_the_root_locus_margin():
    """Cross-check: for H = c*identity the describing-function margin is the
    gain margin found from the closed-loop polynomial's roots, divided by c."""
    from hystcomp import PrandtlIshlinskii
    from hystcomp.studies._repetitive import describing_margins, gain_margin

    st = repetitive_stage()
    pid = st.paper_pid(kp=6.0)
    lin = PrandtlIshlinskii([0.1], [0.0], k=1.0, g0=0.5)
    (df,) = describing_margins(st.G, pid, lin, [1.0])
    assert df == pytest.approx(gain_margin(st.G, pid) / 0.5, rel=1e-3)


def test_hysteresis_eats_the_margin_and_the_inverse_restores_it():
    st = studies.stability()
    assert st.margin > 1.0 > st.margin_with_hysteresis
    # Small oscillations see only the plays' linear part g0 k < 1: more margin there.
    assert st.df_margins[0] > st.margin


def test_repetitive_stage_is_a_full_stage(tmp_path):
    """A stage has H, G, dt, seeded noise, an input range and trial(u);
    it saves and loads like every model."""
    import hystcomp

    st = repetitive_stage(noise_rms=0.01, seed=3)
    path = hystcomp.save(st, tmp_path / "stage.json")
    back = hystcomp.load(path)
    assert back == st and back.sensor_gain == st.sensor_gain
    u = np.linspace(0, 1.5, 500)
    a, b = back.trial(u), st.trial(u)
    np.testing.assert_array_equal(a, b)  # same seed, same trial number: same noise
    assert st.input_range == (-5.0, 5.0)
    np.testing.assert_array_equal(st.simulate(u), st.plant.simulate(u))
