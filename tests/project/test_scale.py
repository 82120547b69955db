"""Scale invariance: the same model written in metres and volts, in
nanometres and millivolts, and at 1e3 V ranges gives the same results relative
to its range — forward, inverse, Preisach and the closed loop — and the
inverses stay accurate (1e-9 of range) at the ends of the range and at
reversals.

Units: an input unit ``a`` (1 = volt, 1e3 = millivolt) and an output unit ``b``
(1 = the model's own, 1e9 = nanometre when the model is in metres). Every
parameter is rescaled as its unit says; nothing else changes.
"""

from __future__ import annotations

import numpy as np
import pytest

import hystcomp as hc
from hystcomp.stages import repetitive_stage, shan_leang_hysteresis

# (name, input unit a, output unit b, base input range in V, base output scale)
UNITS = [
    ("V_m", 1.0, 1e-6, 2.0),  # metres: a 10 um stage has outputs ~1e-6
    ("mV_nm", 1e3, 1e3, 2.0),  # millivolts in, nanometres out
    ("kV_range", 1.0, 1.0, 1e3),  # a 1e3 V range (inputs scaled by 500)
    ("uV_pm", 1e6, 1e6, 2.0),  # microvolts and picometres: large numbers
]


def pi_scaled(H: hc.PrandtlIshlinskii, a: float, b: float) -> hc.PrandtlIshlinskii:
    """``H`` with inputs in units ``a`` times smaller and outputs ``b`` times:
    ``H'[a u] = b H[u]``. The plays' input ``f`` is scaled with the input."""
    return hc.PrandtlIshlinskii(
        H.thresholds * a,
        H.weights * (b / a),
        k=H.k * (b / a),
        g0=H.g0,
        g1=H.g1 * a,
        offset=H.offset * b,
    )


def triangle_with_reversals(lo, hi, n=4001):
    """Full sweeps touching both ends, small reversals near each end and in the
    middle, and a decaying tail: every kind of turning point."""
    span = hi - lo
    pts = [
        0.5 * (lo + hi),
        hi,
        lo,
        hi,
        hi - 1e-9 * span,
        hi,
        lo + 1e-9 * span,
        lo,
        lo + 0.3 * span,
        lo + 0.2999 * span,
        hi - 1e-6 * span,
        lo + 1e-6 * span,
        0.5 * (lo + hi) + 1e-7 * span,
        0.5 * (lo + hi),
    ]
    seg = n // (len(pts) - 1)
    return np.concatenate(
        [np.linspace(p, q, seg, endpoint=False) for p, q in zip(pts[:-1], pts[1:], strict=True)]
        + [[pts[-1]]]
    )


@pytest.mark.parametrize(("name", "a", "b", "vrange"), UNITS, ids=[u[0] for u in UNITS])
def test_prandtl_ishlinskii_and_inverse_scale(name, a, b, vrange):
    H = shan_leang_hysteresis()
    scale_in = vrange / 2.0  # Shan & Leang's model is fitted over +-2 V
    # The 1e3 V case: the same model stretched to +-1e3 V (input and output).
    base = pi_scaled(H, scale_in, scale_in) if scale_in != 1 else H
    Hs = pi_scaled(base, a, b)
    u = triangle_with_reversals(-vrange, vrange)
    v = base.simulate(u)
    vs = Hs.simulate(a * u)
    span = np.ptp(v)
    assert span > 1.5 * vrange  # the stretched model spans its range
    np.testing.assert_allclose(vs / b, v, rtol=0, atol=1e-12 * span)
    # The exact inverse in each unit system, and its round trip at every sample
    # (reversals and both ends included).
    inv, invs = base.inverse(), Hs.inverse()
    back, backs = inv.simulate(v), invs.simulate(vs)
    np.testing.assert_allclose(backs / a, back, rtol=0, atol=1e-12 * 2 * vrange)
    for got, want, rng in ((back, u, 2 * vrange), (backs, a * u, 2 * vrange * a)):
        err = np.abs(got - want) / rng
        assert err.max() <= 1e-9, (name, err.max(), int(err.argmax()))


