"""The excitation that identifies a stage for :func:`~hystcomp.design`: one input
signal, in the user's command units, made of segments that each identify one part.

=============  ===================  ==========================================
segment        default duration     what it identifies
=============  ===================  ==========================================
hysteresis     10 s (10 cycles)     H with its minor loops: a 1 Hz sine about the
                                    middle of the range whose amplitude decays
                                    twice from the full half-range to a fifth of
                                    it (1, 0.8, 0.6, 0.4, 0.2, then again)
dynamics       10 s                 G: a random-phase multisine about the middle,
                                    lines every 10 Hz up to ``bandwidth`` x
                                    Nyquist, peak half the half-range, faded in
                                    over its first period
creep          60 s (if asked)      creep: four steps to 80, 20, 60 and 40 % of
                                    the range, each held 15 s
=============  ===================  ==========================================

The hysteresis segment is slow against any flexure mode of a positioner (a 1 Hz
sine), so the recorded output there is the static map, the dynamics' DC gain
included; the dynamics segment is fitted through that map (Hammerstein).
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np

from .._errors import ParameterError
from .._validate import as_dt, as_float, as_int

HYSTERESIS_S = 10.0
"""Default duration of the hysteresis segment, seconds."""
HYSTERESIS_HZ = 1.0
"""Default frequency of the hysteresis segment's decaying sine, Hz."""
DYNAMICS_S = 10.0
"""Default duration of the dynamics segment, seconds."""
MULTISINE_PERIOD_S = 0.1
"""Period of the dynamics segment's multisine (its lines are 1/period apart), s."""
BANDWIDTH = 0.5
"""Default top line of the multisine, as a fraction of Nyquist."""
CREEP_S = 60.0
"""Default total hold time of the creep segment's steps, seconds."""
CREEP_LEVELS = (0.8, 0.2, 0.6, 0.4)
"""The creep segment's step levels, as fractions of the command range."""
MAX_EXCITATION_SAMPLES = 50_000_000
"""Longest excitation built (400 MB per array)."""


@dataclass(frozen=True, eq=False)
class Excitation:
    """An excitation signal and where its segments lie.

    Attributes
    ----------
    u : numpy.ndarray
        The command, command units, one value per sample.
    dt : float
        Sample time, seconds.
    u_min : float
        The lowest command, command units.
    u_max : float
        The highest command.
    segments : dict
        Segment name (``"hysteresis"``, ``"dynamics"``, ``"creep"``) -> its
        ``(start, stop)`` samples.
    seed : int
        The seed of the multisine's phases.
    """

    u: np.ndarray
    dt: float
    u_min: float
    u_max: float
    segments: dict[str, tuple[int, int]] = field(default_factory=dict)
    seed: int = 0

    @property
    def t(self) -> np.ndarray:
        """Sample times, seconds, from 0."""
        return np.arange(self.u.size) * self.dt

    def __len__(self) -> int:
        return int(self.u.size)

    def segment(self, name: str) -> slice:
        """The samples of one segment, as a slice.

        Parameters
        ----------
        name : str
            A key of :attr:`segments`.

        Returns
        -------
        slice
            ``slice(start, stop)``.

        Raises
        ------
        ParameterError
            No such segment.
        """
        if name not in self.segments:
            raise ParameterError(f"name: expected one of {', '.join(self.segments)}, got {name!r}")
        return slice(*self.segments[name])

    def __repr__(self) -> str:
        parts = ", ".join(f"{k} {(b - a) * self.dt:g} s" for k, (a, b) in self.segments.items())
        return f"Excitation({self.u.size} samples at dt={self.dt:g} s: {parts})"


def _decaying_sine(n_cycles: int, samples_per_cycle: int) -> np.ndarray:
    """The hysteresis segment on [-1, 1]: a sine from 0 (rising) whose amplitude
    falls from 1 to 0.2 over the first half of the cycles and again over the
    second; the amplitude changes at the zero crossings, so the signal is
    continuous."""
    half = max(1, math.ceil(n_cycles / 2))
    i = np.arange(n_cycles)
    amps = 1.0 - 0.8 * (i % half) / max(half - 1, 1)
    phase = np.sin(2 * np.pi * np.arange(samples_per_cycle) / samples_per_cycle)
    return (amps[:, None] * phase[None, :]).ravel()


