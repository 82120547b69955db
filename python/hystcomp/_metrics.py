"""The error metrics of both papers, in one place:
``e_max = max|e| / range * 100`` and ``e_rms = sqrt(mean(e^2)) / range * 100``."""

from __future__ import annotations

import math

import numpy as np


def percent_errors(e: np.ndarray, span: float) -> tuple[float, float]:
    """``(e_max, e_rms)`` of the error ``e`` in percent of ``span`` (NaN for an
    empty error or a zero span). The rms is scaled by the peak first, so that
    squaring cannot overflow for huge errors."""
    if e.size == 0 or not span > 0:
        return math.nan, math.nan
    peak = float(np.max(np.abs(e)))
    if peak == 0 or not math.isfinite(peak):
        return peak / span * 100.0, peak / span * 100.0
    rms = peak * float(np.sqrt(np.mean((e / peak) ** 2)))
    return peak / span * 100.0, rms / span * 100.0
