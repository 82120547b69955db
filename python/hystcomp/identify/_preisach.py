"""Preisach fit: non-negative least squares on the cell weights.

The Preisach output is linear in its weights for a given input history (the
memory curve depends on the input alone), so the regression column of cell
(i, j) is the output of the model whose only weight is that cell, simulated by
the Rust core; the weights follow from bounded linear least squares with an
optional smoothness penalty between neighbouring cells.
"""

from __future__ import annotations

import numpy as np

from .. import models
from .._errors import ParameterError
from .._validate import as_float, as_int
from ._common import (
    Fit,
    bounded_lstsq,
    check_pair,
    cost_rows,
    finish,
    fit_from,
    resolve_train,
    resolve_warmup,
    rise_sign,
    row_count,
    trained,
)


def _preisach_class():
    cls = getattr(models, "Preisach", None)
    if cls is None:  # pragma: no cover - depends on the installed hystcomp
        raise NotImplementedError("fit_preisach needs hystcomp.Preisach, missing in this build")
    return cls


def _cells(levels: int):
    return [(i, j) for i in range(levels) for j in range(i + 1)]


def _smooth_rows(levels: int, cells) -> np.ndarray:
    """One row per pair of neighbouring cells (same alpha or same beta): ``e_a - e_b``."""
    index = {c: k for k, c in enumerate(cells)}
    rows = []
    for i, j in cells:
        for nb in ((i + 1, j), (i, j + 1)):
            if nb in index and nb[0] >= nb[1]:
                r = np.zeros(len(cells))
                r[index[(i, j)]] = 1.0
                r[index[nb]] = -1.0
                rows.append(r)
    return np.array(rows).reshape(-1, len(cells))


def _cell_columns(cls, levels, cells, lo, hi, density, initial, ut) -> np.ndarray:
    """The output of every cell's relay alone (weight 1) over the input ``ut``, one
    column per cell of ``cells``."""
    # H[shift(u, d)] = shift(H[u], d) for a rate-independent H (holding the first
    # input changes nothing), so the columns are simulated once and shifted
    C = np.empty((ut.size, len(cells)))
    for k, (i, j) in enumerate(cells):
        w = np.zeros((levels, levels))
        w[i, j] = 1.0
        C[:, k] = cls(w, lo, hi, density=density, initial=initial).simulate(ut)
    return C


class _CellRegression:
    """The Preisach fit's linear least squares: the cell columns ``C`` delayed by
    ``d`` samples at the cost ``rows``, times the output sign ``s``, (and an
    offset column) against ``yt``, every weight ``>= 0``, with the smoothness
    penalty rows (``penalty``, weighted by ``smooth``) appended."""

    def __init__(self, C, yt, s, offset, penalty, smooth):
        self.C, self.yt, self.s, self.offset = C, yt, s, offset
        self.penalty, self.smooth = penalty, smooth
        self.ncell = C.shape[1]

    def columns(self, d, rows):
        """The regression matrix at ``rows`` for the delay ``d``."""
        ncell = self.ncell
        out = np.empty((rows.size, ncell + int(self.offset)))
        out[:, :ncell] = self.C[rows - d]
        if self.offset:
            out[:, -1] = 1.0
        return out

    def solve(self, d, rows):
        """``(x, result, cost)``: the bounded least-squares solution for the delay
        ``d`` and the cost of its data rows (the penalty not counted)."""
        ncell, penalty, smooth = self.ncell, self.penalty, self.smooth
        A = self.columns(d, rows)
        A[:, :ncell] *= self.s
        b = self.yt[rows]
        lb = np.zeros(A.shape[1])
        if self.offset:
            lb[-1] = -np.inf
        if penalty is not None and penalty.size:
            scale = np.sqrt(smooth * rows.size * np.mean(A[:, :ncell] ** 2))
            P = np.zeros((penalty.shape[0], A.shape[1]))
            P[:, :ncell] = scale * penalty
            A = np.vstack([A, P])
            b = np.concatenate([b, np.zeros(P.shape[0])])
        x, res = bounded_lstsq(A, b, lb, square=True)
        e = (A @ x - b)[: rows.size]
        return x, res, float(e @ e)


