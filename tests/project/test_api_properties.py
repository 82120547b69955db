"""Property tests over every public constructor and simulate function:
random valid and invalid arguments give a result or a hystcomp error — never
another exception, never a Rust panic (pyo3_runtime.PanicException), never a
crash — and valid arguments give finite results of the right shape.

Each test draws every argument from a mixture of a valid strategy and junk
(NaN, inf, huge, negative, wrong types, wrong shapes, numpy arrays of other
dtypes and layouts), so both the error paths and the deep paths get exercised.
"""

from __future__ import annotations

import json
import math
import os
import warnings

import numpy as np
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st
from scipy.signal import BadCoefficients

import hystcomp as hc
from hystcomp import HystcompError

PROPS = settings(
    max_examples=int(os.environ.get("HYSTCOMP_PROPERTY_EXAMPLES", "150")),
    deadline=None,
    suppress_health_check=[HealthCheck.too_slow],
)
DT = 1e-4


def run(call):
    """Call; return the result or None for a hystcomp error. Anything else fails,
    and so does a warning from numpy (a ComplexWarning or an overflow is a silent
    wrong answer); scipy's conditioning warnings are advice, not errors."""
    try:
        with warnings.catch_warnings():
            warnings.simplefilter("error")
            warnings.filterwarnings("ignore", category=BadCoefficients)
            return call()
    except HystcompError as exc:
        assert isinstance(exc, ValueError | ArithmeticError)
        assert str(exc)
        return None
    except BaseException as exc:
        if type(exc).__name__ == "PanicException":
            raise AssertionError(f"a Rust panic reached Python: {exc}") from exc
        raise AssertionError(f"{type(exc).__name__} escaped: {exc}") from exc


# --------------------------------------------------------------- strategies
bad_floats = st.sampled_from(
    [math.nan, math.inf, -math.inf, 1e308, -1e308, 5e-324, -0.0, 0.0, 10**400, -(10**30)]
)
junk_scalar = st.one_of(
    st.none(),
    st.booleans(),
    bad_floats,
    st.text(max_size=3),
    st.just(1 + 2j),
    st.just(object()),
    st.just({}),
)
junk_array = st.one_of(
    st.lists(st.one_of(st.floats(), junk_scalar), max_size=5),
    st.lists(st.lists(st.floats(-1, 1), max_size=3), max_size=3),
    st.just(np.zeros((2, 2))),
    st.just(np.arange(6.0)[::2]),  # non-contiguous
    st.just(np.array([1, 2, 3], dtype=np.int8)),
    st.just(np.array([1 + 1j, 2])),
    st.just(np.array(["a", "b"])),
    st.just(np.array([None, 1.0], dtype=object)),
    st.just(np.zeros(0)),
    st.just(np.float64(1.0)),
    st.just("abc"),
    st.just(b"abc"),
)
junk = st.one_of(junk_scalar, junk_array)


def maybe(valid, bad=junk, p_bad=0.15):
    """Mostly ``valid``, sometimes junk: deep paths and error paths both run."""
    return st.one_of(valid, valid, valid, valid, bad) if p_bad < 0.2 else st.one_of(valid, bad)


fin = st.floats(-10, 10, allow_nan=False)
pos = st.floats(1e-6, 10, allow_nan=False)
signal = st.lists(st.floats(-5, 5, allow_nan=False), min_size=1, max_size=60)
signals = maybe(signal.map(np.array))
thresholds = st.lists(st.floats(0, 3), min_size=1, max_size=6, unique=True).map(sorted)


def finite_out(y, n):
    assert isinstance(y, np.ndarray) and y.shape == (n,)
    assert np.isfinite(y).all()


# --------------------------------------------------------------- operators
def built_and_run(make, u):
    """The operator ``make()`` builds and its output for ``u``, each None where
    refused with a hystcomp error; an output is finite, one value per sample."""
    H = run(make)
    y = None if H is None else run(lambda: H.simulate(u))
    if y is not None:
        finite_out(y, len(u))
    return H, y


