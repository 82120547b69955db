"""hystcomp.Controller: against scipy's filters and a slow reference written from
its documented equations, its state, its model file and the files it refuses."""

from __future__ import annotations

import copy
import json
import math
import pickle

import numpy as np
import pytest
from scipy import signal

import hystcomp
from hystcomp import ModelFileError, ParameterError, StateError

DT = 1e-4


def pieces():
    pid = hystcomp.PID(0.3, 0.05, 0.02, DT)
    rc = hystcomp.RepetitiveControl.with_cutoff(60, 0.7, 800.0, DT, m1=3, m2=1)
    H = hystcomp.PrandtlIshlinskii([0.0, 0.1, 0.25, 0.4], [0.5, 0.2, 0.1, 0.05], offset=0.1)
    return pid, rc, H


def full(**options):
    """``(controller, (pid, rc, H))``: PID + RC + the exact inverse of ``H`` from
    :func:`pieces`, at ``DT``, with ``options`` (delay, limits, units)."""
    pid, rc, H = pieces()
    return hystcomp.Controller(pid, rc, H.inverse(), dt=DT, **options), (pid, rc, H)


def signals(n=1500, seed=0):
    rng = np.random.default_rng(seed)
    t = np.arange(n)
    r = np.sin(t * 0.02) + 0.3 * np.sin(t * 0.11)
    y = 0.8 * np.sin(t * 0.02 - 0.2) + 0.01 * rng.normal(size=n)
    return r, y


def ahead(r, delay):
    return r[np.minimum(np.arange(r.size) + delay, r.size - 1)]


def slow_reference(pid, rc, comp, delay, lo, hi, r, y, r_ahead=None):
    """The controller of docs/feedback.md written out sample by sample: the RC as
    its explicit recursion in absolute time (no ring buffer), Q sections included,
    the PID's conditional integration against both clamps, the RC memory gated by
    the same rule."""
    n = r.size
    lo = -math.inf if lo is None else lo
    hi = math.inf if hi is None else hi
    plo, phi = pid.limits if pid.limits is not None else (None, None)
    plo = -math.inf if plo is None else plo
    phi = math.inf if phi is None else phi
    ra = ahead(r, delay) if r_ahead is None else r_ahead
    ff = comp.stepper() if comp is not None else None
    gain = np.sign(pid.ki if pid.ki != 0 else pid.kp)
    W = np.zeros(n)
    a_lag = a_lead = 0.0
    integral = prev = 0.0
    u = np.zeros(n)
    for k in range(n):
        e = r[k] - y[k]
        c = 0.0
        if rc is not None:
            a, b = rc.q
            L = rc.period - rc.m1 + 1
            w_old = W[k - L] if k - L >= 0 else 0.0
            w_lead = W[k - L + rc.m2] if k - L + rc.m2 >= 0 else 0.0
            a_lag = a * w_old - b * a_lag
            a_lead = a * w_lead - b * a_lead
            c = rc.k_rc * a_lead
        uff = ff.step(ra[k]) if ff is not None else 0.0
        x = e + c
        d = x - prev
        itry = integral + x
        v = pid.kp * x + pid.ki * itry + pid.kd * d
        high = v > phi or uff + v > hi
        low = v < plo or uff + v < lo
        push = pid.ki * x
        if (high and push > 0) or (low and push < 0):
            itry = integral
            v = pid.kp * x + pid.ki * itry + pid.kd * d
        integral, prev = itry, x
        u[k] = min(max(uff + min(max(v, plo), phi), lo), hi)
        if rc is not None:
            hold = (high and gain * e > 0) or (low and gain * e < 0)
            W[k] = (0.0 if hold else e) + a_lag
    return u


