"""Damping filters for :func:`~hystcomp.design`: notches at the first lightly
damped mode of the identified ``G``, on the controller's feedback path, and the
one open loop every margin, bound and prediction of the design is taken on.

The controller runs its feedback ``filters`` ``N`` on the tracking error before
the repetitive controller and the PID (:class:`~hystcomp.Controller`), so the
loop gain is ``C N G`` (``C`` the PID, with the RC's plug-in term where it acts)
and the feedback sees the plant ``N G``: :func:`loop_plant` forms it (and
:func:`loop_frf` on the measured FRF's lines), the rest of the design takes it in
place of ``G``. The feedforward (``H^-1`` and the periodic inversion) reaches
the plant without passing the filters, so it keeps inverting ``G`` itself.

A notch at a lightly damped mode lowers the resonance's peak in the loop gain,
which bounds the PID's gain through the gain margin; widened to span the
frequencies the mode may move to (a narrow notch tuned to one frequency loses
its effect when the resonance moves, the weakness Fleming & Leang, *Design,
Modeling and Control of Nanopositioning Systems*, set damping loops against),
it keeps that margin when the mode moves. The design keeps a candidate only when it lowers
the worst predicted error over the uncertainty set of :meth:`Design.robustness
<hystcomp.commissioning.Design.robustness>`.
"""

from __future__ import annotations

import dataclasses
import math

import numpy as np

from .._modes import continuous, damping
from ..models import Biquad, DiscreteTF

LIGHT_DAMPING = 0.1
"""Complex pole pairs of ``G`` with a damping ratio below this are lightly
damped modes, the ones a notch is tried on."""
PEAK_MIN = 1.0
"""A lightly damped mode gets a notch only when ``|G|`` at its frequency is
above this times the static gain: a resonance the loop sees (not a pole pair
that a nearby zero cancels)."""
NOTCH_SPAN = 0.2
"""The notches span the mode's frequency this fraction either way (the
uncertainty set's frequency scales, 0.8 and 1.2)."""
NOTCH_SHAPES = ((2.0, 0.1), (3.0, 0.3))
"""The notches tried at the first lightly damped mode: ``(width factor,
depth)``, the width that factor times the span's ``2 NOTCH_SPAN f_n`` and the
gain at the mode ``depth``: a deeper one and a wider, shallower one. Only the
first mode gets one: its peak bounds the PID's gain margin, and each notch
costs phase below it, at the loop's crossover."""
DAMPING_NOMINAL = 1.25
"""A damping filter is kept only when the deployed controller's nominal
predicted e_max with it is within this factor of the loop's without: it buys
the worst case, not at the nominal's expense."""
NOTCH_TOP = 0.45
"""Modes above this fraction of the sample rate get no notch (the bilinear
design needs the notch and its band below Nyquist)."""


def lightly_damped_modes(G: DiscreteTF) -> list[tuple[float, float]]:
    """``(f_n Hz, damping ratio)`` of each lightly damped mode of ``G`` (a complex
    pole pair of damping below ``LIGHT_DAMPING``, natural frequency below
    ``NOTCH_TOP`` of the sample rate and ``|G|`` there above ``PEAK_MIN`` times
    the static gain), by frequency."""
    poles = np.roots(np.asarray(G.den, float)).astype(complex)
    poles = poles[(np.abs(poles) > 1e-12) & (poles.imag > 1e-12)]
    s = continuous(poles, G.dt)
    g0 = abs(complex(G(np.array([1.0 + 0j]))[0]))
    out = []
    for p, z in zip(s, damping(s), strict=True):
        f_n = abs(p) / (2 * math.pi)
        if z < LIGHT_DAMPING and f_n < NOTCH_TOP / G.dt:
            peak = abs(complex(G(np.array([np.exp(2j * math.pi * f_n * G.dt)]))[0]))
            if peak > PEAK_MIN * g0:
                out.append((f_n, float(z)))
    return sorted(out)


def notch_for(f_n: float, width_factor: float, depth: float, dt: float) -> Biquad:
    """A notch at the mode ``f_n`` whose width spans ``width_factor`` times
    ``f_n (1 +- NOTCH_SPAN)``, with gain ``depth`` at ``f_n``."""
    width = width_factor * 2 * NOTCH_SPAN * f_n
    # the band stays below Nyquist: the bilinear map squeezes the band's top
    width = min(width, 2 * (0.5 / dt - f_n) * 0.9, 1.9 * f_n)
    return Biquad.notch(f_n, width, depth, dt)


def candidates(G: DiscreteTF) -> list[tuple[Biquad, ...]]:
    """The sets of feedback filters the design tries on ``G``: one notch at its
    first lightly damped mode for each of :data:`NOTCH_SHAPES`; none when ``G``
    has no lightly damped mode."""
    modes = lightly_damped_modes(G)
    if not modes:
        return []
    return [(notch_for(modes[0][0], wf, depth, G.dt),) for wf, depth in NOTCH_SHAPES]


def describe(f: Biquad) -> str:
    """A notch's frequency, width and depth as text (its own figures, from its
    coefficients: the frequency of least gain and its gain, the band where the
    gain is below ``(1 + depth) / 2``)."""
    fz = np.linspace(1.0, 0.5 / f.dt, 20_000)[:-1]
    _, h = f.freqresp(2 * math.pi * fz)
    g = np.abs(h)
    i = int(np.argmin(g))
    inside = fz[g < 0.5 * (1.0 + g[i])]
    return (
        f"notch at {fz[i]:.4g} Hz, depth {g[i]:.3g}, half-depth band "
        f"{inside.min():.4g}-{inside.max():.4g} Hz"
    )


def filters_response(filters, w: np.ndarray, dt: float) -> np.ndarray:
    """``N(e^{j w dt})``: the product of the filters' responses at ``w`` (rad/s);
    ones without filters."""
    out = np.ones(np.shape(w), complex)
    zinv = np.exp(-1j * np.asarray(w, float) * dt)
    for f in filters:
        out = out * np.polyval(f.num[::-1], zinv) / np.polyval(f.den[::-1], zinv)
    return out


def loop_plant(G: DiscreteTF, filters=()) -> DiscreteTF:
    """The plant the feedback sees, ``N G``: the feedback filters in series
    with ``G``, as one transfer function at ``G``'s sample time (``G`` itself
    without filters)."""
    if not filters:
        return G
    num, den = np.asarray(G.num, float), np.asarray(G.den, float)
    for f in filters:
        num, den = np.convolve(num, f.num), np.convolve(den, f.den)
    return DiscreteTF(num, den, G.dt)


def loop_frf(frf, filters=()):
    """The measured FRF as the feedback sees it, ``N G`` at its lines (its
    standard deviation scaled by ``|N|``); ``frf`` itself without filters or
    without an FRF."""
    if frf is None or not filters:
        return frf
    n = filters_response(filters, 2 * math.pi * frf.frequency_hz, filters[0].dt)
    return dataclasses.replace(frf, response=frf.response * n, std=frf.std * np.abs(n))
