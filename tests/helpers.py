"""Slow, obviously-correct references written from the papers' equations."""

from __future__ import annotations

import numpy as np


def play_ref(r: float, u, y0: float = 0.0) -> np.ndarray:
    """Shan & Leang eq. (9), one sample at a time."""
    y, out = y0, []
    for x in u:
        y = max(x - r, min(x + r, y))
        out.append(y)
    return np.array(out)


def pi_ref(thresholds, weights, k, g0, g1, u, offset=0.0) -> np.ndarray:
    """Shan & Leang eq. (10) as a plain sum of plays driven by f = g0 u + g1."""
    f = g0 * np.asarray(u, dtype=float) + g1
    v = offset + k * f
    for r, w in zip(thresholds, weights, strict=True):
        v = v + w * play_ref(r, f)
    return v


def span(x) -> float:
    return float(np.max(x) - np.min(x))