@pytest.mark.parametrize("with_rc", [False, True])
@pytest.mark.parametrize("with_h", [False, True])
def test_unlimited_controller_equals_scipy_filters(with_rc, with_h):
    """Without limits: u = Gc (e + RC e) + H^-1(r ahead), the linear parts by
    scipy.signal.lfilter on their transfer functions."""
    pid, rc, H = pieces()
    rc = rc if with_rc else None
    comp = H.inverse() if with_h else None
    delay = 4
    c = hystcomp.Controller(pid, rc, comp, dt=DT, delay=delay)
    r, y = signals()
    e = r - y
    x = e
    if rc is not None:
        t = rc.tf()
        x = e + signal.lfilter(t.num, t.den, e)
    g = pid.tf()
    want = signal.lfilter(g.num, g.den, x)
    if comp is not None:
        want = want + comp.simulate(ahead(r, delay))
    np.testing.assert_allclose(c.run(r, y), want, rtol=1e-9, atol=1e-9)


@pytest.mark.parametrize("limits", [(-0.5, 0.6), (None, 0.4), (-0.3, None)])
def test_limits_and_anti_windup_follow_the_documented_scheme(limits):
    pid, rc, H = pieces()
    pid = hystcomp.PID(0.3, 0.05, 0.02, DT, limits=(-2.0, 2.0))
    lo, hi = limits
    c = hystcomp.Controller(pid, rc, H.inverse(), dt=DT, delay=2, u_min=lo, u_max=hi)
    r, y = signals(3000)
    r, y = 2.5 * r, 0.3 * y  # an error the limited command cannot remove
    got = c.run(r, y)
    want = slow_reference(pid, rc, H.inverse(), 2, lo, hi, r, y)
    np.testing.assert_allclose(got, want, rtol=0, atol=1e-12)
    assert got.min() >= (lo if lo is not None else -np.inf)
    assert got.max() <= (hi if hi is not None else np.inf)
    assert (got == (hi if hi is not None else lo)).mean() > 0.05, "the test saturates"


@pytest.mark.parametrize("with_rc", [False, True])
def test_anti_windup_recovers_where_free_memories_wind_up(with_rc):
    """An actuator that saturates at +-1 and a reference out of reach for 1000
    samples, then back in reach: with the limits stated, the integral and the RC's
    memory are held and the loop tracks again; without them both wind up and the
    error stays."""
    pid = hystcomp.PID(0.2, 0.05, 0.0, DT)
    rc = hystcomp.RepetitiveControl(50, 0.5, (0.9, -0.1), m1=1) if with_rc else None
    n = 3000
    r = np.where(np.arange(n) < 1000, 1.0, 0.05)

    def error(u_max):
        c = hystcomp.Controller(pid, rc, dt=DT, u_min=-1.0, u_max=u_max)
        e, y = np.zeros(n), 0.0
        for k in range(n):
            u = c.step(r[k], y)
            e[k] = r[k] - y
            y = 0.1 * min(max(u, -1.0), 1.0)
        return np.abs(e[-100:]).max()

    assert error(1.0) < 0.01
    assert error(None) > 0.04


def test_step_equals_run_and_the_preview_is_the_delay():
    c, (pid, rc, H) = full(delay=3, u_min=-1.0, u_max=1.5)
    r, y = signals(800)
    block = c.run(r, y)
    c.reset()
    ra = ahead(r, 3)
    stepped = np.array([c.step(r[k], y[k], ra[k]) for k in range(r.size)])
    assert stepped.tobytes() == block.tobytes()
    # Without reference_ahead the compensator acts on the reference itself.
    c.reset()
    no_preview = np.array([c.step(r[k], y[k]) for k in range(r.size)])
    want = slow_reference(pid, rc, H.inverse(), 3, -1.0, 1.5, r, y, r_ahead=r)
    np.testing.assert_allclose(no_preview, want, rtol=0, atol=1e-12)
    # Zero gains: the command is H^-1 of the reference, leading it by the delay.
    ff = hystcomp.Controller(hystcomp.PID(0, 0, 0, DT), compensator=H.inverse(), dt=DT, delay=3)
    u = ff.run(r, y)
    np.testing.assert_allclose(H.simulate(u)[:-3], r[3:], rtol=0, atol=1e-12)


