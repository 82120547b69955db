"""The dynamic feedforward of a design: the periodic inversion of G at a scan's
harmonics (:func:`periodic_feedforward`, robust over a set of plants) and the
stable inversion with preview for general references (:func:`preview_filter`),
each band-limited to where the model is trusted.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from .._errors import ParameterError
from .._modes import continuous, damping
from .._validate import as_1d, as_float, same_dt
from ..models import Biquad, DiscreteTF
from ._damping import filters_response
from ._frf import frf_disagreement
from ._robust import MODE_DAMPING_MAX

FF_MIN_GAIN = 0.02
"""Harmonics where ``|G|`` is below this fraction of its static gain are left out
of the periodic inversion: there the command would be the model's error and the
noise amplified."""

FF_MODE_FRACTION = 0.8
"""Without a measured FRF the inversion stops at this fraction of the first
lightly damped mode's frequency (a model not checked against a measurement is
not trusted at its resonance)."""

PREVIEW_GRID = 8192
"""Frequencies (over the whole circle) on which :func:`preview_filter` samples
the inverse of ``G`` before its impulse response is cut to the taps."""

PREVIEW_BANDS = (1.0, 0.75, 0.5, 0.375, 0.25)
"""The fractions of the feedforward's band :meth:`Design.preview_controller`
tries, in order."""

PREVIEW_RESIDUAL = 0.01
"""The largest median of ``|1 - G T|`` over a preview filter's flat band (``T``
the taps' response) that :meth:`Design.preview_controller` accepts."""


def _inversion_limits(G: DiscreteTF, band_hz, min_gain) -> tuple[float, float, float]:
    """An inversion's band and gain floor checked (named), and ``|G(1)|``."""
    band = as_float("band_hz", band_hz)
    if not band > 0:
        raise ParameterError(f"band_hz: expected a frequency > 0, got {band:g}")
    floor = as_float("min_gain", min_gain)
    if not floor > 0:
        raise ParameterError(f"min_gain: expected a fraction > 0, got {floor:g}")
    g0 = abs(complex(G(np.array([1.0 + 0j]))[0]))
    if not (math.isfinite(g0) and g0 > 0):
        raise ParameterError("G: expected a finite, non-zero static gain to invert")
    return band, floor, g0


@dataclass(frozen=True)
class PeriodicFeedforward:
    """What :func:`periodic_feedforward` returns.

    Attributes
    ----------
    v : numpy.ndarray
        One period of the wanted output of ``H`` (the compensator's input,
        output units), sample 0 with the reference's sample 0.
    band_hz : float
        The highest harmonic inverted may lie at this frequency (Hz).
    band_reason : str
        Why the band ends there.
    harmonics : int
        How many harmonics (above DC) were inverted.
    refused : list of dict
        The harmonics inside the band left out, each ``frequency_hz``, ``gain``
        (``|G|`` there) and ``reason``.
    uncertainty : int
        How many plants besides ``G`` the inversion is the least mean-square
        error over (0: the exact inversion of ``G``).
    """

    v: np.ndarray
    band_hz: float
    band_reason: str
    harmonics: int
    refused: list
    uncertainty: int = 0


