"""Whether a recording can identify a stage, checked before any fit: a recording
that cannot is refused with a :class:`~hystcomp.RecordingError` that says why.

- a clipped or saturated sensor: more than ``CLIPPED_FRACTION`` of the samples
  equal the output's maximum (or its minimum);
- no coherence between command and output: at the multisine's excited lines, the
  part of the output that repeats from period to period (for a stage, all of it
  but the noise) is less than ``COHERENCE_MIN`` of its power, the median over the
  lines (the magnitude-squared coherence of the periods; Welch's estimate on a
  dynamics segment that is not a multisine);
- too short: fewer than ``MIN_PERIODS`` steady multisine periods;
- a sample time that does not match the excitation: a default layout's dynamics
  segment that does not repeat every multisine period at ``dt`` (or repeats every
  half period);
- an inverted sensor: the output falls as the command rises (a negative static
  gain on the hysteresis segment).
"""

from __future__ import annotations

import numpy as np

from .._errors import ParameterError, RecordingError
from ..identify import METHODS, check_not_clipped
from ._excitation import MULTISINE_PERIOD_S, multisine_period

COHERENCE_MIN = 0.5
"""Least median coherence between command and output at the excited lines."""
MIN_PERIODS = 4
"""Least number of steady multisine periods (after the first, the fade-in)."""
DESIGN_FIT_KEYS = ("by", "methods")
"""Options of :func:`~hystcomp.identify.fit_best` itself that ``fit_options`` may
carry besides the fit methods' own."""


def check_fit_options(fit_options) -> dict:
    """``fit_options`` as a dict whose keys some hysteresis fit method (or
    :func:`~hystcomp.identify.fit_best`) takes."""
    if fit_options is None:
        return {}
    if not isinstance(fit_options, dict):
        raise ParameterError(f"fit_options: expected a dict, got {type(fit_options).__name__}")
    known = {o for m in METHODS.values() if m.is_candidate for o in m.options}
    known |= set(DESIGN_FIT_KEYS)
    unknown = sorted(set(fit_options) - known)
    if unknown:
        raise ParameterError(
            f"fit_options: {', '.join(map(repr, unknown))} is taken by no hysteresis fit; "
            f"expected keys among {', '.join(sorted(known))}"
        )
    return dict(fit_options)


def check_recording(u: np.ndarray, y: np.ndarray, dt: float, seg: dict, default: bool) -> None:
    """Refuse (:class:`~hystcomp.RecordingError`) a recording that cannot identify
    the stage; ``default``: the segments are those of the default layout."""
    check_not_clipped(y)
    a, b = seg["dynamics"]
    P = multisine_period(dt)
    if default and (b - a) // P - 1 < MIN_PERIODS:
        raise RecordingError(
            f"u: the recording is too short: its dynamics segment holds {(b - a) * dt:g} s; "
            f"expected at least {(MIN_PERIODS + 1) * P * dt:g} s ({MIN_PERIODS + 1} periods "
            "of the multisine; record the whole excitation)"
        )
    if _repeats(u[a:b], P):
        if default and P % 2 == 0 and _repeats(u[a:b], P // 2):
            _dt_mismatch(dt, P)
        coherence = _period_coherence(u[a:b], y[a:b], P)
    elif default:
        _dt_mismatch(dt, P)
    else:
        coherence = _welch_coherence(u[a:b], y[a:b])
    if not coherence >= COHERENCE_MIN:
        raise RecordingError(
            f"y: no coherence between the command and the output at the excited lines "
            f"(median {coherence:.2f}, expected at least {COHERENCE_MIN:g}): the output "
            "does not follow the input (an unrelated or disconnected sensor, or the "
            "wrong column)"
        )
    _inverted(u, y, seg["hysteresis"])


def _repeats(x: np.ndarray, P: int) -> bool:
    """Whether ``x`` after its first period repeats every ``P`` samples, with at
    least ``MIN_PERIODS`` periods after the first (else too short)."""
    steady = x[P:]
    if steady.size < MIN_PERIODS * P:
        return False
    d = steady[P:] - steady[:-P]
    return bool(np.max(np.abs(d)) <= 1e-9 * max(float(np.ptp(x)), 1e-300))


def _dt_mismatch(dt: float, P: int) -> None:
    raise RecordingError(
        f"dt: the dynamics segment's command does not repeat every {P} samples (the "
        f"multisine's {MULTISINE_PERIOD_S:g} s at dt = {dt:g} s) over at least "
        f"{MIN_PERIODS + 1} periods: a sample time that does not match the excitation's; "
        "expected the dt the excitation was built with (or give segments)"
    )


def _period_coherence(u: np.ndarray, y: np.ndarray, P: int) -> float:
    """The median, over the excited lines, of the coherence of the steady periods."""
    n = u.size // P
    U = np.fft.rfft(u[P : n * P].reshape(n - 1, P), axis=1)
    Y = np.fft.rfft(y[P : n * P].reshape(n - 1, P), axis=1)
    power = np.abs(U[0])
    lines = np.flatnonzero(power > 1e-3 * power[1:].max())
    lines = lines[lines > 0]
    num = np.abs(np.sum(Y[:, lines] * np.conj(U[:, lines]), axis=0)) ** 2
    den = np.sum(np.abs(U[:, lines]) ** 2, axis=0) * np.sum(np.abs(Y[:, lines]) ** 2, axis=0)
    return float(np.median(num / den))


def _welch_coherence(u: np.ndarray, y: np.ndarray) -> float:
    from scipy.signal import coherence, welch  # deferred: scipy.signal is slow to import

    nper = int(min(1024, max(16, u.size // 8)))
    _, puu = welch(u, nperseg=nper)
    _, c = coherence(u, y, nperseg=nper)
    lines = puu > 1e-2 * puu[1:].max()
    lines[0] = False
    return float(np.median(c[lines]))


def _inverted(u: np.ndarray, y: np.ndarray, seg) -> None:
    a, b = seg
    du, dy = u[a:b] - u[a:b].mean(), y[a:b] - y[a:b].mean()
    gain = float(du @ dy / (du @ du))
    if gain < 0:
        raise RecordingError(
            f"y: the output falls as the command rises (static gain {gain:.3g} on the "
            "hysteresis segment): an inverted sensor or amplifier; expected a positive "
            "gain (negate y, or the sensor's polarity, and the controller acts on it)"
        )
