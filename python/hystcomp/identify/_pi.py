"""Prandtl-Ishlinskii and inverse-play fits (Shan & Leang sections IV-B and IV-C).

Every model evaluation runs in the Rust core: the regression columns of the
free form are play outputs (``Play(r).simulate``); the exponential P-I's
least-squares problem comes reduced from one pass of the core
(``exponential_pi_reduced``: forward-mode derivatives through the plays,
rotated into a triangle row by row), and
the inverse-play's residual simulates an ``InversePlay`` per call.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from scipy.optimize import least_squares

from .. import _core
from .._errors import ParameterError
from .._validate import as_1d, as_float, as_int
from ..models import InversePlay, Play, PrandtlIshlinskii
from ._common import (
    Fit,
    bounded_lstsq,
    check_pair,
    cost_rows,
    errors,
    finish,
    fit_from,
    held_rows,
    resolve_train,
    resolve_warmup,
    rise_sign,
    row_count,
    shift,
    trained,
)

_FORMS = ("exponential", "free")

_JACOBIANS = ("core", "differences")
_SEARCHES = ("centre", "lam")


@dataclass(frozen=True)
class _Search:
    """How the exponential fits search (``fit_pi``'s ``jacobian`` and ``search``).

    ``reduced``: the P-I fit takes its least-squares problem reduced from the
    core in one pass (``False``: full rows and finite-difference Jacobians, the
    inverse-play's path). ``centred``: the search runs over the weight at the
    thresholds' centre, ``W = lam exp(-delta rho (n + 1) / 2)``, in place of
    ``lam``. The weights are then ``w_j = W exp(-delta rho (j - (n + 1) / 2))
    rho``: a change of ``delta`` tilts them about the centre instead of also
    scaling them all, which straightens the long curved valley of the cost
    along ``(lam, delta)``, so the trust region crosses it in fewer steps.
    """

    reduced: bool = True
    centred: bool = True


def _search_of(jacobian, search) -> _Search:
    """The :class:`_Search` of ``fit_pi``'s ``jacobian`` and ``search`` options."""
    if not isinstance(jacobian, str) or jacobian not in _JACOBIANS:
        raise ParameterError(f"jacobian: expected one of {_JACOBIANS}, got {jacobian!r}")
    if not isinstance(search, str) or search not in _SEARCHES:
        raise ParameterError(f"search: expected one of {_SEARCHES}, got {search!r}")
    return _Search(reduced=jacobian == "core", centred=search == "centre")


def _lam_of(w, delta, rho, centre):
    """``lam`` of the centre weight ``w`` (inf where it overflows, which the
    model refuses)."""
    e = delta * rho * centre
    return w * np.exp(e) if e < 700.0 else (np.inf if w else 0.0)


def _centred_jacobian(J, i, lam, delta, rho, centre):
    """The Jacobian ``J`` (columns ``i, i + 1, i + 2``: ``lam``, ``delta``,
    ``rho``) with respect to ``(W, delta, rho)`` instead, by the chain rule
    through ``lam = W exp(delta rho centre)``."""
    J = np.array(J, dtype=float)
    d_lam = J[:, i].copy()
    J[:, i] = d_lam * np.exp(delta * rho * centre)
    J[:, i + 1] += d_lam * (lam * rho * centre)
    J[:, i + 2] += d_lam * (lam * delta * centre)
    return J


def _check_options(n, form, detrend):
    n = as_int("n", n, minimum=1, maximum=512)
    if not isinstance(form, str) or form not in _FORMS:
        raise ParameterError(f"form: expected one of {_FORMS}, got {form!r}")
    if not (detrend is None or (isinstance(detrend, str) and detrend == "linear")):
        raise ParameterError(f"detrend: expected None or 'linear', got {detrend!r}")
    return n


def _plays(f: np.ndarray, thresholds: np.ndarray, rows=slice(None)) -> np.ndarray:
    """Columns ``P_r[f]`` for every threshold, each play from zero (Rust core),
    at the ``rows`` (every play still runs over every sample)."""
    return np.column_stack([Play(float(r)).simulate(f)[rows] for r in thresholds])


def _default_thresholds(n: int, half_range: float) -> np.ndarray:
    """``n`` thresholds spread evenly over the play-input half range:
    ``r_j = R (j - 1/2) / n``, j = 1..n."""
    return half_range * (np.arange(1, n + 1) - 0.5) / n


class _Problem:
    """The training data of one fit, prepared once."""

    def __init__(self, u, y, n_params, validation, warmup, delay, max_delay, train=None):
        self.u_all, self.y_all = check_pair(u, y, minimum=n_params + 3)
        self.n_train, self.val, self.keep = resolve_train(train, validation, self.u_all.size)
        if self.n_train < n_params + 3:
            raise ParameterError(
                f"validation: leaves {self.n_train} training samples, fewer than the "
                f"{n_params + 3} this fit needs"
            )
        self.u = self.u_all[: self.n_train]
        self.y = self.y_all[: self.n_train]
        for name, x in (("u", self.u_fit), ("y", self.y_fit)):
            if np.ptp(x) == 0:
                raise ParameterError(f"{name}: constant over the training samples")
        self.warmup = resolve_warmup(warmup, self.u)
        self.max_delay = as_int("max_delay", max_delay, minimum=0, maximum=1000)
        if delay == "auto":
            self.delay = None
        else:
            self.delay = as_int("delay", delay, minimum=0, maximum=self.u.size // 2)
        left = row_count(self.rows(self.max_delay), self.n_train)
        if left < n_params + 3:
            raise ParameterError(
                f"warmup: leaves {left} training samples after the warm-up, "
                f"fewer than the {n_params + 3} this fit needs"
            )

    @property
    def y_fit(self) -> np.ndarray:
        """The training part's output at the samples the cost may keep
        (:func:`~hystcomp.identify._common.trained`)."""
        return trained(self.y, self.keep)

    @property
    def u_fit(self) -> np.ndarray:
        """The training part's input at the same samples as :attr:`y_fit`."""
        return trained(self.u, self.keep)

    def start(self, delay: int) -> int:
        """The first sample of the cost at ``delay`` (after the warm-up)."""
        return max(self.warmup, delay)

    def rows(self, delay: int, stride: int = 1):
        """Every ``stride``-th training row of the cost at ``delay``."""
        return cost_rows(self.keep, self.start(delay), self.n_train, stride)

    def stride(self, delay: int, max_rows: int) -> int:
        """The stride that leaves at most ``max_rows`` cost rows at ``delay``."""
        return max(1, -(-row_count(self.rows(delay), self.n_train) // max_rows))

    def finish(self, fit: Fit, delay: int) -> Fit:
        """``fit`` with its training and validation errors filled in."""
        return finish(
            fit, self.u_all, self.y_all, self.n_train, self.start(delay), self.val, keep=self.keep
        )


# ---------------------------------------------------------------- free form


def _free_solve(f, y, thresholds, rows, *, offset, detrend, extra):
    """Non-negative linear least squares for ``y = c + k f + sum w_j P_j[f] (+ t)``.

    ``extra(f, plays)`` returns the model-specific columns and their lower
    bounds (every play weight >= 0, the linear gain >= a small k_min).
    """
    # only the rows of the cost are kept (the plays still run over every sample)
    plays = _plays(f, thresholds, rows)
    A, lb = extra(f[rows], plays)
    cols, lower = [A], [lb]
    n = f.size
    if offset:
        cols.append(np.ones((A.shape[0], 1)))
        lower.append([-np.inf])
    if detrend == "linear":
        cols.append((np.arange(n) / n)[rows][:, None])
        lower.append([-np.inf])
    M = np.hstack(cols)
    lb = np.concatenate([np.asarray(x, float) for x in lower])
    return bounded_lstsq(M, y[rows], lb)


def _forward_columns(k_min):
    def extra(f, plays):
        return np.column_stack([f, plays]), [k_min] + [0.0] * plays.shape[1]

    return extra


def _fit_free(p: _Problem, n, thresholds, *, offset, detrend, k_min, delay, stride=1):
    s = rise_sign(p.u_fit, p.y_fit)
    u_c = 0.5 * (p.u.max() + p.u.min()) if offset else 0.0
    g0, g1 = s, -s * u_c
    half = 0.5 * np.ptp(p.u)
    thr = _default_thresholds(n, half) if thresholds is None else thresholds
    k_lo = k_min * np.ptp(p.y_fit) / np.ptp(p.u)
    f = g0 * shift(p.u, delay) + g1
    x, res = _free_solve(
        f,
        p.y,
        thr,
        p.rows(delay, stride),
        offset=offset,
        detrend=detrend,
        extra=_forward_columns(k_lo),
    )
    # bvls can return -1e-18 for a bound-active variable: put it on the bound
    k, w = max(float(x[0]), k_lo), np.maximum(x[1 : 1 + thr.size], 0.0)
    i = 1 + thr.size
    c = float(x[i]) if offset else 0.0
    drift = float(x[i + offset]) / p.u.size if detrend == "linear" else 0.0
    model = PrandtlIshlinskii(thr, w, k=k, g0=g0, g1=g1, offset=c)
    return model, drift, res


def _scan_delay(p: _Problem, n, *, offset, detrend, k_min, max_rows):
    """Integer delay with the least free-form cost over 0..max_delay (same rows)."""
    stride = p.stride(p.max_delay, max_rows)
    rows = p.rows(p.max_delay, stride)
    costs = []
    for d in range(p.max_delay + 1):
        model, drift, _ = _fit_free(
            p, n, None, offset=offset, detrend=detrend, k_min=k_min, delay=d, stride=stride
        )
        pred = model.simulate(shift(p.u, d)) + drift * np.arange(p.u.size)
        e = (pred - p.y)[rows]
        costs.append(float(e @ e))
    return int(np.argmin(costs)), costs


def _pi_options(n, thresholds, k_min):
    """The checked play options of the fits that extend the free form: ``(n,
    thresholds, k_min)``, ``n`` the number of fixed thresholds when given."""
    n = as_int("n", n, minimum=1, maximum=512)
    if thresholds is not None:
        thresholds = as_1d("thresholds", thresholds)
        n = thresholds.size
    return n, thresholds, as_float("k_min", k_min)


def _pi_columns(p: _Problem, n, thresholds, *, k_min, max_rows, info):
    """The free form's regression of a P-I for the fits that extend it: the
    delay (scanned when asked), ``(g0, g1)``, the thresholds and the columns
    ``[f, P_j[f], 1]`` with their lower bounds (``k >= k_min range(y)/range(u)``,
    ``w_j >= 0``, the offset free)."""
    if p.delay is None:
        d, costs = _scan_delay(p, n, offset=True, detrend=None, k_min=k_min, max_rows=max_rows)
        info["delay_costs"] = costs
    else:
        d = p.delay
    s = rise_sign(p.u_fit, p.y_fit)
    u_c = 0.5 * (p.u.max() + p.u.min())
    g0, g1 = s, -s * u_c
    thr = _default_thresholds(n, 0.5 * np.ptp(p.u)) if thresholds is None else thresholds
    f = g0 * shift(p.u, d) + g1
    columns = np.column_stack([f, _plays(f, thr), np.ones(f.size)])
    k_lo = k_min * np.ptp(p.y_fit) / np.ptp(p.u)
    lower = np.concatenate([[k_lo], np.zeros(thr.size), [-np.inf]])
    return d, (g0, g1), thr, columns, lower


def _pi_of(x, thr, g, lower) -> PrandtlIshlinskii:
    """The P-I of :func:`_pi_columns`'s coefficients ``x`` (bounds enforced)."""
    k = max(float(x[0]), lower[0])
    w = np.maximum(x[1 : 1 + thr.size], 0.0)
    return PrandtlIshlinskii(thr, w, k=k, g0=g[0], g1=g[1], offset=float(x[1 + thr.size]))


def _finish_extended(p: _Problem, method, model, d, res, info) -> Fit:
    """The :class:`Fit` of a fit built on :func:`_pi_columns`, errors filled in."""
    fit = fit_from(method, model, res, delay=d, warmup=p.warmup, info=info)
    return p.finish(fit, d)


# --------------------------------------------------------- exponential form


class _ExpLayout:
    """Where each parameter of an exponential fit sits in the search vector ``q``
    (g0, [g1], lam or W, delta, rho, [c], [drift]), its bounds and its starts.

    ``family`` picks P-I (``z = c + f + sum w P[f]``) or inverse-play
    (``z = h - sum w P[h]``); with ``search.centred`` the weight scale in ``q``
    is the centre weight ``W`` (see :class:`_Search`), which :meth:`unpack` takes
    back to ``lam``."""

    def __init__(self, n, family, fit_g1, fit_c, c_fixed, detrend, search):
        self.n, self.family, self.search = n, family, search
        self.fit_g1, self.fit_c, self.c_fixed = fit_g1, fit_c, c_fixed
        self.drift = detrend == "linear"
        self.centre = 0.5 * (n + 1)
        self.i_lam = 1 + int(fit_g1)
        self.i_c = self.i_lam + 3 if fit_c else None
        self.i_dr = self.i_lam + 3 + int(fit_c) if self.drift else None
        # the columns of q among the core's g0, g1, lam, delta, rho, offset, drift
        self.columns = [0] + [1] * fit_g1 + [2, 3, 4] + [5] * fit_c + [6] * self.drift

    def unpack(self, q):
        """``(g0, g1, lam, delta, rho, c, drift)`` of ``q``."""
        i = 0
        g0 = q[i]
        i += 1
        g1 = 0.0
        if self.fit_g1:
            g1 = q[i]
            i += 1
        lam, delta, rho = q[i : i + 3]
        if self.search.centred:
            lam = _lam_of(lam, delta, rho, self.centre)
        i += 3
        c = self.c_fixed
        if self.fit_c:
            c = q[i]
            i += 1
        dr = q[i] if self.drift else 0.0
        return g0, g1, lam, delta, rho, c, dr

    def build(self, q):
        """The model of ``q`` and its drift."""
        g0, g1, lam, delta, rho, c, dr = self.unpack(q)
        n = self.n
        if self.family == "pi":
            return PrandtlIshlinskii.exponential(n, rho, lam, delta, 1.0, g0, g1, offset=c), dr
        return InversePlay.exponential(n, rho, lam, delta, 1.0, g0, g1), dr

    def bounds(self, sign):
        """The lower and upper bounds of ``q`` (``g0`` takes the output's ``sign``)."""
        lo, hi = [], []
        if sign > 0:
            lo.append(1e-3)
            hi.append(50.0)
        else:
            lo.append(-50.0)
            hi.append(-1e-3)
        if self.fit_g1:
            lo.append(-10.0)
            hi.append(10.0)
        lo += [0.0, -500.0, 1e-5]
        hi += [1e6, 500.0, 4.0 / self.n]
        if self.fit_c:
            lo.append(-np.inf)
            hi.append(np.inf)
        if self.drift:
            lo.append(-np.inf)
            hi.append(np.inf)
        return np.array(lo), np.array(hi)

    def default_starts(self, sign, lo, hi):
        """Three starts, in the documented parameters (``lam``): flat, rising and
        falling weights, each summing to 0.3."""
        n = self.n
        starts = []
        for W0 in (0.3,):
            g0 = sign / (1.0 + W0)
            rho = 0.8 * abs(g0) / n
            j = np.arange(1, n + 1)
            for spread in (0.0, -2.0, 2.0):
                delta = spread / (n * rho)
                lam = W0 / (rho * np.exp(-delta * rho * j).sum())
                q = [g0]
                if self.fit_g1:
                    q.append(0.0)
                q += [lam, delta, rho]
                if self.fit_c:
                    q.append(0.0)
                if self.drift:
                    q.append(0.0)
                starts.append(np.clip(q, lo + 1e-12, hi - 1e-12))
        return starts

    def named(self, q):
        """The parameters ``q`` the search ran over, naming ``lam`` (a start)."""
        q = np.array(q, dtype=float)
        if self.search.centred:
            i = self.i_lam
            q[i] = _lam_of(q[i], q[i + 1], q[i + 2], self.centre)
        return q

    def searched(self, q0):
        """A start that names ``lam`` (as the parameters are documented), in the
        parameters the search runs over."""
        q0 = np.array(q0, dtype=float)
        if self.search.centred:
            i = self.i_lam
            q0[i] *= np.exp(-q0[i + 1] * q0[i + 2] * self.centre)
        return q0


class _FullRows:
    """The least-squares problem over the cost rows ``rows`` (every ``m``-th sample
    after the warm-up): the residual of the model simulated over every sample, and
    a Jacobian with analytic columns where the output is linear in a parameter
    (lam, c, drift) and forward differences through the core for the rest."""

    def __init__(self, layout: _ExpLayout, x, z, rows, hi):
        self.layout, self.x, self.z, self.rows, self.hi = layout, x, z, rows, hi
        self.tn = np.arange(x.size) / x.size
        self.key = None
        self.out = None

    def output(self, q):
        """The model output over every sample, or None where it does not exist."""
        key = q.tobytes()
        if self.key != key:
            try:
                H, dr = self.layout.build(q)
            except ParameterError:
                out = None
            else:
                out = H.simulate(self.x)
                if dr:
                    out = out + dr * self.tn
            self.key, self.out = key, out
        return self.out

    def resid(self, q):
        """The residual at ``q`` over the cost rows (large where there is no model)."""
        out = self.output(q)
        r = self.rows
        return np.full(r.size, 1e3) if out is None else (out - self.z)[r]

    def jac(self, q):
        """The Jacobian of :meth:`resid` at ``q``."""
        lay, r, tn = self.layout, self.rows, self.tn
        i_lam, i_c, i_dr = lay.i_lam, lay.i_c, lay.i_dr
        base = self.output(q)
        J = np.zeros((r.size, q.size))
        if base is None:
            return J
        base = base.copy()
        g0, g1, lam, _, _, c, dr = lay.unpack(q)
        for i in range(q.size):
            if i in (i_c, i_dr) or (i == i_lam and q[i_lam] > 1e-12):
                continue
            h = 1.49e-8 * max(1.0, abs(q[i]))
            qq = q.copy()
            qq[i] += h
            if qq[i] > self.hi[i]:
                h = -h
                qq[i] = q[i] + h
            o = self.output(qq)
            if o is not None:
                J[:, i] = (o[r] - base[r]) / h
        if q[i_lam] > 1e-12:
            # the output is linear in q[i_lam] (lam or W) through the weights
            plays = base - (g0 * self.x + g1) - dr * tn
            if lay.family == "pi":
                plays = plays - c
            J[:, i_lam] = plays[r] / q[i_lam]
        if i_c is not None:
            J[:, i_c] = 1.0
        if i_dr is not None:
            J[:, i_dr] = tn[r]
        return J


class _ReducedRows:
    """The P-I family's least-squares problem at ``q`` reduced by the core in one
    pass (``exponential_pi_reduced``: residual and analytic Jacobian rotated into
    ``R``, ``Q^T res`` and the norm of the rest), as the residual ``[Q^T res,
    rest]`` and the Jacobian ``[R; 0]``: the same cost, gradient and Gauss-Newton
    model as the full rows (those from ``start`` to ``stop``, every ``m``-th)."""

    def __init__(self, layout: _ExpLayout, x, z, rows, start, stop, m):
        self.layout, self.size, self.n_rows = layout, x.size, rows.size
        self.xs, self.zs = x[:stop], z[:stop]
        self.start, self.m = start, m
        self.key = None
        self.res = None

    def evaluate(self, q):
        """``(residual, Jacobian)`` at ``q``, or None where the model does not exist;
        cached for the ``jac`` call that follows."""
        key = q.tobytes()
        if self.key != key:
            lay = self.layout
            g0, g1, lam, delta, rho, c, dr = lay.unpack(q)
            try:
                R, qtr, rest = _core.exponential_pi_reduced(
                    self.xs,
                    self.zs,
                    (lay.n, (rho, lam, delta, 1.0, g0, g1, c)),
                    (dr, 1.0 / self.size),
                    self.start,
                    self.m,
                    lay.columns,
                )
            except ParameterError:
                res = None
            else:
                if lay.search.centred:
                    R = _centred_jacobian(R, lay.i_lam, lam, delta, rho, lay.centre)
                res = (np.append(qtr, rest), np.vstack([R, np.zeros((1, q.size))]))
            self.key, self.res = key, res
        return self.res

    def resid(self, q):
        """The reduced residual at ``q``; where the model does not exist, a large
        cost in the same rows."""
        res = self.evaluate(q)
        if res is None:
            return np.full(q.size + 1, 1e3 * np.sqrt(self.n_rows / (q.size + 1)))
        return res[0]

    def jac(self, q):
        """The reduced Jacobian at ``q``."""
        res = self.evaluate(q)
        return np.zeros((q.size + 1, q.size)) if res is None else res[1]


def _exp_fit(
    x,
    z,
    rows,
    n,
    *,
    family,
    sign,
    fit_g1,
    fit_c,
    c_fixed,
    detrend,
    starts,
    options,
    max_rows,
    search: _Search,
):
    """Nonlinear least squares of Shan & Leang's exponential form with k = 1, in
    normalised units (``x`` and ``z`` already scaled to about [-1, 1]).

    Parameters: g0, [g1], lam, delta, rho, [c], [drift] (see :class:`_ExpLayout`);
    ``search`` says how the search runs (:class:`_Search`). Every start is tried,
    the best kept.
    """
    layout = _ExpLayout(n, family, fit_g1, fit_c, c_fixed, detrend, search)
    # long records: the cost uses every m-th sample after the warm-up (at most
    # max_rows of them); the simulation still runs over every sample
    all_rows = np.arange(x.size)[rows]
    m = max(1, -(-all_rows.size // max_rows))
    cost_rows = all_rows[::m]
    lo, hi = layout.bounds(sign)
    if family == "pi" and search.reduced and isinstance(rows, slice):
        start, stop, _ = rows.indices(x.size)
        problem = _ReducedRows(layout, x, z, cost_rows, start, stop, m)
    else:
        problem = _FullRows(layout, x, z, cost_rows, hi)
    if starts is None:
        starts = layout.default_starts(sign, lo, hi)
    opts = {"x_scale": "jac", "xtol": 1e-10, "ftol": 1e-10, "max_nfev": 400}
    opts.update(options)
    best, tried = None, []
    for q0 in starts:
        r = least_squares(
            problem.resid, layout.searched(q0), jac=problem.jac, bounds=(lo, hi), **opts
        )
        tried.append(float(2 * r.cost))
        if best is None or r.cost < best.cost:
            best = r
    best.solution = layout.named(best.x)  # what starts= takes, to start from it again
    return layout.unpack(best.x), best, tried


def _fit_exponential(p: _Problem, n, *, offset, detrend, delay, starts, options, max_rows, search):
    u_c = 0.5 * (p.u.max() + p.u.min())
    a = 0.5 * np.ptp(p.u)
    y_c = 0.5 * (p.y_fit.max() + p.y_fit.min())
    b = 0.5 * np.ptp(p.y_fit)
    if not offset:
        u_c = 0.0
    x = (shift(p.u, delay) - u_c) / a
    z = (p.y - y_c) / b
    (g0n, g1n, lam, delta, rho, c, dr), res, tried = _exp_fit(
        x,
        z,
        p.rows(delay),
        n,
        family="pi",
        sign=rise_sign(p.u_fit, p.y_fit),
        fit_g1=not offset,
        fit_c=offset,
        c_fixed=-y_c / b,
        detrend=detrend,
        starts=starts,
        options=options,
        max_rows=max_rows,
        search=search,
    )
    # back to recorded units; k stays 1 by scaling f and the thresholds by b
    model = PrandtlIshlinskii.exponential(
        n,
        rho * b,
        lam / b,
        delta / b,
        1.0,
        b * g0n / a,
        b * (g1n - g0n * u_c / a),
        offset=float(y_c + b * c) if offset else 0.0,
    )
    params = {
        "g0": b * g0n / a,
        "g1": b * (g1n - g0n * u_c / a),
        "lam": lam / b,
        "delta": delta / b,
        "rho": rho * b,
        "k": 1.0,
    }
    return model, b * dr / p.u.size, res, params, tried


# ----------------------------------------------------------------- public


def fit_pi(
    u,
    y,
    n: int = 8,
    form: str = "exponential",
    *,
    thresholds=None,
    offset: bool = True,
    delay="auto",
    max_delay: int = 5,
    warmup="auto",
    detrend: str | None = None,
    validation=None,
    train=None,
    k_min: float = 1e-3,
    starts=None,
    max_rows: int = 20000,
    jacobian: str = "core",
    search: str = "centre",
    **options,
) -> Fit:
    """Fit a Prandtl-Ishlinskii model ``y = offset + k f + sum_j w_j P_{r_j}[f]``,
    ``f = g0 u + g1``, to a recording.

    Parameters
    ----------
    u, y : array_like
        Recorded input (command units) and output (output units); 1-D, same
        length, finite.
    n : int, optional
        Number of plays, 1 to 512.
    form : {"exponential", "free"}, optional
        ``"exponential"``: Shan & Leang section IV-B, ``r_j = rho j``,
        ``w_j = lam exp(-delta r_j) rho``, fitted by
        ``scipy.optimize.least_squares`` over (g0, g1, lam, delta, rho) with
        ``k = 1`` fixed. The form has a scaling redundancy (scaling ``f``, the
        thresholds and the weights together leaves the output unchanged);
        fixing ``k`` removes it, as the paper does. Three starts (flat,
        rising, falling weights) are tried, the best kept.
        ``"free"``: thresholds fixed (``thresholds`` or ``n`` spread evenly
        over the input half range, ``R (j - 1/2)/n``), and ``k``, ``w_j`` and
        the offset found by bounded linear least squares
        (``scipy.optimize.lsq_linear``) with ``w_j >= 0`` and
        ``k >= k_min * range(y)/range(u)``, so the exact inverse exists.
    thresholds : array_like, optional
        The free form's fixed thresholds, in the units of ``f`` (their number
        replaces ``n``).
    offset : bool, optional
        Fit an output offset (a recorded sensor's zero is arbitrary). With an
        offset, ``g1`` is fixed so that ``f = 0`` at the middle of the input
        range (the two are otherwise redundant once the warm-up is dropped);
        without one, ``g1`` is fitted (Shan & Leang's form).
    delay : int or "auto", optional
        Sensor delay in samples, or ``"auto"``: every integer delay in
        ``0..max_delay`` is tried with the free form and the best kept.
    max_delay : int, optional
        The largest delay ``"auto"`` tries, in samples.
    warmup : int or "auto", optional
        Samples at the start to leave out of the cost, or ``"auto"``: until
        the input has reached both its maximum and its minimum, after which the
        plays' state no longer depends on the unknown initial state. The model
        itself starts with every play at zero (``f = 0``).
    detrend : "linear", optional
        ``"linear"`` adds an output drift ``drift * k`` (sample index ``k``) to
        the fit, for slow sensor drift or creep; ``predict`` includes it.
    validation : float or tuple, optional
        ``None``; a fraction in (0, 1): the end of the record is held out and
        predicted by simulating the model over the whole record; or a pair
        ``(u_val, y_val)`` of a separate record (with its own warm-up).
    train : array_like of bool, slice or list of slice, optional
        The samples the cost uses; the model is still simulated over the whole
        record (so held-out stretches keep its memory warm), and the held-out
        samples after the warm-up are the validation.
    k_min : float, optional
        The free form's lower bound on ``k``, in units of
        ``range(y) / range(u)``.
    starts : list of array_like, optional
        Starting points of the exponential form's least squares, in its
        normalised parameters (``None``: the three above).
    max_rows : int, optional
        Long records: the exponential form's cost and the delay scan use every
        m-th sample after the warm-up, at most ``max_rows`` of them (the model
        is still simulated over every sample; the final free-form fit and the
        reported errors use every sample).
    jacobian : {"core", "differences"}, optional
        The exponential form's least-squares problem: ``"core"`` takes it
        reduced from one pass of the core (residual and analytic Jacobian
        rotated into a triangle); ``"differences"`` evaluates the residual over
        every cost row and its Jacobian by forward differences through the core
        (slower; the same minimum, a cross-check).
    search : {"centre", "lam"}, optional
        The weight scale the exponential form's search runs over: ``"centre"``
        the weight at the thresholds' centre, ``lam exp(-delta rho (n + 1) /
        2)``, so that a change of ``delta`` tilts the weights about the centre
        (a straighter valley of the cost, fewer steps); ``"lam"`` over ``lam``
        itself. Starts and results name ``lam`` either way.
    **options
        Passed to ``scipy.optimize.least_squares`` (exponential form).

    Returns
    -------
    Fit
        ``.model`` a :class:`~hystcomp.PrandtlIshlinskii`; ``.info["params"]``
        the exponential parameters; ``.e_max``/``.e_rms`` (training) and
        ``.val_e_max``/``.val_e_rms`` in percent of output range.

    Raises
    ------
    ParameterError
        An invalid option, thresholds with another form than ``"free"``, or a
        record too short for the fit after the warm-up and the validation.

    Notes
    -----
    The sign of the output (a sensor that decreases with extension) is found
    from the data and carried by ``g0 < 0``; the model is in recorded units.
    """
    n = _check_options(n, form, detrend)
    if thresholds is not None:
        if form != "free":
            raise ParameterError("thresholds: only the free form takes fixed thresholds")
        thresholds = as_1d("thresholds", thresholds)
        n = thresholds.size
    n_params = (n + 2) if form == "free" else 6
    k_min = as_float("k_min", k_min)
    max_rows = as_int("max_rows", max_rows, minimum=100)
    how = _search_of(jacobian, search)
    p = _Problem(u, y, n_params, validation, warmup, delay, max_delay, train)
    info = {}
    if p.delay is None:
        d, costs = _scan_delay(p, n, offset=offset, detrend=detrend, k_min=k_min, max_rows=max_rows)
        info["delay_costs"] = costs
    else:
        d = p.delay
    if form == "free":
        model, drift, res = _fit_free(
            p, n, thresholds, offset=offset, detrend=detrend, k_min=k_min, delay=d
        )
    else:
        model, drift, res, params, tried = _fit_exponential(
            p,
            n,
            offset=offset,
            detrend=detrend,
            delay=d,
            starts=starts,
            options=options,
            max_rows=max_rows,
            search=how,
        )
        info["params"] = params
        info["start_costs"] = tried
        info["solution"] = res.solution
    fit = fit_from(
        f"P-I {form} (n={n})", model, res, delay=d, warmup=p.warmup, drift=drift, info=info
    )
    return p.finish(fit, d)


def _inverse_free(h, z, thresholds, rows, *, k_min):
    """Inverse-play free form ``z = c + q0 h + sum w_j (h - P_j[h])``: ``q0``
    is the final slope ``k - sum w`` (>= ``k_min``) and ``w_j >= 0``, so the
    model's own exact inverse exists."""

    def extra(f, plays):
        return np.column_stack([f, f[:, None] - plays]), [k_min] + [0.0] * plays.shape[1]

    x, res = _free_solve(h, z, thresholds, rows, offset=True, detrend=None, extra=extra)
    q0, w, c = max(float(x[0]), k_min), np.maximum(x[1:-1], 0.0), float(x[-1])
    return q0 + w.sum(), w, c, q0, res


def fit_inverse_play(
    u,
    y,
    n: int = 8,
    form: str = "exponential",
    *,
    delay="auto",
    max_delay: int = 5,
    warmup="auto",
    validation=None,
    train=None,
    k_min: float = 1e-3,
    max_rows: int = 20000,
    **options,
) -> Fit:
    """Fit the inverse-play model of Shan & Leang section IV-C directly: it maps the
    measured output ``y`` to the input ``u`` that produced it,

    ``u = k h + sum_j w_j Pinv_{r_j}[h]``, ``h = g0 y + g1``.

    The delay is estimated by a forward :func:`fit_pi` (same ``form``, ``n``),
    and the pair aligned (``y[k + d]`` with ``u[k]``). ``form="exponential"``
    fits (g0, g1, lam, delta, rho) with ``k = 1``; ``"free"`` fits the weights
    on fixed thresholds by bounded linear least squares with ``w_j >= 0`` and
    final slope ``k - sum w_j >= k_min``, so the model stays invertible. The
    input offset is carried by ``g1`` (the inverse-play has no output offset).

    The result's errors are in percent of the input range, predicting ``u``
    from ``y``; ``info["comparison"]`` puts them beside those of the exact
    inverse of the forward fit (``info["forward"]``) on the same samples.
    ``predict(y)`` takes the aligned output (``y`` shifted back by the delay).
    ``validation`` is a fraction or a pair ``(u_val, y_val)``, as in
    :func:`fit_pi`; both fits are validated on it.

    Parameters
    ----------
    u, y : array_like
        The recording, as in :func:`fit_pi`.
    n : int, optional
        Number of plays, 1 to 512.
    form : {"exponential", "free"}, optional
        As above.
    delay : int or "auto", optional
        As in :func:`fit_pi`: the forward fit estimates the delay (samples).
    max_delay : int, optional
        As in :func:`fit_pi`.
    warmup : int or "auto", optional
        As in :func:`fit_pi` (samples).
    validation : float or tuple, optional
        A fraction or a pair ``(u_val, y_val)``, as in :func:`fit_pi`.
    train : array_like of bool, slice or list of slice, optional
        As in :func:`fit_pi` (the samples of the recorded input and output).
    k_min : float, optional
        As in :func:`fit_pi`; for ``"free"``, the bound on the final slope.
    max_rows : int, optional
        As in :func:`fit_pi`.
    **options
        Passed to ``scipy.optimize.least_squares`` (exponential form).

    Returns
    -------
    Fit
        ``.model`` an :class:`~hystcomp.InversePlay` from output to command units;
        ``.e_max``/``.e_rms`` in percent of the input range; ``.info["forward"]``
        the forward :func:`fit_pi` result and ``.info["comparison"]``.

    Raises
    ------
    ParameterError
        As for :func:`fit_pi`.
    """
    n = _check_options(n, form, None)
    fwd = fit_pi(
        u,
        y,
        n,
        form,
        delay=delay,
        max_delay=max_delay,
        warmup=warmup,
        validation=validation,
        train=train,
        k_min=k_min,
        max_rows=max_rows,
        **options,
    )
    d = fwd.delay
    u_all, y_all = check_pair(u, y, minimum=8)
    n_train, val, keep = resolve_train(train, validation, u_all.size)
    # aligned pair: output sample k + d answers input sample k
    yin = y_all[d:] if d else y_all
    uout = u_all[: u_all.size - d]
    n_train_a = n_train - d
    w0 = max(fwd.warmup - d, 0)
    keep_a = None if keep is None else keep[d:]
    # the output's own warm-up (it drives the inverse), over the training samples
    seen = np.arange(n_train_a) if keep_a is None else np.flatnonzero(keep_a)
    w_in = max(w0, int(seen[min(resolve_warmup("auto", yin[seen]), seen.size - 1)]))
    rows = cost_rows(keep_a, w_in, n_train_a)
    yt, ut = yin[:n_train_a], uout[:n_train_a]
    info: dict = {"alignment_delay": d}
    if form == "free":
        model, res = _inverse_free_model(yt, ut, rows, n, k_min, keep_a)
    else:
        model, res, params, tried = _inverse_exponential(
            yin, uout, rows, n_train_a, n, keep_a, options=options, max_rows=max_rows
        )
        info["params"] = params
        info["start_costs"] = tried
    fit = fit_from(f"inverse-play {form} (n={n})", model, res, delay=0, warmup=w_in, info=info)
    val_a = val
    if val is not None and val[0] == "pair":
        uv, yv = check_pair(val[1][0], val[1][1], minimum=d + 3, names=("u_val", "y_val"))
        val_a = ("pair", (yv[d:] if d else yv, uv[: uv.size - d]))
    elif val is not None and val[0] == "held":
        val_a = ("held", val[1][d:])
    finish(fit, yin, uout, n_train_a, w_in, val_a, keep=keep_a)
    info["comparison"] = _comparison(fit, fwd, yin, uout, ut, rows, n_train_a, val_a, info)
    info["forward"] = fwd
    return fit


def _inverse_free_model(yt, ut, rows, n, k_min, keep):
    """The free form of :func:`fit_inverse_play` on the aligned training pair
    (``yt`` in, ``ut`` out; the cost may keep the samples ``keep`` keeps): the
    model and the least-squares result."""
    s = rise_sign(trained(yt, keep), trained(ut, keep))
    y_c = 0.5 * (yt.max() + yt.min())
    g0 = s
    h = g0 * (yt - y_c)
    thr = _default_thresholds(n, 0.5 * np.ptp(yt))
    k_lo = k_min * np.ptp(trained(ut, keep)) / np.ptp(yt)
    k, w, c, q0, res = _inverse_free(h, ut, thr, rows, k_min=k_lo)
    # the offset c moves into g1: after the warm-up the plays are translation
    # equivariant, so u = c + k h - sum w P[h] = k h' - sum w P[h'], h' = h + c/q0
    return InversePlay(thr, w, k=k, g0=g0, g1=-g0 * y_c + c / q0), res


def _inverse_exponential(yin, uout, rows, n_train_a, n, keep, *, options, max_rows):
    """The exponential form of :func:`fit_inverse_play` on the aligned pair (the
    first ``n_train_a`` samples train, the cost keeping those ``keep`` keeps):
    the model, the least-squares result, its parameters in recorded units and
    the cost of every start."""
    yt, ut = yin[:n_train_a], uout[:n_train_a]
    a = 0.5 * np.ptp(yt)
    y_c = 0.5 * (yt.max() + yt.min())
    b = float(np.max(np.abs(trained(ut, keep))))
    x = (yin - y_c) / a
    z = uout / b
    (g0n, g1n, lam, delta, rho, _, _), res, tried = _exp_fit(
        x[:n_train_a],
        z[:n_train_a],
        rows,
        n,
        family="inverse",
        sign=rise_sign(trained(yt, keep), trained(ut, keep)),
        fit_g1=True,
        fit_c=False,
        c_fixed=0.0,
        detrend=None,
        starts=None,
        options=options,
        max_rows=max_rows,
        search=_Search(),
    )
    g0 = b * g0n / a
    g1 = b * (g1n - g0n * y_c / a)
    model = InversePlay.exponential(n, rho * b, lam / b, delta / b, 1.0, g0, g1)
    params = {
        "g0": g0,
        "g1": g1,
        "lam": lam / b,
        "delta": delta / b,
        "rho": rho * b,
        "k": 1.0,
    }
    return model, res, params, tried


def _comparison(fit, fwd, yin, uout, ut, rows, n_train_a, val_a, info) -> dict:
    """The errors of the direct inverse-play ``fit`` beside those of the exact
    inverse of the forward fit ``fwd``, on the same samples (training, and the
    validation when there is one); the exact inverse goes into ``info`` too."""
    d = fwd.delay
    comparison = {"direct": {"e_max": fit.e_max, "e_rms": fit.e_rms}}
    if val_a is not None:
        comparison["direct"].update(val_e_max=fit.val_e_max, val_e_rms=fit.val_e_rms)
    try:
        exact = fwd.model.inverse()
    except ValueError as exc:  # NoInverseError: the message says which condition fails
        comparison["exact_inverse"] = {"error": str(exc)}
        return comparison
    pu = exact.simulate(yin - fwd.drift * np.arange(d, d + yin.size))
    em, er = errors(pu[rows], ut[rows])
    comparison["exact_inverse"] = {"e_max": em, "e_rms": er}
    if val_a is not None and val_a[0] in ("tail", "held"):
        held = held_rows(val_a, n_train_a, fit.warmup)
        vem, ver = errors(pu[held], uout[held])
        comparison["exact_inverse"].update(val_e_max=vem, val_e_rms=ver)
    elif val_a is not None:
        yv_in, uv_out = val_a[1]
        wv = fit.info["validation_warmup"]
        vem, ver = errors(exact.simulate(yv_in)[wv:], uv_out[wv:])
        comparison["exact_inverse"].update(val_e_max=vem, val_e_rms=ver)
    info["exact_inverse"] = exact
    return comparison