def periodic_feedforward(
    G: DiscreteTF,
    r_period,
    *,
    output_offset: float = 0.0,
    band_hz: float,
    band_reason: str = "",
    min_gain: float = FF_MIN_GAIN,
    uncertainty=(),
    damping=(),
) -> PeriodicFeedforward:
    """The exact periodic inversion of the linear dynamics ``G`` for one period of
    a periodic reference: the wanted output ``v`` of the hysteresis such that
    ``G v + output_offset`` is the reference at every harmonic inverted.

    With ``N = len(r_period)``, ``R_k`` the DFT of ``r_period - output_offset``
    and ``w_k = 2 pi k / N``: ``V_k = R_k / G(e^{j w_k})`` at the harmonics up to
    ``band_hz`` where ``|G|`` is at least ``min_gain`` times its static gain, 0
    elsewhere; ``v = IDFT(V)``. In steady state the periodic ``v`` through ``G``
    gives exactly the band-limited reference. ``G``'s delay is in its phase, so
    ``v`` leads the reference by it: fed sample by sample from the period's start
    (:class:`~hystcomp.Controller` with ``feedforward=v``), it needs no
    preview.

    With an ``uncertainty`` set (other plants ``G_t`` the stage may be, e.g.
    ``G`` with its modes moved) each harmonic's ``V_k`` is instead the one of
    least mean-square error over ``G`` and the set: the error the loop leaves
    at a harmonic is ``(R_k - G_t V_k) / (1 + G_t D_k)`` (``D`` the controller's
    ``damping`` loop, 0 without), so ``V_k = sum_t w_t conj(G_t) R_k / sum_t w_t
    |G_t|^2`` with ``w_t = 1 / |1 + G_t D_k|^2``. Where the plants agree it is
    ``R_k / G``; near a mode whose frequency is uncertain it does not invert a
    resonance that may not be there, the case Devasia, "Should model-based
    inverse inputs be used as feedforward under plant uncertainty?", shows an
    exact inverse to be worse than none.

    Parameters
    ----------
    G : DiscreteTF
        The identified dynamics, at the reference's sample time.
    r_period : array_like
        One period of the reference (1-D, at least 4 samples), output units.
    output_offset : float, optional
        The constant the plant adds to ``G``'s output.
    band_hz : float
        The highest harmonic inverted (Hz, > 0).
    band_reason : str, optional
        Why the band ends there (kept in the result).
    min_gain : float, optional
        Harmonics where ``|G|`` is below this fraction of ``|G(1)|`` are refused.
    uncertainty : list of DiscreteTF, optional
        Other plants the stage may be, at ``G``'s sample time (above; empty:
        the exact inversion of ``G``).
    damping : list of Biquad, optional
        The controller's damping loop's blocks, which weigh the set (above).

    Returns
    -------
    PeriodicFeedforward
        ``v``, the band, the harmonics inverted and those refused with the reason.

    Raises
    ------
    ParameterError
        A reference that is too short or not finite, a band or gain floor that is
        not a positive number, or a ``G`` without static gain.
    """
    r = as_1d("r_period", r_period)
    if r.size < 4:
        raise ParameterError(f"r_period: expected at least 4 samples, got {r.size}")
    band, floor, g0 = _inversion_limits(G, band_hz, min_gain)
    N, dt = r.size, G.dt
    R = np.fft.rfft(r - as_float("output_offset", output_offset))
    k = np.arange(R.size)
    f = k / (N * dt)
    Gk = G(np.exp(2j * math.pi * k / N))
    in_band = f <= band
    tiny = in_band & (np.abs(Gk) < floor * g0)
    keep = in_band & ~tiny
    V = np.zeros_like(R)
    V[keep] = _inverted(R[keep], Gk[keep], k[keep], N, G, uncertainty, damping)
    present = np.abs(R) > 1e-12 * np.abs(R).max()  # a triangle has no even lines
    refused = [
        dict(
            frequency_hz=float(f[i]),
            gain=float(abs(Gk[i])),
            reason=f"|G| = {abs(Gk[i]):.3g} is below {floor:g} x its static gain {g0:.3g}",
        )
        for i in np.flatnonzero(tiny & present)
    ]
    return PeriodicFeedforward(
        v=np.fft.irfft(V, n=N),
        band_hz=band,
        band_reason=band_reason,
        harmonics=int(np.count_nonzero(keep & present & (k > 0))),
        refused=refused,
        uncertainty=len(uncertainty),
    )


def _inverted(R, Gk, k, N: int, G: DiscreteTF, uncertainty, loop) -> np.ndarray:
    """``V_k`` of :func:`periodic_feedforward` at the harmonics ``k``: ``R / G``,
    or the least mean-square inversion over ``G`` and the ``uncertainty`` set
    weighed by the damping ``loop``'s blocks."""
    for name, items, kinds in (
        ("uncertainty", uncertainty, (DiscreteTF,)),
        ("damping", loop, (Biquad, DiscreteTF)),
    ):
        expected = " or ".join(k.__name__ for k in kinds)
        if not isinstance(items, list | tuple):
            raise ParameterError(
                f"{name}: expected a list of {expected} blocks, got {type(items).__name__}"
            )
        for i, g in enumerate(items):
            if not isinstance(g, kinds):
                raise ParameterError(
                    f"{name}: expected {expected} blocks, got {type(g).__name__} at {i}"
                )
            same_dt(name, g.dt, G.dt, "G")
    if not len(uncertainty):
        return R / Gk
    z = np.exp(2j * math.pi * k / N)
    gs = np.array([Gk, *(g(z) for g in uncertainty)])
    weights = np.ones(gs.shape)
    if len(loop):
        dk = filters_response(loop, 2 * math.pi * k / (N * G.dt), G.dt)
        weights = 1.0 / np.abs(1.0 + gs * dk) ** 2
    return np.sum(weights * np.conj(gs), axis=0) * R / np.sum(weights * np.abs(gs) ** 2, axis=0)


