"""The actuators of a multi-axis Hammerstein model, fitted for given linear
dynamics: ``y = G[z] + y0`` with ``z_i = H_i[u_i]`` a Prandtl-Ishlinskii
operator per input (its free form: ``k_i f_i + sum_j w_ij P_{r_ij}[f_i]``,
``f_i = u_i - c_i`` centred on the input's middle).

For a fixed ``G`` the output is linear in every actuator's ``k`` and weights
and in the output offsets ``y0``: each regressor ``P_r[f_i]`` (and ``f_i``)
passed through ``G``'s column ``i`` is a column of one bounded linear
least-squares problem (``k_i >= k_min``, ``w_ij >= 0``, so every actuator has
its exact inverse). On periodic experiments in steady state the response of
``G`` to a periodic regressor is exact by the discrete Fourier transform
(``G(e^{j w_k})`` at every line of the period), so no transient enters.
"""

from __future__ import annotations

import numpy as np

from .._errors import ParameterError
from .._validate import as_float, as_int
from ..models import PrandtlIshlinskii
from ._common import bounded_lstsq
from ._pi import _default_thresholds, _plays


def frequency_response(a, b, c, d, z, delays=None) -> np.ndarray:
    """``G(z) = C (z I - A)^-1 B + D`` (times ``z^-delays[i]`` on input ``i``) at
    the points ``z``: an array of shape ``(len(z), p, m)``."""
    a, b, c, d = (np.atleast_2d(np.asarray(x, dtype=float)) for x in (a, b, c, d))
    z = np.asarray(z, dtype=complex).ravel()
    n = a.shape[0]
    if n:
        zi = z[:, None, None] * np.eye(n) - a  # (k, n, n)
        g = c @ np.linalg.solve(zi, np.broadcast_to(b, (len(z), *b.shape))) + d
    else:
        g = np.broadcast_to(d.astype(complex), (len(z), *d.shape)).copy()
    if delays is not None:
        g = g * z[:, None, None] ** -np.asarray(delays, dtype=float)[None, None, :]
    return g


def periodic_response(g_lines: np.ndarray, phi: np.ndarray) -> np.ndarray:
    """The steady-state response to periodic inputs: ``phi`` is one period,
    shape ``(P, R)`` (``R`` signals on one input), ``g_lines`` the response of
    that input's column at the ``P // 2 + 1`` lines of ``numpy.fft.rfft``
    (shape ``(P // 2 + 1, p)``); the result has shape ``(P, p, R)``."""
    period = phi.shape[0]
    spectrum = np.fft.rfft(phi, axis=0)  # (L, R)
    return np.fft.irfft(g_lines[:, :, None] * spectrum[:, None, :], n=period, axis=0)


def steady_plays(f: np.ndarray, thresholds: np.ndarray) -> np.ndarray:
    """Every play's steady-state output over one period of the periodic input
    ``f`` (the second of two periods: after the input has visited its extremes
    once, a play's output depends on the period alone)."""
    period = f.shape[0]
    return _plays(np.concatenate([f, f]), thresholds, slice(period, None))


