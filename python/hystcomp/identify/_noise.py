"""The sensor's noise floor from a recording, in output units, without a model.

Three estimators of the standard deviation ``sigma`` of white measurement noise,
each blind to the signal it rides on:

- a quiet stretch (the input held): the second differences of white noise have
  variance ``6 sigma^2``, and they cancel a slow drift (creep) and attenuate a
  mode's ringing by ``(2 sin(pi f dt))^2``; the scale comes from the median
  absolute deviation, so a remnant spike does not count;
- a periodic excitation (``period`` samples): two periods of the same steady
  output differ by the noise alone, ``var(y[k + P] - y[k]) = 2 sigma^2`` (each
  pair's mean removed, for the drift between them), as in Pintelon & Schoukens'
  nonparametric noise analysis of periodic data;
- neither: the residual of a local cubic least-squares smoother (Savitzky-Golay)
  of ``SMOOTHING_WINDOW`` samples, ``var(y - S y) = sigma^2 (1 - h0)`` for white
  noise, ``h0`` the smoother's centre weight; signal the smoother cannot follow
  counts as noise, so this one is an upper bound.
"""

from __future__ import annotations

import math

import numpy as np
from scipy.signal import savgol_coeffs, savgol_filter

from .._errors import ParameterError
from .._validate import as_1d, as_dt, as_int

SMOOTHING_WINDOW = 7
"""Samples of the smoother of the residual estimate (odd)."""
MAD_TO_SD = 1.482602218505602
"""Standard deviation over median absolute deviation, for Gaussian data."""


def _second_differences(y: np.ndarray) -> float:
    d2 = np.diff(y, 2)
    mad = float(np.median(np.abs(d2 - np.median(d2))))
    return MAD_TO_SD * mad / math.sqrt(6.0)


def _periods(y: np.ndarray, period: int) -> float:
    n = y.size // period
    if n < 2:
        raise ParameterError(
            f"period: expected at least two periods of {period} samples in y, got {y.size} samples"
        )
    x = y[: n * period].reshape(n, period)
    d = np.diff(x, axis=0)
    d -= d.mean(axis=1, keepdims=True)
    dof = d.size - d.shape[0]
    return math.sqrt(float(np.sum(d**2)) / dof / 2.0)