@PROPS
@given(maybe(st.floats(0, 3)), maybe(fin), signals, maybe(fin))
def test_play(r, initial, u, x):
    H, y = built_and_run(lambda: hc.Play(r, initial), u)
    if H is None:
        return
    s = H.stepper()
    out = run(lambda: s.step(x))
    assert out is None or math.isfinite(out)
    run(lambda: H.inverse())
    run(lambda: H.describing_function(x))
    run(lambda: setattr(s, "state", u))


@st.composite
def pi_args(draw):
    thr = draw(thresholds)
    n = len(thr)
    return dict(
        thresholds=draw(maybe(st.just(thr))),
        weights=draw(maybe(st.lists(fin, min_size=n, max_size=n))),
        k=draw(maybe(fin)),
        g0=draw(maybe(fin)),
        g1=draw(maybe(fin)),
        offset=draw(maybe(fin)),
        initial=draw(maybe(st.none() | st.lists(fin, min_size=n, max_size=n))),
    )


@PROPS
@given(pi_args(), signals)
def test_prandtl_ishlinskii_and_inverses(kw, u):
    H, y = built_and_run(lambda: hc.PrandtlIshlinskii(**kw), u)
    if H is None:
        return
    if y is not None:
        s = H.stepper()
        assert np.array_equal(s.simulate(u), y)
    inv = run(H.inverse)
    if inv is not None and y is not None:
        back = inv.simulate(y)
        span = max(float(np.ptp(np.asarray(u, float))), 1.0)
        assert np.max(np.abs(back - np.asarray(u, float))) <= 1e-6 * span
    run(lambda: hc.loads(json.dumps(H.to_dict())))
    ip = run(lambda: hc.InversePlay(kw["thresholds"], kw["weights"], kw["k"], kw["g0"], kw["g1"]))
    if ip is not None:
        run(lambda: ip.simulate(u))
        run(ip.inverse)


@PROPS
@given(maybe(st.integers(1, 40)), maybe(pos), maybe(fin), maybe(fin), maybe(pos), maybe(fin))
def test_exponential_constructors(n, rho, lam, delta, k, g0):
    for cls in (hc.PrandtlIshlinskii, hc.InversePlay):
        H = run(lambda cls=cls: cls.exponential(n, rho, lam, delta, k=k, g0=g0))
        if H is not None:
            y = run(lambda H=H: H.simulate(np.linspace(-1, 1, 9)))
            assert y is None or np.isfinite(y).all() or not np.isfinite(H.weights).all()


@st.composite
def preisach_args(draw):
    L = draw(st.integers(1, 8))
    w = np.tril(
        np.array(draw(st.lists(st.floats(0, 2), min_size=L * L, max_size=L * L))).reshape(L, L)
    )
    lo = draw(st.floats(-10, 10))
    hi = lo + draw(st.floats(1e-3, 20))
    return dict(
        weights=draw(maybe(st.just(w))),
        u_min=draw(maybe(st.just(lo))),
        u_max=draw(maybe(st.just(hi))),
        density=draw(maybe(st.sampled_from(["cell", "relay"]))),
        initial=draw(maybe(st.sampled_from(["negative", "positive", "demagnetized"]))),
        capacity=draw(maybe(st.none() | st.integers(4, 100))),
        tolerance=draw(maybe(st.none() | st.floats(0, 0.1))),
        strict=draw(maybe(st.booleans())),
    )


