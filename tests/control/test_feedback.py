"""Feedback: DiscreteTF, PID, repetitive control, the closed loop and the RC
stability test, each checked against an independent computation (scipy.signal,
python-control, or the paper's equations written out here)."""

from __future__ import annotations

import math
import pickle

import control
import numpy as np
import pytest
from hypothesis import given
from hypothesis import strategies as st
from scipy import signal

import hystcomp as hc
from hystcomp import ParameterError

DT = 1e-4


def random_stable_den(rng, order, rmax=0.95):
    """A monic z^-1 polynomial with random roots inside radius ``rmax``."""
    roots = []
    while len(roots) < order:
        if order - len(roots) >= 2 and rng.random() < 0.6:
            r, th = rmax * math.sqrt(rng.random()), rng.uniform(0, math.pi)
            roots += [r * np.exp(1j * th), r * np.exp(-1j * th)]
        else:
            roots.append(rng.uniform(-rmax, rmax))
    return np.real(np.poly(roots))


def triangle(period, periods):
    ph = np.arange(period) / period
    return np.tile(np.where(ph < 0.5, 4 * ph - 1, 3 - 4 * ph), periods)


def flexure(zr=0.9, th=0.2):
    """A second-order plant with unit DC gain (poles zr e^{+-j th})."""
    ag = np.array([1.0, -2 * zr * math.cos(th), zr * zr])
    dc = ag.sum()
    return hc.DiscreteTF([0.0, 0.5 * dc, 0.5 * dc], ag, DT)


# ---------------------------------------------------------------- DiscreteTF


def test_simulate_equals_lfilter_on_random_stable_filters():
    rng = np.random.default_rng(1)
    for _ in range(60):
        order = int(rng.integers(1, 7))
        den = random_stable_den(rng, order) * rng.uniform(0.5, 2.0)
        num = rng.normal(size=int(rng.integers(1, order + 2)))
        u = rng.normal(size=500)
        G = hc.DiscreteTF(num, den, DT)
        want = signal.lfilter(num, den, u)
        np.testing.assert_allclose(G.simulate(u), want, rtol=1e-10, atol=1e-10)


def test_freqresp_poles_zeros_dcgain_against_scipy():
    rng = np.random.default_rng(2)
    for _ in range(20):
        den = random_stable_den(rng, 4)
        num = np.concatenate([[0.0], rng.normal(size=3)])
        G = hc.DiscreteTF(num, den, DT)
        w, h = G.freqresp(n=256)
        wz, hz = signal.freqz(num, den, worN=256)
        np.testing.assert_allclose(w * DT, wz, rtol=1e-12, atol=1e-15)
        np.testing.assert_allclose(h, hz, rtol=1e-9, atol=1e-12)
        # Positive powers of z over a common degree (no leading zeros for scipy).
        num_z = np.trim_zeros(np.r_[num, np.zeros(den.size - num.size)], "f")
        z, p, _ = signal.tf2zpk(num_z, den)
        np.testing.assert_allclose(np.sort_complex(G.poles()), np.sort_complex(p), atol=1e-9)
        np.testing.assert_allclose(np.sort_complex(G.zeros()), np.sort_complex(z), atol=1e-9)
        assert G.dcgain() == pytest.approx(num.sum() / den.sum(), rel=1e-12)
    integrator = hc.DiscreteTF([0.0, 1.0], [1.0, -1.0], DT)
    assert integrator.dcgain() == math.inf


def test_python_control_round_trip_and_response():
    G = hc.DiscreteTF([0.0, 0.2, 0.1], [1.0, -1.3, 0.5], DT)
    sys = G.to_control()
    assert sys.dt == DT
    u = np.sin(np.arange(300) * 0.05)
    t = np.arange(300) * DT
    resp = control.forced_response(sys, T=t, U=u)
    np.testing.assert_allclose(G.simulate(u), np.squeeze(resp.outputs), atol=1e-12)
    back = hc.DiscreteTF.from_control(sys)
    np.testing.assert_allclose(back.simulate(u), G.simulate(u), atol=1e-12)
    ss_back = hc.DiscreteTF.from_control(G.to_statespace())
    np.testing.assert_allclose(ss_back.simulate(u), G.simulate(u), atol=1e-10)
    # A python-control system with relative degree 2 keeps its delays.
    d2 = hc.DiscreteTF.from_control(control.tf([1.0], [1.0, -0.5, 0.0], DT))
    np.testing.assert_allclose(d2.simulate([1, 0, 0, 0]), [0, 0, 1, 0.5])
    with pytest.raises(ParameterError, match="sys.dt"):
        hc.DiscreteTF.from_control(control.tf([1.0], [1.0, 1.0]))


