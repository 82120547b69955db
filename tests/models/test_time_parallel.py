"""Long simulations (time-parallel in the core, on one thread or two) equal
the stepper's sample-by-sample recurrence bit for bit, outputs and final
state, for the play, P-I operators (the fixed-size n = 8 path and the generic
one), the exact inverse and the inverse-play model, on inputs whose plays
sweep their bands and on inputs that never leave them."""

from __future__ import annotations

import copy
import threading
import time

import numpy as np
import pytest

import hystcomp as hc
from hystcomp import _core
from hystcomp._parallel import side_by_side

N = _core.PARALLEL_MIN + 4321
"""Long enough for threads, not a multiple of any block or tile."""


def _inputs():
    rng = np.random.default_rng(5)
    t = np.arange(N)
    large = 2.0 * np.sin(2 * np.pi * t / 7000.0) + 0.05 * rng.standard_normal(N)
    small = 0.01 * np.sin(2 * np.pi * t / 900.0) + 0.001 * rng.standard_normal(N)
    # Signed zeros where band edges are zero (the Python API refuses NaN and
    # infinities; the core's tests cover those).
    special = np.round(large * 2.0) / 2.0
    special[::7] = -0.0
    return {"large": large, "small": small, "special": special}


def _operators():
    pi = hc.PrandtlIshlinskii.exponential(**hc.stages.SHAN_LEANG_PI)
    rng = np.random.default_rng(9)
    thr = np.cumsum(rng.uniform(0.05, 0.3, 5))
    generic = hc.PrandtlIshlinskii(thr, rng.uniform(-0.1, 0.5, 5), k=0.8)
    return {
        "play": hc.Play(0.25),
        "pi_n8": pi,
        "pi_inverse": pi.inverse(),
        "pi_n5": generic,
        "inverse_play": hc.InversePlay(thr, rng.uniform(0.0, 0.3, 5), k=1.1),
        # the other fixed-size paths (their own kernels)
        "pi_n16": hc.PrandtlIshlinskii.exponential(16, 0.12, 0.3, 0.5),
        "pi_n32": hc.PrandtlIshlinskii(np.linspace(0.0, 1.9, 32), rng.uniform(0.0, 0.1, 32)),
    }


def _bits(a):
    a = np.asarray(a, dtype=np.float64)
    # Any NaN equals any NaN (vector code may carry another NaN payload).
    return np.where(np.isnan(a), np.nan, a).view(np.int64)


@pytest.fixture
def threads():
    before = hc.get_threads()
    yield
    hc.set_threads(before)


@pytest.mark.parametrize("name", list(_operators()))
def test_simulate_equals_stepper(name, threads):
    op = _operators()[name]
    for kind, u in _inputs().items():
        st = op.stepper()
        want = np.array([st.step(x) for x in u])
        for n in (1, 2):
            hc.set_threads(n)
            got = op.simulate(u)
            np.testing.assert_array_equal(_bits(got), _bits(want), err_msg=f"{kind}, {n}")
            # A stepper continues from the final state the long run left.
            run = op.stepper()
            run.simulate(u)
            np.testing.assert_array_equal(_bits(run.state), _bits(st.state))
            after = copy.copy(st)
            assert _bits([run.step(0.3)]) == _bits([after.step(0.3)])


def test_set_threads(threads):
    hc.set_threads(2)
    assert hc.get_threads() == 2
    for bad in (0, -1, _core.MAX_THREADS + 1):
        with pytest.raises(hc.ParameterError, match="n"):
            hc.set_threads(bad)
    assert hc.get_threads() == 2


@pytest.mark.parametrize("threads", [1, 2])
def test_long_runs_name_the_first_bad_sample(threads):
    """The finiteness checks ride on the core's run (no pass of their own):
    a long input with a NaN or an infinity is refused naming its first such
    element, a stepper keeps its state, and an output that overflows is named
    by its sample (found here by hand: below sample ``k`` the input is 0 and
    so is the output; at ``k`` both plays move to 2 and 1.5, and 2e308 +
    1.5e308 is not a double)."""
    pi = hc.PrandtlIshlinskii.exponential(**hc.stages.SHAN_LEANG_PI)
    u = _inputs()["large"]
    k = N - 777
    previous = hc.get_threads()
    hc.set_threads(threads)
    try:
        for bad in (np.nan, np.inf, -np.inf):
            v = u.copy()
            v[[k, k + 5]] = bad
            for run in (pi.simulate, pi.inverse().simulate):
                with pytest.raises(hc.ParameterError, match=rf"u: .*element {k} is"):
                    run(v)
            st = pi.stepper()
            st.simulate(u[:1000])
            before = st.state
            with pytest.raises(hc.ParameterError, match=rf"element {k} is"):
                st.simulate(v)
            np.testing.assert_array_equal(st.state, before)

        huge = hc.PrandtlIshlinskii([0.0, 0.5], [1e308, 1e308])
        w = np.zeros(N)
        w[k:] = 2.0
        for run in (huge.simulate, huge.stepper().simulate):
            with pytest.raises(
                hc.ParameterError, match=rf"at sample {k} is not a finite number.*overflows "
            ):
                run(w)
        w[k:] = 1.0  # 1e308 + 0.5e308 is still a double
        assert np.isfinite(huge.simulate(w)).all()
    finally:
        hc.set_threads(previous)


def test_side_by_side_keeps_order_and_stops_at_the_first_error():
    """The fits and scans that run side by side: results in the items' order,
    on up to get_threads() threads (the calling one alone with one), and the
    first error raised without the pieces not yet started."""
    before = hc.get_threads()
    try:
        hc.set_threads(2)
        seen = set()

        def slow_square(x):
            seen.add(threading.get_ident())
            time.sleep(0.02)
            return x * x

        assert side_by_side(slow_square, range(8)) == [x * x for x in range(8)]
        assert len(seen) == 2 and threading.get_ident() not in seen
        started = []

        def fails_first(x):
            started.append(x)
            if x == 0:
                raise ValueError("the first piece")
            time.sleep(0.05)
            return x

        with pytest.raises(ValueError, match="the first piece"):
            side_by_side(fails_first, range(20))
        assert len(started) < 20
        hc.set_threads(1)
        seen.clear()
        assert side_by_side(slow_square, [3, 1]) == [9, 1]
        assert seen == {threading.get_ident()}
    finally:
        hc.set_threads(before)