@PROPS
@given(preisach_args(), signals, maybe(fin), maybe(fin))
def test_preisach_forward_inverse_and_helpers(kw, u, a, b):
    H, y = built_and_run(lambda: hc.Preisach(**kw), u)
    if H is None:
        return
    if y is not None:
        assert np.all(np.abs(y) <= 0.5 * H.output_range * (1 + 1e-12) + 1e-12)
    s = H.stepper()
    run(lambda: s.step(a))
    run(lambda: s.simulate(u))
    run(lambda: setattr(s, "state", u))  # a random vector is not a state
    st_ = s.state
    s2 = H.stepper()
    s2.state = st_  # a recorded state is
    run(lambda: H.everett(a, b))
    inv = H.inverse()
    v = run(lambda: inv.simulate(u))
    if v is not None:
        finite_out(v, len(u))
        assert np.all((v >= H.u_min) & (v <= H.u_max))
    run(lambda: inv.saturation(u))
    si = inv.stepper()
    run(lambda: si.step(a))
    assert si.saturation in ("none", "lower", "upper")
    again = run(lambda: hc.loads(json.dumps(H.to_dict())))
    assert again is None or again == H
    run(lambda: hc.Preisach(H.weights, H.u_min, H.u_max, initial=u))


@PROPS
@given(
    maybe(st.integers(1, 30)),
    maybe(fin),
    maybe(pos),
    maybe(pos),
    maybe(st.floats(0, 60)),
    maybe(st.none() | fin),
    maybe(st.none() | pos),
)
def test_preisach_gaussian(levels, lo, width, out_range, hyst, center, spread):
    hi = lo + width if all(isinstance(x, float) for x in (lo, width)) else width
    H = run(lambda: hc.Preisach.gaussian(levels, lo, hi, out_range, hyst, center, spread))
    if H is not None:
        assert math.isclose(H.output_range, out_range, rel_tol=1e-9)
        run(lambda: H.simulate(np.linspace(H.u_min, H.u_max, 11)))


@PROPS
@given(junk, junk)
def test_preisach_inverse_and_cascade_refuse_junk(x, g):
    run(lambda: hc.PreisachInverse(x))
    run(lambda: hc.Cascade(x, g))
    run(lambda: hc.Cascade(hc.Play(0.1), g))


# --------------------------------------------------------- linear systems
coeffs = st.lists(fin, min_size=1, max_size=6)


@PROPS
@given(maybe(coeffs), maybe(coeffs), maybe(pos), signals, maybe(st.integers(1, 64)), junk)
def test_discrete_tf(num, den, dt, u, n, omega):
    G = run(lambda: hc.DiscreteTF(num, den, dt))
    if G is None:
        return
    y = run(lambda: G.simulate(u))
    if y is not None:
        assert y.shape == (len(u),)
    run(lambda: G.freqresp(n=n))
    run(lambda: G.freqresp(omega))
    run(G.poles)
    run(G.dcgain)
    back = run(lambda: hc.DiscreteTF.from_control(G.to_control()))
    if back is not None:
        np.testing.assert_allclose(back(0.7 + 0.2j), G(0.7 + 0.2j), rtol=1e-6, atol=1e-9)


@PROPS
@given(
    maybe(st.tuples(coeffs, coeffs)),
    maybe(pos),
    maybe(st.sampled_from(["zoh", "bilinear", "foh", "euler"])),
    junk,
)
def test_from_continuous_and_from_control_junk(system, dt, method, other):
    run(lambda: hc.DiscreteTF.from_continuous(system, dt, method=method))
    run(lambda: hc.DiscreteTF.from_continuous(other, 1e-3))
    run(lambda: hc.DiscreteTF.from_control(other))


limits = st.none() | st.tuples(st.none() | fin, st.none() | fin)


@PROPS
@given(maybe(fin), maybe(fin), maybe(fin), maybe(pos), maybe(limits), signals)
def test_pid(kp, ki, kd, dt, lim, e):
    pid = run(lambda: hc.PID(kp, ki, kd, dt, limits=lim))
    if pid is None:
        return
    out = run(lambda: pid.simulate(e))
    if out is not None:
        assert out.shape == (len(e),)
        if pid.limits is not None:
            lo, hi = pid.limits
            assert lo is None or out.min() >= lo
            assert hi is None or out.max() <= hi
    run(pid.tf)
    run(lambda: hc.loads(json.dumps(pid.to_dict())))