def test_zero_order_hold_discretisation():
    # A 2 kHz resonance with 5 % damping, as python-control samples it.
    wn, zeta = 2 * math.pi * 2000, 0.05
    num, den = [wn**2], [1.0, 2 * zeta * wn, wn**2]
    G = hc.DiscreteTF.from_continuous((num, den), DT)
    assert G.is_strictly_proper
    ref = control.sample_system(control.tf(num, den), DT, method="zoh")
    u = np.ones(400)
    t = np.arange(400) * DT
    want = np.squeeze(control.forced_response(ref, T=t, U=u).outputs)
    np.testing.assert_allclose(G.simulate(u), want, atol=1e-10)
    # The same from a continuous python-control system and from scipy.signal.lti.
    for sys in (control.tf(num, den), signal.lti(num, den)):
        np.testing.assert_allclose(
            hc.DiscreteTF.from_continuous(sys, DT).simulate(u), want, atol=1e-10
        )
    assert G.dcgain() == pytest.approx(1.0, rel=1e-9)


# ----------------------------------------------------------------------- PID


@pytest.mark.parametrize("kp,ki,kd", [(8.5, 1.0, 4.0), (1.0, 1.0, 4.0), (0.3, 0.02, -0.1)])
def test_pid_equals_the_papers_transfer_function(kp, ki, kd):
    # Gc(z) = Kp + Ki z/(z-1) + Kd (z-1)/z built by python-control's algebra.
    z = control.tf([1.0, 0.0], [1.0], DT)
    gc = kp + ki * z / (z - 1) + kd * (z - 1) / z
    e = np.random.default_rng(3).normal(size=200)
    t = np.arange(200) * DT
    want = np.squeeze(control.forced_response(gc, T=t, U=e).outputs)
    pid = hc.PID(kp, ki, kd, DT)
    np.testing.assert_allclose(pid.simulate(e), want, rtol=1e-9, atol=1e-9)
    # Impulse response by hand: Kp + Ki + Kd, Ki - Kd, Ki, Ki, ...
    np.testing.assert_allclose(pid.simulate([1, 0, 0, 0]), [kp + ki + kd, ki - kd, ki, ki])
    np.testing.assert_allclose(pid.tf().simulate(e), want, rtol=1e-9, atol=1e-9)
    # And scipy's impulse response of the same Gc in positive powers of z:
    # ((Kp + Ki + Kd) z^2 - (Kp + 2 Kd) z + Kd) / (z^2 - z).
    _, (h,) = signal.dimpulse(([kp + ki + kd, -kp - 2 * kd, kd], [1.0, -1.0, 0.0], DT), n=50)
    h = np.squeeze(h)  # (scipy may return one sample fewer than asked: float time grid)
    imp = np.zeros(h.size)
    imp[0] = 1.0
    assert h.size >= 40
    np.testing.assert_allclose(pid.simulate(imp), h, rtol=1e-12, atol=1e-12)


def test_pid_limits_and_anti_windup():
    pid = hc.PID(0.0, 1.0, 0.0, DT, limits=(-1.0, 1.0))
    e = np.concatenate([np.ones(100), -0.5 * np.ones(3)])
    u = pid.simulate(e)
    assert np.all(u[:100] == 1.0)
    # Conditional integration: the integral held at 1, so one negative sample
    # brings the output back inside the range (unlimited it would be 99.5).
    np.testing.assert_allclose(u[100:], [0.5, 0.0, -0.5])
    assert hc.PID(0.0, 1.0, 0.0, DT).simulate(e)[100] == 99.5
    one_sided = hc.PID(2.0, 0.1, 0.0, DT, limits=(None, 0.5))
    assert one_sided.simulate(np.full(10, 3.0)).max() == 0.5
    assert one_sided.simulate(np.full(10, -3.0)).min() < -6


# ---------------------------------------------------------------- repetitive


def test_q_from_cutoff_meets_its_specification():
    a, b = hc.q_from_cutoff(250.0, DT)
    assert a + abs(b) == pytest.approx(1.0, abs=1e-15)
    assert a / (1 + b) == pytest.approx(1.0, abs=1e-12)
    assert (a, b) == pytest.approx((0.14508, -0.85492), abs=1e-5)
    _, h = signal.freqz([0.0, a], [1.0, b], worN=[2 * math.pi * 250 * DT])
    assert abs(h[0]) == pytest.approx(1 / math.sqrt(2), rel=1e-12)