def preview_filter(
    G: DiscreteTF, *, band_hz: float, past: int, ahead: int, min_gain: float = FF_MIN_GAIN
) -> np.ndarray:
    """The taps of a stable inversion of ``G`` with preview, for general references:
    the FIR that a :class:`~hystcomp.Controller`'s ``preview_taps`` holds
    (``preview_past=past``) and ``step_window`` runs.

    The inverse ``W(w) / G(e^{jw})`` is sampled on ``PREVIEW_GRID`` frequencies,
    ``W`` 1 up to 0.8 ``band_hz``, a raised-cosine roll-off to 0 at ``band_hz``
    and 0 where ``|G|`` is below ``min_gain`` of its static gain; its impulse
    response is the stable, non-causal inverse (a zero outside the unit circle
    turns into a response before the reference, a delay into a lead), cut to the
    lags from ``past`` samples back to ``ahead - 1`` ahead. ``v = sum_m h_m
    r_{k+m-past}`` through ``G`` is then the band-limited reference, up to what
    the cut leaves out.

    Parameters
    ----------
    G : DiscreteTF
        The identified dynamics.
    band_hz : float
        Where the inversion ends (Hz, > 0).
    past, ahead : int
        Taps on past references, and on the current and future ones (``ahead >=
        1``: the window :meth:`~hystcomp.Controller.step_window` takes).
    min_gain : float, optional
        Frequencies where ``|G|`` is below this fraction of ``|G(1)|`` are not
        inverted.

    Returns
    -------
    numpy.ndarray
        ``past + ahead`` taps, oldest reference first.

    Raises
    ------
    ParameterError
        A band, gain floor or tap count out of range (named), or a ``G`` without
        static gain.
    """
    band, floor, g0 = _inversion_limits(G, band_hz, min_gain)
    for name, n, least in (("past", past, 0), ("ahead", ahead, 1)):
        if not (isinstance(n, int | np.integer) and least <= n <= PREVIEW_GRID // 4):
            raise ParameterError(
                f"{name}: expected a whole number of taps in [{least}, {PREVIEW_GRID // 4}], "
                f"got {n!r}"
            )
    M = PREVIEW_GRID
    k = np.arange(M // 2 + 1)
    f = k / (M * G.dt)
    Gk = G(np.exp(2j * math.pi * k / M))
    edge = 0.8 * band
    W = np.where(f <= edge, 1.0, 0.5 * (1.0 + np.cos(math.pi * (f - edge) / (band - edge))))
    W[(f > band) | (np.abs(Gk) < floor * g0)] = 0.0
    inverse = np.zeros_like(Gk)
    inverse[W > 0] = W[W > 0] / Gk[W > 0]
    g = np.fft.irfft(inverse, n=M)  # g[i]: the response at lag i, negative lags wrapped
    lags = past - np.arange(past + ahead)
    return g[lags % M]


def _preview_taps(G: DiscreteTF, band_hz: float, past: int, ahead: int) -> np.ndarray:
    """The taps of :meth:`Design.preview_controller`: the widest band of
    :data:`PREVIEW_BANDS` at which the cut inverse still inverts ``G``."""
    lags = np.arange(past + ahead) - past
    worst = math.inf
    for frac in PREVIEW_BANDS:
        band = frac * band_hz
        taps = preview_filter(G, band_hz=band, past=past, ahead=ahead)
        w = np.linspace(0.0, 0.8 * band, 256)[1:] * 2 * math.pi * G.dt
        T = np.exp(1j * np.outer(w, lags)) @ taps
        residual = float(np.median(np.abs(1.0 - G(np.exp(1j * w)) * T)))
        if residual <= PREVIEW_RESIDUAL:
            return taps
        worst = min(worst, residual)
    raise ParameterError(
        f"ahead: {past} past and {ahead} ahead taps cannot hold the inverse of G in any "
        f"band down to {PREVIEW_BANDS[-1] * band_hz:g} Hz (best median |1 - G T| "
        f"{worst:.3g}); give more taps"
    )


def _ff_band(G: DiscreteTF, frf) -> tuple[float, str]:
    """Where the periodic inversion stops, and why: with a measured FRF, below the
    band of its highest lines where ``G`` departs from it for good (the model is
    trusted up to there; departures at lower lines are gains the feedback
    removes), else up to its highest line; without one, below
    ``FF_MODE_FRACTION`` of the first lightly damped mode, or half of Nyquist."""
    if frf is not None:
        f = frf.frequency_hz
        top = float(f[-1])
        bands = frf_disagreement(frf, G)["bands_hz"]
        if bands and bands[-1][1] >= top:
            lo = bands[-1][0]
            below = f[f < lo]
            if below.size:
                return float(below[-1]), (
                    f"below {lo:g} Hz, where G departs from the measured FRF up to its last "
                    f"line ({top:g} Hz)"
                )
            return float(f[0]), "G departs from the measured FRF at every line: its first only"
        return top, "the measured FRF's band, where G agrees with it at the highest lines"
    dt = G.dt
    poles = np.roots(np.asarray(G.den, float)).astype(complex)
    s = continuous(poles[np.abs(poles) > 1e-12], dt)
    modes = [
        abs(p) / (2 * math.pi)
        for p, zeta in zip(s, damping(s), strict=True)
        if abs(p) > 0 and abs(p.imag) > 1e-9 and zeta < MODE_DAMPING_MAX
    ]
    if modes:
        first = min(modes)
        return FF_MODE_FRACTION * first, (
            f"{FF_MODE_FRACTION:g} x the first lightly damped mode of G ({first:.4g} Hz): "
            "no measured FRF to trust the model at its resonance"
        )
    return 0.25 / dt, "half of Nyquist: no measured FRF and no lightly damped mode"
