"""Fits of the differential hysteresis models: Bouc-Wen (piezo form) and the
generalized Duhem model (Coleman-Hodgdon class).

Both are fitted by nonlinear least squares (``scipy.optimize.least_squares``)
from several starts, each start given by a regression that is linear in some of
the parameters once the others are fixed; every model evaluation is a core
simulation (``BoucWen.simulate``, ``Duhem.simulate``). The fits work in
normalised units (input divided by its largest magnitude, output centred,
scaled to about [-1, 1] and made increasing) and convert the result exactly to
recorded units (both models are homogeneous under these scalings).
"""

from __future__ import annotations

import numpy as np
from scipy.optimize import least_squares

from .._errors import ParameterError
from .._validate import as_int
from ..models import BoucWen, Duhem
from ._common import Fit, fit_from, rise_sign, shift
from ._pi import _Problem, _scan_delay

# The bounds of the normalised parameters (input and output of size ~1).
_BIG = 1e3
_SMALL = 1e-4


class _Normalised:
    """The training record in normalised units: ``x = u / a`` (so ``u = 0``,
    where both models start, stays 0) and ``z = (s y - c) / b``."""

    def __init__(self, p: _Problem):
        self.p = p
        self.a = float(np.max(np.abs(p.u_all)))
        self.s = rise_sign(p.u_fit, p.y_fit)
        yf = self.s * p.y_fit
        self.c = 0.5 * float(yf.max() + yf.min())
        self.b = 0.5 * float(np.ptp(yf))
        self.z = (self.s * p.y - self.c) / self.b

    def x(self, delay: int) -> np.ndarray:
        return shift(self.p.u, delay) / self.a

    def rows(self, delay: int, max_rows: int) -> np.ndarray:
        r = np.arange(self.p.n_train)[self.p.rows(delay)]
        return r[:: max(1, -(-r.size // max_rows))]

    def training(self, delay: int, max_rows: int):
        """``(x, z, rows)``: the input at ``delay``, the training part of the
        output and the rows of the cost."""
        return self.x(delay), self.z[: self.p.n_train], self.rows(delay, max_rows)


def _multistart(resid, starts, lo, hi, options):
    """``least_squares`` from every start (clipped into the bounds); the best
    result and every start's final cost."""
    opts = {"x_scale": "jac", "max_nfev": 400, **options}
    best, costs = None, []
    for q0 in starts:
        q0 = np.clip(np.asarray(q0, float), lo + 1e-12, hi - 1e-12)
        r = least_squares(resid, q0, bounds=(lo, hi), **opts)
        costs.append(float(2 * r.cost))
        if best is None or r.cost < best.cost:
            best = r
    return best, costs


def _starts_option(starts, maximum: int):
    """``starts`` as ``(count, given)``: a count of regression starts (1 to
    ``maximum``), or a list of parameter vectors to start from (a warm start:
    ``Fit.result.x`` of an earlier fit of the same family), ``count`` 0."""
    if isinstance(starts, list | tuple):
        if not starts:
            raise ParameterError("starts: expected a count or a non-empty list of start vectors")
        return 0, [np.asarray(q, float) for q in starts]
    return as_int("starts", starts, minimum=1, maximum=maximum), None


def _scan(p: _Problem, max_rows: int):
    """``(delay, costs)``: the given delay, or the one of 0..max_delay at which
    the free P-I (a linear fit, cheap at every delay) costs least: the delay is
    the sensor's, whatever family describes the loops."""
    if p.delay is not None:
        return p.delay, None
    return _scan_delay(p, 8, offset=True, detrend=None, k_min=1e-3, max_rows=max_rows)


def _prepare(u, y, n_params, invertible, max_rows, validation, warmup, delay, max_delay, train):
    """The checked options and the normalised training record of a fit."""
    if not isinstance(invertible, bool):
        raise ParameterError(f"invertible: expected True or False, got {invertible!r}")
    max_rows = as_int("max_rows", max_rows, minimum=100)
    p = _Problem(u, y, n_params, validation, warmup, delay, max_delay, train)
    return p, _Normalised(p), max_rows


def _finished(method, model, p, d, res, info, delay_costs, gain, bias=0.0) -> Fit:
    """The :class:`Fit` of ``model``, its errors filled in."""
    if delay_costs is not None:
        info["delay_costs"] = delay_costs
    fit = fit_from(method, model, res, delay=d, warmup=p.warmup, info=info, _gain=gain, _bias=bias)
    return p.finish(fit, d)


# ------------------------------------------------------------------ Bouc-Wen


def _bw_slope_factor(beta, sigma):
    return np.maximum(1.0, 2.0 * beta / sigma)


def _steps(rows, keep):
    """The rows ``i`` whose step from ``i - 1`` the start regressions use: both
    samples in the record and, with ``keep``, both training samples."""
    i = rows[1:] if rows[0] > 0 else rows[2:]
    return i if keep is None else i[keep[i - 1]]


def _bw_regression(x, z, rows, d, keep=None):
    """``(A, beta, gamma, C, cost)`` given the piezo gain ``d``: ``h = d x - z +
    C`` centred (its loop is symmetric about 0), then ``dh = A dx - beta |dx| h
    - gamma dx |h|`` by linear least squares, ``h`` at the midpoints."""
    h = d * x - z
    C = -0.5 * float(h[rows].max() + h[rows].min())
    h = h + C
    i = _steps(rows, keep)
    dx = x[i] - x[i - 1]
    hm = 0.5 * (h[i] + h[i - 1])
    M = np.column_stack([dx, -np.abs(dx) * hm, -dx * np.abs(hm)])
    dh = h[i] - h[i - 1]
    coef, *_ = np.linalg.lstsq(M, dh, rcond=None)
    e = M @ coef - dh
    return float(coef[0]), float(coef[1]), float(coef[2]), C, float(e @ e)


def _bw_starts(x, z, rows, n, invertible, keep=None):
    """The ``n`` best starts of the regression over a grid of piezo gains."""
    slope = float(np.ptp(z[rows]) / max(np.ptp(x[rows]), 1e-300))
    cands = []
    for k in (1.05, 1.2, 1.5, 2.0, 3.0, 5.0, 8.0):
        A, beta, gamma, C, cost = _bw_regression(x, z, rows, k * slope, keep)
        A = max(A, _SMALL)
        beta = max(beta, 0.0)
        sigma = max(beta + gamma, _SMALL)
        d = k * slope
        if invertible:
            q = [A, beta, sigma, max(d - A * _bw_slope_factor(beta, sigma), _SMALL), C]
        else:
            q = [d, A, beta, sigma, C]
        cands.append((cost, q))
    cands.sort(key=lambda t: t[0])
    return [q for _, q in cands[:n]]


def _bw_unpack(q, invertible):
    if invertible:
        A, beta, sigma, delta, C = q
        d = A * _bw_slope_factor(beta, sigma) + delta
    else:
        d, A, beta, sigma, C = q
    return float(d), float(A), float(beta), float(sigma - beta), float(C)


def _bw_bounds(invertible):
    if invertible:  # A, beta, sigma = beta + gamma, delta = d - A max(1, ...), C
        lo = np.array([_SMALL, 0.0, _SMALL, _SMALL, -10.0])
        hi = np.array([_BIG, _BIG, _BIG, _BIG, 10.0])
    else:  # d, A, beta, sigma, C
        lo = np.array([-_BIG, _SMALL, 0.0, _SMALL, -10.0])
        hi = np.array([_BIG, _BIG, _BIG, _BIG, 10.0])
    return lo, hi


def _bw_fit_at(nz: _Normalised, delay, starts, invertible, max_rows, options):
    x, z, rows = nz.training(delay, max_rows)
    n_starts, given = starts

    def resid(q):
        d, A, beta, gamma, C = _bw_unpack(q, invertible)
        return BoucWen(d, A, beta, gamma).simulate(x)[rows] + C - z[rows]

    lo, hi = _bw_bounds(invertible)
    if given is None:
        given = _bw_starts(x, z, rows, n_starts, invertible, nz.p.keep)
    return _multistart(resid, given, lo, hi, options)


def fit_bouc_wen(
    u,
    y,
    *,
    invertible: bool = True,
    delay="auto",
    max_delay: int = 5,
    warmup="auto",
    validation=None,
    train=None,
    starts: int = 3,
    max_rows: int = 20000,
    **options,
) -> Fit:
    """Fit the piezo Bouc-Wen model ``y = s (d u - h) + c``,
    ``dh = A du - beta |du| h - gamma du |h|``, to a recording.

    The starts come from the regression that is linear in ``(A, beta, gamma)``
    once ``h`` is known: for each piezo gain ``d`` of a grid (1.05 to 8 times
    the record's mean slope), ``h = d u - y`` centred on zero and ``dh`` regressed
    on ``du``, ``|du| h`` and ``du |h|``; the ``starts`` best of them are refined
    by ``scipy.optimize.least_squares`` on the simulated output (every
    evaluation a core simulation), and the best result kept. The model starts
    at ``h = 0``; the warm-up leaves the samples before the input has visited
    both extremes out of the cost.

    Parameters
    ----------
    u, y : array_like
        Recorded input (command units) and output (output units); 1-D, same
        length, finite.
    invertible : bool, optional
        Keep ``d > A max(1, 2 beta / (beta + gamma))``, so that ``y`` is strictly
        increasing along every path and the fitted model has an exact
        inverse (the fit parametrises ``d`` as that bound plus a margin > 0).
    delay : int or "auto", optional
        Sensor delay in samples, or ``"auto"``: the delay in ``0..max_delay``
        at which the free P-I (a linear fit) costs least (the delay is the
        sensor's, whatever family describes the loops).
    max_delay : int, optional
        The largest delay ``"auto"`` tries, in samples.
    warmup : int or "auto", optional
        Samples at the start left out of the cost, or ``"auto"`` (as in
        :func:`fit_pi`).
    validation : float or tuple, optional
        ``None``, a held-out fraction at the end of the record, or a separate
        record ``(u_val, y_val)``, as in :func:`fit_pi`.
    train : array_like of bool, slice or list of slice, optional
        As in :func:`fit_pi`.
    starts : int or list of array_like, optional
        How many regression starts the nonlinear least squares refines (1 to 50),
        or the parameter vectors to start from (an earlier fit's
        ``result.x``: a warm start).
    max_rows : int, optional
        The cost uses every m-th sample after the warm-up, at most ``max_rows``
        of them (the model is still simulated over every sample).
    **options
        Passed to ``scipy.optimize.least_squares``.

    Returns
    -------
    Fit
        ``.model`` a :class:`~hystcomp.BoucWen` (``d u - h``, recorded input
        units, output units times the sign ``s``); the fit's predictions add
        the sign and offset, ``info["output_gain"]`` (``s``) and
        ``info["output_offset"]`` (``c``); ``info["start_costs"]``, and
        ``info["delay_costs"]`` for an estimated delay.

    Raises
    ------
    ParameterError
        An invalid option, or a record too short for the fit after the warm-up
        and the validation.
    """
    starts = _starts_option(starts, 50)
    p, nz, max_rows = _prepare(
        u, y, 5, invertible, max_rows, validation, warmup, delay, max_delay, train
    )
    d, delay_costs = _scan(p, max_rows)
    res, costs = _bw_fit_at(nz, d, starts, invertible, max_rows, options)
    dn, A, beta, gamma, C = _bw_unpack(res.x, invertible)
    a, b = nz.a, nz.b
    model = BoucWen(b * dn / a, b * A / a, beta / a, gamma / a)
    offset = nz.s * (nz.c + b * C)
    info = {
        "output_gain": nz.s,
        "output_offset": offset,
        "start_costs": costs,
        "params": {"d": model.d, "A": model.A, "beta": model.beta, "gamma": model.gamma},
    }
    method = "Bouc-Wen" + (" (invertible)" if invertible else "")
    return _finished(method, model, p, d, res, info, delay_costs, nz.s, offset)


# --------------------------------------------------------------------- Duhem


def _duhem_regression(x, z, rows, nf, ng, keep=None):
    """Starting ``(alpha, F, G)`` from ``dz = alpha |dx| F(x) - alpha |dx| z +
    G(x) dx``: linear in ``alpha``, ``alpha F_k`` and ``G_k`` (midpoints)."""
    i = _steps(rows, keep)
    dx = x[i] - x[i - 1]
    xm = 0.5 * (x[i] + x[i - 1])
    zm = 0.5 * (z[i] + z[i - 1])
    ad = np.abs(dx)
    cols = [-ad * zm] + [ad * xm**k for k in range(nf)] + [dx * xm**k for k in range(ng)]
    M = np.column_stack(cols)
    coef, *_ = np.linalg.lstsq(M, z[i] - z[i - 1], rcond=None)
    alpha = max(float(coef[0]), 0.1)
    F = coef[1 : 1 + nf] / alpha
    G = coef[1 + nf :]
    return alpha, F, G


def _duhem_classical_pack(alpha, F, G, invertible):
    """The classical form's vector ``(alpha, a0, a1, e)``, ``b = a1 / 2 + e``
    when invertible (``a1 > 0``, ``e > 0``), else ``(alpha, a0, a1, b)``."""
    a0, a1 = float(F[0]), float(F[1])
    b = float(G[0])
    if invertible:
        a1 = max(a1, _SMALL)
        return [alpha, a0, a1, max(b - a1 / 2, _SMALL)]
    return [alpha, a0, a1, b]


def _duhem_unpack(q, nf, ng, invertible):
    """``(alpha, F, G)`` of a parameter vector."""
    alpha = float(q[0])
    if nf == 2 and ng == 1 and invertible:
        a0, a1, e = q[1:]
        return alpha, np.array([a0, a1]), np.array([a1 / 2 + e])
    return alpha, np.asarray(q[1 : 1 + nf], float), np.asarray(q[1 + nf :], float)


def _duhem_fit_at(nz: _Normalised, delay, nf, ng, starts, invertible, max_rows, options):
    x, z, rows = nz.training(delay, max_rows)
    n_starts, given = starts
    classical = nf == 2 and ng == 1
    lo_x, hi_x = min(0.0, float(x.min())), max(0.0, float(x.max()))
    grid = np.linspace(lo_x, hi_x, 64)

    def build(q):
        alpha, F, G = _duhem_unpack(q, nf, ng, invertible)
        return Duhem(alpha, F, G, initial=F[0])

    def resid(q):
        e = build(q).simulate(x)[rows] - z[rows]
        if invertible and not classical:
            # penalty: min g - max |g - f'| > 0 on the input range (the core checks it
            # again on the result)
            _, F, G = _duhem_unpack(q, nf, ng, invertible)
            gv = np.polynomial.polynomial.polyval(grid, G)
            dfv = np.polynomial.polynomial.polyval(grid, np.polynomial.polynomial.polyder(F))
            gap = gv.min() - np.abs(gv - dfv).max()
            e = np.append(e, 10.0 * np.sqrt(rows.size) * max(0.0, 0.02 - gap))
        return e

    if given is None:
        alpha0, F0, G0 = _duhem_regression(x, z, rows, nf, ng, nz.p.keep)
        given = []
        for scale in (1.0, 0.3, 3.0, 0.1, 10.0)[:n_starts]:
            if classical:
                q = _duhem_classical_pack(alpha0 * scale, F0, G0, invertible)
            else:
                q = [alpha0 * scale, *F0, *G0]
            given.append(q)
    n = len(given[0])
    lo = np.full(n, -_BIG)
    hi = np.full(n, _BIG)
    lo[0] = _SMALL
    if classical and invertible:
        lo[2] = lo[3] = _SMALL
    return _multistart(resid, given, lo, hi, options), build


def fit_duhem(
    u,
    y,
    *,
    f_degree: int = 1,
    g_degree: int = 0,
    invertible: bool = True,
    delay="auto",
    max_delay: int = 5,
    warmup="auto",
    validation=None,
    train=None,
    starts: int = 3,
    max_rows: int = 20000,
    **options,
) -> Fit:
    """Fit the generalized Duhem model ``dy = alpha |du| (f(u) - y) + g(u) du``
    (polynomial ``f`` and ``g``; by default the classical Coleman-Hodgdon form
    ``f = a0 + a1 u``, ``g = b``) to a recording.

    The starts come from the regression that is linear in ``alpha``, ``alpha f``
    and ``g``: ``dy = alpha |du| f(u) - alpha |du| y + g(u) du`` on the recorded
    increments (midpoint values); ``scipy.optimize.least_squares`` refines them
    on the simulated output from ``starts`` scalings of ``alpha``, and the best
    result is kept. ``f``'s constant term carries the output offset, and the
    model starts on ``y = f(0)``.

    Parameters
    ----------
    u, y : array_like
        Recorded input (command units) and output (output units); 1-D, same
        length, finite.
    f_degree : int, optional
        Degree of ``f``, 1 to 5.
    g_degree : int, optional
        Degree of ``g``, 0 to 5. Other than ``(1, 0)`` the model gets
        ``u_range``: the recorded input range (and 0), widened by 5 %.
    invertible : bool, optional
        Keep ``y`` strictly increasing along every path so that the fitted
        model has an exact inverse: for the classical form ``a1 > 0`` and ``b >
        a1 / 2`` (parametrised so); otherwise a penalty keeps ``min g - max |g -
        f'|`` above 2 % of the output's slope on the input range.
    delay : int or "auto", optional
        Sensor delay in samples, or ``"auto"`` (as in :func:`fit_bouc_wen`).
    max_delay : int, optional
        The largest delay ``"auto"`` tries, in samples.
    warmup : int or "auto", optional
        Samples at the start left out of the cost, or ``"auto"`` (as in
        :func:`fit_pi`).
    validation : float or tuple, optional
        ``None``, a held-out fraction, or a separate record ``(u_val, y_val)``.
    train : array_like of bool, slice or list of slice, optional
        As in :func:`fit_pi`.
    starts : int or list of array_like, optional
        How many starts (scalings 1, 0.3, 3, 0.1, 10 of the regression's
        ``alpha``) the nonlinear least squares refines, 1 to 5, or the vectors
        to start from (as in :func:`fit_bouc_wen`).
    max_rows : int, optional
        The cost uses at most ``max_rows`` samples after the warm-up.
    **options
        Passed to ``scipy.optimize.least_squares``.

    Returns
    -------
    Fit
        ``.model`` a :class:`~hystcomp.Duhem` in recorded input units and the
        output units times the sign ``s`` (``info["output_gain"]``; the
        predictions multiply by it); ``info["start_costs"]``, and
        ``info["delay_costs"]`` for an estimated delay.

    Raises
    ------
    ParameterError
        An invalid option, or a record too short for the fit after the warm-up
        and the validation.
    """
    nf = as_int("f_degree", f_degree, minimum=1, maximum=5) + 1
    ng = as_int("g_degree", g_degree, minimum=0, maximum=5) + 1
    starts = _starts_option(starts, 5)
    p, nz, max_rows = _prepare(
        u, y, nf + ng + 1, invertible, max_rows, validation, warmup, delay, max_delay, train
    )
    d, delay_costs = _scan(p, max_rows)
    (res, costs), _ = _duhem_fit_at(nz, d, nf, ng, starts, invertible, max_rows, options)
    alpha, F, G = _duhem_unpack(res.x, nf, ng, invertible)
    # back to recorded units: u = a x, s y = c + b z
    a, b = nz.a, nz.b
    f = b * F / a ** np.arange(nf)
    f[0] += nz.c
    g = (b / a) * G / a ** np.arange(ng)
    u_range = None
    if (nf, ng) != (2, 1):
        lo, hi = float(p.u_all.min()), float(p.u_all.max())
        margin = 0.05 * (hi - lo)
        u_range = (min(0.0, lo - margin), max(0.0, hi + margin))
    model = Duhem(alpha / a, f, g, initial=float(f[0]), u_range=u_range)
    info = {"output_gain": nz.s, "start_costs": costs}
    form = "classical" if (nf, ng) == (2, 1) else f"f degree {nf - 1}, g degree {ng - 1}"
    method = f"Duhem {form}" + (" (invertible)" if invertible else "")
    return _finished(method, model, p, d, res, info, delay_costs, nz.s)
