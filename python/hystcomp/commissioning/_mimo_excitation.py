"""Orthogonal random-phase multisines for a stage with ``m`` inputs, for
:func:`~hystcomp.identify.fit_mimo`.

A realisation is ``m`` experiments. Each input ``j`` gets its own random phases
``phi_jl`` on the lines ``l = 1..L`` (harmonics of the period ``N``, equal
amplitudes), and in experiment ``e`` input ``j`` is

``u_ej[t] = mid_j + a_j sum_l cos(2 pi l t / N + phi_jl + 2 pi e j / m)``,

the phases turned by the ``m``-point DFT matrix: at every line the ``m x m``
input matrix of the realisation is a diagonal of unit phases times that
(unitary) matrix, so the MIMO FRF is solvable line by line with the best
conditioning there is (Pintelon & Schoukens, *System Identification: A Frequency
Domain Approach*, on orthogonal multisines). Each experiment repeats its period
``periods`` times (the first is the transient to drop). The scale ``a_j`` of
each input is one for the whole realisation: the peak fraction ``amplitude`` of
its half range, or the rms ``rms``, lowered to keep within the input's slew
rate; a peak outside the range is refused.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from .._errors import ParameterError
from .._validate import as_dt, as_float, as_int

MIMO_PERIOD = 4096
"""Default period of the multisine, samples."""
MIMO_BANDWIDTH = 0.94
"""Default top line, as a fraction of Nyquist (3 kHz at 6.4 kHz sampling)."""


@dataclass(frozen=True, eq=False)
class MimoExcitation:
    """The experiments of :func:`mimo_multisine`.

    Attributes
    ----------
    experiments : list of numpy.ndarray
        ``realisations x m`` commands, each ``(periods x period, m)``; realisation
        ``r``'s experiments are ``experiments[r m : (r + 1) m]``.
    dt : float
        Sample time, seconds.
    period : int
        Samples of one period.
    lines : numpy.ndarray
        The excited harmonics (line ``l`` is at ``l / (period dt)`` Hz).
    seed : int
        The seed of the phases.
    """

    experiments: list
    dt: float
    period: int
    lines: np.ndarray
    seed: int

    @property
    def f(self) -> np.ndarray:
        """The excited lines, Hz."""
        return self.lines / (self.period * self.dt)


def _per_axis(name: str, x, m: int) -> np.ndarray:
    """A value or ``m`` values, finite."""
    a = np.atleast_1d(np.asarray(x, dtype=float))
    if a.size == 1:
        a = np.full(m, a[0])
    if a.shape != (m,) or not np.isfinite(a).all():
        raise ParameterError(f"{name}: expected a number or {m} finite numbers, got {x!r}")
    return a


def mimo_multisine(
    dt: float,
    u_min,
    u_max,
    inputs: int = 3,
    *,
    realisations: int = 2,
    periods: int = 3,
    period: int = MIMO_PERIOD,
    bandwidth: float = MIMO_BANDWIDTH,
    amplitude: float = 0.5,
    rms=None,
    slew=None,
    seed: int = 0,
) -> MimoExcitation:
    """Orthogonal random-phase multisine experiments for ``inputs`` inputs (module
    docstring: the construction).

    Parameters
    ----------
    dt : float
        Sample time, seconds.
    u_min, u_max : float or array_like
        Each input's range (one value for all, or one per input).
    inputs : int, optional
        ``m``, the number of inputs (1 to 16).
    realisations : int, optional
        Independent phase realisations, ``m`` experiments each.
    periods : int, optional
        Periods per experiment (at least 2: the first is the transient).
    period : int, optional
        Samples per period (the lines are ``1 / (period dt)`` apart).
    bandwidth : float, optional
        The top line as a fraction of Nyquist, in (0, 1).
    amplitude : float, optional
        Peak of each input as a fraction of its half range, in (0, 1].
    rms : float or array_like, optional
        Instead of ``amplitude``: each input's rms, command units.
    slew : float or array_like, optional
        Each input's largest slew rate, command units per second.
    seed : int, optional
        Seed of the random phases.

    Returns
    -------
    MimoExcitation
        The experiments and their lines.

    Raises
    ------
    ParameterError
        A bad count, range, bandwidth, amplitude, rms or slew, no line below the
        bandwidth, or an rms whose peak leaves the range.
    """
    dt = as_dt("dt", dt)
    m = as_int("inputs", inputs, minimum=1, maximum=16)
    R = as_int("realisations", realisations, minimum=1, maximum=1000)
    n_per = as_int("periods", periods, minimum=2, maximum=10_000)
    N = as_int("period", period, minimum=8, maximum=10_000_000)
    lo, hi = _per_axis("u_min", u_min, m), _per_axis("u_max", u_max, m)
    if not (lo < hi).all():
        raise ParameterError(f"u_max: expected u_min < u_max on every input, got {lo} and {hi}")
    bw = as_float("bandwidth", bandwidth)
    if not 0 < bw < 1:
        raise ParameterError(f"bandwidth: expected a fraction of Nyquist in (0, 1), got {bw:g}")
    L = int(math.floor(bw * N / 2))
    if L < 1:
        raise ParameterError(f"bandwidth: {bw:g} x Nyquist is below the first line")
    mid, half = 0.5 * (lo + hi), 0.5 * (hi - lo)
    rng = np.random.default_rng(as_int("seed", seed, minimum=0))
    lines = np.arange(1, L + 1)
    out = []
    for _ in range(R):
        phases = rng.uniform(0.0, 2 * np.pi, (m, L))
        turn = 2 * np.pi * np.outer(np.arange(m), np.arange(m)) / m  # [e, j]
        spec = np.zeros((m, m, N // 2 + 1), complex)  # [e, j, bin]
        spec[:, :, lines] = np.exp(1j * (phases[None, :, :] + turn[:, :, None]))
        x = np.fft.irfft(spec, n=N, axis=2) * N / 2  # unit amplitude per line
        scale = _scale(x, half, amplitude, rms, slew, dt, m)
        for e in range(m):
            one = mid[:, None] + scale[:, None] * x[e]
            out.append(np.ascontiguousarray(np.tile(one, n_per).T))
    return MimoExcitation(out, dt, N, lines, int(seed))


def _scale(x: np.ndarray, half, amplitude, rms, slew, dt: float, m: int) -> np.ndarray:
    """Each input's scale over the realisation ``x`` ``(e, j, t)``: to the peak
    ``amplitude`` x ``half`` or to ``rms``, lowered for ``slew``; checked to stay
    in range."""
    peak = np.max(np.abs(x), axis=(0, 2))
    if rms is None:
        amp = as_float("amplitude", amplitude)
        if not 0 < amp <= 1:
            raise ParameterError(
                f"amplitude: expected a fraction of the half range in (0, 1], got {amp:g}"
            )
        scale = amp * half / peak
    else:
        target = _per_axis("rms", rms, m)
        if not (target > 0).all():
            raise ParameterError(f"rms: expected values > 0, got {target}")
        scale = target / np.sqrt(np.mean(x**2, axis=(0, 2)))
        if (scale * peak > half * (1 + 1e-12)).any():
            raise ParameterError(
                f"rms: {target} puts the peak at {scale * peak} from the middle; expected "
                f"at most the half range {half} (a lower rms)"
            )
    if slew is not None:
        rate = _per_axis("slew", slew, m)
        if not (rate > 0).all():
            raise ParameterError(f"slew: expected rates > 0, got {rate}")
        step = np.max(np.abs(np.diff(x, axis=2, append=x[:, :, :1])), axis=(0, 2)) / dt
        scale = np.minimum(scale, rate / step)
    return scale
