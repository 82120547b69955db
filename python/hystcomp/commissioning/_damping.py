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

A damping loop ``D`` (:class:`DampingLoop`, the controller's ``damping``) adds
``D(e)`` to the compensator's input: with the compensator exact, the linear part
sees the inner loop ``1 + G D``, so the feedback sees the plant ``N G / (1 + G
D)`` and :func:`loop_plant` closes it. Positive position feedback (Fleming &
Leang) is the second-order low pass ``D = -g w_f^2 / (s^2 + 2 zeta_f w_f s +
w_f^2)``: at the mode its phase lag turns the structure's own response into
added damping, so the resonance is damped, not avoided, and stays damped when it
moves; the feedforward's errors at the moved mode then ring less. Its ``(g,
zeta_f, w_f)`` are chosen for the least resonance peak of the damped plant ``G /
(1 + G D)`` (its largest gain up to :data:`PPF_BAND` times the mode over its
static gain) over the uncertainty set, among those that keep the inner loop
stable there with twice the gain and its sensitivity peak at most
:data:`PPF_MAX_SENSITIVITY` on the model and on the measured FRF.
"""

from __future__ import annotations

import dataclasses
import math
from dataclasses import dataclass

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


PPF_GAINS = (0.1, 0.2, 0.3, 0.5, 0.7)
"""The damping loop's DC loop gains ``g |G(1)|`` tried (below 1: the positive
feedback at DC stays stable)."""
PPF_DAMPINGS = (0.2, 0.35, 0.5, 0.7, 1.0, 1.5)
"""The damping ratios ``zeta_f`` of the low pass tried."""
PPF_RATIOS = (0.8, 1.0, 1.25, 1.5, 2.0, 2.5)
"""The low pass's frequency ``f_f`` tried, as multiples of the mode's."""
PPF_MAX_SENSITIVITY = 2.0
"""The largest ``|1 / (1 + G D)|`` a damping loop may have, on the model at the
uncertainty set's vertices and on the measured FRF's lines."""
PPF_BAND = 1.6
"""The damped plant's resonance peak is taken up to this multiple of the mode's
frequency (below the next mode of a stage whose modes are a factor 2 or more
apart)."""


@dataclass(frozen=True)
class DampingLoop:
    """A block of the controller's damping loop (its ``damping``), as an entry
    of a design's blocks beside the feedback filters (which are plain
    :class:`~hystcomp.Biquad` entries)."""

    block: Biquad

    @property
    def dt(self) -> float:
        """The block's sample time, seconds."""
        return self.block.dt


def split(blocks) -> tuple[tuple, tuple]:
    """``(filters, damping)``: a design's blocks as the controller's feedback
    filters and its damping loop's blocks."""
    filters = tuple(b for b in blocks if not isinstance(b, DampingLoop))
    return filters, tuple(b.block for b in blocks if isinstance(b, DampingLoop))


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


def candidates(G: DiscreteTF, variants=(), frf=None) -> list[tuple]:
    """The sets of blocks the design tries on ``G``: one notch at its first
    lightly damped mode for each of :data:`NOTCH_SHAPES`, then the damping loop
    :func:`ppf_for` tunes there on ``G`` and its ``variants`` (when one
    qualifies); none when ``G`` has no lightly damped mode."""
    modes = lightly_damped_modes(G)
    if not modes:
        return []
    out = [(notch_for(modes[0][0], wf, depth, G.dt),) for wf, depth in NOTCH_SHAPES]
    ppf = ppf_for(G, modes[0][0], variants, frf)
    return out + ([(DampingLoop(ppf),)] if ppf is not None else [])


def _closed_inner(G: DiscreteTF, d: Biquad) -> tuple[np.ndarray, np.ndarray]:
    """Numerator and denominator of ``G / (1 + G D)`` in powers of ``z^-1``."""
    ng, dg = np.asarray(G.num, float), np.asarray(G.den, float)
    num = np.convolve(ng, d.den)
    a, b = np.convolve(dg, d.den), np.convolve(ng, d.num)
    den = np.zeros(max(a.size, b.size))
    den[: a.size] += a
    den[: b.size] += b
    return num, den


def _inner_stable(G: DiscreteTF, d: Biquad) -> bool:
    """Whether the inner loop ``1 + G D`` is stable (every pole of ``G / (1 + G
    D)`` inside the unit circle)."""
    poles = np.roots(_closed_inner(G, d)[1])
    return bool(poles.size == 0 or np.abs(poles).max() < 1.0)


def _resonance_peak(responses, d: Biquad, w: np.ndarray) -> float:
    """The largest ``|G / (1 + G D)|`` over ``w`` (from 0) over its value at
    ``w[0]``, the worst over the responses of ``G`` at ``w``."""
    dr = filters_response((d,), w, d.dt)
    peak = 0.0
    for g in responses:
        seen = np.abs(g / (1.0 + g * dr))
        peak = max(peak, float(seen.max() / seen[0]))
    return peak


def _inner_peak(responses, d: Biquad, w: np.ndarray) -> float:
    """The largest ``|1 / (1 + G D)|`` over the responses of ``G`` at ``w``."""
    dr = filters_response((d,), w, d.dt)
    return max(float(np.max(1.0 / np.abs(1.0 + g * dr))) for g in responses)


