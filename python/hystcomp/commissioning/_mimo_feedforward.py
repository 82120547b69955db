"""The periodic feedforward of a stage with several inputs and outputs: the
command that makes a fitted multi-axis model track a periodic reference on
every axis at once, the coupling included.

With ``G(e^{j w_k})`` the linear part's ``p x m`` response at the harmonics
``w_k = 2 pi k / N`` of the reference's period ``N``, the first command is the
exact inversion of the linear part, ``U_k = G_k^+ (R_k - Y0_k)`` (``G_k^+`` the
pseudo-inverse, the inverse of a square ``G_k``) at every harmonic up to the
band where the model is trusted, 0 above; at ``k = 0`` that is the static
decoupling, ``G(1)^-1``. The model's nonlinearity (the actuators' hysteresis,
a stiffness that moves a resonance) leaves an error ``E = R - M[u]`` in the
model's periodic steady state; the command is then refined on the model,
``U <- U + gain G_k^+ E_k``, a learning loop, for ``iterations`` rounds, the
round of least error kept. Run on the model, its errors are predictions, and
no better than the model: a model fitted to multisines can be several percent
off on a structured scan (its hysteresis loops are not the multisine's). Run on
the stage itself (``stage``: a callback that plays a command and returns what
the sensors measured, real hardware or a simulation), the same loop learns the
stage's own response and every error it reports is measured; it converges
while ``gain G^+`` inverts the stage's linear response to within a factor of
two at every harmonic inverted.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np

from .._errors import ParameterError
from .._validate import as_float, as_int, returned

SETTLE_PERIODS = 3
"""Least periods a model (or the stage) runs from rest before its last one
counts as steady."""
SETTLE_DECAYS = 7.0
"""...and at least this many time constants of the fit's slowest pole (its
transient from rest then below ``e^-7``, 0.1 %, of where it started)."""
MIN_SINGULAR = 1e-3
"""Harmonics where ``G``'s smallest singular value is below this fraction of the
static gain's largest are refused: there a direction of the command would be
the model's error amplified."""


@dataclass(frozen=True, eq=False)
class MimoFeedforward:
    """The result of :func:`mimo_feedforward`.

    Attributes
    ----------
    u : numpy.ndarray
        One period of the command, ``(N, m)``, played from the reference's
        sample 0 on.
    y : numpy.ndarray
        The model's steady-state output over that period, ``(N, p)``.
    band_hz : float
        The highest harmonic inverted, Hz.
    harmonics : int
        How many harmonics (``k >= 1``) were inverted.
    refused : list of dict
        Harmonics below the band left out, each with ``frequency_hz`` and
        ``reason``.
    rounds : list of dict
        Per round (0: the linear inversion alone) ``e_max`` and ``e_rms`` over
        the period, percent of each axis's range, the worst axis.
    measured : bool
        Whether the rounds ran on the stage (their errors measured) rather than
        on the model (predicted).
    periods : int
        The periods each round played from rest (enough for the fit's slowest mode to settle), its
        errors over the last.
    """

    u: np.ndarray
    y: np.ndarray
    band_hz: float
    harmonics: int
    refused: list = field(default_factory=list)
    rounds: list = field(default_factory=list)
    measured: bool = False
    periods: int = SETTLE_PERIODS


def settle_periods(a: np.ndarray, period: int) -> int:
    """Repetitions of a period of ``period`` samples after which a linear part
    of state matrix ``a`` has settled (:data:`SETTLE_PERIODS`,
    :data:`SETTLE_DECAYS`): a lightly damped mode takes many short periods.

    Parameters
    ----------
    a : numpy.ndarray
        The linear part's state matrix (stable).
    period : int
        Samples per period.

    Returns
    -------
    int
        At least :data:`SETTLE_PERIODS`.
    """
    radius = float(np.abs(np.linalg.eigvals(a)).max()) if a.size else 0.0
    if not radius < 1.0:
        return SETTLE_PERIODS
    tau = -1.0 / math.log(max(radius, 1e-300))  # samples
    return max(SETTLE_PERIODS, math.ceil(SETTLE_DECAYS * tau / period))