def _multisine(n: int, period: int, n_lines: int, rng: np.random.Generator) -> np.ndarray:
    """``n`` samples of a random-phase multisine of ``period`` samples with
    ``n_lines`` lines of equal amplitude (harmonics 1..n_lines), peak 1, faded in
    over its first period."""
    k = np.arange(1, n_lines + 1)
    phases = rng.uniform(0.0, 2 * np.pi, n_lines)
    t = np.arange(period)
    one = np.cos(2 * np.pi * np.outer(t, k) / period + phases).sum(axis=1)
    one /= np.abs(one).max()
    x = np.tile(one, -(-n // period))[:n]
    fade = min(period, n)
    x[:fade] *= 0.5 - 0.5 * np.cos(np.pi * np.arange(fade) / fade)
    return x


def excitation(
    dt: float,
    u_min: float,
    u_max: float,
    seed: int = 0,
    *,
    hysteresis_s: float = HYSTERESIS_S,
    hysteresis_hz: float = HYSTERESIS_HZ,
    dynamics_s: float = DYNAMICS_S,
    bandwidth: float = BANDWIDTH,
    creep: bool = False,
    creep_s: float = CREEP_S,
) -> Excitation:
    """One input signal that identifies what :func:`~hystcomp.design` needs:
    the hysteresis with its minor loops, the dynamics, and (``creep=True``) creep.

    The segments, in order (module :mod:`hystcomp.commissioning` lists them with
    their amplitudes): a decaying 1 Hz sine over the whole range (``hysteresis_s``),
    a random-phase multisine about the middle up to ``bandwidth`` x Nyquist
    (``dynamics_s``), and with ``creep`` four held steps (``creep_s`` in all).
    The default is 20 s without creep. Every value lies in ``[u_min, u_max]``.

    Parameters
    ----------
    dt : float
        Sample time of the stage's loop, seconds.
    u_min, u_max : float
        The command range to cover, command units (``u_min < u_max``).
    seed : int, optional
        Seed of the multisine's random phases.
    hysteresis_s : float, optional
        Duration of the hysteresis segment, seconds (at least 4 cycles).
    hysteresis_hz : float, optional
        Frequency of its decaying sine, Hz.
    dynamics_s : float, optional
        Duration of the dynamics segment, seconds (at least one multisine
        period, 0.1 s).
    bandwidth : float, optional
        The multisine's top line as a fraction of Nyquist, in (0, 1).
    creep : bool, optional
        Append the held steps for creep.
    creep_s : float, optional
        Their total duration, seconds (at least 60 s is needed to see creep).

    Returns
    -------
    Excitation
        The command and its segments.

    Raises
    ------
    ParameterError
        ``u_min >= u_max``, a non-positive duration or frequency, fewer than
        four hysteresis cycles or 8 samples a cycle, a bandwidth outside
        (0, 1) or below the first multisine line, or more than 5e7 samples.
    """
    dt = as_dt("dt", dt)
    lo, hi = _command_range(u_min, u_max)
    seed = as_int("seed", seed, minimum=0)
    values = {}
    for name, v in (
        ("hysteresis_s", hysteresis_s),
        ("hysteresis_hz", hysteresis_hz),
        ("dynamics_s", dynamics_s),
        ("creep_s", creep_s),
    ):
        values[name] = as_float(name, v)
        if not values[name] > 0:
            raise ParameterError(f"{name}: expected a value > 0, got {values[name]:g}")
    bandwidth = as_float("bandwidth", bandwidth)
    if not 0 < bandwidth < 1:
        raise ParameterError(
            f"bandwidth: expected a fraction of Nyquist in (0, 1), got {bandwidth:g}"
        )
    cycles, per_cycle = _hysteresis_size(values, dt)
    ms_period, n_lines, n_dyn = _dynamics_size(values, bandwidth, dt)
    n_creep = _samples("creep_s", values["creep_s"] / dt, dt) if creep else 0
    total = cycles * per_cycle + n_dyn + n_creep
    if total > MAX_EXCITATION_SAMPLES:
        raise ParameterError(
            f"dt: the excitation would be {total} samples; expected at most "
            f"{MAX_EXCITATION_SAMPLES} (a longer dt or shorter segments)"
        )
    mid, half = 0.5 * lo + 0.5 * hi, 0.5 * (hi - lo)
    parts = [mid + half * _decaying_sine(cycles, per_cycle)]
    parts.append(
        mid + 0.5 * half * _multisine(n_dyn, ms_period, n_lines, np.random.default_rng(seed))
    )
    if creep:
        hold = -(-n_creep // len(CREEP_LEVELS))
        steps = np.repeat([lo + f * (hi - lo) for f in CREEP_LEVELS], hold)[:n_creep]
        parts.append(steps)
    segments, at = {}, 0
    for name, p in zip(("hysteresis", "dynamics", "creep"), parts, strict=False):
        segments[name] = (at, at + p.size)
        at += p.size
    u = np.clip(np.concatenate(parts), lo, hi)
    return Excitation(u=u, dt=dt, u_min=lo, u_max=hi, segments=segments, seed=seed)


def _command_range(u_min, u_max) -> tuple[float, float]:
    """``(u_min, u_max)`` checked: finite, ordered, of finite width."""
    lo, hi = as_float("u_min", u_min), as_float("u_max", u_max)
    if not lo < hi:
        raise ParameterError(f"u_max: expected u_min < u_max, got {lo:g} and {hi:g}")
    if not math.isfinite(hi - lo):
        raise ParameterError(
            f"u_max: the range u_max - u_min = {hi:g} - {lo:g} overflows; expected a range "
            "of finite width (in command units)"
        )
    return lo, hi


def _samples(name: str, count: float, dt: float) -> int:
    """``count`` samples (a float: a duration over ``dt``) as an int, refused
    naming ``name`` beyond :data:`MAX_EXCITATION_SAMPLES` (or when infinite)."""
    if not count <= MAX_EXCITATION_SAMPLES:
        raise ParameterError(
            f"{name}: at dt = {dt:g} s this would be more than {MAX_EXCITATION_SAMPLES} "
            "samples; expected a shorter duration, a higher frequency or a longer dt"
        )
    return int(round(count))


def _hysteresis_size(values: dict[str, float], dt: float) -> tuple[int, int]:
    """The decaying sine's cycles and samples a cycle."""
    hz, seconds = values["hysteresis_hz"], values["hysteresis_s"]
    per_cycle = _samples("hysteresis_hz", 1.0 / (hz * dt), dt)
    cycles = _samples("hysteresis_s", seconds * hz, dt)
    _samples("hysteresis_s", float(cycles) * per_cycle, dt)
    if cycles < 4:
        raise ParameterError(
            f"hysteresis_s: expected at least 4 cycles of the {hz:g} Hz sine, got {seconds:g} s"
        )
    if per_cycle < 8:
        raise ParameterError(
            f"hysteresis_hz: expected at least 8 samples a cycle at dt = {dt:g} s, got {hz:g} Hz"
        )
    return cycles, per_cycle


def _dynamics_size(values: dict[str, float], bandwidth: float, dt: float) -> tuple[int, int, int]:
    """The multisine's period and lines, and the dynamics segment's samples."""
    ms_period = max(2, int(round(MULTISINE_PERIOD_S / dt)))
    n_lines = int(math.floor(bandwidth * 0.5 * ms_period))
    if n_lines < 1:
        raise ParameterError(
            f"bandwidth: {bandwidth:g} x Nyquist is below the multisine's first line "
            f"({1 / (ms_period * dt):g} Hz)"
        )
    n_dyn = _samples("dynamics_s", values["dynamics_s"] / dt, dt)
    if n_dyn < ms_period:
        raise ParameterError(
            f"dynamics_s: expected at least one multisine period ({ms_period * dt:g} s), "
            f"got {values['dynamics_s']:g}"
        )
    return ms_period, n_lines, n_dyn


def default_segments(n: int, dt: float) -> dict[str, tuple[int, int]]:
    """Where the segments of a default :func:`excitation` of ``n`` samples at
    ``dt`` lie (creep, if any, after the 20 s)."""
    per_cycle = int(round(1.0 / (HYSTERESIS_HZ * dt)))
    n_h = int(round(HYSTERESIS_S * HYSTERESIS_HZ)) * per_cycle
    n_d = int(round(DYNAMICS_S / dt))
    out = {"hysteresis": (0, min(n_h, n)), "dynamics": (min(n_h, n), min(n_h + n_d, n))}
    if n > n_h + n_d:
        out["creep"] = (n_h + n_d, n)
    return out
