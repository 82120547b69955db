"""How a design holds when the stage's modes move: the identified ``G`` with each
lightly damped mode's frequency and damping scaled (a load, a temperature, a
second stage of the same make), and the deployed controller's margins and
predicted error on each, beside the nominal."""

from __future__ import annotations

import itertools
import math

import numpy as np

from .._errors import ParameterError
from .._modes import continuous, damping
from .._validate import as_1d
from ..models import DiscreteTF
from ._damping import loop_plant
from ._prediction import plant_of, predicted_scan, side_by_side
from ._tuning import _margins, _stable

MODE_DAMPING_MAX = 0.5
"""Complex pole pairs of ``G`` with a damping ratio below this are its modes
(the ones scaled); better damped pairs and real poles stay."""

FREQUENCY_SCALES = (0.8, 1.2)
"""The default scales of every mode's frequency (20 % either way)."""
DAMPING_SCALES = (0.5, 2.0)
"""The default scales of every mode's damping ratio."""
FF_GRID = tuple(
    (kf, kd)
    for kf in (FREQUENCY_SCALES[0], 0.9, 1.0, 1.1, FREQUENCY_SCALES[1])
    for kd in (DAMPING_SCALES[0], 1.0, DAMPING_SCALES[1])
)
"""``(frequency_scale, damping_scale)`` of the plants a robust design's periodic
feedforward is the least mean-square inversion over: the uncertainty set's
frequencies in steps of a tenth, inside as well as at its vertices, since the
error of an inversion is largest where the true mode sits between them."""


def moved_modes(G: DiscreteTF, frequency_scale: float, damping_scale: float) -> DiscreteTF:
    """``G`` with every mode (a complex pole pair of damping below
    ``MODE_DAMPING_MAX``) at ``frequency_scale`` times its natural frequency and
    ``damping_scale`` times its damping ratio (at most 0.99), the zeros and the
    static gain kept: each pole ``z = exp(s dt)`` moved in ``s``."""
    dt = G.dt
    den = np.asarray(G.den, float)
    num = np.asarray(G.num, float)
    poles = np.roots(den)
    moved = []
    for p in poles:
        if abs(p) < 1e-12:  # a pole at the origin (a pure delay) is no mode
            moved.append(p)
            continue
        s = complex(continuous(p, dt))
        wn, zeta = abs(s), float(damping(s))
        if abs(p.imag) > 1e-12 and zeta < MODE_DAMPING_MAX:
            wn2, z2 = wn * frequency_scale, min(zeta * damping_scale, 0.99)
            s2 = complex(-z2 * wn2, math.copysign(wn2 * math.sqrt(1.0 - z2 * z2), s.imag))
            p = np.exp(s2 * dt)
        moved.append(p)
    den2 = np.real(np.poly(moved)) * den[0]
    num2 = num * (den2.sum() / den.sum()) if den.sum() != 0 else num
    return DiscreteTF(num2, den2, dt)


def vertices(frequency_scales=FREQUENCY_SCALES, damping_scales=DAMPING_SCALES) -> list[tuple]:
    """``(frequency_scale, damping_scale)`` of the nominal, then every vertex of the
    scales, checked (named)."""
    fs = as_1d("frequency_scales", frequency_scales)
    ds = as_1d("damping_scales", damping_scales)
    for name, v in (("frequency_scales", fs), ("damping_scales", ds)):
        if np.any(v <= 0):
            raise ParameterError(f"{name}: expected scales > 0, got {v.tolist()}")
    return [(1.0, 1.0), *itertools.product(fs.tolist(), ds.tolist())]


def at(G: DiscreteTF, scales) -> DiscreteTF:
    """``G`` at one vertex ``(frequency_scale, damping_scale)`` (itself at the nominal)."""
    return G if tuple(scales) == (1.0, 1.0) else moved_modes(G, *scales)


def vertex_errors(controller, H, G, scan, at_vertices) -> list[tuple[float, float]]:
    """``(e_max, e_rms)`` of ``controller`` predicted on ``H`` then ``G`` at each of
    ``at_vertices`` (infinite where the scan diverges); ``scan`` holds the
    prediction's ``(r, noise_rms, seed, output_offset, preview, period)``."""

    def errors(scales):
        (e_max, e_rms), _ = predicted_scan(controller, plant_of(H, at(G, scales)), *scan)
        if not math.isfinite(e_max):  # a divergence: no error to speak of
            return math.inf, math.inf
        return float(e_max), float(e_rms)

    return side_by_side(errors, at_vertices)


def robustness(d, frequency_scales=FREQUENCY_SCALES, damping_scales=DAMPING_SCALES) -> list[dict]:
    """The rows of :meth:`Design.robustness <hystcomp.commissioning.Design.robustness>`:
    the nominal, then every vertex of the scales; the loop is ``C N G`` with the
    design's feedback filters ``N``."""
    s = d.settings
    points = vertices(frequency_scales, damping_scales)
    scan = (d.reference, d.noise_rms, s["seed"], s["output_offset"], s["preview"], s["period"])
    errors = vertex_errors(d.controller, d.H, d.G, scan, points)
    rows = []
    for (kf, kd), (e_max, e_rms) in zip(points, errors, strict=True):
        G = loop_plant(at(d.G, (kf, kd)), d._blocks)
        margins = _margins(G, d.pid, d.slopes)
        stable = all(_stable(G, d.pid, k) for k in d.slopes)
        rows.append(
            dict(
                frequency_scale=kf,
                damping_scale=kd,
                gain_margin=min(m["gain_margin"] for m in margins),
                phase_margin=min(m["phase_margin"] for m in margins),
                stable=bool(stable and math.isfinite(e_max)),
                e_max=e_max,
                e_rms=e_rms,
            )
        )
    return rows


def robustness_table(rows) -> str:
    """:meth:`Design.robustness <hystcomp.commissioning.Design.robustness>`'s
    rows as text, the worst case marked with ``*``.

    Parameters
    ----------
    rows : list of dict
        The rows.

    Returns
    -------
    str
        One line per row: the scales, the least margins, the predicted errors and
        whether the loop is stable.
    """
    worst = max(range(len(rows)), key=lambda i: rows[i]["e_max"])
    lines = [
        f"  {'modes':<24} {'gain margin':>11} {'phase margin':>12} {'e_max %':>8} "
        f"{'e_rms %':>8}  stable"
    ]
    for i, row in enumerate(rows):
        label = (
            "nominal"
            if (row["frequency_scale"], row["damping_scale"]) == (1.0, 1.0)
            else f"f x{row['frequency_scale']:g}, damping x{row['damping_scale']:g}"
        )
        lines.append(
            f"{'*' if i == worst else ' '} {label:<24} {row['gain_margin']:11.3g} "
            f"{row['phase_margin']:11.1f}° {row['e_max']:8.3f} {row['e_rms']:8.3f}  "
            f"{'yes' if row['stable'] else 'NO'}"
        )
    return "\n".join(lines)