@pytest.mark.parametrize("period,m1,m2,k", [(400, 6, 0, 1.5), (50, 3, 4, 0.7), (9, 0, 7, 1.0)])
def test_rc_alone_equals_its_block_diagram(period, m1, m2, k):
    """Impulse response of the RC from e to its output against python-control's
    block algebra of Fig. 1(a): A/E = positive feedback of Q z^m1 z^-N around 1,
    output k z^m2 A."""
    a, b = hc.q_from_cutoff(300.0, DT)
    rc = hc.RepetitiveControl(period, k, (a, b), m1=m1, m2=m2)
    z = control.tf([1.0, 0.0], [1.0], DT)
    Q = control.tf([a], [1.0, b], DT)
    delay = control.tf([1.0], [1.0] + [0.0] * (period - m1), DT)  # z^m1 z^-N
    A_over_E = control.feedback(Q * delay, 1, sign=1)
    lead = control.tf([1.0] + [0.0] * m2, [1.0], DT)  # z^m2
    out = k * lead * A_over_E
    n = 3 * period + 20
    imp = np.zeros(n)
    imp[0] = 1.0
    want = np.squeeze(control.forced_response(out, T=np.arange(n) * DT, U=imp).outputs)
    got = rc.simulate(imp)
    np.testing.assert_allclose(got, want, atol=1e-12)
    first = period - m1 - m2 + 1  # samples from the error to the first RC output
    assert np.all(got[:first] == 0) and got[first] == pytest.approx(k * a)
    np.testing.assert_allclose(rc.tf(DT).simulate(imp), want, atol=1e-12)
    del z


# ---------------------------------------------------------------- the loop


def error_over_reference(G, pid, rc=None):
    """E/R of Shan & Leang eq. (4) by polynomial algebra in z^-1, written here
    independently of the package: G = Bg/Ag, Gc = Bc/Ac, F = Q z^m1 z^-N =
    a z^-L / (1 + b z^-1) with L = N - m1 + 1, P2 F = a z^-(L - m2)/(1 + b z^-1);
    E/R = (1 - F) S / (1 - F (1 - k P2 T))."""

    def padd(p, q):
        out = np.zeros(max(len(p), len(q)))
        out[: len(p)] += p
        out[: len(q)] += q
        return out

    bc = np.array([pid.kp + pid.ki + pid.kd, -pid.kp - 2 * pid.kd, pid.kd])
    ac = np.array([1.0, -1.0])
    acag = np.convolve(ac, G.den)
    bcbg = np.convolve(bc, G.num)
    char = padd(acag, bcbg)  # 1 + Gc G, times Ac Ag
    if rc is None:
        return acag, char
    a, b = rc.q
    L = rc.period - rc.m1 + 1
    one_minus_f = padd([1.0, b], np.concatenate([np.zeros(L), [-a]]))
    pn = np.concatenate([np.zeros(L - rc.m2), [a]])
    num = np.convolve(one_minus_f, acag)
    den = padd(np.convolve(one_minus_f, char), rc.k_rc * np.convolve(pn, bcbg))
    return num, den


def test_linear_loop_error_equals_eq4_random():
    rng = np.random.default_rng(4)
    checked = 0
    while checked < 40:
        order = int(rng.integers(1, 4))
        den = random_stable_den(rng, order, 0.9)
        num = np.concatenate([[0.0], rng.normal(size=order)])
        num *= den.sum() / num.sum()  # unit DC gain
        G = hc.DiscreteTF(num, den, DT)
        pid = hc.PID(rng.uniform(0, 0.5), rng.uniform(0, 0.1), rng.uniform(0, 0.2), DT)
        if np.abs(np.roots(error_over_reference(G, pid)[1])).max() >= 0.999:
            continue  # Assumption 2 fails; draw again
        use_rc = checked % 2 == 0
        rc = None
        if use_rc:
            m1, m2 = int(rng.integers(0, 7)), int(rng.integers(0, 4))
            N = int(rng.integers(m1 + m2 + 2, 80))
            p = rng.uniform(0.3, 0.9)
            probe = hc.RepetitiveControl(N, 1.0, (1 - p, -p), m1, m2)
            kmax = hc.rc_stability(G, pid, probe, n=2048).k_rc_max
            rc = hc.RepetitiveControl(N, rng.uniform(0.1, 0.9) * min(kmax, 2.0), probe.q, m1, m2)
            r = triangle(N, 5)
        else:
            r = triangle(int(rng.integers(10, 100)), 4)
        res = hc.simulate_loop(G, r, pid, rc)
        want = signal.lfilter(*error_over_reference(G, pid, rc), r)
        scale = max(1.0, np.abs(want).max())
        np.testing.assert_allclose(res.e, want, rtol=0, atol=1e-9 * scale)
        np.testing.assert_allclose(res.y, r - res.e, atol=1e-12)
        checked += 1