def fit_preisach(
    u,
    y,
    levels: int = 16,
    smooth: float = 0.0,
    *,
    density: str = "cell",
    initial="demagnetized",
    u_min: float | None = None,
    u_max: float | None = None,
    offset: bool = True,
    delay="auto",
    max_delay: int = 5,
    warmup="auto",
    validation=None,
    train=None,
    max_rows: int = 20000,
) -> Fit:
    """Fit a :class:`~hystcomp.Preisach` model with ``levels`` x ``levels`` cells.

    ``y = c + s * sum_ij w_ij R_ij[u]`` with every ``w_ij >= 0``: ``s = +-1`` is the
    sign of the output (found from the data), ``c`` an output offset. The
    regression column of each cell is the output of a single-cell model
    simulated by the core; ``scipy.optimize.lsq_linear`` solves for the weights.

    Parameters
    ----------
    u, y : array_like
        Recorded input (command units) and output (output units); 1-D, same
        length, finite.
    levels : int, optional
        Grid levels ``L`` (``L (L + 1) / 2`` weights), 1 to 64.
    smooth : float, optional
        Smoothness penalty: ``smooth * S * sum (w_a - w_b)^2`` over neighbouring
        cells, ``S`` the mean square of the regression columns times the number
        of fitted samples (so ``smooth`` is dimensionless; 1e-4..1e-2 is mild).
    density : {"cell", "relay"}, optional
        As in :class:`~hystcomp.Preisach`.
    initial : str or array_like, optional
        As in :class:`~hystcomp.Preisach`. The initial state matters only over
        the warm-up.
    u_min, u_max : float, optional
        The input range of the grid, command units; the training input's range
        by default.
    offset : bool, optional
        Fit an output offset ``c``.
    delay : int or "auto", optional
        As in :func:`~hystcomp.identify.fit_pi` (the delay scan uses this model).
    max_delay : int, optional
        As in :func:`~hystcomp.identify.fit_pi`.
    warmup : int or "auto", optional
        As in :func:`~hystcomp.identify.fit_pi`.
    validation : float or tuple, optional
        As in :func:`~hystcomp.identify.fit_pi`.
    train : array_like of bool, slice or list of slice, optional
        As in :func:`~hystcomp.identify.fit_pi`.
    max_rows : int, optional
        The regression uses every m-th sample after the warm-up, at most
        ``max_rows`` of them; errors use every sample.

    Returns
    -------
    Fit
        ``.model`` the Preisach model in its own units; ``predict`` applies
        ``info["output_gain"]`` (``s``) and ``info["output_offset"]`` (``c``).

    Raises
    ------
    ParameterError
        An invalid option, ``u_min >= u_max``, or fewer samples after the
        warm-up than the weights need.
    """
    cls = _preisach_class()
    levels = as_int("levels", levels, minimum=1, maximum=64)
    smooth = as_float("smooth", smooth)
    if smooth < 0:
        raise ParameterError(f"smooth: expected a penalty >= 0, got {smooth}")
    ncell = levels * (levels + 1) // 2
    u_all, y_all = check_pair(u, y, minimum=ncell + 3)
    n_train, val, keep = resolve_train(train, validation, u_all.size)
    ut, yt = u_all[:n_train], y_all[:n_train]
    w0 = resolve_warmup(warmup, ut)
    max_delay = as_int("max_delay", max_delay, minimum=0, maximum=1000)
    max_rows = as_int("max_rows", max_rows, minimum=100)
    lo = float(ut.min()) if u_min is None else as_float("u_min", u_min)
    hi = float(ut.max()) if u_max is None else as_float("u_max", u_max)
    if not lo < hi:
        raise ParameterError(f"u_max: expected u_min < u_max, got {lo}, {hi}")

    def rows_from(start):
        """Every m-th training row from ``start``, at most ``max_rows`` of them."""
        r = np.arange(n_train)[cost_rows(keep, start, n_train)]
        return r[:: max(1, -(-r.size // max_rows))]

    left = rows_from(max(w0, max_delay)).size
    if left < ncell + 2 and row_count(cost_rows(keep, max(w0, max_delay), n_train), n_train) < (
        ncell + 2
    ):
        raise ParameterError(
            f"levels: {ncell} weights need more than the {left} training samples after the warm-up"
        )
    cells = _cells(levels)
    s = rise_sign(trained(ut, keep), trained(yt, keep))

    C = _cell_columns(cls, levels, cells, lo, hi, density, initial, ut)
    penalty = _smooth_rows(levels, cells) if smooth > 0 else None
    regression = _CellRegression(C, yt, s, offset, penalty, smooth)
    solve = regression.solve

    info: dict = {}
    if delay == "auto":
        rows = rows_from(max(w0, max_delay))
        costs = [solve(d, rows)[2] for d in range(max_delay + 1)]
        d = int(np.argmin(costs))
        info["delay_costs"] = costs
    else:
        d = as_int("delay", delay, minimum=0, maximum=n_train // 2)
    start = max(w0, d)
    x, res, _ = solve(d, rows_from(start))
    W = np.zeros((levels, levels))
    for k, (i, j) in enumerate(cells):
        W[i, j] = max(x[k], 0.0)  # bvls can return -1e-18 for a bound-active weight
    c = float(x[-1]) if offset else 0.0
    model = cls(W, lo, hi, density=density, initial=initial)
    info.update(output_gain=s, output_offset=c, levels=levels, smooth=smooth)
    method = f"Preisach {density} (L={levels}, smooth={smooth:g})"
    fit = fit_from(method, model, res, delay=d, warmup=w0, info=info, _gain=s, _bias=c)
    return finish(fit, u_all, y_all, n_train, start, val, keep=keep)
