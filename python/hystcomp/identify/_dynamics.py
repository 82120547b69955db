"""Linear dynamics ``G(z)`` from input/output data: ARX (linear least squares)
and output error (nonlinear least squares, started from ARX), for the cascade of
Shan & Leang Fig. 2(a).

Transfer functions are in powers of ``z^-1`` as scipy.signal has them:
``G(z) = (b0 + b1 z^-1 + ...) / (1 + a1 z^-1 + ...)``.
"""

from __future__ import annotations

import numpy as np
from scipy.optimize import least_squares

from .._errors import ParameterError
from .._validate import as_float, as_int
from ..models import DiscreteTF
from ._common import Fit, check_pair, cost_rows, finish, fit_from, resolve_train, row_count


def _orders(order):
    if isinstance(order, tuple | list):
        if len(order) != 2:
            raise ParameterError(f"order: expected an int or a pair (na, nb), got {order!r}")
        na = as_int("order", order[0], minimum=0, maximum=100)
        nb = as_int("order", order[1], minimum=1, maximum=100)
    else:
        na = as_int("order", order, minimum=1, maximum=100)
        nb = na
    return na, nb


def _arx(u, y, na, nb, nk, start, offset, keep=None):
    """Rows k >= start of ``y[k] = -sum a_i y[k-i] + sum b_j u[k-nk-j] (+ c)``;
    with ``keep``, only the rows whose every sample (the row's and its
    regressors') is kept."""
    n = u.size
    cols = [-y[start - i : n - i] for i in range(1, na + 1)]
    cols += [u[start - nk - j : n - nk - j] for j in range(nb)]
    if offset:
        cols.append(np.ones(n - start))
    A = np.column_stack(cols)
    b = y[start:]
    if keep is not None:
        ok = keep[start:].copy()
        for i in range(1, start + 1):
            ok &= keep[start - i : n - i]
        A, b = A[ok], b[ok]
    x, *_ = np.linalg.lstsq(A, b, rcond=None)
    a = x[:na]
    b = x[na : na + nb]
    c = float(x[-1]) if offset else 0.0
    den = np.concatenate([[1.0], a])
    num = np.concatenate([np.zeros(nk), b])
    # steady output offset: y_off (1 + sum a) = c
    y_off = c / den.sum() if offset else 0.0
    return num, den, y_off


def fit_dynamics(
    u,
    y,
    dt: float,
    order=2,
    method: str = "arx",
    *,
    nk: int = 1,
    offset: bool = True,
    validation=None,
    train=None,
    warmup: int = 0,
    **options,
) -> Fit:
    """Fit a linear ``G(z) = B(z^-1) / A(z^-1)`` to a recording.

    Parameters
    ----------
    u, y : array_like
        Input and output (1-D, same length).
    dt : float
        Sample time in seconds.
    order : int or tuple of int, optional
        ``n`` (``na = nb = n``) or a pair ``(na, nb)``: poles, and numerator
        coefficients after the input delay.
    method : {"arx", "oe"}, optional
        ``"arx"``: the equation error ``A y - B u`` is minimised by linear least
        squares (fast; biased when the noise is at the output).
        ``"oe"``: the output error ``y - B/A u`` (simulated from rest) is
        minimised by ``scipy.optimize.least_squares``, started from the ARX fit
        (unbiased for output noise). ``options`` go to ``least_squares``.
    nk : int, optional
        Input delay in samples (``nk >= 1``: strictly proper, no algebraic loop).
    offset : bool, optional
        Fit a constant output offset (``predict`` adds it).
    validation : float or tuple, optional
        As in :func:`fit_pi`.
    train : array_like of bool, slice or list of slice, optional
        As in :func:`fit_pi`.
    warmup : int, optional
        Samples at the start left out of the cost.
    **options
        Passed to ``scipy.optimize.least_squares`` (``"oe"``).

    Returns
    -------
    Fit
        ``.model`` a :class:`hystcomp.DiscreteTF` (``num``/``den`` in powers of
        ``z^-1``, padded to a common length); ``predict`` adds the output offset
        ``info["output_offset"]``; ``info["num"]``/``info["den"]`` unpadded.

    Raises
    ------
    ParameterError
        An unknown ``method``, invalid orders or sample time, or a record too
        short for the model.
    """
    if not isinstance(method, str) or method not in ("arx", "oe"):
        raise ParameterError(f"method: expected 'arx' or 'oe', got {method!r}")
    dt = as_float("dt", dt)
    if dt <= 0:
        raise ParameterError(f"dt: expected a sample time > 0, got {dt}")
    na, nb = _orders(order)
    nk = as_int("nk", nk, minimum=0, maximum=1000)
    n_params = na + nb + int(offset)
    u_all, y_all = check_pair(u, y, minimum=max(n_params + na + nb + nk, 2 * n_params + 3))
    n_train, val, keep = resolve_train(train, validation, u_all.size)
    ut, yt = u_all[:n_train], y_all[:n_train]
    warmup = as_int("warmup", warmup, minimum=0, maximum=n_train - 1)
    start = max(na, nb + nk - 1, warmup)
    rows = cost_rows(keep, warmup, n_train)
    left = row_count(cost_rows(keep, start, n_train), n_train)
    if left < n_params + 1:
        raise ParameterError(
            f"u: {left} usable training samples, fewer than the {n_params + 1} this fit needs"
        )
    num, den, y_off = _arx(ut, yt, na, nb, nk, start, offset, keep)
    result, success, message = None, True, "linear least squares"
    if method == "oe":

        def resid(q):
            a, b = q[:na], q[na : na + nb]
            off = q[-1] if offset else 0.0
            tf = DiscreteTF(np.concatenate([np.zeros(nk), b]), np.concatenate([[1.0], a]), dt)
            try:
                out = tf.simulate(ut)
            except ParameterError:  # the search visits unstable G: a large residual
                return np.full(row_count(rows, ut.size), 1e6)
            return (out + off - yt)[rows]

        q0 = np.concatenate([den[1:], num[nk:], [y_off] if offset else []])
        opts = {"x_scale": "jac"}
        opts.update(options)
        result = least_squares(resid, q0, **opts)
        a, b = result.x[:na], result.x[na : na + nb]
        den = np.concatenate([[1.0], a])
        num = np.concatenate([np.zeros(nk), b])
        y_off = float(result.x[-1]) if offset else 0.0
        success, message = bool(result.success and result.status > 0), str(result.message)
    poles = np.roots(den)
    stable = bool((np.abs(poles) < 1).all()) if poles.size else True
    if not stable:
        success = False
        message = f"{message}; the fitted G(z) is unstable (max |pole| {np.abs(poles).max():.4g})"
    model = DiscreteTF(num, den, dt)
    info = {"num": num, "den": den, "dt": dt, "output_offset": y_off, "stable": stable}
    method = f"G(z) {method} (na={na}, nb={nb}, nk={nk})"
    fit = fit_from(
        method,
        model,
        result,
        success=success,
        message=message,
        warmup=warmup,
        info=info,
        _bias=y_off,
    )
    return finish(fit, u_all, y_all, n_train, warmup, val, keep=keep)
