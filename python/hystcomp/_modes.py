"""The modes of discrete linear dynamics, shared by the layers above: each pole
``p = exp(s dt)`` seen as its continuous-time ``s``, with its natural frequency
``|s|`` and damping ratio ``-Re(s) / |s|``. Commissioning moves and bounds the
modes of a single-axis ``G``; the multi-axis fits pick the lightly damped modes
of their linear part and report the coupling at them."""

from __future__ import annotations

import numpy as np


def continuous(poles, dt: float) -> np.ndarray:
    """``s = log(p) / dt`` of each discrete pole (none at the origin), complex."""
    return np.log(np.asarray(poles, dtype=complex)) / dt


def damping(s) -> np.ndarray:
    """The damping ratio ``-Re(s) / |s|`` of each continuous-time pole (1 at
    ``s = 0``)."""
    s = np.asarray(s, dtype=complex)
    wn = np.abs(s)
    return np.where(wn > 0, -s.real / np.where(wn > 0, wn, 1.0), 1.0)