def test_state_restores_copies_and_pickles():
    c, _ = full(delay=1, u_min=-1, u_max=2)
    r, y = signals(600)
    whole = c.run(r, y)
    c.reset()
    c.run(r[:250], y[:250])
    s = c.state
    assert s.size == c.state_len == 2 + (60 - 3 + 1 + 2) + 4
    for other in (copy.copy(c), copy.deepcopy(c), pickle.loads(pickle.dumps(c))):
        np.testing.assert_array_equal(other.state, s)
    fresh = hystcomp.Controller.from_dict(c.to_dict())
    fresh.state = s
    # The block form previews within its block only: compare stepping with the
    # same preview.
    ra = ahead(r, 1)
    rest = [fresh.step(r[k], y[k], ra[k]) for k in range(250, 600)]
    np.testing.assert_array_equal(rest[:-1], whole[250:-1])
    c.reset()
    np.testing.assert_array_equal(c.state, np.zeros(c.state_len))
    with pytest.raises(StateError):
        c.state = np.zeros(c.state_len - 1)
    with pytest.raises(ParameterError, match="state"):
        c.state = np.full(c.state_len, np.nan)


def test_bad_samples_raise_and_leave_the_state():
    c, _ = full()
    c.step(0.2, 0.1)
    before = c.state
    for args, name in [
        ((math.nan, 0.0), "reference"),
        ((0.0, math.inf), "measurement"),
        ((0.0, 0.0, math.inf), "reference_ahead"),
        ((0.0, 0.0, math.nan), "reference_ahead"),  # None, not NaN, says "no preview"
        ((np.float64(math.nan), 0.0), "reference"),
        ((0.0, "0.1"), "measurement"),
    ]:
        with pytest.raises(ParameterError, match=name):
            c.step(*args)
    with pytest.raises(ParameterError, match="measurement"):
        c.run(np.zeros(3), np.zeros(2))
    with pytest.raises(ParameterError, match="measurement"):
        c.run(np.zeros(3), [0.0, math.nan, 0.0])
    np.testing.assert_array_equal(c.state, before)


def test_constructor_checks():
    pid, rc, H = pieces()
    with pytest.raises(ParameterError, match="pid"):
        hystcomp.Controller(rc, dt=DT)
    with pytest.raises(ParameterError, match="compensator"):
        hystcomp.Controller(pid, compensator=pid, dt=DT)
    with pytest.raises(ParameterError, match="pid"):
        hystcomp.Controller(pid, dt=2 * DT)
    with pytest.raises(ParameterError, match="u_max"):
        hystcomp.Controller(pid, dt=DT, u_min=1.0, u_max=1.0)
    with pytest.raises(ParameterError, match="delay"):
        hystcomp.Controller(pid, dt=DT, delay=-1)
    with pytest.raises(ParameterError, match="units"):
        hystcomp.Controller(pid, dt=DT, units={"input": "V"})


def test_one_model_file_round_trips(tmp_path):
    units = {"input_units": "V", "output_units": "um"}
    c, (pid, _, _) = full(delay=2, u_min=-1.0, u_max=1.0, units=units)
    path = hystcomp.save(c, tmp_path / "controller.json")
    d = json.loads(path.read_text())
    assert d["kind"] == "Controller"
    assert set(d["params"]) == {"pid", "rc", "compensator", "dt", "delay", "u_min", "u_max"}
    assert d["params"]["compensator"]["kind"] == "PrandtlIshlinskii"
    assert d["meta"] == {"input_units": "V", "output_units": "um"}
    back = hystcomp.load(path)
    assert back == c and back.units == c.units and back.delay == 2
    r, y = signals(400)
    np.testing.assert_array_equal(back.run(r, y), c.run(r, y))
    # Any operator kind as the compensator.
    P = hystcomp.Preisach.gaussian(
        levels=12, u_min=-1.0, u_max=1.0, output_range=2.0, hysteresis_percent=10.0
    )
    cp = hystcomp.Controller(pid, compensator=P.inverse(), dt=DT)
    assert hystcomp.load(hystcomp.save(cp, tmp_path / "p.json")) == cp