def ppf_for(G: DiscreteTF, f_n: float, variants=(), frf=None) -> Biquad | None:
    """The positive-position-feedback low pass (module docstring) for the mode
    at ``f_n``: over :data:`PPF_GAINS`, :data:`PPF_DAMPINGS` and
    :data:`PPF_RATIOS`, the least resonance peak of ``G / (1 + G D)`` up to
    :data:`PPF_BAND` times ``f_n`` over ``G`` and its ``variants``, among the
    loops that stay stable with twice their gain there and keep ``|1 / (1 + G
    D)|`` at most :data:`PPF_MAX_SENSITIVITY` on them and on the measured
    ``frf``'s lines; ``None`` when no loop qualifies or none halves the peak."""
    plants = (G, *variants)
    g0 = abs(complex(G(np.array([1.0 + 0j]))[0]))
    w_all = 2 * math.pi * np.linspace(0.0, 0.5 / G.dt, 4096)[1:-1]
    w_band = 2 * math.pi * np.linspace(0.0, PPF_BAND * f_n, 2048)
    on_all = [g.freqresp(w_all)[1] for g in plants]
    on_band = [g.freqresp(w_band)[1] for g in plants]
    zero = Biquad(0.0, 0.0, 0.0, 0.0, 0.0, G.dt)
    best, best_peak = None, 0.5 * _resonance_peak(on_band, zero, w_band)
    for kg in PPF_GAINS:
        for zf in PPF_DAMPINGS:
            for ratio in PPF_RATIOS:
                if ratio * f_n >= NOTCH_TOP / G.dt:
                    continue
                d = Biquad.low_pass(ratio * f_n, zf, -kg / g0, G.dt)
                peak = _resonance_peak(on_band, d, w_band)
                if not peak < best_peak or not _qualifies(d, plants, on_all, w_all, frf):
                    continue
                best, best_peak = d, peak
    return best


def _qualifies(d: Biquad, plants, responses, w: np.ndarray, frf) -> bool:
    """Whether the damping loop ``d`` is stable on every plant with its gain
    and twice it, and its inner sensitivity is at most
    :data:`PPF_MAX_SENSITIVITY` on their ``responses`` at ``w`` and on the
    measured ``frf``."""
    twice = Biquad(*(2 * np.asarray(d.num)), *d.den[1:], d.dt)
    if not all(_inner_stable(g, d) and _inner_stable(g, twice) for g in plants):
        return False
    if _inner_peak(responses, d, w) > PPF_MAX_SENSITIVITY:
        return False
    lines = 2 * math.pi * frf.frequency_hz if frf is not None else None
    return frf is None or _inner_peak([frf.response], d, lines) <= PPF_MAX_SENSITIVITY


def describe(f) -> str:
    """A notch's frequency, width and depth as text (its own figures, from its
    coefficients: the frequency of least gain and its gain, the band where the
    gain is below ``(1 + depth) / 2``); a damping loop's low pass by its
    frequency, damping ratio and DC gain (from its poles and ``D(1)``)."""
    if isinstance(f, DampingLoop):
        q = f.block
        pole = np.roots(q.den).astype(complex)[0]
        s = continuous(np.array([pole]), q.dt)
        dc = float(np.sum(q.num) / np.sum(q.den))
        return (
            f"damping loop (positive position feedback) at {abs(s[0]) / (2 * math.pi):.4g} Hz, "
            f"damping {float(damping(s)[0]):.3g}, DC gain {dc:.3g}"
        )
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
    """The plant the feedback sees, ``N G / (1 + G D)``: the damping loop's
    blocks ``D`` (:class:`DampingLoop` entries) closed around ``G``, then the
    feedback filters ``N`` in series, as one transfer function at ``G``'s sample
    time (``G`` itself without blocks)."""
    if not filters:
        return G
    series, damping_blocks = split(filters)
    num, den = np.asarray(G.num, float), np.asarray(G.den, float)
    if damping_blocks:
        num, den = _closed_inner(G, _product(damping_blocks))
    for f in series:
        num, den = np.convolve(num, f.num), np.convolve(den, f.den)
    return DiscreteTF(num, den, G.dt)


def _product(blocks) -> Biquad | DiscreteTF:
    """The blocks in series as one block with ``num``, ``den`` and ``dt``."""
    if len(blocks) == 1:
        return blocks[0]
    num, den = np.ones(1), np.ones(1)
    for b in blocks:
        num, den = np.convolve(num, b.num), np.convolve(den, b.den)
    return DiscreteTF(num, den, blocks[0].dt)


def _factors(filters, g: np.ndarray, w: np.ndarray, dt: float):
    """``(N, 1 + G D)`` at ``w`` (rad/s) from ``g``, ``G``'s response there."""
    series, damping_blocks = split(filters)
    n = filters_response(series, w, dt)
    inner = 1.0 + g * filters_response(damping_blocks, w, dt) if damping_blocks else 1.0
    return n, inner


def loop_response(filters, g: np.ndarray, w: np.ndarray, dt: float) -> np.ndarray:
    """``N G / (1 + G D)`` at ``w`` (rad/s) from ``g``, ``G``'s response there:
    what the feedback sees (:func:`loop_plant`) on a grid or on measured lines."""
    n, inner = _factors(filters, np.asarray(g, complex), w, dt)
    return g * n / inner


def loop_frf(frf, filters=()):
    """The measured FRF as the feedback sees it, ``N G / (1 + G D)`` at its lines
    (its standard deviation scaled by the derivative's magnitude, ``|N| / |1 + G
    D|^2``); ``frf`` itself without blocks or without an FRF."""
    if frf is None or not filters:
        return frf
    w = 2 * math.pi * frf.frequency_hz
    n, inner = _factors(filters, frf.response, w, filters[0].dt)
    return dataclasses.replace(
        frf, response=frf.response * n / inner, std=frf.std * np.abs(n) / np.abs(inner) ** 2
    )