def command_limit(name: str, value, m: int) -> np.ndarray:
    """A command limit, one for all ``m`` inputs or one each, as ``(m,)``
    finite numbers (a :class:`ParameterError` naming ``name`` otherwise).

    Parameters
    ----------
    name : str
        The argument's name, for the error.
    value : float or array_like
        The limit.
    m : int
        The number of inputs.

    Returns
    -------
    numpy.ndarray
        ``(m,)``.
    """
    try:
        v = np.broadcast_to(np.asarray(value, dtype=float), (m,)).copy()
    except (TypeError, ValueError):
        raise ParameterError(
            f"{name}: expected one number or one for each of the {m} inputs, got {value!r}"
        ) from None
    if not np.isfinite(v).all():
        raise ParameterError(f"{name}: expected finite numbers, got {value!r}")
    return v


def _measured(stage, p: int):
    """``stage`` with its answers checked: ``(n, p)`` finite measurements for
    the ``n`` commands played (a :class:`ParameterError` naming ``stage``)."""
    if not callable(stage):
        raise ParameterError(
            f"stage: expected a callable stage(u) -> y or None, got {type(stage).__name__}"
        )

    def run(u: np.ndarray) -> np.ndarray:
        try:
            y = stage(u)
        except Exception as exc:  # the user's callback: any failure is named as the stage's
            raise ParameterError(f"stage raised {type(exc).__name__}: {exc}") from exc
        return returned("stage", y, (u.shape[0], p), f"{p} measurements a command")

    return run


def steady_period(predict, u_period: np.ndarray, periods: int = SETTLE_PERIODS) -> np.ndarray:
    """The output of ``predict`` (``(n, m) -> (n, p)``) over the last of
    ``periods`` repetitions of ``u_period``."""
    n = u_period.shape[0]
    return predict(np.tile(u_period, (periods, 1)))[-n:]