@PROPS
@given(
    maybe(st.integers(2, 300)),
    maybe(st.floats(0, 3)),
    maybe(st.tuples(st.floats(0, 0.5), st.floats(-0.5, 0.5))),
    maybe(st.integers(0, 8)),
    maybe(st.integers(0, 8)),
    maybe(st.none() | pos),
    signals,
    maybe(st.floats(1, 6000)),
)
def test_repetitive_control(period, k_rc, q, m1, m2, dt, e, cutoff):
    rc = run(lambda: hc.RepetitiveControl(period, k_rc, q, m1, m2, dt=dt))
    run(lambda: hc.RepetitiveControl.with_cutoff(period, k_rc, cutoff, DT, m1=m1, m2=m2))
    run(lambda: hc.q_from_cutoff(cutoff, dt))
    if rc is None:
        return
    out = run(lambda: rc.simulate(e))
    if out is not None:
        assert out.shape == (len(e),) and np.isfinite(out).all()
    run(lambda: rc.tf(DT))


# ---------------------------------------------------------------- the loop
def _plant():
    ag = np.array([1.0, -2 * 0.9 * math.cos(0.2), 0.81])
    return hc.DiscreteTF([0.0, 0.5 * ag.sum(), 0.5 * ag.sum()], ag, DT)


@PROPS
@given(
    maybe(st.sampled_from(["linear", "cascade", "preisach"])),
    maybe(st.lists(st.floats(-1, 1), min_size=1, max_size=200).map(np.array)),
    maybe(st.tuples(st.floats(0, 1), st.floats(0, 0.2), st.floats(0, 0.5))),
    maybe(st.none() | st.integers(4, 50)),
    maybe(st.none() | st.just("inverse")),
    maybe(st.none() | st.floats(0, 0.1)),
    maybe(st.none() | st.floats(0.01, 1e6)),
    maybe(st.none() | st.integers(1, 50)),
)
def test_simulate_loop_and_stepper(kind, r, gains, n_rc, ff, noise, bound, period):
    G = _plant()
    H = None
    if not isinstance(kind, str):
        plant = kind  # junk in place of the plant
    elif kind == "cascade":
        H = hc.PrandtlIshlinskii([0.1, 0.3], [0.2, 0.1])
    elif kind == "preisach":
        H = hc.Preisach.gaussian(6, -2.0, 2.0, 4.0, 10.0)
    if isinstance(kind, str):
        plant = G if H is None else hc.Cascade(H, G)
    pid = run(lambda: hc.PID(*gains, DT)) if isinstance(gains, tuple) else gains
    rc = None
    if isinstance(n_rc, int) and not isinstance(n_rc, bool):
        rc = run(lambda: hc.RepetitiveControl(n_rc, 0.3, (0.5, -0.5), 1, 0, dt=DT))
    elif n_rc is not None:
        rc = n_rc
    if isinstance(ff, str) and ff == "inverse":
        ffw = None if H is None else H.inverse()
    else:
        ffw = ff  # None or junk
    res = run(
        lambda: hc.simulate_loop(
            plant,
            r,
            pid,
            rc=rc,
            feedforward=ffw,
            noise=noise,
            seed=1,
            period=period,
            divergence_bound=bound,
        )
    )
    if res is not None:
        assert res.y.shape == res.e.shape == np.shape(r)
    stepper = run(
        lambda: hc.LoopStepper(plant, pid, rc=rc, feedforward=ffw, divergence_bound=bound)
    )
    if stepper is not None and res is not None:
        blocks = run(lambda: [stepper.run(c) for c in np.array_split(np.asarray(r, float), 3)])
        if blocks is not None and res is not None and noise is None:
            y = np.concatenate([b[0] for b in blocks])
            assert np.array_equal(y, res.y)
    if isinstance(rc, hc.RepetitiveControl) and isinstance(pid, hc.PID):
        run(lambda: hc.rc_stability(plant, pid, rc, n=64))


