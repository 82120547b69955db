"""The biquad (second-order section) kind against scipy.signal: its response,
its run, the notch design (against scipy's own bilinear transform of the
analog prototype), its inverse, its checks and its files."""

from __future__ import annotations

import math

import numpy as np
import pytest
import scipy.signal as sig

import hystcomp
from hystcomp import NoInverseError, ParameterError

DT = 1e-4
SECTION = (0.5, -0.2, 0.1, -1.2, 0.5)


def _input(n: int = 3000) -> np.ndarray:
    rng = np.random.default_rng(11)
    t = np.arange(n) * DT
    return np.sin(2 * np.pi * 37.0 * t) + 0.3 * rng.standard_normal(n)


def test_freqresp_is_scipy_freqz():
    q = hystcomp.Biquad(*SECTION, DT)
    w, h = q.freqresp(n=256)
    _, want = sig.freqz([0.5, -0.2, 0.1], [1.0, -1.2, 0.5], worN=w * DT)
    np.testing.assert_allclose(h, want, rtol=1e-12, atol=1e-14)


def test_simulate_and_stepper_are_scipy_lfilter():
    q = hystcomp.Biquad(*SECTION, DT)
    u = _input()
    want = sig.lfilter([0.5, -0.2, 0.1], [1.0, -1.2, 0.5], u)
    np.testing.assert_allclose(q.simulate(u), want, rtol=0, atol=1e-12)
    s = q.stepper()
    stepped = np.array([s.step(x) for x in u[:200]])
    np.testing.assert_allclose(stepped, want[:200], rtol=0, atol=1e-12)


@pytest.mark.parametrize(("f0", "width", "depth"), [(120.0, 15.0, 0.05), (1500.0, 300.0, 0.0)])
def test_notch_is_the_prewarped_bilinear_transform_of_its_prototype(f0, width, depth):
    q = hystcomp.Biquad.notch(f0, width, depth, DT)
    w0 = 2.0 / DT * math.tan(math.pi * f0 * DT)  # prewarped
    zeta = width / (2.0 * f0)
    b, a = sig.bilinear(
        [1.0, 2.0 * depth * zeta * w0, w0**2], [1.0, 2.0 * zeta * w0, w0**2], fs=1.0 / DT
    )
    np.testing.assert_allclose(q.num, b / a[0], rtol=1e-9, atol=1e-12)
    np.testing.assert_allclose(q.den, a / a[0], rtol=1e-9, atol=1e-12)
    gain = np.abs(q.freqresp(2 * np.pi * np.array([f0, 0.0, f0 / 20.0, 0.999 / (2 * DT)]))[1])
    assert gain[0] == pytest.approx(depth, abs=1e-9)
    assert gain[1] == pytest.approx(1.0, abs=1e-12)
    assert gain[2] == pytest.approx(1.0, abs=1e-2)
    assert gain[3] == pytest.approx(1.0, abs=1e-2)


@pytest.mark.parametrize(("f0", "zeta", "gain"), [(800.0, 0.5, -0.3), (150.0, 0.05, 2.0)])
def test_low_pass_is_the_prewarped_bilinear_transform_of_its_prototype(f0, zeta, gain):
    q = hystcomp.Biquad.low_pass(f0, zeta, gain, DT)
    w0 = 2.0 / DT * math.tan(math.pi * f0 * DT)  # prewarped
    b, a = sig.bilinear([gain * w0**2], [1.0, 2.0 * zeta * w0, w0**2], fs=1.0 / DT)
    b = np.pad(b, (3 - b.size, 0))
    np.testing.assert_allclose(q.num, b / a[0], rtol=1e-9, atol=1e-12)
    np.testing.assert_allclose(q.den, a / a[0], rtol=1e-9, atol=1e-12)
    h = q.freqresp(2 * np.pi * np.array([0.0, f0]))[1]
    assert h[0].real == pytest.approx(gain, rel=1e-9)
    assert abs(h[1]) == pytest.approx(abs(gain) / (2 * zeta), rel=1e-9)
    for name, args in [("zeta", (f0, 0.0, gain, DT)), ("f0", (0.6 / DT, zeta, gain, DT))]:
        with pytest.raises(ParameterError, match=name):
            hystcomp.Biquad.low_pass(*args)