def axis_errors(r: np.ndarray, y: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Each axis's ``(e_max, e_rms)`` of ``y`` against ``r`` (``(n, p)``), percent
    of that axis's span of ``r`` (an axis that does not move: of 1).

    Parameters
    ----------
    r, y : numpy.ndarray
        ``(n, p)`` reference and output.

    Returns
    -------
    tuple of numpy.ndarray
        ``(p,)`` each.
    """
    span = np.ptp(r, axis=0)
    span = np.where(span > 0, span, 1.0)
    e = np.abs(r - y)
    return 100 * e.max(axis=0) / span, 100 * np.sqrt(np.mean(e**2, axis=0)) / span


def _errors(r: np.ndarray, y: np.ndarray) -> dict:
    e_max, e_rms = axis_errors(r, y)
    return {"e_max": float(e_max.max()), "e_rms": float(e_rms.max())}


def mimo_feedforward(
    fit,
    r_period,
    *,
    stage=None,
    band_hz=None,
    iterations: int = 10,
    gain: float = 0.5,
    u_min=None,
    u_max=None,
    per_axis: bool = False,
) -> MimoFeedforward:
    """One period of the command that makes ``fit``'s model track the periodic
    reference ``r_period`` on every output at once (module docstring).

    Parameters
    ----------
    fit : MimoFit
        A fit of :func:`hystcomp.identify.fit_mimo` (linear, Hammerstein or LFR):
        its ``predict`` is the model refined on, its linear part the one
        inverted.
    r_period : array_like
        One period of the reference, ``(N, p)`` (at least 4 samples), in the
        recorded output units.
    stage : callable, optional
        ``stage(u) -> y``: plays the commands ``u`` (``(n, m)``, several periods
        from rest or from where the last call left the stage) and returns the
        measured outputs ``(n, p)``; the refinement then runs on it and its
        errors are measured (default: on the fit's model, predicted).
    band_hz : float, optional
        The highest harmonic inverted, Hz (default: the fit's highest excited
        line, the band its linear part was fitted on).
    iterations : int, optional
        Rounds of refinement on the model (0: the linear inversion alone).
    gain : float, optional
        The refinement's learning gain, in (0, 1].
    u_min, u_max : float or array_like, optional
        The command's limits, one for all inputs or one per input: every
        round's command is clipped to them.
    per_axis : bool, optional
        Invert each axis alone, ``1 / G_ii`` on the diagonal and the coupling
        left out (a square stage), as one single-axis design per axis would:
        the baseline that shows what the coupling costs.

    Returns
    -------
    MimoFeedforward
        The command, the model's output, the band, the refused harmonics and the
        error of each round.

    Raises
    ------
    ParameterError
        A reference of the wrong shape or not finite, a bad ``band_hz``,
        ``iterations`` or ``gain``, or a ``stage`` that raised (the error
        chained) or answered other than ``(n, p)`` finite real measurements.
    """
    lin = fit.linear
    p, m = lin.outputs, lin.inputs
    r = np.asarray(r_period, dtype=float)
    if r.ndim == 1 and p == 1:
        r = r[:, None]
    if r.ndim != 2 or r.shape[1] != p or r.shape[0] < 4:
        raise ParameterError(
            f"r_period: expected one period of the reference, (N, {p}) with N >= 4, "
            f"got shape {r.shape}"
        )
    if not np.isfinite(r).all():
        raise ParameterError("r_period: expected finite values")
    iterations = as_int("iterations", iterations, minimum=0, maximum=1000)
    gain = as_float("gain", gain)
    if not 0 < gain <= 1:
        raise ParameterError(f"gain: expected a learning gain in (0, 1], got {gain:g}")
    dt = fit.model.dt
    band = float(np.max(fit.frf.f)) if band_hz is None else as_float("band_hz", band_hz)
    if not 0 < band:
        raise ParameterError(f"band_hz: expected a frequency > 0 Hz, got {band:g}")
    n = r.shape[0]
    k = np.arange(n // 2 + 1)
    f = k / (n * dt)
    g = lin.freqresp(f)
    if per_axis and m != p:
        raise ParameterError(f"per_axis: needs as many inputs as outputs, got {m} and {p}")
    ginv = np.zeros((k.size, m, p), dtype=complex)
    if per_axis:
        diag = np.diagonal(g, axis1=1, axis2=2)  # (lines, m)
        small, reason = np.abs(diag).min(axis=1), "a diagonal term of G is nearly zero there"
        keep = (f <= band) & (small >= MIN_SINGULAR * np.abs(diag[0]).max())
        rows, idx = np.flatnonzero(keep), np.arange(m)
        ginv[rows[:, None], idx, idx] = 1.0 / diag[rows]
    else:
        s = np.linalg.svd(g, compute_uv=False)  # (lines, min(p, m))
        keep = (f <= band) & (s[:, -1] >= MIN_SINGULAR * s[0, 0])
        reason = "G is nearly singular there"
        ginv[keep] = np.linalg.pinv(g[keep])
    refused = [
        {"frequency_hz": float(fk), "reason": reason}
        for fk, kk in zip(f, keep, strict=True)
        if fk <= band and not kk
    ]

    def step(err: np.ndarray) -> np.ndarray:
        """``G^+ err`` at the kept harmonics, back in time, ``(N, m)``."""
        spec = np.fft.rfft(err, axis=0)
        return np.fft.irfft(np.einsum("kmp,kp->km", ginv, spec), n=n, axis=0)

    lo = -np.inf if u_min is None else command_limit("u_min", u_min, m)
    hi = np.inf if u_max is None else command_limit("u_max", u_max, m)
    run = fit.predict if stage is None else _measured(stage, p)
    periods = settle_periods(lin.a, n)
    u = np.clip(fit.u0 + step(r - fit.y0), lo, hi)
    y = steady_period(run, u, periods)
    rounds = [dict(iteration=0, **_errors(r, y))]
    best = (rounds[0]["e_rms"], u, y)
    for it in range(1, iterations + 1):
        u = np.clip(u + gain * step(r - y), lo, hi)
        try:
            y = steady_period(run, u, periods)
        except ParameterError:  # the model's simulation diverged: keep the best so far
            if stage is not None:  # a stage's bad answer is the caller's to see
                raise
            break
        rounds.append(dict(iteration=it, **_errors(r, y)))
        if rounds[-1]["e_rms"] < best[0]:
            best = (rounds[-1]["e_rms"], u, y)
    return MimoFeedforward(
        best[1], best[2], band, int(keep[1:].sum()), refused, rounds, stage is not None, periods
    )