def _smoothing(y: np.ndarray) -> float:
    h0 = float(savgol_coeffs(SMOOTHING_WINDOW, 3)[SMOOTHING_WINDOW // 2])
    r = (y - savgol_filter(y, SMOOTHING_WINDOW, 3, mode="interp"))[
        SMOOTHING_WINDOW:-SMOOTHING_WINDOW
    ]
    return float(np.sqrt(np.mean(r**2) / (1.0 - h0)))


def _quiet_slice(quiet, n: int, dt) -> slice:
    if isinstance(quiet, slice):
        a, b, step = quiet.indices(n)
        if step != 1:
            raise ParameterError(f"quiet: expected a slice of consecutive samples, got {quiet}")
    else:
        try:
            a, b = quiet
        except (TypeError, ValueError):
            raise ParameterError(
                f"quiet: expected a slice or (start, stop) samples, got {quiet!r}"
            ) from None
        a, b = as_int("quiet", a, minimum=0), as_int("quiet", b, minimum=0)
    if not 0 <= a < b <= n or b - a < 16:
        raise ParameterError(
            f"quiet: expected at least 16 samples inside the {n} of y, got ({a}, {b})"
        )
    return slice(a, b)


def noise_floor(y, dt=None, *, quiet=None, period=None) -> float:
    """The standard deviation of the white measurement noise on ``y``, in its units.

    With ``quiet``, from the second differences of that stretch (the input held
    still); with ``period``, from the differences of consecutive periods of a
    periodic excitation's steady response (``y`` holding only whole steady
    periods: leave the transient out); with neither, from the residual of a local
    cubic smoother (an upper bound when the signal has content near Nyquist).
    White noise of standard deviation ``sigma`` gives second differences of
    variance ``6 sigma^2`` (their median absolute deviation is used, robust to
    a spike), period-to-period differences of variance ``2 sigma^2`` (after
    Pintelon & Schoukens' use of periodic data), and a smoothing residual of
    variance ``sigma^2 (1 - h0)``, ``h0`` the smoother's centre weight.

    Parameters
    ----------
    y : array_like
        The recorded output, 1-D.
    dt : float, optional
        Sample time, seconds; when given, ``period`` may be a duration in seconds
        (a float) that is a whole number of samples.
    quiet : slice or tuple of int, optional
        Samples of ``y`` where the input is held and the output has settled.
    period : int or float, optional
        The excitation's period, samples (or seconds with ``dt``).

    Returns
    -------
    float
        The noise's standard deviation, output units.

    Raises
    ------
    ParameterError
        ``y`` not finite or shorter than 16 samples, both ``quiet`` and ``period``,
        a stretch outside ``y``, fewer than two periods, or a period in seconds that
        is not a whole number of samples.
    """
    y = as_1d("y", y)
    if y.size < 16:
        raise ParameterError(f"y: expected at least 16 samples, got {y.size}")
    if quiet is not None and period is not None:
        raise ParameterError("quiet: expected either quiet or period, not both")
    if quiet is not None:
        return _second_differences(y[_quiet_slice(quiet, y.size, dt)])
    if period is not None:
        return _periods(y, _period_samples(period, dt))
    return _smoothing(y)


def _period_samples(period, dt) -> int:
    if dt is None or isinstance(period, int | np.integer):
        return as_int("period", period, minimum=1)
    dt = as_dt("dt", dt)
    n = float(period) / dt
    if not (math.isfinite(n) and n >= 1 and abs(n - round(n)) <= 1e-6 * n):
        raise ParameterError(
            f"period: expected a whole number of samples of dt = {dt:g} s, got {period!r} s"
        )
    return int(round(n))


MAX_EFFECT_ROWS = 20000
"""Rows of the error :func:`residual_effect` regresses at most (every m-th)."""

EFFECTS = {
    "rate": "dynamics or rate dependence (the error follows the input's rate: fit_dynamics, "
    "a Hammerstein model, or a rate-dependent family)",
    "slow": "creep or drift (a slow trend over the record: the creep fit, or detrend)",
    "shape": "the loops' shape (more plays or levels, or another family)",
    "none": "no single effect stands out (a richer model, or a longer recording)",
}
"""What :func:`residual_effect` can name, and what to try for it."""


def _explained(X: np.ndarray, r: np.ndarray, rest: float) -> float:
    """The share of ``rest`` (the residual's variance above the noise, summed)
    that a least-squares fit of ``r`` on the columns ``X`` removes."""
    beta, *_ = np.linalg.lstsq(X, r, rcond=None)
    return float(r @ r - np.sum((r - X @ beta) ** 2)) / rest


def residual_effect(u: np.ndarray, r: np.ndarray, rows, sigma: float) -> str:
    """Which effect the model error ``r`` (prediction minus measurement, over the
    whole record) at ``rows`` follows most: the input's rate (``"rate"``:
    linear dynamics or rate-dependent loops), a slow trend over the record
    (``"slow"``: creep or drift), the input's level (``"shape"``: a static
    shape the family lacks), or ``"none"`` when none removes a quarter of the
    error above the noise ``sigma``; a key of :data:`EFFECTS`."""
    n = u.size
    rows = np.arange(n)[rows]
    rows = rows[:: max(1, -(-rows.size // MAX_EFFECT_ROWS))]
    du = np.diff(u, prepend=u[0])
    t = np.linspace(-1.0, 1.0, n)
    slow = np.polynomial.legendre.legvander(t, 5)
    span = float(np.ptp(u)) or 1.0
    level = np.polynomial.legendre.legvander(2.0 * (u - u.min()) / span - 1.0, 5)
    # a lag's error is the rate times the loop's local slope, which varies with the level
    rate = np.column_stack([du[:, None] * level[:, :4], np.abs(du)[:, None] * level[:, :4]])
    rr = r[rows] - np.mean(r[rows])
    total = float(rr @ rr)
    rest = max(total - rr.size * sigma**2, 0.05 * total)
    if total == 0.0:
        return "none"
    shares = {
        name: _explained(np.column_stack([X[rows], np.ones(rr.size)]), rr, rest)
        for name, X in (("rate", rate), ("slow", slow), ("shape", level))
    }
    best = max(shares, key=shares.get)
    return best if shares[best] >= 0.25 else "none"