@PROPS
@given(junk, junk, junk, junk)
def test_loop_functions_refuse_junk(a, b, c, d):
    run(lambda: hc.simulate_loop(a, b, c, d))
    run(lambda: hc.simulate_loop(_plant(), a, hc.PID(0.1, 0, 0, DT), rc=b, feedforward=c, noise=d))
    run(lambda: hc.rc_stability(a, b, c, d))
    run(lambda: hc.LoopStepper(a, b, c, d))
    run(lambda: hc.error_envelope(a, b))
    run(lambda: hc.convergence_time(a, b, c, d))
    run(lambda: hc.loads(a))
    run(lambda: hc.Model.from_dict(a))
    run(lambda: hc.save(a, "/nonexistent-dir/x.json"))


@PROPS
@given(
    maybe(st.floats(10, 4000)),
    maybe(st.floats(0.01, 1)),
    maybe(pos),
    maybe(st.integers(0, 3)),
    maybe(pos),
)
def test_stage_constructors(f_n, zeta, gain, delay, dt):
    from hystcomp.stages import flexure, repetitive_stage

    G = run(lambda: flexure(f_n, zeta, gain, delay, dt * 1e-4 if isinstance(dt, float) else dt))
    if G is not None:
        assert np.isfinite(G.simulate(np.ones(10))).all()
    run(lambda: repetitive_stage(noise_rms=zeta))


# ------------------------------------------------- learning and identification
def _small_stage(noise=0.0, dynamics=None):
    from hystcomp.stages import HystereticStage

    H = hc.Preisach.gaussian(8, -5.0, 5.0, 50.0, 12.0)
    return HystereticStage(
        H, 2e-4, noise_rms=noise, seed=1, initialization=[0.0, 5.0, -5.0, 0.0], dynamics=dynamics
    )


@PROPS
@given(
    maybe(st.floats(1e-3, 2)),
    maybe(st.none() | st.integers(1, 10)),
    maybe(st.none() | st.tuples(st.floats(-6, 0), st.floats(0.1, 6))),
    maybe(st.lists(st.floats(-20, 20), min_size=2, max_size=40).map(np.array)),
    maybe(st.integers(0, 4)),
    maybe(st.none() | st.just("auto") | st.just([0, 5, 10])),
    maybe(st.none() | st.floats(0, 5)),
    maybe(st.sampled_from(["stage", "callable", "short", "nan"])),
)
def test_iterative_control(rho, decay, rng, v_d, iterations, sections, tol, plant_kind):
    ilc = run(lambda: hc.IterativeControl(rho, decay_from=decay, input_range=rng))
    if ilc is None:
        return
    stage = _small_stage()
    plant = (
        {
            "stage": stage,
            "callable": lambda u: 3.0 * np.tanh(np.asarray(u) / 3.0),
            "short": lambda u: np.zeros(1),  # a plant that answers with the wrong length
            "nan": lambda u: np.full(len(u), np.nan),  # or with NaN
        }.get(plant_kind, plant_kind)
        if isinstance(plant_kind, str)
        else plant_kind
    )
    res = run(lambda: ilc.run(plant, v_d, iterations, sections=sections, tol=tol))
    if res is not None:
        assert len(res.e_max) == len(res.e_rms) >= 1
        assert np.all(np.isfinite(res.u))
        if ilc.input_range is not None:
            lo, hi = ilc.input_range
            assert res.u.min() >= lo - 1e-12 and res.u.max() <= hi + 1e-12
    again = run(lambda: hc.loads(json.dumps(ilc.to_dict())))
    assert again == ilc


@PROPS
@given(*(maybe(st.none() | st.floats(1e-3, 100)) for _ in range(7)), maybe(st.integers(1, 5)))
def test_ilc_bound(mu_min, mu_max, eps, u_min, u_max, rho, delta, sections):
    b = run(lambda: hc.ilc_bound(mu_min, mu_max, eps, u_min, u_max, rho, delta, sections=sections))
    assert b is None or isinstance(b, hc.IlcBound)
    run(lambda: hc.ilc_bound(model=mu_min))