def test_paper_rc_settings_learn_the_triangle():
    # Shan & Leang's RC settings (m1 = 6, m2 = 0, 250 Hz cut-off, 10 kHz) on a 25 Hz
    # triangle: the error is exactly eq. (4), and it converges.
    G = flexure()
    pid = hc.PID(0.3, 0.05, 0.0, DT)
    rc = hc.RepetitiveControl.with_cutoff(400, 1.5, 250.0, DT, m1=6, m2=0)
    r = triangle(400, 30)
    res = hc.simulate_loop(G, r, pid, rc)
    want = signal.lfilter(*error_over_reference(G, pid, rc), r)
    np.testing.assert_allclose(res.e, want, atol=1e-9)
    assert res.stability.ok
    pid_only = hc.simulate_loop(G, r, pid, period=400)
    assert res.e_max < 0.2 * pid_only.e_max
    assert res.envelope[-1] < 0.2 * res.envelope[1]
    assert 0 < res.convergence_time < 30 * 400 * DT
    assert res.window == (29 * 400, 30 * 400)
    assert res.e_max == pytest.approx(np.abs(res.e[-400:]).max() / 2 * 100)


def test_cascade_with_exact_inverse_behaves_like_g():
    H = hc.PrandtlIshlinskii.exponential(
        n=8, rho=0.0919, lam=0.0211, delta=-6.2904, g0=0.7938, g1=0.0295
    )
    G = flexure()
    pid = hc.PID(0.3, 0.05, 0.0, DT)
    rc = hc.RepetitiveControl.with_cutoff(400, 1.5, 250.0, DT, m1=6)
    r = triangle(400, 6)
    lin = hc.simulate_loop(G, r, pid, rc)
    comp = hc.simulate_loop(hc.Cascade(H, G), r, pid, rc, feedforward=H.inverse())
    np.testing.assert_allclose(comp.e, lin.e, atol=1e-12)
    np.testing.assert_allclose(comp.y, lin.y, atol=1e-12)
    hyst = hc.simulate_loop(hc.Cascade(H, G), r, pid, rc)
    assert np.abs(hyst.e - lin.e).max() > 1e-3  # without H^-1 the hysteresis shows
    assert hc.Cascade(H, G).simulate(r[:50]) == pytest.approx(G.simulate(H.simulate(r[:50])))


def test_python_control_plant_and_unstable_pid_message():
    G = flexure()
    pid = hc.PID(0.3, 0.05, 0.0, DT)
    r = triangle(100, 4)
    a = hc.simulate_loop(G, r, pid)
    b = hc.simulate_loop(G.to_control(), r, pid)
    np.testing.assert_allclose(b.e, a.e, atol=1e-12)
    # Shan & Leang's Ziegler-Nichols gains on a lightly damped G: the PID loop itself
    # is unstable, and the error says so.
    with pytest.raises(hc.DivergenceError, match="UNSTABLE"):
        hc.simulate_loop(flexure(0.98, 0.05), triangle(400, 10), hc.PID(8.5, 1.0, 4.0, DT))


def test_noise_enters_the_measurement_and_is_seeded():
    G = flexure()
    pid = hc.PID(0.3, 0.05, 0.0, DT)
    r = triangle(100, 5)
    a = hc.simulate_loop(G, r, pid, noise=0.01, seed=7)
    b = hc.simulate_loop(G, r, pid, noise=0.01, seed=7)
    np.testing.assert_array_equal(a.e, b.e)
    np.testing.assert_allclose(a.e, r - a.y - a.noise, atol=1e-15)
    assert a.noise.std() == pytest.approx(0.01, rel=0.1)
    # The explicit array gives the same run.
    c = hc.simulate_loop(G, r, pid, noise=a.noise)
    np.testing.assert_array_equal(c.e, a.e)
    assert hc.simulate_loop(G, r, pid, noise=0.01, seed=8).e[0] != a.e[0]


def test_convergence_time_definition():
    period, dt = 10, 0.01
    env = np.array([10.0, 6.0, 3.0, 1.5, 1.2, 1.0, 1.0, 1.0])
    e = np.repeat(env, period) * np.tile([1.0] + [0.0] * (period - 1), env.size)
    # final 1, peak 10: settled once env - 1 <= 0.05 * 9 = 0.45: from period 4 on.
    assert hc.convergence_time(e, period, dt) == pytest.approx(4 * period * dt)
    np.testing.assert_array_equal(hc.error_envelope(e, period), env)
    assert hc.convergence_time(np.ones(30), period, dt) == 0.0
    assert math.isnan(hc.convergence_time(np.ones(15), period, dt))


