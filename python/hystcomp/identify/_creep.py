"""A P-I operator followed by linear creep, ``y = C[H[u]]``, fitted jointly.

``C`` is linear, so ``C[H[u]]`` is linear in the P-I's parameters for a fixed
``C``, and linear in the creep weights for a fixed ``H``: the fit alternates the
two bounded linear least-squares problems (``scipy.optimize.lsq_linear``), each
of which lowers the same cost. The creep weights are kept non-negative and the
sampled inverse's condition ``c0 > sum_j w_j tanh(dt / (2 tau_j))`` is a bound
too: ``c0 = c' + sum_j w_j tanh(dt / (2 tau_j))`` with ``c' >= c_min``.
"""

from __future__ import annotations

import math

import numpy as np
from scipy.signal import lfilter

from .._errors import ParameterError
from .._validate import as_1d, as_dt, as_float, as_int
from ..models import Creep, Series
from ._common import Fit, bounded_lstsq
from ._pi import _finish_extended, _pi_columns, _pi_of, _pi_options, _Problem


def default_taus(dt: float, duration: float) -> np.ndarray:
    """Time constants one decade apart from ``10 dt`` to a third of the record.

    Parameters
    ----------
    dt : float
        Sample time, seconds.
    duration : float
        Length of the record, seconds.

    Returns
    -------
    numpy.ndarray
        The time constants, seconds (at least one: ``10 dt``).
    """
    lo, hi = 10.0 * dt, duration / 3.0
    if hi <= lo:
        return np.array([lo])
    count = int(math.ceil(math.log10(hi / lo) - 1e-9)) + 1
    return np.geomspace(lo, hi, count)


def _lags(v: np.ndarray, a: np.ndarray) -> np.ndarray:
    """Columns ``x_j[v]``: the zero-order-hold first-order sections of the creep
    block (``x[k+1] = a x[k] + (1 - a) v[k]``, from rest)."""
    return np.column_stack([lfilter([0.0, 1.0 - aj], [1.0, -aj], v) for aj in a])


def creep_options(u, dt, taus, c_min, iterations, tol):
    """The checked options of a fit with a creep block: ``(dt, taus, c_min,
    iterations, tol)``, the time constants by default one per decade from
    ``10 dt`` to a third of the record ``u``."""
    dt = as_dt("dt", dt)
    c_min = as_float("c_min", c_min)
    if not 0 < c_min < 1:
        raise ParameterError(f"c_min: expected a value in (0, 1), got {c_min}")
    iterations = as_int("iterations", iterations, minimum=1, maximum=1000)
    tol = as_float("tol", tol)
    tau = default_taus(dt, as_1d("u", u).size * dt) if taus is None else as_1d("taus", taus)
    if np.any(tau <= 0):
        raise ParameterError("taus: expected time constants > 0 (seconds)")
    return dt, tau, c_min, iterations, tol


def creep_sections(columns: np.ndarray, dt: float, taus: np.ndarray, rows):
    """``(L, t)``: the sections of the creep block on every column, at the
    cost's ``rows`` (rows x columns x time constants, each section from rest),
    and each section's ``tanh(dt / (2 tau_j))``."""
    a = np.exp(-dt / taus)
    L = np.stack([_lags(col, a)[rows] for col in columns.T], axis=1)
    return L, np.tanh(dt / (2.0 * taus))


def alternate(B, L, b, lb_h, t, *, c_min, iterations, tol, X=None, lb_x=()):
    """The joint fit of ``b = C[B h] + X x`` (``C`` a creep block with ``c0 =
    1``) by alternating its two bounded linear least-squares problems, each of
    which lowers the same cost: ``h`` and ``x`` for the current creep, then the
    creep weights and ``x`` for that ``h``.

    ``B`` holds the cost's rows of the columns the creep acts on, ``L[:, i, j]``
    the section ``j`` of column ``i`` at those rows (the block is linear, so
    ``C[B h] = B h + sum_j w_j L[:, :, j] h``), ``X`` the columns it does not
    act on; ``lb_h`` and ``lb_x`` are their lower bounds and ``t`` the
    sections' ``tanh(dt / (2 tau_j))``. The creep weights stay ``>= 0`` and
    ``c0 - sum_j w_j t_j >= c_min c0`` (the sampled inverse's condition).
    Returns ``(h, cw, x, result, costs)``, ``result`` the last ``h`` step's."""
    X = np.zeros((B.shape[0], 0)) if X is None else X
    lb_x = np.asarray(lb_x, float)
    n_h, n_tau = B.shape[1], t.size
    lb_hx = np.concatenate([lb_h, lb_x])
    lb_q = np.concatenate([np.zeros(1 + n_tau), lb_x])
    cw = np.zeros(n_tau)  # creep weights (c0 = 1)
    costs, res, x = [], None, np.zeros(X.shape[1])
    for _ in range(iterations):
        # H for the current creep: C[B] h + X x = b
        CB = np.hstack([B + (L.reshape(-1, n_tau) @ cw).reshape(B.shape), X])
        hx, res = bounded_lstsq(CB, b, lb_hx, square=True)
        h, x = hx[:n_h], hx[n_h:]
        e = CB @ hx - b
        costs.append(float(e @ e))
        # creep for this H: b = c' v + sum_j w_j (x_j[v] + t_j v) + X x, c' >= c_min c0
        v = B @ h
        lags = np.tensordot(L, h, axes=([1], [0]))
        vq = np.column_stack([v, lags + t * v[:, None], X])
        q, _ = bounded_lstsq(vq, b, lb_q, square=True)
        w = np.maximum(q[1 : 1 + n_tau], 0.0)
        c_prime = max(float(q[0]), c_min * float(w @ t) / (1.0 - c_min))
        if c_prime <= 0.0:  # v explains nothing: keep the creep as it was
            c_prime, w = 1.0, cw
        else:
            x = q[1 + n_tau :]
        c0 = c_prime + float(w @ t)
        h, cw = h * c0, w / c0  # c0 = 1: the scale moves into H
        if costs[-1] <= 1e-24 * float(b @ b):  # exact to rounding
            break
        if len(costs) > 1 and abs(costs[-2] - costs[-1]) <= tol * costs[-2]:
            break
    return h, cw, x, res, costs


