"""hystcomp.excitation and `hystcomp excite`: the segments, their durations and
amplitudes, the multisine's band, the creep steps, and bad arguments."""

from __future__ import annotations

import numpy as np
import pytest

import hystcomp
from hystcomp.cli import main

DT = 1e-4


@pytest.fixture(scope="module")
def ex():
    return hystcomp.excitation(DT, -2.0, 6.0, seed=3)


def test_segments_durations_and_range(ex):
    assert ex.segments == {"hysteresis": (0, 100_000), "dynamics": (100_000, 200_000)}
    assert len(ex) == 200_000 and ex.t[-1] == pytest.approx(20.0 - DT)
    assert ex.u.min() >= -2.0 and ex.u.max() <= 6.0
    assert ex.u.max() == pytest.approx(6.0) and ex.u.min() == pytest.approx(-2.0)


def test_hysteresis_segment_is_a_decaying_sine(ex):
    """Each 1 Hz cycle is a sine about the middle; its peaks follow 1, 0.8, ..., 0.2
    twice (in units of the half range)."""
    h = ex.u[ex.segment("hysteresis")].reshape(10, 10_000)
    peaks = (h.max(axis=1) - 2.0) / 4.0
    np.testing.assert_allclose(peaks, [1, 0.8, 0.6, 0.4, 0.2] * 2, atol=1e-6)
    t = np.arange(10_000) * DT
    for cycle, a in zip(h, peaks, strict=True):
        np.testing.assert_allclose(cycle, 2.0 + 4.0 * a * np.sin(2 * np.pi * t), atol=1e-9)


def test_dynamics_segment_is_a_band_limited_multisine(ex):
    """After its fade-in period, the segment repeats every 0.1 s, its spectrum has
    lines only at multiples of 10 Hz up to half of Nyquist, and it stays within half
    the half-range about the middle."""
    d = ex.u[ex.segment("dynamics")]
    period = 1000
    np.testing.assert_allclose(d[period : 2 * period], d[-period:], atol=1e-12)
    assert np.abs(d - 2.0).max() <= 2.0 + 1e-9
    spec = np.abs(np.fft.rfft(d[period:] - d[period:].mean()))
    f = np.fft.rfftfreq(d.size - period, DT)
    on_line = np.isclose(f % 10.0, 0.0) | np.isclose(f % 10.0, 10.0)
    band = (f > 0) & (f <= 2500.0 + 1e-9)
    assert spec[~on_line].max() < 1e-8 * spec.max()
    assert spec[on_line & ~band & (f > 0)].max() < 1e-8 * spec.max()
    assert (spec[on_line & band] > 1e-3 * spec.max()).all()  # every line present


def test_seed_changes_only_the_phases():
    a, b = hystcomp.excitation(DT, 0, 1, seed=1), hystcomp.excitation(DT, 0, 1, seed=2)
    h = a.segment("hysteresis")
    np.testing.assert_array_equal(a.u[h], b.u[h])
    d = a.segment("dynamics")
    assert not np.allclose(a.u[d], b.u[d])
    sa = np.abs(np.fft.rfft(a.u[d][1000:]))
    sb = np.abs(np.fft.rfft(b.u[d][1000:]))
    assert (
        np.flatnonzero(sa > 1e-6 * sa.max()).tolist()
        == np.flatnonzero(sb > 1e-6 * sb.max()).tolist()
    )


def test_creep_steps_are_held_60_s():
    e = hystcomp.excitation(1e-3, 0.0, 10.0, creep=True)
    a, b = e.segments["creep"]
    assert (b - a) * e.dt == pytest.approx(60.0)
    steps = e.u[a:b].reshape(4, -1)
    assert (steps == steps[:, :1]).all()
    np.testing.assert_allclose(steps[:, 0], [8.0, 2.0, 6.0, 4.0])


@pytest.mark.parametrize(
    ("kwargs", "name"),
    [
        (dict(dt=0.0), "dt"),
        (dict(u_min=1.0, u_max=1.0), "u_max"),
        (dict(bandwidth=1.0), "bandwidth"),
        (dict(hysteresis_s=2.0), "hysteresis_s"),
        (dict(dynamics_s=-1.0), "dynamics_s"),
        (dict(dynamics_s=0.05), "dynamics_s"),
        (dict(seed=-1), "seed"),
        (dict(dt=1.0), "hysteresis_hz"),
    ],
)
def test_bad_arguments_name_the_parameter(kwargs, name):
    args = dict(dt=DT, u_min=0.0, u_max=1.0)
    args.update(kwargs)
    with pytest.raises(hystcomp.ParameterError, match=f"^{name}:"):
        hystcomp.excitation(**args)


def test_cli_excite_writes_t_u(tmp_path, capsys):
    out = tmp_path / "excitation.csv"
    assert main(["excite", "--dt", "1e-3", "--u-min", "0", "--u-max", "100", "-o", str(out)]) == 0
    assert "hysteresis 0-10 s, dynamics 10-20 s" in capsys.readouterr().out
    rec = hystcomp.load_recording(out, u="u", y="u")
    assert rec.dt == pytest.approx(1e-3)
    np.testing.assert_allclose(rec.u, hystcomp.excitation(1e-3, 0, 100).u, rtol=0, atol=1e-12)
    assert out.read_text().splitlines()[0] == "t,u"
    assert main(["excite", "--dt", "1e-3", "--u-min", "5", "--u-max", "1", "-o", str(out)]) == 2
    assert "u_max" in capsys.readouterr().err


@pytest.mark.parametrize(
    ("kwargs", "name"),
    [
        (dict(u_min=-1e308, u_max=1e308), "u_max"),
        (dict(hysteresis_hz=1e-310), "hysteresis_hz"),
        (dict(hysteresis_s=1e300), "hysteresis_s"),
        (dict(dynamics_s=1e300), "dynamics_s"),
        (dict(creep=True, creep_s=1e300), "creep_s"),
    ],
)
def test_ranges_and_durations_that_overflow_are_refused_naming_them(kwargs, name):
    """Never a NaN excitation, never a raw OverflowError."""
    args = dict(dt=1e-3, u_min=-1.0, u_max=1.0, seed=0) | kwargs
    with pytest.raises(hystcomp.ParameterError, match=f"^{name}:"):
        hystcomp.excitation(**args)


def test_a_range_near_float_max_gives_finite_commands_inside_it():
    e = hystcomp.excitation(1e-3, 1e308, 1.7e308, seed=0)
    assert np.isfinite(e.u).all() and e.u.min() >= 1e308 and e.u.max() <= 1.7e308