def _controller_dict():
    return full(delay=2, u_min=-1.0)[0].to_dict()


def _edit(d, path, value):
    d = json.loads(json.dumps(d))
    node = d
    for p in path[:-1]:
        node = node[p]
    if value is KeyError:
        del node[path[-1]]
    else:
        node[path[-1]] = value
    return d


@pytest.mark.parametrize(
    "path,value,field",
    [
        (("params", "pid"), KeyError, "pid"),
        (("params", "dt"), KeyError, "dt"),
        (("params", "dt"), 0.0, "dt"),
        (("params", "delay"), -1, "delay"),
        (("params", "delay"), 1 << 25, "delay"),
        (("params", "u_max"), -2.0, "u_max"),
        (("params", "surprise"), 1, "surprise"),
        (("params", "pid", "kind"), "RepetitiveControl", "pid"),
        (("params", "rc", "kind"), "PID", "rc"),
        (("params", "rc", "params", "period"), 3, "period"),
        (("params", "pid", "params", "kp"), "x", "kp"),
        (("params", "compensator", "kind"), "PID", "compensator"),
        (("params", "compensator", "params", "weights"), [1.0], "weights"),
    ],
)
def test_bad_files_are_refused_naming_the_field(path, value, field):
    d = _edit(_controller_dict(), path, value)
    with pytest.raises(ModelFileError, match=field):
        hystcomp.loads(json.dumps(d))


def reference_loop(
    controller,
    H,
    G,
    r,
    *,
    offset=0.0,
    noise=None,
    preview=False,
    error_filter=None,
    damping=None,
):
    """The controller around ``y = G[H[u]] + offset`` sample by sample in Python:
    ``G`` as its difference equation (direct form I over the normalised
    coefficients), ``H`` by its stepper, the controller by :meth:`step`; with
    ``error_filter`` (``e_k -> x_k``) the controller is given the measurement
    ``r - x``, so that it sees the filtered error; with ``damping`` (``e_k ->
    d_k``) its compensator is given the (previewed) reference plus ``d_k``.
    Returns ``(y, u, e)``."""
    n = r.size
    w = np.zeros(n) if noise is None else noise
    b = np.asarray(G.num, float) / G.den[0]
    a = np.asarray(G.den, float) / G.den[0]
    controller.reset()
    h = H.stepper()
    x_hist, g_hist = [], []  # inputs and outputs of G so far, newest last
    y, u = np.zeros(n), np.zeros(n)
    for k in range(n):
        g = sum(b[j] * x_hist[-j] for j in range(1, b.size) if j <= len(x_hist))
        g -= sum(a[j] * g_hist[-j] for j in range(1, a.size) if j <= len(g_hist))
        y[k] = g + offset
        ra = r[min(k + controller.delay, n - 1)] if preview else None
        meas = y[k] + w[k]
        if damping is not None:
            ra = (r[k] if ra is None else ra) + damping(r[k] - meas)
        if error_filter is not None:
            meas = r[k] - error_filter(r[k] - meas)
        u[k] = controller.step(float(r[k]), float(meas), ra)
        x_hist.append(h.step(u[k]))
        g_hist.append(g)
    return y, u, r - (y + w)


