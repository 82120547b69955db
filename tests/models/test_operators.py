"""Play, Prandtl-Ishlinskii and inverse-play operators against the papers' equations."""

from __future__ import annotations

import numpy as np
import pytest
from hypothesis import given
from hypothesis import strategies as st

import hystcomp
from helpers import pi_ref, span
from hystcomp import InversePlay, Play, PrandtlIshlinskii

# Shan & Leang section IV-B as printed, to check the one constant the package uses
PRINTED = dict(n=8, rho=0.0919, lam=0.0211, delta=-6.2904, k=1.0, g0=0.7938, g1=0.0295)


def test_the_papers_constant_is_the_printed_table():
    assert hystcomp.models.SHAN_LEANG_PI == PRINTED


def test_play_hand_values_inside_and_outside_dead_band():
    # r = 0.5, from 0: the output waits until the input leaves [y - r, y + r].
    u = [0.2, 1.0, 1.4, 1.1, 0.95, 0.4, -0.5, -0.2, 0.6]
    want = [0.0, 0.5, 0.9, 0.9, 0.9, 0.9, 0.0, 0.0, 0.1]
    np.testing.assert_allclose(Play(0.5).simulate(u), want, rtol=0, atol=1e-15)
    # Initial output 1: stays until the input drops below 0.5.
    np.testing.assert_allclose(Play(0.5, initial=1.0).simulate([0.9, 0.6, 0.2]), [1.0, 1.0, 0.7])


def test_pi_hand_values():
    # v = 2 f + 1*P_0.5[f] + 0.5*P_1[f], f = 2u - 0.5 (worked out by hand)
    H = PrandtlIshlinskii([0.5, 1.0], [1.0, 0.5], k=2.0, g0=2.0, g1=-0.5)
    u = [0.25, 1.25, 1.0, 0.0]
    # f = 0, 2, 1.5, -0.5;  P_0.5: 0, 1.5, 1.5, 0;  P_1: 0, 1, 1, 0.5
    want = [0.0, 4 + 1.5 + 0.5, 3 + 1.5 + 0.5, -1 + 0 + 0.25]
    np.testing.assert_allclose(H.simulate(u), want, rtol=0, atol=1e-15)


def test_exponential_form_follows_design_convention():
    H = PrandtlIshlinskii.exponential(**PRINTED)
    r = 0.0919 * np.arange(1, 9)
    np.testing.assert_allclose(H.thresholds, r)
    np.testing.assert_allclose(H.weights, 0.0211 * np.exp(6.2904 * r) * 0.0919)
    # docs/conventions.md: with the quadrature factor rho, the paper's values give a loop
    # about 14 % of range wide for the +-2 V excitation.
    a = np.linspace(0, 2, 401)
    cycle = np.concatenate([a, a[::-1][1:], -a[1:], -a[::-1][1:]])
    v = H.simulate(np.concatenate([cycle, cycle]))
    n = cycle.size
    up, down = v[n : n + 401], v[n + 400 : n + 801][::-1]
    width = np.abs(down - up).max() / span(v) * 100
    assert 12.0 < width < 16.0


def test_matches_reference_on_random_input():
    rng = np.random.default_rng(1)
    H = PrandtlIshlinskii.exponential(**PRINTED)
    u = np.cumsum(rng.normal(size=500)) * 0.1
    np.testing.assert_allclose(
        H.simulate(u), pi_ref(H.thresholds, H.weights, 1.0, 0.7938, 0.0295, u), atol=1e-13
    )


def test_inverse_play_is_equation_12():
    Hi = InversePlay.exponential(n=8, rho=0.526, lam=0.0211, delta=-1.766, g0=1.1435, g1=-0.29)
    v = np.sin(np.linspace(0, 12, 700)) * np.linspace(1.0, 0.2, 700) * 4
    h = 1.1435 * v - 0.29
    want = Hi.k * h
    for r, w in zip(Hi.thresholds, Hi.weights, strict=True):
        y, p = 0.0, []
        for x in h:  # eq. (11): max(-h - r, min(-h + r, y))
            y = max(-x - r, min(-x + r, y))
            p.append(y)
        want = want + w * np.array(p)
    np.testing.assert_allclose(Hi.simulate(v), want, atol=1e-13)