def fit_creep(
    u,
    y,
    dt: float,
    n: int = 8,
    *,
    taus=None,
    thresholds=None,
    delay="auto",
    max_delay: int = 5,
    warmup="auto",
    validation=None,
    train=None,
    k_min: float = 1e-3,
    c_min: float = 1e-3,
    iterations: int = 200,
    tol: float = 1e-10,
    max_rows: int = 8000,
) -> Fit:
    """Fit a P-I operator followed by linear creep, ``y = C[H[u]]``, from a
    recording with holds (the creep shows while the input rests).

    ``H`` is the P-I of :func:`fit_pi`'s free form (``k f + sum_j w_j P_{r_j}[f]
    + c``, ``w_j >= 0``, ``k >= k_min range(y)/range(u)``); ``C`` is a
    :class:`~hystcomp.Creep` block ``c0 + sum_j w_j / (tau_j s + 1)`` at ``dt``
    with ``w_j >= 0`` and ``c0 - sum_j w_j tanh(dt / (2 tau_j)) >= c_min c0``,
    so its sampled inverse is stable. The two are fitted jointly: for a fixed
    ``C`` the output is linear in ``H``'s parameters, for a fixed ``H`` in ``C``'s;
    the fit alternates the two bounded linear least-squares problems until the
    cost changes by less than ``tol`` (relative) or after ``iterations``. The
    scale ``H`` and ``C`` share is fixed by ``c0 = 1``: ``H`` is the
    instantaneous hysteresis, ``C`` the creep after it.

    Parameters
    ----------
    u, y : array_like
        The recording, as in :func:`fit_pi`; it should hold the input still for
        longer than the slowest creep (holds of a minute or more).
    dt : float
        Sample time, seconds.
    n : int, optional
        Number of plays, 1 to 512.
    taus : array_like, optional
        The creep time constants, seconds (default one per decade from
        ``10 dt`` to a third of the record).
    thresholds : array_like, optional
        The plays' thresholds, as in :func:`fit_pi`'s free form.
    delay : int or "auto", optional
        As in :func:`fit_pi` (samples).
    max_delay : int, optional
        As in :func:`fit_pi`.
    warmup : int or "auto", optional
        As in :func:`fit_pi` (samples).
    validation : float or tuple, optional
        As in :func:`fit_pi`.
    train : array_like of bool, slice or list of slice, optional
        As in :func:`fit_pi`.
    k_min : float, optional
        As in :func:`fit_pi`.
    c_min : float, optional
        The margin of the sampled inverse's condition, relative to ``c0``.
    iterations : int, optional
        Most alternations, 1 to 1000.
    tol : float, optional
        Relative change of the cost at which the alternation stops.
    max_rows : int, optional
        Long records: the least squares use every m-th sample after the
        warm-up, at most ``max_rows`` of them (the model is simulated over every
        sample).

    Returns
    -------
    Fit
        ``.model`` a :class:`~hystcomp.Series` ``(H, C)``; its ``inverse()`` is
        ``C^-1`` then ``H^-1``. ``.info["H"]``, ``.info["creep"]``,
        ``.info["iterations"]``, ``.info["costs"]``.

    Raises
    ------
    ParameterError
        An invalid option, or a record too short for the fit.
    """
    n, thresholds, k_min = _pi_options(n, thresholds, k_min)
    dt, tau, c_min, iterations, tol = creep_options(u, dt, taus, c_min, iterations, tol)
    max_rows = as_int("max_rows", max_rows, minimum=100)
    p = _Problem(u, y, n + 3 + tau.size, validation, warmup, delay, max_delay, train)
    info: dict = {"taus": tau}
    d, g, thr, basis, lb_h = _pi_columns(
        p, n, thresholds, k_min=k_min, max_rows=max_rows, info=info
    )  # H = basis @ h
    rows = p.rows(d, p.stride(d, max_rows))
    # C is linear: the sections of every basis column, once (on the cost's rows)
    B = basis[rows]
    L, t = creep_sections(basis, dt, tau, rows)
    yr = p.y[rows]
    h, cw, _, res, costs = alternate(B, L, yr, lb_h, t, c_min=c_min, iterations=iterations, tol=tol)
    H = _pi_of(h, thr, g, lb_h)
    C = Creep(tau, cw, 1.0, dt)
    info.update(H=H, creep=C, iterations=len(costs), costs=costs)
    method = f"P-I (n={n}) + creep ({tau.size} time constants)"
    return _finish_extended(p, method, Series(H, C), d, res, info)