@pytest.mark.parametrize("preview", [False, True])
def test_simulate_is_the_loop_of_its_steps(preview):
    """Controller.simulate (the core's loop) equals the controller stepped in
    Python against the plant, with limits, preview, output offset and noise; the
    controller's own state is left alone."""
    pid, rc, H = pieces()
    G = hystcomp.DiscreteTF([0.0, 0.0, 0.25, 0.1], [1.0, -0.9, 0.25], DT)
    stage_h = hystcomp.PrandtlIshlinskii([0.0, 0.15, 0.3], [0.7, 0.2, 0.1])
    c = hystcomp.Controller(pid, rc, H.inverse(), dt=DT, delay=2, u_min=-0.6, u_max=0.4)
    r, _ = signals(900)
    noise = 1e-3 * np.cos(np.arange(r.size) * 2.1)
    c.step(0.5, 0.1)
    before = c.state
    res = c.simulate(hystcomp.Cascade(stage_h, G), r, noise, output_offset=0.05, preview=preview)
    np.testing.assert_array_equal(c.state, before)
    y, u, e = reference_loop(c, stage_h, G, r, offset=0.05, noise=noise, preview=preview)
    scale = max(np.abs(y).max(), np.abs(u).max())
    for got, want in ((res.y, y), (res.u, u), (res.e, e)):
        np.testing.assert_allclose(got, want, rtol=0, atol=1e-12 * scale)
    assert np.any(u == 0.4) and np.any(u == -0.6), "both limits are reached"
    np.testing.assert_array_equal(res.noise, noise)
    assert res.period == rc.period


def test_simulate_refuses_what_the_loop_cannot_run():
    pid, _, _ = pieces()
    c = hystcomp.Controller(pid, dt=DT)
    G = hystcomp.DiscreteTF([0.0, 0.5], [1.0, -0.5], DT)
    with pytest.raises(ParameterError, match="^controller: .*dt"):
        c.simulate(hystcomp.DiscreteTF([0.0, 0.5], [1.0, -0.5], 2 * DT), np.ones(10))
    with pytest.raises(ParameterError, match="^plant: expected a strictly proper"):
        c.simulate(hystcomp.DiscreteTF([1.0, 0.5], [1.0, -0.5], DT), np.ones(10))
    with pytest.raises(ParameterError, match="^output_offset: "):
        c.simulate(G, np.ones(10), output_offset=math.nan)
    with pytest.raises(ParameterError, match="^noise: "):
        c.simulate(G, np.ones(10), np.ones(3))
    fast = hystcomp.Controller(hystcomp.PID(5.0, 0.0, 0.0, DT), dt=DT)
    with pytest.raises(hystcomp.DivergenceError) as err:
        fast.simulate(hystcomp.DiscreteTF([0.0, 1.0], [1.0], DT), np.ones(50))
    assert np.isnan(err.value.result.y[err.value.sample :]).all()


def biquad_stepper(b, a):
    """``e_k -> x_k`` of ``(b0 + b1 z^-1 + b2 z^-2) / (1 + a1 z^-1 + a2 z^-2)`` as
    its difference equation (direct form I)."""
    xs, ys = [0.0, 0.0], [0.0, 0.0]

    def step(x):
        y = b[0] * x + b[1] * xs[0] + b[2] * xs[1] - a[0] * ys[0] - a[1] * ys[1]
        xs[:] = [x, xs[0]]
        ys[:] = [y, ys[0]]
        return y

    return step