@st.composite
def pi_operators(draw):
    n = draw(st.integers(1, 10))
    gaps = draw(st.lists(st.floats(0.01, 1.0), min_size=n, max_size=n))
    r0 = draw(st.sampled_from([0.0, 0.05, 0.3]))
    thr = r0 + np.concatenate([[0.0], np.cumsum(gaps[:-1])])
    w = np.array(draw(st.lists(st.floats(0.0, 2.0), min_size=n, max_size=n)))
    k = draw(st.floats(0.05, 3.0))
    g0 = draw(st.floats(0.2, 3.0)) * draw(st.sampled_from([1.0, -1.0]))
    g1 = draw(st.floats(-1.0, 1.0))
    offset = draw(st.floats(-2.0, 2.0))
    return PrandtlIshlinskii(thr, w, k=k, g0=g0, g1=g1, offset=offset)


bounded_inputs = st.lists(st.floats(-3.0, 3.0), min_size=1, max_size=200).map(np.array)


@given(pi_operators(), bounded_inputs)
def test_inverse_round_trips(H, u):
    Hinv = H.inverse()
    v = H.simulate(u)
    scale = max(span(v), span(u), 1e-3)
    np.testing.assert_allclose(Hinv.simulate(v), u, rtol=0, atol=1e-9 * scale)
    np.testing.assert_allclose(H.simulate(Hinv.simulate(u)), u, rtol=0, atol=1e-9 * scale)


@given(pi_operators())
def test_inverse_of_inverse_is_the_operator(H):
    u = np.sin(np.linspace(0, 20, 400)) * np.linspace(3, 0.1, 400)
    np.testing.assert_allclose(H.inverse().inverse().simulate(u), H.simulate(u), atol=1e-9)


@given(pi_operators(), st.lists(st.floats(-3, 3), min_size=2, max_size=40), st.integers(1, 6))
def test_rate_independence(H, u, m):
    """Extra samples on monotone stretches leave the output at the original samples."""
    u = np.array(u)
    dense = [u[:1]]
    for a, b in zip(u[:-1], u[1:], strict=True):
        dense.append(a + (b - a) * np.arange(1, m + 2) / (m + 1))
    dense = np.concatenate(dense)
    idx = np.arange(u.size) * (m + 1)
    np.testing.assert_allclose(H.simulate(dense)[idx], H.simulate(u), rtol=0, atol=1e-12)


@given(pi_operators(), bounded_inputs, st.integers(0, 199))
def test_stepper_equals_simulate_and_continues(H, u, cut):
    want = H.simulate(u)
    s = H.stepper()
    got = [s.step(x) for x in u]
    np.testing.assert_array_equal(got, want)
    s.reset()
    cut = min(cut, u.size)
    first = s.simulate(u[:cut]) if cut else np.empty(0)
    state = s.state
    rest = s.simulate(u[cut:]) if cut < u.size else np.empty(0)
    np.testing.assert_array_equal(np.concatenate([first, rest]), want)
    # A restored state reproduces the continuation.
    s2 = H.stepper()
    s2.state = state
    if cut < u.size:
        np.testing.assert_array_equal(s2.simulate(u[cut:]), rest)


@given(pi_operators(), bounded_inputs)
def test_save_load_bit_identical(tmp_path_factory, H, u):
    path = tmp_path_factory.mktemp("m") / "model.json"
    hystcomp.save(H, path)
    H2 = hystcomp.load(path)
    assert H2 == H
    np.testing.assert_array_equal(H2.simulate(u), H.simulate(u))
    Hi = H.inverse()
    hystcomp.save(Hi, path)
    np.testing.assert_array_equal(hystcomp.load(path).simulate(u), Hi.simulate(u))


def test_save_load_every_kind(tmp_path):
    ops = [
        Play(0.3, initial=0.1),
        PrandtlIshlinskii([0.1, 0.4], [0.5, 0.2], initial=[0.05, -0.1]),
        InversePlay.exponential(n=4, rho=0.2, lam=0.3, delta=0.5),
    ]
    u = np.sin(np.linspace(0, 9, 300))
    for op in ops:
        p = hystcomp.save(op, tmp_path / f"{op.kind}.json")
        back = hystcomp.load(p)
        assert type(back) is type(op)
        np.testing.assert_array_equal(back.simulate(u), op.simulate(u))
        assert type(op).from_dict(op.to_dict()) == op


