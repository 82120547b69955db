"""hystcomp.Preisach against a slow numpy relay grid written from Leang & Devasia eq. (20)-(21)."""

from __future__ import annotations

import json

import numpy as np
import pytest
from hypothesis import given
from hypothesis import strategies as st

import hystcomp
from hystcomp import HystcompError, ParameterError, Preisach, PreisachInverse

try:
    from pyo3_runtime import PanicException
except ImportError:  # older PyO3 exposes it only through raised instances
    PanicException = None


def relay_ref(weights, u_min, u_max, u, positive=False, refine=1):
    """The relay sum of docs/preisach.md, vectorised over relays, one sample at a time.

    With ``refine = s > 1`` each cell is split into ``s x s`` sub-relays of weight
    ``w / s^2`` (diagonal cells: only the upper-left half, ``alpha >= beta``), the
    relay picture of the "cell" density.
    """
    w = np.asarray(weights, dtype=float)
    n = w.shape[0]
    d = (u_max - u_min) / n
    i, j = np.tril_indices(n)
    if refine == 1:
        alpha = u_min + (i + 0.5) * d
        beta = u_min + (j + 0.5) * d
        ww = w[i, j]
    else:
        s = refine
        a, b = np.meshgrid(np.arange(s), np.arange(s), indexing="ij")
        a, b = a.ravel(), b.ravel()
        al, be, wl = [], [], []
        for ii, jj in zip(i, j, strict=True):
            if ii == jj:
                keep = a >= b
                wt = np.where(a > b, 2.0, 1.0)[keep] * w[ii, jj] / s**2
                aa, bb = a[keep], b[keep]
            else:
                wt = np.full(s * s, w[ii, jj] / s**2)
                aa, bb = a, b
            al.append(u_min + ii * d + (aa + 0.5) * d / s)
            be.append(u_min + jj * d + (bb + 0.5) * d / s)
            wl.append(wt)
        alpha, beta, ww = np.concatenate(al), np.concatenate(be), np.concatenate(wl)
    r = np.full(alpha.shape, 1.0 if positive else -1.0)
    out = np.empty(len(u))
    for k, x in enumerate(u):
        r[x > alpha] = 1.0
        r[x < beta] = -1.0
        out[k] = ww @ r
    return out


