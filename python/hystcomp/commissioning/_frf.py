"""The nonparametric frequency response of ``G`` at the multisine's excited lines,
with its standard deviation, from the periodic data of the dynamics segment (as
Pintelon & Schoukens estimate it from periodic excitations).

The input of ``G`` is ``x = H[u]`` (the fitted hysteresis's output, noise-free),
its output the recorded ``y``. After the first two periods (the fade-in and the
transient) each period ``p`` gives ``X_p(k)``, ``Y_p(k)`` by the FFT; at a line
``k`` the command excites, ``G(k) = mean_p Y_p(k) / mean_p X_p(k)``, and its
standard deviation is the spread of ``Y_p(k)`` over the periods over
``sqrt(periods)``, over ``|X(k)|`` (the noise is on the output).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from ..control import small_gain_bounds
from ._excitation import multisine_period

MIN_PERIODS = 4
"""Least steady periods the FRF is measured from."""


@dataclass(frozen=True, eq=False)
class Frf:
    """A measured frequency response.

    Attributes
    ----------
    frequency_hz : numpy.ndarray
        The excited lines, Hz.
    response : numpy.ndarray
        ``G`` at each line, complex.
    std : numpy.ndarray
        Its standard deviation (of the complex value), each line.
    periods : int
        The periods it was averaged over.
    """

    frequency_hz: np.ndarray
    response: np.ndarray
    std: np.ndarray
    periods: int


def measured_frf(u: np.ndarray, x: np.ndarray, y: np.ndarray, seg, dt: float) -> Frf | None:
    """The FRF of ``x -> y`` on the dynamics segment ``seg`` (module docstring) at
    the lines the command ``u`` excites (``x`` also holds the hysteresis's
    harmonics), ``None`` when the segment is not a multisine of at least
    ``MIN_PERIODS`` steady periods at ``dt``."""
    a, b = seg
    P = multisine_period(dt)
    n = (b - a) // P - 2
    if n < MIN_PERIODS:
        return None
    xs = x[a + 2 * P : a + (n + 2) * P].reshape(n, P)
    if np.max(np.abs(np.diff(xs, axis=0))) > 1e-6 * max(float(np.ptp(xs)), 1e-300):
        return None  # not periodic: not the multisine at this dt
    X = np.fft.rfft(xs, axis=1).mean(axis=0)
    Y = np.fft.rfft(y[a + 2 * P : a + (n + 2) * P].reshape(n, P), axis=1)
    U = np.abs(np.fft.rfft(u[a + 2 * P : a + 3 * P]))
    lines = np.flatnonzero(U > 1e-3 * U[1:].max())
    lines = lines[lines > 0]
    mag = np.abs(X)
    Ym = Y[:, lines].mean(axis=0)
    sd = np.sqrt(np.sum(np.abs(Y[:, lines] - Ym) ** 2, axis=0) / (n - 1) / n)
    return Frf(
        frequency_hz=lines / (P * dt),
        response=Ym / X[lines],
        std=sd / mag[lines],
        periods=int(n),
    )


def rc_bound_on_lines(frf: Frf, pid, rc, slope: float, dt: float) -> float:
    """The exact small-gain bound of :func:`~hystcomp.rc_stability` (Shan & Leang
    eq. (5), ``|Q|`` kept) evaluated on the measured lines: ``min_k k_hi``."""
    w = 2 * math.pi * frf.frequency_hz * dt
    z = np.exp(1j * w)
    _, gc = pid.freqresp(w / dt)
    gc_g = slope * gc * frf.response
    T = gc_g / (1.0 + gc_g)
    k_hi, _ = small_gain_bounds(np.exp(1j * rc.m2 * w) * T, np.abs(rc.Q(z)))
    return float(np.min(k_hi))


def _polyval_zinv(c: np.ndarray, zinv: np.ndarray) -> np.ndarray:
    """``c[0] + c[1] z^-1 + ...`` at ``zinv``."""
    return np.polynomial.polynomial.polyval(zinv, c)


def fit_to_frf(frf: Frf, dt: float, num, den, nk: int):
    """``(num, den)`` of ``G(z) = z^-nk B(z^-1) / A(z^-1)``, of the orders of
    ``num`` and ``den`` (unpadded, ``num`` with its ``nk`` leading zeros),
    fitted to the measured FRF by nonlinear least squares on the complex error
    at each line weighted by its standard deviation (the frequency-domain output
    error, as Pintelon & Schoukens fit periodic data), started from them (e.g.
    the time-domain fit of the same orders); ``None`` when the fit fails or is
    not stable."""
    from scipy.optimize import least_squares  # deferred: slow to import

    num = np.asarray(num, float)
    den = np.asarray(den, float)
    b0 = num[nk:]
    na, nb = den.size - 1, b0.size
    if nb < 1 or frf.frequency_hz.size < na + nb + 1:
        return None
    zinv = np.exp(-2j * math.pi * frf.frequency_hz * dt)
    delay = zinv**nk
    # a floor on the weights' spread: a line measured with no scatter counts as
    # 1 % of the response there, not infinitely
    w = 1.0 / np.maximum(frf.std, 0.01 * np.abs(frf.response) + 1e-300)

    def resid(q):
        a = np.concatenate([[1.0], q[:na]])
        g = delay * _polyval_zinv(q[na:], zinv) / _polyval_zinv(a, zinv)
        e = (g - frf.response) * w
        return np.concatenate([e.real, e.imag])

    try:
        r = least_squares(resid, np.concatenate([den[1:], b0]), x_scale="jac", max_nfev=200)
    except (ValueError, FloatingPointError):
        return None
    den_f = np.concatenate([[1.0], r.x[:na]])
    if not np.all(np.isfinite(r.x)) or np.any(np.abs(np.roots(den_f)) >= 1.0):
        return None
    return np.concatenate([np.zeros(nk), r.x[na:]]), den_f


def frf_disagreement(frf: Frf, G, sigmas: float = 3.0, tolerance: float = 0.1) -> dict:
    """Where ``G`` departs from the measured FRF beyond its uncertainty and by a
    margin that matters: at the lines where ``|G - FRF|`` exceeds both ``sigmas``
    standard deviations and ``tolerance`` of ``|FRF|``. ``{"lines": n,
    "outside": k, "bands_hz": [(f_lo, f_hi), ...], "median_relative": ...,
    "median_sigmas": ...}``: consecutive lines outside joined into a band, and
    the median error relative to ``|FRF|`` and in standard deviations."""
    _, g = G.freqresp(2 * math.pi * frf.frequency_hz)
    err = np.abs(g - frf.response)
    rel = err / np.maximum(np.abs(frf.response), 1e-300)
    in_sd = err / np.maximum(frf.std, 1e-300)
    out = (in_sd > sigmas) & (rel > tolerance)
    bands, start = [], None
    f = frf.frequency_hz
    for i, o in enumerate(out):
        if o and start is None:
            start = i
        if start is not None and (not o or i == out.size - 1):
            stop = i if o else i - 1
            bands.append((float(f[start]), float(f[stop])))
            start = None
    return {
        "lines": int(out.size),
        "outside": int(out.sum()),
        "bands_hz": bands,
        "median_relative": float(np.median(rel)),
        "median_sigmas": float(np.median(in_sd)),
    }