def test_simulate_does_not_change_operator():
    H = PrandtlIshlinskii.exponential(**PRINTED)
    u = np.linspace(0, 2, 50)
    a = H.simulate(u)
    H.simulate(-u)
    np.testing.assert_array_equal(H.simulate(u), a)


def test_input_array_is_not_copied_into_a_new_buffer():
    u = np.linspace(0, 1, 10)
    from hystcomp._validate import as_1d

    assert as_1d("u", u) is u
    assert np.shares_memory(as_1d("u", u[:5]), u)


def test_inverse_play_inverse_is_exact():
    Hi = InversePlay.exponential(n=8, rho=0.05, lam=0.5, delta=1.0, k=1.0, g0=1.0, g1=0.0)
    v = np.sin(np.linspace(0, 15, 600)) * 0.7
    u = Hi.simulate(v)
    np.testing.assert_allclose(Hi.inverse().simulate(u), v, atol=1e-12)


def test_describing_function_matches_python_control():
    control = pytest.importorskip("control")
    r = 0.4
    for A in (0.5, 1.0, 3.0):
        ours = Play(r).describing_function(A, num_points=4096)
        theirs = control.friction_backlash_nonlinearity(2 * r).describing_function(A)
        assert abs(ours - theirs) < 2e-3
    # python-control's own tool accepts our operators and uses our method.
    H = PrandtlIshlinskii.exponential(**PRINTED)
    amps = np.array([0.5, 1.0, 2.0])
    np.testing.assert_allclose(control.describing_function(H, amps), H.describing_function(amps))
    # A P-I operator lags (negative imaginary part): energy is lost around the loop.
    assert (np.imag(H.describing_function(amps)) < 0).all()


def _caller_arrays():
    """Model constructors fed the caller's own float64 arrays (what ``as_1d``
    passes through uncopied), each with those arrays."""
    a = [np.array([0.0, 0.5]), np.array([1.0, 0.2])]
    yield PrandtlIshlinskii, a, lambda: PrandtlIshlinskii(*a, initial=a[0].copy())
    b = [np.array([0.0, 0.5]), np.array([1.0, 0.2])]
    yield InversePlay, b, lambda: InversePlay(*b)
    c = [np.array([0.0, 0.5]), np.array([1.0, 0.2])]
    yield hystcomp.RatePrandtlIshlinskii, c, lambda: hystcomp.RatePrandtlIshlinskii(*c, dt=1e-3)
    d = [np.array([0.0, 0.5]), np.array([1.0, 0.2])]
    yield hystcomp.DeadZone, d, lambda: hystcomp.DeadZone(*d)
    e = [np.array([1e-2, 1e-1]), np.array([0.02, 0.03])]
    yield hystcomp.Creep, e, lambda: hystcomp.Creep(*e, 0.95, 1e-3)
    f = [np.array([0.0, 1.0]), np.array([0.8])]
    yield hystcomp.Duhem, f, lambda: hystcomp.Duhem(2.0, *f)


_CALLER_ARRAYS = list(_caller_arrays())


@pytest.mark.parametrize(
    ("kind", "arrays", "build"), _CALLER_ARRAYS, ids=[k.__name__ for k, _, _ in _CALLER_ARRAYS]
)
def test_a_model_keeps_its_own_read_only_copy_of_the_callers_arrays(kind, arrays, build):
    model = build()
    assert isinstance(model, kind)
    u = np.sin(np.linspace(0.0, 6.0, 40))
    before = model.simulate(u)
    for a in arrays:
        assert a.flags.writeable  # the caller's array is left as it was
        a *= 3.0  # and changing it does not change the model
    np.testing.assert_array_equal(model.simulate(u), before)
    params = [v for v in vars(model).values() if isinstance(v, np.ndarray)]
    assert params and not any(p.flags.writeable for p in params)
