"""The rate-dependent P-I fit: recordings at several scan rates, one model.

For fixed thresholds and a fixed rate law (``beta``, ``tau``) every play's
output is a fixed column (each play runs alone on the recorded input, in the
core), so the output is linear in ``k``, the weights and the offset: a bounded
linear least-squares problem (``k >= k_min``, ``w_j >= 0``), solved once per
rate law. The rate law is searched over ``tau`` and ``b`` in ``[0, 1]``, the
fraction of the inverse's bound (``beta = b (1 - c / 2) dt / c``, ``c = 1 -
exp(-dt / tau)``): a coarse grid, the sensor delay, then golden-section
refinement in ``log tau`` and in ``b``, each step one least-squares solve.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from .._errors import ParameterError
from .._validate import as_1d, as_dt, as_float, as_int
from ..models import RatePrandtlIshlinskii
from ._common import (
    Fit,
    bounded_lstsq,
    check_pair,
    cost_rows,
    errors,
    finish,
    fit_from,
    note_noise_floor,
    recording_pairs,
    resolve_train,
    resolve_warmup,
    rise_sign,
    row_count,
    shift,
    trained,
)

_GOLDEN = (math.sqrt(5.0) - 1.0) / 2.0


def _beta(b: float, tau: float, dt: float) -> float:
    """``beta`` at the fraction ``b`` in ``[0, 1]`` of the inverse's bound,
    ``beta c / dt <= 1 - c / 2`` (``c = 1 - exp(-dt / tau)``, 1 for ``tau = 0``),
    a rounding below it so that ``b = 1`` passes the check."""
    c = 1.0 if tau == 0.0 else -math.expm1(-dt / tau)
    return b * (1.0 - 0.5 * c) * dt / c * (1.0 - 1e-12)


class _Columns:
    """The regression of one search: the play input of every recording, the
    rows of the cost (after each recording's warm-up, strided) and the
    thresholds."""

    def __init__(self, fs, warmups, thresholds, dt, max_rows, keep=None):
        self.fs, self.thr, self.dt = fs, thresholds, dt
        # every recording the same share of the rows (up to its length): a slow
        # scan is long, and would otherwise outweigh the fast ones
        share = max(1, max_rows // len(fs))
        self.rows = []
        for f, w in zip(fs, warmups, strict=True):
            rows = cost_rows(keep, w, f.size)  # keep: the one recording's train= mask
            stride = max(1, -(-row_count(rows, f.size) // share))
            self.rows.append(cost_rows(keep, w, f.size, stride))
        self.f = np.concatenate([f[r] for f, r in zip(fs, self.rows, strict=True)])

    def plays(self, beta: float, tau: float) -> np.ndarray:
        """Columns ``p_j`` of every play at the cost's rows (each play alone, in
        the core: ``k f + p_j`` with ``k = 1``, less ``f``)."""
        cols = []
        for r in self.thr:
            one = RatePrandtlIshlinskii([float(r)], [1.0], 1.0, beta, tau, dt=self.dt)
            cols.append(
                np.concatenate(
                    [
                        (one.simulate(f) - f)[rows]
                        for f, rows in zip(self.fs, self.rows, strict=True)
                    ]
                )
            )
        return np.column_stack(cols)


def fit_rate_pi(
    u,
    y=None,
    dt: float | None = None,
    n: int = 12,
    *,
    thresholds=None,
    taus=None,
    delay="auto",
    max_delay: int = 3,
    warmup="auto",
    validation=None,
    train=None,
    k_min: float = 1e-3,
    max_rows: int = 8000,
    refine: int = 8,
) -> Fit:
    """Fit a :class:`~hystcomp.RatePrandtlIshlinskii` (plays whose thresholds
    grow with the input's rate) to recordings at one or several scan rates.

    ``y = offset + k f + sum_j w_j p_j``, ``f = g0 u + g1`` with ``g0 = +-1``
    (the output's sign) and ``g1`` centring the input range; the thresholds
    at rest are ``r_j = R j / n`` (``j = 0..n-1``, ``R`` half the input range),
    so the first play (threshold 0 at rest) lags the input by the rate law
    alone. For each rate law the weights are a bounded linear least-squares
    solve (``k >= k_min range(y) / range(u)``, ``w_j >= 0``); the rate law
    (``tau``, and ``beta = b (1 - c / 2) dt / c`` with ``b`` in ``[0, 1]``, so
    the model always has its stable exact inverse) is searched on a grid of
    ``taus`` and ``b`` in ``{0, 1/3, 2/3, 1}``, then the sensor delay near the
    grid's best, then refined by golden section (``refine`` steps in ``log
    tau``, then in ``b``).

    Parameters
    ----------
    u, y : array_like
        One recording (input in command units, output in output units, 1-D),
        or, with ``y=None``, ``u`` a list of ``(u, y)`` recordings (or of
        :class:`~hystcomp.io.Recording`) at several scan rates, each starting
        at rest: the cost pools them, each after its own warm-up.
    dt : float
        Sample time, seconds (every recording's).
    n : int, optional
        Number of plays, 1 to 64.
    thresholds : array_like, optional
        The thresholds at rest (units of ``f``), instead of the default.
    taus : array_like, optional
        The rate filter's time constants of the coarse grid, seconds (default
        ten, geometrically spaced from ``dt`` to ``1000 dt``).
    delay : int or "auto", optional
        The sensor delay in samples; ``"auto"`` tries 0 to ``max_delay`` (after
        the coarse grid, with the rate laws near its best: a delay and the rate
        law's lag trade against each other).
    max_delay : int, optional
        The largest delay ``"auto"`` tries, 0 to 100.
    warmup : int or "auto", optional
        Samples at the start of each recording left out of the cost (as in
        :func:`fit_pi`).
    validation : float or tuple, optional
        As in :func:`fit_pi`: a held-out fraction at the end of a single
        recording, or a separate recording ``(u, y)``, predicted from rest.
    train : array_like of bool, slice or list of slice, optional
        As in :func:`fit_pi` (one recording only).
    k_min : float, optional
        Lower bound of ``k``, relative to ``range(y) / range(u)`` (the inverse
        needs ``k > 0``).
    max_rows : int, optional
        The least squares use every m-th row, at most ``max_rows`` in all (the
        plays run over every sample: the rate needs consecutive samples).
    refine : int, optional
        Golden-section steps per refined parameter, 0 to 40.

    Returns
    -------
    Fit
        ``.model`` the :class:`~hystcomp.RatePrandtlIshlinskii` (its offset
        inside, so it is complete and its ``inverse()`` is the compensator);
        ``.info["beta"]``, ``info["tau"]``, ``info["b"]``,
        ``info["searched"]`` (each rate law tried and its cost) and
        ``info["recordings"]``.

    Raises
    ------
    ParameterError
        A missing or bad ``dt``, bad recordings or options, or too few
        samples.
    """
    if dt is None:
        raise ParameterError("dt: the rate-dependent P-I fit needs the sample time (seconds)")
    dt = as_dt("dt", dt)
    n = as_int("n", n, minimum=1, maximum=64)
    k_min = as_float("k_min", k_min)
    max_rows = as_int("max_rows", max_rows, minimum=100)
    refine = as_int("refine", refine, minimum=0, maximum=40)
    max_delay = as_int("max_delay", max_delay, minimum=0, maximum=100)
    if not (isinstance(delay, str) and delay == "auto"):
        delay = as_int("delay", delay, minimum=0, maximum=100)
    t = _training(u, y, dt, validation, train, warmup)
    u_cat = np.concatenate([a for a, _ in t.pairs])
    y_cat = np.concatenate([b for _, b in t.pairs])
    u_fit, y_fit = (
        (u_cat, y_cat) if len(t.pairs) > 1 else (trained(u_cat, t.keep), trained(y_cat, t.keep))
    )
    for name, x in (("u", u_fit), ("y", y_fit)):
        if np.ptp(x) == 0:
            raise ParameterError(f"{name}: constant over the training samples")
    g0 = rise_sign(u_fit, y_fit)
    g1 = -g0 * 0.5 * (u_cat.max() + u_cat.min())
    half = 0.5 * float(np.ptp(u_cat))
    thr = half * np.arange(n) / n if thresholds is None else as_1d("thresholds", thresholds)
    tau_grid = np.geomspace(dt, 1000.0 * dt, 10) if taus is None else as_1d("taus", taus)
    if np.any(tau_grid <= 0):
        raise ParameterError("taus: expected time constants > 0 (seconds)")
    k_lo = k_min * float(np.ptp(y_fit)) / float(np.ptp(u_cat))
    lower = np.concatenate([[k_lo], np.zeros(thr.size), [-np.inf]])
    search = _Search(t, (g0, g1), thr, dt, max_rows, lower)
    tau, b, d = search.run(tau_grid, delay, max_delay, refine)
    _, x, res = search.searched[(tau, b, d)]
    beta = _beta(b, tau, dt)
    model = RatePrandtlIshlinskii(
        thr,
        np.maximum(x[1 : 1 + thr.size], 0.0),
        max(float(x[0]), k_lo),
        beta,
        tau,
        dt=dt,
        g0=g0,
        g1=g1,
        offset=float(x[-1]),
    )
    info = {
        "beta": beta,
        "tau": tau,
        "b": b,
        "searched": [(tt, q, dd, c[0]) for (tt, q, dd), c in search.searched.items()],
        "recordings": len(t.pairs),
    }
    method = f"rate-dependent P-I (n={thr.size})"
    start = max(t.warmups[0], d)
    fit = fit_from(method, model, res, delay=d, warmup=start, info=info)
    if len(t.pairs) == 1:
        return finish(fit, t.u_all, t.y_all, t.n_train, start, t.val, keep=t.keep)
    return _finish_pooled(fit, t.pairs, [max(w, d) for w in t.warmups], t.val)


@dataclass
class _Training:
    """The training recordings of a fit: ``pairs`` (the training part of one
    recording, or every recording), each one's warm-up, and for one recording
    the whole record, its split and its ``train=`` mask."""

    pairs: list
    warmups: list
    u_all: np.ndarray | None
    y_all: np.ndarray | None
    n_train: int
    val: object
    keep: np.ndarray | None


def _training(u, y, dt, validation, train, warmup) -> _Training:
    """The checked recordings and split of :func:`fit_rate_pi`."""
    pairs = [check_pair(u, y, minimum=8)] if y is not None else recording_pairs(u, dt)[0]
    if len(pairs) > 1 and validation is not None and not isinstance(validation, tuple | list):
        raise ParameterError(
            "validation: with several recordings, give a separate recording (u, y)"
        )
    if len(pairs) > 1 and train is not None:
        raise ParameterError(
            "train: with several recordings, each is a training recording; give train=None"
        )
    n_train, val, keep = resolve_train(train, validation, pairs[0][0].size)
    u_all = y_all = None
    if len(pairs) == 1:
        u_all, y_all = pairs[0]
        pairs = [(u_all[:n_train], y_all[:n_train])]
    warmups = [resolve_warmup(warmup, a) for a, _ in pairs]
    return _Training(pairs, warmups, u_all, y_all, n_train, val, keep)


class _Search:
    """The search over the rate law (``tau``, ``b``) and the sensor delay: each
    point one bounded linear least-squares solve of the weights, cached."""

    def __init__(self, t: _Training, g, thr, dt, max_rows, lower):
        self.t, self.g, self.thr, self.dt, self.max_rows, self.lower = (
            t,
            g,
            thr,
            dt,
            max_rows,
            lower,
        )
        self.shifted: dict[int, _Columns] = {}
        self.target: dict[int, np.ndarray] = {}
        self.searched: dict[tuple[float, float, int], tuple[float, np.ndarray, object]] = {}
        if self.columns(0).f.size < thr.size + 3:
            raise ParameterError(
                f"u: {self.columns(0).f.size} samples after the warm-up, fewer than the "
                f"{thr.size + 3} this fit needs"
            )

    def columns(self, d: int) -> _Columns:
        """The regression's columns at the delay ``d``."""
        if d not in self.shifted:
            g0, g1 = self.g
            fs = [g0 * shift(a, d) + g1 for a, _ in self.t.pairs]
            warm = [max(w, d) for w in self.t.warmups]
            self.shifted[d] = _Columns(fs, warm, self.thr, self.dt, self.max_rows, self.t.keep)
        return self.shifted[d]

    def cost(self, tau: float, b: float, d: int) -> float:
        """The mean squared residual at the rate law ``(tau, b)`` and delay ``d``."""
        key = (float(tau), float(b), d)
        if key not in self.searched:
            cols = self.columns(d)
            if d not in self.target:
                self.target[d] = np.concatenate(
                    [yy[r] for (_, yy), r in zip(self.t.pairs, cols.rows, strict=True)]
                )
            beta = _beta(b, tau, self.dt)
            M = np.column_stack([cols.f, cols.plays(beta, tau), np.ones(cols.f.size)])
            x, res, cost2 = _bounded_normal(M, self.target[d], self.lower)
            self.searched[key] = (cost2 / M.shape[0], x, res)
        return self.searched[key][0]

    def best(self) -> tuple[float, float, int]:
        return min(self.searched, key=lambda key: self.searched[key][0])

    def run(self, tau_grid, delay, max_delay: int, refine: int) -> tuple[float, float, int]:
        """The grid, then the delay near its best, then golden-section refinement:
        the best ``(tau, b, delay)``."""
        cost = self.cost
        d0 = 0 if delay == "auto" else delay
        for t in tau_grid:
            for b in (1.0 / 3.0, 2.0 / 3.0, 1.0):
                cost(t, b, d0)
        cost(float(tau_grid[0]), 0.0, d0)  # the rate-independent P-I (tau has no effect)
        tau, b, d = self.best()
        if delay == "auto":  # a sensor delay trades against the rate law's lag: both moved
            i = int(np.argmin(np.abs(tau_grid - tau)))
            for dd in range(1, max_delay + 1):
                for t in tau_grid[max(i - 2, 0) : i + 1]:
                    cost(t, b, dd)
            tau, b, d = self.best()
        if b > 0.0 and refine:
            i = int(np.argmin(np.abs(np.log(tau_grid / tau))))
            lo = math.log(tau_grid[max(i - 1, 0)])
            hi = math.log(tau_grid[min(i + 1, tau_grid.size - 1)])
            tau = math.exp(_golden(lambda s: cost(math.exp(s), b, d), lo, hi, refine))
            span = (max(b - 1.0 / 3.0, 0.0), min(b + 1.0 / 3.0, 1.0))
            _golden(lambda q: cost(tau, q, d), *span, refine)
        return self.best()


def _bounded_normal(M: np.ndarray, b: np.ndarray, lower: np.ndarray):
    """``(x, result, cost)``: ``min |M x - b|^2`` subject to ``x >= lower``, on the
    normal equations of ``M`` with unit-norm columns (a square system of its
    column count; a ridge of 1e-12 keeps the factor when two columns coincide,
    as the first play and the linear term do at rest), ``cost`` the squared
    residual. The products are summed in numpy's own loops (``einsum``), which
    a tall, narrow matrix does not hand to threaded BLAS."""
    norms = np.sqrt(np.einsum("ij,ij->j", M, M))
    norms[norms == 0] = 1.0
    G = np.einsum("ij,ik->jk", M, M) / np.outer(norms, norms)
    g = np.einsum("ij,i->j", M, b) / norms
    R = np.linalg.cholesky(G + 1e-12 * np.eye(G.shape[0])).T
    xs, res = bounded_lstsq(R, np.linalg.solve(R.T, g), lower * norms)
    cost = float(xs @ G @ xs - 2.0 * xs @ g + b @ b)
    return xs / norms, res, max(cost, 0.0)


def _golden(f, lo: float, hi: float, steps: int) -> float:
    """The point of the least ``f`` found by ``steps`` golden-section steps on
    ``[lo, hi]`` (its ends' values not needed)."""
    a, b = lo, hi
    c, d = b - _GOLDEN * (b - a), a + _GOLDEN * (b - a)
    fc, fd = f(c), f(d)
    for _ in range(steps):
        if fc <= fd:
            b, d, fd = d, c, fc
            c = b - _GOLDEN * (b - a)
            fc = f(c)
        else:
            a, c, fc = c, d, fd
            d = a + _GOLDEN * (b - a)
            fd = f(d)
    return c if fc <= fd else d


def _finish_pooled(fit: Fit, pairs, warmups, val) -> Fit:
    """The errors of a fit to several recordings: each predicted from rest, the
    rows after its warm-up pooled; a validation recording likewise."""
    pred = np.concatenate([fit.predict(a)[w:] for (a, _), w in zip(pairs, warmups, strict=True)])
    meas = np.concatenate([b[w:] for (_, b), w in zip(pairs, warmups, strict=True)])
    fit.e_max, fit.e_rms = errors(pred, meas)
    fit.n_train = int(sum(a.size for a, _ in pairs))
    inputs = np.concatenate([a[w:] for (a, _), w in zip(pairs, warmups, strict=True)])
    fit._data, fit._rows = (inputs, meas, 0), slice(None)
    note_noise_floor(fit, inputs, meas, pred, slice(None))
    if val is not None:
        uv, yv = check_pair(val[1][0], val[1][1], minimum=3, names=("u_val", "y_val"))
        w = resolve_warmup("auto", uv)
        fit.val_e_max, fit.val_e_rms = errors(fit.predict(uv)[w:], yv[w:])
        fit.info["validation_samples"] = int(uv.size - w)
        fit.info["validation_warmup"] = int(w)
    return fit
