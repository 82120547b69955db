"""hystcomp.excitation and `hystcomp excite`: the segments, their durations and
amplitudes, the multisine's band, the creep steps, and bad arguments."""

from __future__ import annotations

import json

import numpy as np
import pytest

import hystcomp
from hystcomp.cli import main

DT = 1e-4


@pytest.fixture(scope="module")
def ex():
    return hystcomp.excitation(DT, -2.0, 6.0, seed=3)


def test_segments_durations_and_range(ex):
    assert ex.segments == {
        "ramp": (0, 5_000),
        "quiet": (5_000, 10_000),
        "hysteresis": (10_000, 110_000),
        "dynamics": (110_000, 210_000),
    }
    assert len(ex) == 210_000 and ex.t[-1] == pytest.approx(21.0 - DT)
    assert ex.u.min() >= -2.0 and ex.u.max() <= 6.0
    assert ex.u.max() == pytest.approx(6.0) and ex.u.min() == pytest.approx(-2.0)


def test_starts_at_rest_and_ramps_in_without_a_step(ex):
    """From u_rest (u_min) along a half cosine to the middle, then held there; the
    largest sample-to-sample change of the ramp is a half cosine's, pi/2 x the
    step over its samples, and the hysteresis segment starts where the hold ends."""
    u = ex.u
    assert u[0] == -2.0
    ramp = u[ex.segment("ramp")]
    assert np.all(np.diff(ramp) >= 0) and ramp[-1] == pytest.approx(2.0, abs=1e-12)
    assert np.abs(np.diff(ramp)).max() <= np.pi / 2 * 4.0 / (ramp.size - 1) * (1 + 1e-9)
    assert np.all(u[ex.segment("quiet")] == ramp[-1])
    h = u[ex.segment("hysteresis")]
    assert h[0] == pytest.approx(2.0, abs=1e-12)
    rest = hystcomp.excitation(DT, -2.0, 6.0, u_rest=1.0)
    assert rest.u[0] == 1.0


@pytest.mark.parametrize(
    ("kwargs", "digest", "segments"),
    [
        (
            dict(dt=1e-4, u_min=0.0, u_max=100.0),
            "67f07de42fd8ce9f9f7a43559c7e47f9bfe1c2f784be1b61ae92cef5d0c74a45",
            {"hysteresis": (0, 100000), "dynamics": (100000, 200000)},
        ),
        (
            dict(dt=5e-5, u_min=0.0, u_max=150.0, seed=3),
            "3c08e7256f7ac77a6ff5915b3a0797000baff19a9292405caa54fa08fa562f52",
            {"hysteresis": (0, 200000), "dynamics": (200000, 400000)},
        ),
        (
            dict(
                dt=1e-3,
                u_min=-2.0,
                u_max=2.0,
                seed=1,
                creep=True,
                bandwidth=0.3,
                hysteresis_s=8.0,
                dynamics_s=2.0,
                creep_s=8.0,
                hysteresis_hz=0.5,
            ),
            "59df70b5bafa21831aa1bcdf5700e35e45ce39a305078c863ebf112fd1e78dcb",
            {"hysteresis": (0, 8000), "dynamics": (8000, 10000), "creep": (10000, 18000)},
        ),
    ],
)
def test_layout_1_is_the_earlier_signal_bit_for_bit(kwargs, digest, segments):
    """The SHA-256 of the command's bytes as the earlier versions built it."""
    import hashlib

    e = hystcomp.excitation(**kwargs, layout=1)
    assert hashlib.sha256(e.u.tobytes()).hexdigest() == digest
    assert e.segments == segments