def fit_actuators(
    periods,
    a,
    b,
    c,
    d,
    *,
    delays=None,
    n: int = 8,
    centres=None,
    thresholds=None,
    k_min: float = 1e-3,
):
    """``(actuators, offsets)``: one :class:`~hystcomp.PrandtlIshlinskii` per
    input and the output offsets ``y0`` (shape ``(p,)``) of the Hammerstein
    model ``y = G[H[u]] + y0`` that best fits, in least squares, the periodic
    steady state of every experiment, for the given linear dynamics ``G``
    (``a, b, c, d``, per-input ``delays`` in samples).

    Parameters
    ----------
    periods : list of (array_like, array_like)
        One period of each periodic experiment in steady state: the input
        ``(P, m)`` and the measured output over the period ``(P, p)`` (the
        mean over its steady periods, which lowers the noise).
    a, b, c, d : array_like
        The linear dynamics, from the actuators' outputs to the sensors.
    delays : array_like of int, optional
        Per-input delays of ``G``, samples.
    n : int, optional
        Plays per actuator, 1 to 512.
    centres : array_like, optional
        The input value at which each actuator's plays are centred (default
        the middle of each input's range over the experiments): ``H_i`` maps
        ``u_i = centre_i`` at rest to 0.
    thresholds : array_like, optional
        The plays' thresholds, one row per input or one row for all (default
        spread evenly over each input's half range).
    k_min : float, optional
        Lower bound of each actuator's linear gain ``k_i``.

    Returns
    -------
    list of PrandtlIshlinskii, numpy.ndarray
        ``H_i`` (with ``g1 = -centre_i``, so it takes ``u_i`` itself) and ``y0``.

    Raises
    ------
    ParameterError
        No experiment, shapes that disagree with ``G`` or between experiments,
        or a period too short.
    """
    a, b, c, d = (np.atleast_2d(np.asarray(x, dtype=float)) for x in (a, b, c, d))
    p, m = d.shape
    n = as_int("n", n, minimum=1, maximum=512)
    k_min = as_float("k_min", k_min)
    pairs = _period_pairs(periods, m, p)
    if centres is None:
        lo = np.min([u.min(axis=0) for u, _ in pairs], axis=0)
        hi = np.max([u.max(axis=0) for u, _ in pairs], axis=0)
        centres, half = (lo + hi) / 2, (hi - lo) / 2
    else:
        centres = np.asarray(centres, dtype=float).reshape(m)
        half = np.max([np.abs(u - centres).max(axis=0) for u, _ in pairs], axis=0)
    thr = _thresholds(thresholds, n, half, m)
    cols = m * (thr.shape[1] + 1) + p
    gram, rhs = np.zeros((cols, cols)), np.zeros(cols)
    for u, y in pairs:
        period = u.shape[0]
        lines = np.exp(2j * np.pi * np.arange(period // 2 + 1) / period)
        g = frequency_response(a, b, c, d, lines, delays)
        blocks = []
        for i in range(m):
            f = u[:, i] - centres[i]
            phi = np.column_stack([f, steady_plays(f, thr[i])])
            blocks.append(periodic_response(g[:, :, i], phi).reshape(period * p, -1))
        blocks.append(np.tile(np.eye(p), (period, 1)))
        M = np.hstack(blocks)
        gram += M.T @ M
        rhs += M.T @ y.reshape(-1)
    lb = np.concatenate([np.r_[k_min, np.zeros(thr.shape[1])]] * m + [np.full(p, -np.inf)])
    R, q = _factor(gram, rhs)
    x, _ = bounded_lstsq(R, q, lb)
    per = thr.shape[1] + 1
    actuators = [
        PrandtlIshlinskii(thr[i], x[i * per + 1 : (i + 1) * per], k=x[i * per], g1=-centres[i])
        for i in range(m)
    ]
    return actuators, x[m * per :]


def _factor(gram: np.ndarray, rhs: np.ndarray):
    """``(R, q)`` with ``R^T R = gram`` and ``R^T q = rhs``: the square system
    whose bounded least squares equal the tall one's."""
    scale = np.sqrt(np.maximum(np.diag(gram), 1e-300))
    g = gram / np.outer(scale, scale)
    ridge = 1e-12 * np.trace(g) / g.shape[0]
    R = np.linalg.cholesky(g + ridge * np.eye(g.shape[0])).T * scale
    return R, np.linalg.solve(R.T, rhs)


def _period_pairs(periods, m: int, p: int):
    if not isinstance(periods, list | tuple) or not periods:
        raise ParameterError("periods: expected a non-empty list of (u, y) periods")
    out = []
    for k, pair in enumerate(periods):
        try:
            u, y = pair
        except (TypeError, ValueError):
            raise ParameterError(f"periods[{k}]: expected a (u, y) pair") from None
        u = np.asarray(u, dtype=float).reshape(len(u), -1)
        y = np.asarray(y, dtype=float).reshape(len(y), -1)
        if u.shape[1] != m or y.shape[1] != p:
            raise ParameterError(
                f"periods[{k}]: u has {u.shape[1]} and y {y.shape[1]} columns, "
                f"expected {m} inputs and {p} outputs as the linear dynamics have"
            )
        if u.shape[0] != y.shape[0] or u.shape[0] < 4:
            raise ParameterError(
                f"periods[{k}]: u and y must have one period of the same length, "
                f"at least 4 samples (got {u.shape[0]} and {y.shape[0]})"
            )
        if not (np.isfinite(u).all() and np.isfinite(y).all()):
            raise ParameterError(f"periods[{k}]: u and y must be finite")
        out.append((u, y))
    return out


def _thresholds(thresholds, n: int, half: np.ndarray, m: int) -> np.ndarray:
    if thresholds is None:
        return np.stack([_default_thresholds(n, h) for h in half])
    thr = np.atleast_2d(np.asarray(thresholds, dtype=float))
    if thr.shape[0] == 1:
        thr = np.repeat(thr, m, axis=0)
    if thr.shape[0] != m or not np.isfinite(thr).all() or (thr < 0).any():
        raise ParameterError(
            f"thresholds: expected one row of non-negative thresholds or {m} rows (one per input)"
        )
    return thr
