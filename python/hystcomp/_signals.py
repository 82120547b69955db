"""Trajectories shared by the layers above: the monotonicity partition of a
sampled trajectory (Leang & Devasia, section V, Fig. 6) and the triangle scan
(Shan & Leang's reference). Both the stages and iterative control cut
trajectories into monotone sections, and both commissioning and the studies
track triangle scans, so they live below all of them."""

from __future__ import annotations

import numpy as np

from ._errors import ParameterError
from ._validate import as_1d, as_float


def monotone_partition(v, tol: float = 0.0) -> np.ndarray:
    """Cut points of the monotonicity partition of ``v`` (Leang & Devasia Fig. 6).

    Returns the sample indices ``[0, c_1, ..., c_{N-1}, len(v) - 1]`` such that
    ``v`` is monotone on every closed section ``v[c_i : c_{i+1} + 1]``; the
    paper's ``Lambda(v) = {t_i}`` with ``t_0`` and ``T`` included, so the number
    of monotone sections ``N_m`` of eq. (42) is ``len(cuts) - 1``. Neighbouring
    sections share their cut sample.

    Each interior cut is the sample where an extremum is first reached: on a flat
    top (or bottom) the cut is at the plateau's first sample and the plateau goes
    to the following section. Flat stretches inside a monotone run, at the start
    and at the end do not cut. A constant signal is one section.

    ``tol`` (same units as ``v``) ignores reversals smaller than ``tol``, for
    measured, noisy trajectories: a new section starts only once ``v`` has moved
    more than ``tol`` back from the running extremum; the sections are then
    monotone up to ``tol``. With the default ``tol = 0`` every strict reversal
    cuts.

    Parameters
    ----------
    v : array_like
        The trajectory (1-D), e.g. a desired output in output units.
    tol : float, optional
        Reversals ignored, ``>= 0``, in the units of ``v``.

    Returns
    -------
    numpy.ndarray
        The cut indices (integers), first ``0`` and last ``len(v) - 1`` (a single
        ``0`` for one sample).

    Raises
    ------
    ParameterError
        ``tol < 0``, or ``v`` not a non-empty 1-D array of finite numbers.
    """
    v = as_1d("v", v)
    tol = as_float("tol", tol)
    if tol < 0:
        raise ParameterError(f"tol: expected a reversal tolerance >= 0, got {tol}")
    n = v.size
    if n == 1:
        return np.array([0], dtype=np.intp)
    if tol == 0.0:
        d = np.sign(np.diff(v))
        moves = np.flatnonzero(d)  # indices of strict steps v[i] -> v[i+1]
        if moves.size == 0:
            return np.array([0, n - 1], dtype=np.intp)
        s = d[moves]
        turn = np.flatnonzero(s[1:] != s[:-1])  # step moves[j+1] reverses moves[j]
        inner = moves[turn] + 1  # first sample at the extremum
        return np.concatenate([[0], inner, [n - 1]]).astype(np.intp)
    cuts = [0]
    direction = 0
    hi = lo = 0  # running extremes (indices) while the first direction is unknown
    ext = 0
    for i in range(1, n):
        x = v[i]
        if direction == 0:
            if x > v[hi]:
                hi = i
            if x < v[lo]:
                lo = i
            if v[hi] - v[lo] > tol:
                # the first move larger than tol sets the direction
                if hi > lo:
                    direction, ext = 1, hi
                else:
                    direction, ext = -1, lo
        elif direction > 0:
            if x > v[ext]:
                ext = i
            elif v[ext] - x > tol:
                cuts.append(ext)
                direction, ext = -1, i
        else:
            if x < v[ext]:
                ext = i
            elif x - v[ext] > tol:
                cuts.append(ext)
                direction, ext = 1, i
    if cuts[-1] != n - 1:
        cuts.append(n - 1)
    return np.array(cuts, dtype=np.intp)


def triangle(frequency_hz: float, amplitude: float, dt: float, periods: int) -> np.ndarray:
    """A triangle scan from 0 (rising first), a whole number of periods long."""
    n_per = int(round(1.0 / (frequency_hz * dt)))
    t = np.arange(n_per * periods) * dt
    return amplitude * (2 / np.pi) * np.arcsin(np.sin(2 * np.pi * frequency_hz * t))