def test_amplitude_and_slew_bound_the_multisine():
    e = hystcomp.excitation(DT, 0.0, 100.0, amplitude=0.2)
    assert np.abs(e.u[e.segment("dynamics")] - 50.0).max() <= 0.2 * 50.0 * (1 + 1e-12)
    slow = hystcomp.excitation(DT, 0.0, 100.0, slew=2000.0, ramp_s=0.01)
    assert np.abs(np.diff(slow.u)).max() / DT <= 2000.0 * (1 + 1e-9)
    # the ramp lengthened to keep within it: pi/2 x 50 / 2000 s
    a, b = slow.segments["ramp"]
    assert (b - a) * DT == pytest.approx(np.pi / 2 * 50.0 / 2000.0, abs=2 * DT)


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
        (dict(layout=3), "layout"),
        (dict(u_rest=2.0), "u_rest"),
        (dict(amplitude=0.0), "amplitude"),
        (dict(amplitude=1.5), "amplitude"),
        (dict(slew=0.0), "slew"),
        (dict(slew=1.0), "hysteresis_hz"),
        (dict(ramp_s=0.0), "ramp_s"),
        (dict(quiet_s=-1.0), "quiet_s"),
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
    assert "ramp 0-0.5 s, quiet 0.5-1 s, hysteresis 1-11 s, dynamics 11-21 s" in (
        capsys.readouterr().out
    )
    rec = hystcomp.load_recording(out, u="u", y="u")
    assert rec.dt == pytest.approx(1e-3)
    np.testing.assert_allclose(rec.u, hystcomp.excitation(1e-3, 0, 100).u, rtol=0, atol=1e-12)
    assert out.read_text().splitlines()[0] == "t,u"
    assert main(["excite", "--dt", "1e-3", "--u-min", "5", "--u-max", "1", "-o", str(out)]) == 2
    assert "u_max" in capsys.readouterr().err
    args = ["excite", "--dt", "1e-3", "--u-min", "0", "--u-max", "100", "--layout", "1"]
    assert main([*args, "--slew", "1e4", "--amplitude", "0.3", "-o", str(out)]) == 0
    rec = hystcomp.load_recording(out, u="u", y="u")
    ref = hystcomp.excitation(1e-3, 0, 100, layout=1, slew=1e4, amplitude=0.3)
    np.testing.assert_allclose(rec.u, ref.u, rtol=0, atol=1e-12)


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


@pytest.mark.parametrize("creep", [False, True])
@pytest.mark.parametrize("layout", [1, 2])
def test_design_finds_the_layout_from_the_length(layout, creep):
    """A recording without segments: its length says which default layout it is,
    and the segments design assumes are the excitation's own."""
    from hystcomp.commissioning._excitation import default_layout, default_segments

    e = hystcomp.excitation(1e-3, 0.0, 1.0, layout=layout, creep=creep)
    assert default_layout(len(e), 1e-3) == layout
    assert default_segments(len(e), 1e-3, layout) == e.segments


def test_cli_excite_writes_its_segments_and_design_reads_them(tmp_path, monkeypatch, capsys):
    out = tmp_path / "ex.csv"
    args = ["excite", "--dt", "1e-3", "--u-min", "0", "--u-max", "100", "-o", str(out)]
    assert main(args) == 0
    written = json.loads((tmp_path / "ex.segments.json").read_text())
    e = hystcomp.excitation(1e-3, 0, 100)
    assert {k: tuple(v) for k, v in written["segments"].items()} == e.segments
    assert written["dt"] == 1e-3 and written["samples"] == len(e)
    capsys.readouterr()
    seen = {}

    def design(u, y, dt, frequency, **kwargs):
        seen.update(kwargs)
        raise hystcomp.RecordingError("y: stopped here")

    monkeypatch.setattr(hystcomp.commissioning, "design", design)
    rec = ["design", str(out), "--columns", "u", "u", "--frequency", "25"]
    assert main([*rec, "--segments", str(tmp_path / "ex.segments.json")]) == 2
    assert {k: tuple(v) for k, v in seen["segments"].items()} == e.segments
    assert main([*rec, "--segments", str(tmp_path / "missing.json")]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert err[-1].startswith("hystcomp design: error: --segments: cannot read")