def test_a_damping_loop_is_the_loop_with_its_filtered_error_fed_forward():
    """Controller(..., damping=[low pass]) around a hysteretic plant equals the
    controller without it stepped with its compensator fed the previewed
    reference plus the low pass's difference equation on the raw error (a notch
    on the feedback path beside it); the loop round-trips through the model
    file and is refused by name when it is not linear."""
    pid, rc, H = pieces()
    G = hystcomp.DiscreteTF([0.0, 0.0, 0.25, 0.1], [1.0, -0.9, 0.25], DT)
    stage_h = hystcomp.PrandtlIshlinskii([0.0, 0.15, 0.3], [0.7, 0.2, 0.1])
    notch = hystcomp.Biquad.notch(900.0, 200.0, 0.02, DT)
    ppf = hystcomp.Biquad.low_pass(700.0, 0.4, -0.5, DT)
    kw = dict(dt=DT, delay=2, u_min=-0.6, u_max=0.4)
    plain = hystcomp.Controller(pid, rc, H.inverse(), **kw)
    notched = hystcomp.Controller(pid, rc, H.inverse(), filters=[notch], **kw)
    c = hystcomp.Controller(pid, rc, H.inverse(), filters=[notch], damping=[ppf], **kw)
    r, _ = signals(900)
    res = c.simulate(hystcomp.Cascade(stage_h, G), r, preview=True)

    def filt(q):
        p = q.params()
        return biquad_stepper([p[k] for k in ("b0", "b1", "b2")], [p["a1"], p["a2"]])

    y, u, e = reference_loop(
        plain, stage_h, G, r, preview=True, error_filter=filt(notch), damping=filt(ppf)
    )
    for got, want in ((res.y, y), (res.u, u), (res.e, e)):
        np.testing.assert_allclose(got, want, rtol=0, atol=1e-9)
    without = notched.simulate(hystcomp.Cascade(stage_h, G), r, preview=True)
    assert np.abs(res.u - without.u).max() > 1e-3
    back = hystcomp.Controller.from_dict(json.loads(json.dumps(c.to_dict())))
    assert back == c and back.damping == (ppf,) and back.filters == (notch,)
    assert c.state_len == notched.state_len + 2
    with pytest.raises(ParameterError, match="^damping: expected blocks of linear kinds"):
        hystcomp.Controller(pid, dt=DT, damping=[hystcomp.Play(0.1)])
    with pytest.raises(ParameterError, match="^damping: "):
        hystcomp.Controller(pid, dt=DT, damping=[hystcomp.Biquad.low_pass(900.0, 0.5, 1.0, 2 * DT)])
    with pytest.raises(ParameterError, match="^damping: expected operators"):
        hystcomp.Controller(pid, dt=DT, damping=[1.0])
    for name in ("damping", "filters"):  # a block alone, or a string, is not a list of them
        for bad in (ppf, "ppf"):
            with pytest.raises(ParameterError, match=f"^{name}: expected a list"):
                hystcomp.Controller(pid, dt=DT, **{name: bad})
    with pytest.raises(ParameterError, match="^damping: expected at most 16 blocks"):
        hystcomp.Controller(pid, dt=DT, damping=[ppf] * 17)


def test_a_notch_filter_is_the_loop_with_the_notch_cascaded():
    """Controller(..., filters=[notch]) around a plant equals the controller
    without it stepped against the plant with the notch's difference equation
    cascaded on its error; the filter round-trips through the model file."""
    pid, rc, H = pieces()
    G = hystcomp.DiscreteTF([0.0, 0.0, 0.25, 0.1], [1.0, -0.9, 0.25], DT)
    notch = hystcomp.Biquad.notch(900.0, 200.0, 0.02, DT)
    kw = dict(dt=DT, delay=2, u_min=-0.6, u_max=0.4)
    plain = hystcomp.Controller(pid, rc, H.inverse(), **kw)
    c = hystcomp.Controller(pid, rc, H.inverse(), filters=[notch], **kw)
    r, _ = signals(900)
    res = c.simulate(G, r, preview=True)
    coef = notch.params()
    step = biquad_stepper([coef[k] for k in ("b0", "b1", "b2")], [coef["a1"], coef["a2"]])
    y, u, e = reference_loop(plain, hystcomp.Play(0.0), G, r, preview=True, error_filter=step)
    for got, want in ((res.y, y), (res.u, u), (res.e, e)):
        np.testing.assert_allclose(got, want, rtol=0, atol=1e-9)
    assert np.abs(res.u - plain.simulate(G, r, preview=True).u).max() > 1e-3
    back = hystcomp.Controller.from_dict(json.loads(json.dumps(c.to_dict())))
    assert back == c and back.filters == (notch,)
    assert c.state_len == plain.state_len + 2
    with pytest.raises(ParameterError, match="^filters: expected blocks of linear kinds"):
        hystcomp.Controller(pid, dt=DT, filters=[hystcomp.Play(0.1)])
    with pytest.raises(ParameterError, match="^filters: "):
        hystcomp.Controller(pid, dt=DT, filters=[hystcomp.Biquad.notch(900.0, 200.0, 0.02, 2 * DT)])