def lower(n, values):
    w = np.zeros((n, n))
    w[np.tril_indices(n)] = values[: n * (n + 1) // 2]
    return w


def grids(min_value=0.0):
    return st.integers(1, 6).flatmap(
        lambda n: st.lists(
            st.floats(min_value, 2.0), min_size=n * (n + 1) // 2, max_size=n * (n + 1) // 2
        ).map(lambda v: lower(n, np.array(v)))
    )


W3 = lower(3, np.array([1.0, 2.0, 3.0, 4.0, 5.0, 6.0]))


# ------------------------------------------------------------------ hand values


def test_hand_computed_l2():
    w = lower(2, np.array([1.0, 2.0, 3.0]))
    relay = Preisach(w, 0.0, 2.0, density="relay")
    np.testing.assert_array_equal(
        relay.simulate([1.0, 2.0, 1.0, 0.2, 1.5, 1.6]), [-4, 6, 0, -6, -4, 6]
    )
    cell = Preisach(w, 0.0, 2.0)
    np.testing.assert_allclose(
        cell.simulate([0.5, 1.5, 2.0, 1.0, 0.5, 1.5]), [-5.5, -0.5, 6, 0, -2.5, 0.5], atol=1e-14
    )
    assert cell.output_range == 12.0
    assert cell.mu_min == 2.0 and cell.mu_max == 6.0
    assert cell.everett(2.0, 0.0) == 6.0
    np.testing.assert_allclose(cell.everett([1.5, 0.5], [0.5, 0.0]), [1.5, 0.25])
    assert cell.everett(0.5, 1.5) == 0.0


# --------------------------------------------------- against the numpy reference


@given(
    w=grids(),
    positive=st.booleans(),
    u=st.lists(
        st.one_of(
            st.floats(-1.3, 2.3),
            st.sampled_from([-1.0 + (k + 0.5) * 0.6 for k in range(5)]),
        ),
        min_size=1,
        max_size=60,
    ),
)
def test_relay_density_is_the_relay_sum(w, positive, u):
    p = Preisach(w, -1.0, 2.0, density="relay", initial="positive" if positive else "negative")
    got = p.simulate(u)
    want = relay_ref(w, -1.0, 2.0, u, positive=positive)
    np.testing.assert_allclose(got, want, rtol=0, atol=1e-12 * (1 + w.sum()))


def test_cell_density_is_the_limit_of_refined_relays():
    rng = np.random.default_rng(1)
    u = np.clip(np.cumsum(rng.uniform(-0.3, 0.3, 200)), -1.05, 1.05)
    p = Preisach(W3, -1.0, 1.0)
    v = p.simulate(u)
    errs = [
        np.abs(relay_ref(W3, -1.0, 1.0, u, refine=s) - v).max() / p.output_range
        for s in (8, 16, 32)
    ]
    assert errs[2] < 0.01, errs
    assert errs[1] < 0.6 * errs[0] and errs[2] < 0.6 * errs[1], errs


@given(w=grids(min_value=0.05), v=st.lists(st.floats(-0.999, 0.999), min_size=1, max_size=40))
def test_inverse_then_forward_is_the_identity(w, v):
    p = Preisach(w, -2.0, 3.0, initial="demagnetized")
    target = np.array(v) * 0.5 * p.output_range
    u = p.inverse().simulate(target)
    assert ((u >= -2.0) & (u <= 3.0)).all()
    np.testing.assert_allclose(p.simulate(u), target, rtol=0, atol=1e-9 * p.output_range)


def test_inverse_stepper_keeps_the_forward_state_and_reports_saturation():
    p = Preisach.gaussian(30, 0.0, 10.0, 50.0, 12.0)
    inv = p.inverse()
    assert isinstance(inv, PreisachInverse) and inv.inverse() is p
    s = inv.stepper()
    t = np.linspace(0, 2, 400)
    target = 20 * np.sin(2 * np.pi * t) * np.exp(-t)
    xs = np.array([s.step(v) for v in target])
    assert s.saturation == "none"
    np.testing.assert_allclose(p.simulate(xs), target, atol=1e-9 * 50)
    assert abs(s.output - target[-1]) < 1e-9 * 50
    assert s.step(30.0) == 10.0 and s.saturation == "upper"
    assert s.step(-30.0) == 0.0 and s.saturation == "lower"
    np.testing.assert_array_equal(inv.saturation([30.0, 0.0, -30.0]), [1, 0, -1])


# ------------------------------------------------------------------ properties


def test_wiping_out_and_congruent_minor_loops():
    p = Preisach(W3, 0.0, 1.0)
    cycle = np.concatenate([np.linspace(0.3, 0.7, 21), np.linspace(0.7, 0.3, 21)])
    loops = []
    for history in ([0.9, 0.1, 0.8], [0.95, 0.05, 0.6, 0.2, 0.75]):
        v = p.simulate(np.concatenate([history, cycle, cycle]))[-cycle.size :]
        loops.append(v - v[0])
    np.testing.assert_allclose(loops[0], loops[1], atol=1e-12)
    # an excursion inside (0.2, 0.8) is forgotten once the input is back at 0.8
    a = p.simulate([0.2, 0.8, 0.5, 0.7, 0.4, 0.8, 0.3, 0.6])
    b = p.simulate([0.2, 0.8, 0.3, 0.6])
    np.testing.assert_allclose(a[-2:], b[-2:], atol=1e-12)


def test_demagnetized_symmetric_stage_starts_near_zero():
    p = Preisach.gaussian(40, -5.0, 5.0, 50.0, 12.0, initial="demagnetized")
    s = p.stepper()
    assert abs(s.step(0.0)) < 1e-3 * p.output_range
    assert p.initial_state()[2] == 0.0  # the current input is the middle of the range


def test_gaussian_range_and_width():
    for levels, pct in ((30, 12.0), (60, 5.0)):
        p = Preisach.gaussian(levels, 0.0, 100.0, 25.0, pct)
        assert p.output_range == pytest.approx(25.0, rel=1e-9)
        up = np.linspace(0, 100, 2001)
        asc = p.simulate(up)
        pos = Preisach(p.weights, 0.0, 100.0, initial="positive")
        desc = pos.simulate(up[::-1])[::-1]
        assert asc[-1] - asc[0] == pytest.approx(25.0, abs=0.005 * 25)
        assert 100 * (desc - asc).max() / 25.0 == pytest.approx(pct, abs=0.5)
        assert p.hysteresis_percent == pytest.approx(pct, abs=1e-3)


def test_saturation_and_strict_mode():
    p = Preisach(W3, 0.0, 1.0)
    np.testing.assert_array_equal(p.simulate([2.0, -1.0, 0.5]), p.simulate([1.0, 0.0, 0.5]))
    strict = Preisach(W3, 0.0, 1.0, strict=True)
    with pytest.raises(ParameterError, match="^u:"):
        strict.simulate([0.5, 1.5])
    s = strict.stepper()
    with pytest.raises(ParameterError, match="^x:"):
        s.step(-0.1)
    with pytest.raises(ParameterError, match="^u:"):
        s.simulate([0.2, 3.0])
    assert s.step(1.0) == 21.0


# ----------------------------------------------------------- state and model files


def test_state_round_trips_through_json(tmp_path):
    p = Preisach(W3, 0.0, 1.0, density="cell")
    s = p.stepper()
    s.simulate([0.9, 0.1, 0.8, 0.3, 0.6])
    saved = json.loads(json.dumps(s.state.tolist()))
    rest = [0.4, 0.7, 0.2]
    want = s.simulate(rest)
    s.reset()
    s.state = saved
    np.testing.assert_array_equal(s.simulate(rest), want)
    q = Preisach(W3, 0.0, 1.0, initial=saved)
    np.testing.assert_array_equal(q.simulate(rest), want)
    # model files
    for model in (q, p, p.inverse(), Preisach.gaussian(10, 0, 1, 2, 30, density="relay")):
        path = hystcomp.save(model, tmp_path / "m.json")
        back = hystcomp.load(path)
        assert back == model and type(back) is type(model)
        np.testing.assert_array_equal(
            back.simulate([0.3, 0.9, 0.1]), model.simulate([0.3, 0.9, 0.1])
        )
    with pytest.raises(hystcomp.StateError):
        s.state = np.zeros(s.state.size)


def test_memory_stays_bounded_under_noise():
    p = Preisach(W3, 0.0, 1.0, capacity=8)
    rng = np.random.default_rng(0)
    u = np.clip(0.5 + np.cumsum(rng.normal(0, 0.01, 100_000)), 0, 1) + rng.normal(0, 0.003, 100_000)
    s = p.stepper()
    s.simulate(u)
    assert 1 <= s.state[0] <= 8
    assert s.state.size == 4 + 2 * 9


# --------------------------------------------------------------------- bad input


@pytest.mark.parametrize(
    ("make", "name"),
    [
        (lambda: Preisach(lower(2, np.array([1.0, np.nan, 1.0])), 0, 1), "weights"),
        (lambda: Preisach(lower(2, np.array([1.0, np.inf, 1.0])), 0, 1), "weights"),
        (lambda: Preisach(lower(2, np.array([1.0, -1.0, 1.0])), 0, 1), "weights"),
        (lambda: Preisach(np.ones((2, 3)), 0, 1), "weights"),
        (lambda: Preisach(np.ones(4), 0, 1), "weights"),
        (lambda: Preisach(np.ones((2, 2)), 0, 1), "weights"),
        (lambda: Preisach(np.zeros((0, 0)), 0, 1), "weights"),
        (lambda: Preisach("ab", 0, 1), "weights"),
        (lambda: Preisach(W3, 1.0, 1.0), "u_max"),
        (lambda: Preisach(W3, 2.0, 1.0), "u_max"),
        (lambda: Preisach(W3, float("nan"), 1.0), "u_min"),
        (lambda: Preisach(W3, 0.0, float("inf")), "u_max"),
        (lambda: Preisach(W3, 0, 1, density="box"), "density"),
        (lambda: Preisach(W3, 0, 1, initial="virgin"), "initial"),
        (lambda: Preisach(W3, 0, 1, initial=[1.0, 2.0]), "initial"),
        (lambda: Preisach(W3, 0, 1, initial=[np.nan]), "initial"),
        (lambda: Preisach(W3, 0, 1, capacity=2), "capacity"),
        (lambda: Preisach(W3, 0, 1, capacity=2.5), "capacity"),
        (lambda: Preisach(W3, 0, 1, tolerance=-1.0), "tolerance"),
        (lambda: Preisach(W3, 0, 1, tolerance=float("nan")), "tolerance"),
        (lambda: Preisach(W3, 0, 1, strict="yes"), "strict"),
        (lambda: Preisach(W3, 0, 1).simulate([0.1, float("nan")]), "u"),
        (lambda: Preisach(W3, 0, 1).simulate([]), "u"),
        (lambda: Preisach(W3, 0, 1).stepper().step(float("nan")), "x"),
        (lambda: Preisach(W3, 0, 1).inverse().simulate([float("nan")]), "v"),
        (lambda: Preisach(W3, 0, 1).everett(float("nan"), 0.0), "alpha"),
        (lambda: Preisach.gaussian(10, 0, 1, 1, 0.01), "hysteresis_percent"),
        (lambda: Preisach.gaussian(10, 0, 1, 1, 150.0), "hysteresis_percent"),
        (lambda: Preisach.gaussian(10, 0, 1, -1, 10.0), "output_range"),
        (lambda: Preisach.gaussian(0, 0, 1, 1, 10.0), "levels"),
        (lambda: Preisach.gaussian(10, 0, 1, 1, 10.0, center_spread=0.0), "center_spread"),
        (lambda: PreisachInverse(hystcomp.Play(0.1)), "forward"),
    ],
)
def test_bad_input_names_the_parameter(make, name):
    with pytest.raises(ParameterError) as info:
        make()
    assert isinstance(info.value, ValueError) and isinstance(info.value, HystcompError)
    assert str(info.value).startswith(name + ":"), str(info.value)


@given(
    garbage=st.lists(st.floats(allow_nan=True, allow_infinity=True), max_size=40),
    xs=st.lists(st.floats(allow_nan=False, allow_infinity=False, width=32), min_size=1, max_size=5),
)
def test_no_panics_on_garbage_states(garbage, xs):
    p = Preisach(W3, 0, 1, capacity=8)
    s = p.stepper()
    n = s.state.size
    try:
        s.state = (garbage + [0.5] * n)[:n]
    except HystcompError:
        return
    except BaseException as exc:  # pragma: no cover - the point of the test
        if PanicException is not None and isinstance(exc, PanicException):
            raise AssertionError("PanicException") from exc
        raise
    for x in xs:
        assert np.isfinite(s.step(x))


def test_docs_example_runs():
    import contextlib
    import io
    import re

    from conftest import REPO

    text = (REPO / "docs" / "preisach.md").read_text()
    (code,) = re.findall(r"```python\n(.*?)```", text, flags=re.S)
    out = io.StringIO()
    with contextlib.redirect_stdout(out):
        exec(compile(code, "docs/preisach.md", "exec"), {})
    assert float(out.getvalue().split()[-1]) < 1e-9


def test_inverse_as_feedforward_in_the_loop():
    # Shan & Leang Fig. 2(b) with a Preisach stage: the numerical inverse placed
    # between the PID and the stage removes most of the hysteresis error
    H = Preisach.gaussian(30, -1.0, 1.0, 2.0, 12.0, initial="demagnetized")
    G = hystcomp.DiscreteTF([0, 0.5], [1, -0.5], 1e-4)
    pid = hystcomp.PID(0.2, 0.05, 0.0, 1e-4)
    r = 0.8 * np.sin(2 * np.pi * 5 * np.arange(4000) * 1e-4)
    plain = hystcomp.simulate_loop(hystcomp.Cascade(H, G), r, pid)
    comp = hystcomp.simulate_loop(hystcomp.Cascade(H, G), r, pid, feedforward=H.inverse())
    assert comp.e_max < 0.8 * plain.e_max