# ------------------------------------------------------------ rc_stability


def small_gain_kmax(G, pid, rc, w):
    """Eq. (5) evaluated independently: T from python-control's feedback(),
    then bisection on k for max_w |Q| |1 - k e^{j m2 w} T| < 1."""
    L = pid.tf().to_control() * G.to_control()
    T = control.feedback(L, 1)
    z = np.exp(1j * w)
    c = z**rc.m2 * np.array([complex(T(zz)) for zz in z])
    q = np.abs(rc.q[0] / (z + rc.q[1]))

    def holds(k):
        return np.max(q * np.abs(1 - k * c)) < 1

    lo, hi = 0.0, 1.0
    while holds(hi):
        lo, hi = hi, hi * 2
    for _ in range(60):
        mid = 0.5 * (lo + hi)
        lo, hi = (mid, hi) if holds(mid) else (lo, mid)
    return lo, c


@pytest.mark.parametrize(
    "zr,th,cutoff,m1,m2",
    [(0.9, 0.2, 500.0, 2, 3), (0.9, 0.2, 1000.0, 0, 0), (0.8, 0.5, 2000, 1, 0)],
)
def test_k_rc_max_against_independent_eq5(zr, th, cutoff, m1, m2):
    G = flexure(zr, th)
    pid = hc.PID(0.3, 0.05, 0.0, DT)
    rc = hc.RepetitiveControl.with_cutoff(200, 1.0, cutoff, DT, m1=m1, m2=m2)
    n = 1024
    st = hc.rc_stability(G, pid, rc, n=n)
    w = np.linspace(0, math.pi, n + 2)[1:-1]
    kmax, c = small_gain_kmax(G, pid, rc, w)
    assert st.k_rc_max == pytest.approx(kmax, rel=1e-9)
    # Theorem 1, eq. (2)-(3), from the magnitude and phase of T.
    A, theta = np.abs(c), np.angle(c)  # angle of e^{j m2 w} T = theta_T + theta_2
    assert st.k_rc_max_theorem1 == pytest.approx(np.min(2 * np.cos(theta) / A), rel=1e-9)
    assert st.phase_ok == bool(np.all(np.abs(theta) < math.pi / 2))
    assert st.stable_without_rc
    i = int(np.argmin(st.k_max_per_frequency))
    assert st.binding_frequency == pytest.approx(w[i] / (2 * math.pi * DT))
    # These sampled plants fail the phase condition near Nyquist, so Theorem 1
    # gives no gain at all while the exact condition does.
    assert not st.phase_ok and st.k_rc_max_theorem1 < 0 < st.k_rc_max
    assert st.ok == (0 < rc.k_rc < st.k_rc_max)


def test_rc_gain_limits_against_independent_eq5_for_each_rc():
    G = flexure(0.9, 0.2)
    pid = hc.PID(0.3, 0.05, 0.0, DT)
    rcs = [
        hc.RepetitiveControl.with_cutoff(200, 1.0, fc, DT, m1=m1, m2=m2)
        for fc, m1, m2 in ((500.0, 2, 3), (1000.0, 0, 0), (2000.0, 1, 0))
    ]
    n = 1024
    w = np.linspace(0, math.pi, n + 2)[1:-1]
    limits = hc.control.rc_gain_limits(G, pid, rcs, n=n)
    assert len(limits) == 3
    for got, rc in zip(limits, rcs, strict=True):
        assert got == pytest.approx(small_gain_kmax(G, pid, rc, w)[0], rel=1e-9)
    assert hc.control.rc_gain_limits(G, pid, []) == []
    with pytest.raises(ParameterError, match="^rcs: expected a list"):
        hc.control.rc_gain_limits(G, pid, rcs[0])
    with pytest.raises(ParameterError, match="^rcs: expected a list of hystcomp.Repetitive"):
        hc.control.rc_gain_limits(G, pid, [pid])
    with pytest.raises(ParameterError, match="^pid"):
        hc.control.rc_gain_limits(G, rcs[0], rcs)