def test_inverse_undoes_a_minimum_phase_section():
    q = hystcomp.Biquad(1.0, -0.5, 0.2, -1.2, 0.5, DT)
    u = _input()
    np.testing.assert_allclose(q.inverse().simulate(q.simulate(u)), u, rtol=0, atol=1e-9)
    assert q.inverse().inverse() == q
    notch = hystcomp.Biquad.notch(100.0, 10.0, 0.2, DT)  # depth > 0: zeros inside
    np.testing.assert_allclose(
        np.abs(notch.inverse().freqresp([2 * np.pi * 100.0])[1]), [5.0], rtol=1e-9
    )


def test_no_inverse_names_the_condition():
    with pytest.raises(NoInverseError, match="b0"):
        hystcomp.Biquad.notch(100.0, 10.0, 0.0, DT).inverse()  # zeros on the circle
    with pytest.raises(NoInverseError, match="b0"):
        hystcomp.Biquad(0.0, 1.0, 0.0, 0.0, 0.0, DT).inverse()  # not causal


@pytest.mark.parametrize(
    ("args", "name"),
    [
        ((np.nan, 0.0, 0.0, 0.0, 0.0, DT), "b0"),
        ((1.0, 0.0, 0.0, 0.0, 1.0, DT), "a2"),
        ((1.0, 0.0, 0.0, 1.6, 0.5, DT), "a1"),
        ((1.0, 0.0, 0.0, 0.0, 0.0, 0.0), "dt"),
        ((1.0, 0.0, 0.0, 0.0, 0.0, 1e12), "dt"),
    ],
)
def test_bad_sections_are_refused_by_name(args, name):
    with pytest.raises(ParameterError, match=rf"^(Biquad: )?{name}:"):
        hystcomp.Biquad(*args)


@pytest.mark.parametrize(
    ("args", "name"),
    [
        ((0.0, 10.0, 0.1, DT), "f0"),
        ((6000.0, 10.0, 0.1, DT), "f0"),
        ((100.0, 0.0, 0.1, DT), "width"),
        ((100.0, 10.0, -0.1, DT), "depth"),
        ((100.0, 10.0, 0.1, -1.0), "dt"),
    ],
)
def test_bad_notches_are_refused_by_name(args, name):
    with pytest.raises(ParameterError, match=rf"^{name}:"):
        hystcomp.Biquad.notch(*args)


def test_a_design_the_core_does_not_have_is_refused_by_name():
    from hystcomp import _core

    for kind, name, args in [("Biquad", "lowpass", [1.0, 1e-3]), ("Play", "notch", [1.0] * 4)]:
        with pytest.raises(ParameterError, match="^name: the core has no design"):
            _core.design(kind, name, args)


def test_save_load_round_trip(tmp_path):
    for q in (
        hystcomp.Biquad.notch(120.0, 15.0, 0.05, DT),
        hystcomp.Biquad(*SECTION, DT).inverse(),
    ):
        back = hystcomp.load(hystcomp.save(q, tmp_path / "q.json"))
        assert back == q and back.mode == q.mode
        assert hystcomp.Biquad.from_dict(q.to_dict()) == q
        u = _input(500)
        np.testing.assert_array_equal(back.simulate(u), q.simulate(u))


def test_a_series_runs_it_as_a_block():
    q = hystcomp.Biquad.notch(120.0, 15.0, 0.05, DT)
    play = hystcomp.Play(0.1)
    u = _input()
    np.testing.assert_allclose(
        hystcomp.Series(q, play).simulate(u), play.simulate(q.simulate(u)), rtol=0, atol=1e-12
    )