@pytest.mark.parametrize(("name", "a", "b", "vrange"), UNITS, ids=[u[0] for u in UNITS])
@pytest.mark.parametrize("density", ["cell", "relay"])
def test_preisach_and_inverse_scale(name, a, b, vrange, density):
    base = hc.Preisach.gaussian(
        40, 0.0, vrange, output_range=50.0, hysteresis_percent=12.0, density=density
    )
    P = hc.Preisach(base.weights, 0.0, vrange, density=density)
    Ps = hc.Preisach(base.weights * b, 0.0, vrange * a, density=density)
    assert Ps.output_range == pytest.approx(P.output_range * b, rel=1e-12)
    assert Ps.hysteresis_percent == pytest.approx(P.hysteresis_percent, rel=1e-9)
    u = triangle_with_reversals(0.0, vrange)
    v, vs = P.simulate(u), Ps.simulate(a * u)
    R = P.output_range
    np.testing.assert_allclose(vs / b, v, rtol=0, atol=1e-12 * R)
    if density == "relay":
        return  # the relay inverse returns grid lines; compared in test_preisach.py
    # Desired outputs from saturation to saturation, through reversals near
    # both ends (1e-9 of range from +-W) and exactly at +-W.
    W = 0.5 * R
    vd = triangle_with_reversals(-W, W)
    for model, scale in ((P, 1.0), (Ps, b)):
        inv = model.inverse()
        ud = inv.simulate(vd * scale)
        assert ud.min() >= model.u_min and ud.max() <= model.u_max
        err = np.abs(model.simulate(ud) - vd * scale) / (R * scale)
        assert err.max() <= 1e-9, (name, err.max(), int(err.argmax()), vd[err.argmax()])
        if scale == 1.0:
            ref = ud
        else:
            np.testing.assert_allclose(ud / a, ref, rtol=0, atol=1e-9 * vrange)


@pytest.mark.parametrize(("name", "a", "b", "vrange"), UNITS, ids=[u[0] for u in UNITS])
def test_closed_loop_scale(name, a, b, vrange):
    """PID + RC + H^-1 + H + G on Shan & Leang's stage, with the actuator voltage in
    units ``a`` (and stretched to +-vrange) and the position in units ``b`` (um
    in the base case). With H^-1 in front of H the PID commands H's output, so
    its gains scale by 1/b; H's input scales by a; G's gain by b. The tracking
    error in percent of range is the same."""
    st = repetitive_stage()
    s = vrange / 2.0
    H0 = pi_scaled(st.H, s, 1.0) if s != 1 else st.H  # inputs over +-vrange V
    pid0 = st.paper_pid()
    rc = hc.RepetitiveControl.with_cutoff(400, 1.5, 250.0, st.dt, m1=6)
    Hs = pi_scaled(H0, a, 1.0)
    Gs = hc.DiscreteTF(st.G.num * b, st.G.den, st.G.dt)
    pids = hc.PID(pid0.kp / b, pid0.ki / b, pid0.kd / b, pid0.dt)
    ph = np.arange(400) / 400
    r = 4.0 * np.tile(np.where(ph < 0.5, 4 * ph - 1, 3 - 4 * ph), 12)
    base = hc.simulate_loop(hc.Cascade(H0, st.G), r, pid0, rc=rc, feedforward=H0.inverse())
    scaled = hc.simulate_loop(hc.Cascade(Hs, Gs), r * b, pids, rc=rc, feedforward=Hs.inverse())
    np.testing.assert_allclose(scaled.y / b, base.y, rtol=0, atol=1e-9 * 8.0)
    np.testing.assert_allclose(scaled.u / a, base.u, rtol=0, atol=1e-9 * 2 * vrange)
    assert np.abs(base.u).max() > 0.5 * vrange  # the stretched stage uses its range
    assert scaled.e_max == pytest.approx(base.e_max, rel=1e-6)
    assert scaled.e_rms == pytest.approx(base.e_rms, rel=1e-6)
    assert base.e_max < 3.0  # and the loop tracks (Table I's PID+RC+H^-1 row)