@PROPS
@given(
    maybe(st.lists(st.floats(-10, 10), min_size=1, max_size=80).map(np.array)),
    maybe(st.floats(0, 1)),
)
def test_monotone_partition(v, tol):
    cuts = run(lambda: hc.monotone_partition(v, tol))
    if cuts is not None:
        n = len(v)
        assert cuts[0] == 0 and cuts[-1] == n - 1 and np.all(np.diff(cuts) > 0 if n > 1 else True)


@PROPS
@given(
    maybe(st.floats(0.01, 10)),
    maybe(st.integers(2, 30)),
    maybe(st.integers(4, 64)),
    maybe(fin),
    maybe(st.floats(0, 0.1)),
    maybe(st.integers(0, 2**40)),
    maybe(st.lists(st.floats(-6, 6), min_size=1, max_size=30).map(np.array)),
)
def test_stages_and_initialisation(amp, cycles, spc, center, noise, seed, u):
    from hystcomp.stages import HystereticStage, decaying_sinusoid

    s = run(lambda: decaying_sinusoid(amp, cycles, spc, center))
    if s is not None:
        assert np.isfinite(s).all() and abs(s[0] - center) < 1e-9 * max(1, abs(center)) + 1e-12
    stage = run(
        lambda: HystereticStage(hc.Play(0.2), 1e-3, noise_rms=noise, seed=seed, input_range=(-5, 5))
    )
    if stage is not None:
        v = run(lambda: stage.trial(u))
        if v is not None:
            assert v.shape == np.shape(u) and np.isfinite(v).all()
        run(lambda: stage.trial_true(u))
        assert run(lambda: hc.loads(json.dumps(stage.to_dict()))) == stage


@PROPS
@given(
    maybe(st.integers(0, 400)),
    maybe(st.sampled_from(["exponential", "free"])),
    maybe(st.integers(1, 6)),
    maybe(st.sampled_from(["sine", "constant", "nan", "short", "mismatch"])),
    st.sampled_from(["fit_pi", "fit_inverse_play", "fit_preisach", "fit_dynamics"]),
)
def test_identify_never_leaks_scipy_errors(n, form, order, data, which):
    from hystcomp import identify

    length = n if isinstance(n, int) and not isinstance(n, bool) and 0 <= n <= 400 else 200
    t = np.linspace(0, 4 * np.pi, length)
    u = 2 * np.sin(t) * np.linspace(1, 0.3, t.size)
    y = hc.PrandtlIshlinskii.exponential(4, 0.3, 0.2, 0.5).simulate(u) if u.size else u
    if not isinstance(data, str):
        u = data  # junk in place of the input
    elif data == "constant":
        u = np.ones_like(u)
        y = np.ones_like(u)
    elif data == "nan" and y.size:
        y = y.copy()
        y[y.size // 2] = np.nan
    elif data == "short":
        u, y = u[:3], y[:3]
    elif data == "mismatch":
        y = y[:-1]
    fn = getattr(identify, which)
    if which == "fit_dynamics":
        fit = run(lambda: fn(u, y, 1e-3, order=order))
    elif which == "fit_preisach":
        levels = order + 2 if isinstance(order, int) else order
        fit = run(lambda: fn(u, y, levels=levels))
    else:
        fit = run(lambda: fn(u, y, n=order, form=form))
    if fit is not None:
        assert math.isfinite(fit.e_max) and math.isfinite(fit.e_rms)


@settings(max_examples=60, deadline=None, suppress_health_check=list(HealthCheck))
@given(
    st.binary(max_size=300),
    st.sampled_from([".csv", ".dat", ".mat", ".npz", ".txt"]),
)
def test_load_recording_on_garbage_files(tmp_path_factory, data, suffix):
    """Recordings are files from the outside too: garbage gives a hystcomp
    error (or OSError), never a parser's own exception."""
    p = tmp_path_factory.mktemp("rec") / f"garbage{suffix}"
    p.write_bytes(data)
    try:
        run(lambda: hc.load_recording(p))
    except AssertionError as exc:
        if "OSError escaped" not in str(exc) and "FileNotFoundError" not in str(exc):
            raise