def test_k_rc_just_below_and_above_the_tight_bound():
    # Here eq. (5) binds at the lowest frequencies (k_rc_max -> 2 as w -> 0,
    # where |Q| -> 1 and T -> 1), where the small-gain bound is also necessary.
    G = flexure()
    pid = hc.PID(0.3, 0.05, 0.0, DT)
    N = 200
    probe = hc.RepetitiveControl.with_cutoff(N, 1.0, 500.0, DT, m1=2, m2=3)
    kmax = hc.rc_stability(G, pid, probe).k_rc_max
    assert kmax == pytest.approx(2.0, rel=1e-4)
    r = triangle(N, 100)

    below = hc.RepetitiveControl(N, 0.95 * kmax, probe.q, 2, 3, dt=DT)
    res = hc.simulate_loop(G, r, pid, below)
    assert res.stability.ok and res.stability.small_gain < 1
    env = res.envelope
    assert env[-1] < 0.2 * env[1]  # learned
    assert env[50:].max() < 1.2 * env[20:50].max()  # and stays bounded

    above = hc.RepetitiveControl(N, 1.05 * kmax, probe.q, 2, 3, dt=DT)
    try:
        res = hc.simulate_loop(G, r, pid, above)
        env = res.envelope
    except hc.DivergenceError as exc:
        env = exc.result.envelope[: exc.sample // N]
    assert not hc.rc_stability(G, pid, above).ok
    assert hc.rc_stability(G, pid, above).small_gain > 1
    assert env[-1] > 10 * env[20]  # grows period after period


def test_assumption2_detects_an_unstable_pid_loop():
    G = flexure(0.98, 0.05)
    rc = hc.RepetitiveControl.with_cutoff(200, 1.0, 250.0, DT, m1=6)
    st = hc.rc_stability(G, hc.PID(8.5, 1.0, 4.0, DT), rc)
    roots = np.roots(error_over_reference(G, hc.PID(8.5, 1.0, 4.0, DT))[1])
    assert st.stable_without_rc == bool(np.abs(roots).max() < 1) is False
    assert not st.ok
    assert st.spectral_radius == pytest.approx(np.abs(roots).max())


def test_divergence_raises_with_partial_result():
    G = flexure()
    pid = hc.PID(0.3, 0.05, 0.0, DT)
    rc = hc.RepetitiveControl.with_cutoff(200, 3.0, 500.0, DT, m1=2, m2=3)
    with pytest.raises(hc.DivergenceError, match="diverged") as info:
        hc.simulate_loop(G, triangle(200, 200), pid, rc)
    exc = info.value
    assert isinstance(exc, ArithmeticError)
    k = exc.sample
    assert np.all(np.isnan(exc.result.y[k:])) and np.all(np.isfinite(exc.result.y[:k]))
    assert np.abs(exc.result.y[:k]).max() <= 1e6
    assert "NOT ok" in str(exc)


# ----------------------------------------------------------- plumbing, errors


def test_models_save_and_load(tmp_path):
    H = hc.PrandtlIshlinskii.exponential(n=4, rho=0.1, lam=0.02, delta=-6.0)
    objs = [
        flexure(),
        hc.PID(1.0, 1.0, 4.0, DT, limits=(None, 10.0)),
        hc.RepetitiveControl.with_cutoff(400, 1.5, 250.0, DT, m1=6),
        hc.Cascade(H, flexure()),
    ]
    for i, obj in enumerate(objs):
        path = hc.save(obj, tmp_path / f"m{i}.json")
        back = hc.load(path)
        assert back == obj and type(back) is type(obj)
        assert pickle.loads(pickle.dumps(obj)) == obj
    e = np.random.default_rng(0).normal(size=50)
    np.testing.assert_array_equal(hc.load(tmp_path / "m2.json").simulate(e), objs[2].simulate(e))


def test_plot_draws_the_signals():
    import matplotlib

    matplotlib.use("Agg")
    res = hc.simulate_loop(flexure(), triangle(100, 4), hc.PID(0.3, 0.05, 0, DT), period=100)
    ax0, ax1 = res.plot()
    np.testing.assert_array_equal(ax0.lines[1].get_ydata(), res.y)
    np.testing.assert_allclose(ax1.lines[0].get_ydata(), res.e / res.range * 100)
    import matplotlib.pyplot as plt

    plt.close("all")


@pytest.mark.parametrize(
    "make,name",
    [
        (lambda: hc.DiscreteTF([1.0], [0.0, 1.0], DT), "den"),
        (lambda: hc.DiscreteTF([np.nan], [1.0], DT), "num"),
        (lambda: hc.DiscreteTF([1.0], [1.0, np.inf], DT), "den"),
        (lambda: hc.DiscreteTF([1.0], [1.0], 0.0), "dt"),
        (lambda: hc.DiscreteTF([1.0], [1.0], -1e-3), "dt"),
        (lambda: hc.DiscreteTF([], [1.0], DT), "num"),
        (lambda: hc.PID(1.0, np.nan, 0.0, DT), "ki"),
        (lambda: hc.PID(1.0, 1.0, 0.0, 0.0), "dt"),
        (lambda: hc.PID(1.0, 1.0, 0.0, DT, limits=(1.0, -1.0)), "limits"),
        (lambda: hc.RepetitiveControl(7, 1.0, (0.2, -0.8), m1=6), "period"),
        (lambda: hc.RepetitiveControl(100, 1.0, (0.5, -0.6)), "q"),
        (lambda: hc.RepetitiveControl(100, 1.0, (0.0, 1.0)), "q"),
        (lambda: hc.RepetitiveControl(100, -1.0, (0.2, -0.8)), "k_rc"),
        (lambda: hc.RepetitiveControl(100, 1.0, (0.2, -0.8), m1=-1), "m1"),
        (lambda: hc.RepetitiveControl(2**40, 1.0, (0.2, -0.8)), "period"),
        (lambda: hc.q_from_cutoff(6000.0, DT), "cutoff_hz"),
        (lambda: hc.q_from_cutoff(100.0, 0.0), "dt"),
        (lambda: hc.PID(1.0, 1.0, 0.0, DT, limits=(np.inf, None)), "limits"),
        (lambda: hc.PID(1.0, 1.0, 0.0, DT, limits="ab"), "limits"),
        (lambda: flexure().freqresp(n=0), "n"),
        (lambda: hc.DiscreteTF.from_continuous(([1.0, 0.0, 0.0], [1.0, 1.0]), DT), "system"),
        (lambda: hc.DiscreteTF.from_control(flexure()), "sys"),
    ],
)
def test_bad_parameters_raise_parameter_error(make, name):
    with pytest.raises(ParameterError) as info:
        make()
    assert str(info.value).startswith(name + ":"), str(info.value)


def test_bad_loop_inputs_raise_parameter_error():
    G = flexure()
    pid = hc.PID(0.3, 0.05, 0.0, DT)
    rc = hc.RepetitiveControl(100, 1.0, (0.2, -0.8), dt=DT)
    r = triangle(100, 3)
    cases = [
        (dict(plant=hc.DiscreteTF([1.0, 0.5], [1.0, -0.5], DT)), "plant"),
        (dict(pid=hc.PID(0.3, 0.05, 0.0, 2 * DT)), "pid"),
        (dict(rc=hc.RepetitiveControl(100, 1.0, (0.2, -0.8), dt=2 * DT)), "rc"),
        (dict(rc=rc, reference=r[:150]), "reference"),
        (dict(reference=np.r_[r[:10], np.nan]), "reference"),
        (dict(noise=np.zeros(5)), "noise"),
        (dict(noise=-1.0), "noise"),
        (dict(feedforward=lambda u: u), "feedforward"),
        (dict(plant="G"), "plant"),
        (dict(pid=None), "pid"),
        (dict(period=0), "period"),
    ]
    for override, name in cases:
        kw = dict(plant=G, reference=r, pid=pid) | override
        with pytest.raises(ParameterError) as info:
            hc.simulate_loop(**kw)
        assert str(info.value).startswith(name + ":"), str(info.value)
    with pytest.raises(ParameterError, match="pid"):
        hc.rc_stability(G, hc.PID(1, 1, 1, 2 * DT), rc)


def test_core_refusals_surface_as_parameter_errors():
    # Reaching the compiled module directly: still a ParameterError, never a panic.
    from hystcomp import _core

    with pytest.raises(ParameterError, match="period"):
        _core.Repetitive(5, 1.0, 0.2, -0.8, 6, 0)
    with pytest.raises(ParameterError, match="den"):
        _core.DiscreteTF(np.array([1.0]), np.array([0.0]))
    with pytest.raises(ParameterError, match="plant"):
        _core.simulate_loop(
            _core.DiscreteTF(np.array([1.0]), np.array([1.0])),
            _core.Pid(1.0, 0.0, 0.0, -math.inf, math.inf),
            np.zeros(3),
        )
    with pytest.raises(ParameterError, match="noise"):
        _core.simulate_loop(
            _core.DiscreteTF(np.array([0.0, 1.0]), np.array([1.0])),
            _core.Pid(1.0, 0.0, 0.0, -math.inf, math.inf),
            np.zeros(3),
            noise=np.zeros(2),
        )


junk = st.one_of(
    st.none(),
    st.booleans(),
    st.integers(-(2**70), 2**70),
    st.floats(allow_nan=True, allow_infinity=True),
    st.text(max_size=3),
    st.lists(st.floats(allow_nan=True, allow_infinity=True), max_size=4),
    st.tuples(st.floats(-2, 2), st.floats(-2, 2)),
)


@given(junk, junk, junk, junk)
def test_no_panic_reaches_python(a, b, c, d):
    """Junk through every feedback constructor and the loop: only hystcomp errors."""
    G = flexure()
    pid = hc.PID(0.3, 0.05, 0.0, DT)
    calls = (
        lambda: hc.DiscreteTF(a, b, c),
        lambda: hc.DiscreteTF([0.0, 1.0], [1.0], DT).simulate(a),
        lambda: hc.PID(a, 0.0, 0.0, DT, limits=b),
        lambda: hc.RepetitiveControl(a, 1.0, b, m1=c, m2=d),
        lambda: hc.RepetitiveControl(50, a, (0.2, -0.8), m1=c),
        lambda: hc.q_from_cutoff(a, b),
        lambda: hc.simulate_loop(G, a, pid, noise=b, seed=None),
        lambda: hc.simulate_loop(
            G,
            np.zeros(300),
            pid,
            hc.RepetitiveControl(100, 1.0, (0.2, -0.8)),
            noise=a,
            divergence_bound=b,
        ),
        lambda: hc.rc_stability(G, pid, hc.RepetitiveControl(100, 1.0, (0.2, -0.8)), n=a),
    )
    for call in calls:
        try:
            call()
        except hc.HystcompError:
            pass
        except BaseException as exc:  # noqa: BLE001 - anything else is a bug
            assert type(exc).__name__ != "PanicException", exc
            raise


def test_docs_example():
    """docs/feedback.md's example runs and gives the numbers the page quotes."""
    import contextlib
    import io
    import re

    from conftest import REPO

    text = (REPO / "docs" / "feedback.md").read_text()
    (code,) = re.findall(r"```python\n(.*?)```", text, flags=re.S)
    env: dict = {}
    with contextlib.redirect_stdout(io.StringIO()):
        exec(compile(code, "docs/feedback.md", "exec"), env)
    st_, res = hc.rc_stability(env["G"], env["pid"], env["rc"]), env["res"]
    assert st_.ok and not st_.phase_ok
    assert st_.k_rc_max == pytest.approx(1.663, abs=5e-4)
    assert st_.binding_frequency == pytest.approx(1532, abs=1)
    assert st_.k_rc_max_theorem1 == pytest.approx(-6350, rel=1e-3)
    assert (res.e_max, res.e_rms) == pytest.approx((1.52, 0.38), abs=0.005)
    assert res.convergence_time == pytest.approx(0.24)
    assert hc.simulate_loop(env["G"], env["r"], env["pid"], period=400).e_max == pytest.approx(
        10.0, abs=0.05
    )
    rc2 = hc.RepetitiveControl.with_cutoff(400, 1.5, 250.0, 1e-4, m1=6, m2=2)
    assert hc.rc_stability(env["G"], env["pid"], rc2).k_rc_max == pytest.approx(2.0, abs=5e-4)


def test_convergence_time_of_a_flat_envelope_is_zero_despite_rounding():
    e = np.ones(50)
    assert hc.convergence_time(e, 10, 1.0) == 0.0
    e[3] += 1e-15  # rounding noise is not a decay
    assert hc.convergence_time(e, 10, 1.0) == 0.0
    e[3] += 0.5  # a real decay from the first period is
    assert hc.convergence_time(e, 10, 1.0) == 10.0


def test_pid_continuous_equivalents_match_its_response_below_the_sample_rate():
    """Kp + Ki/s + Kd s (PID.continuous) against the discrete PID's own
    frequency response, written here from Gc(z) = kp + ki z/(z-1) + kd (z-1)/z,
    at frequencies far below the sample rate; and the standard form."""
    dt = 1e-4
    pid = hc.PID(0.2, 0.04, 0.05, dt)
    c = pid.continuous()
    assert c["Ti"] == pytest.approx(c["Kp"] / c["Ki"]) and c["Td"] == pytest.approx(
        c["Kd"] / c["Kp"]
    )
    for f in (1.0, 5.0, 20.0):
        w = 2 * np.pi * f
        z = np.exp(1j * w * dt)
        discrete = 0.2 + 0.04 * z / (z - 1) + 0.05 * (z - 1) / z
        continuous = c["Kp"] + c["Ki"] / (1j * w) + c["Kd"] * 1j * w
        assert abs(continuous - discrete) <= 0.01 * abs(discrete)
    zero = hc.PID(0.0, 0.04, 0.05, dt).continuous()
    assert zero["Ti"] is None and zero["Td"] is None and zero["Ki"] == pytest.approx(400.0)
