"""Kuhnen's modified Prandtl-Ishlinskii model, fitted by its error model, alone
or with linear creep between the P-I and the dead zone.

``y = y_c + S[H[u]]`` with ``H`` a P-I operator and ``S`` a dead-zone operator.
Kuhnen's error model ``e = H[u] - S^-1[y - y_c]`` is linear in both weight sets,
so with fixed thresholds the fit is one bounded linear least-squares problem
(``scipy.optimize.lsq_linear``). ``S^-1`` is parametrised by its slopes between
thresholds, so that its monotonicity (every slope at least ``slope_min``) is a
bound; the slope around 0 is fixed to 1, which removes the scale that ``H`` and
``S`` otherwise share. ``S`` is then the closed-form inverse of ``S^-1``.

With creep, ``y = y_c + S[C[H[u]]]``: the error model ``S^-1[y - y_c] =
C[H[u]]`` is linear in ``H``'s and ``S^-1``'s weights for a fixed creep block
``C``, and in ``C``'s weights and ``S^-1``'s for a fixed ``H``, so the fit
alternates the two bounded problems as the P-I creep fit does.
"""

from __future__ import annotations

import numpy as np

from .._errors import ParameterError
from .._validate import as_1d, as_float, as_int
from ..models import Affine, Creep, DeadZone, PrandtlIshlinskii, Series
from ._common import Fit, bounded_lstsq, fit_from
from ._creep import alternate, creep_options, creep_sections
from ._pi import _finish_extended, _pi_columns, _pi_of, _pi_options, _plays, _Problem


def _segments(y: np.ndarray, r: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """The columns of ``S^-1[y]`` in its slopes, for dead-zone thresholds ``r``
    (strictly increasing, with one 0): ``S^-1[y] = phi0(y) + sum_i sigma_i
    phi_i(y)``, ``phi_i`` the part of ``y`` inside segment ``i`` outward from the
    central one (whose slope is 1, so ``phi0`` is known). Returns ``(phi0,
    columns)`` with the columns ordered as the thresholds other than 0."""
    z = int(np.flatnonzero(r == 0)[0])
    lo = r[z - 1] if z > 0 else -np.inf
    hi = r[z + 1] if z + 1 < r.size else np.inf
    phi0 = np.clip(y, lo, hi)
    cols = []
    for i in range(r.size):
        if i == z:
            continue
        if i > z:  # segment [r_i, r_{i+1}) above 0
            top = r[i + 1] if i + 1 < r.size else np.inf
            cols.append(np.clip(y - r[i], 0.0, top - r[i]))
        else:  # segment (r_{i-1}, r_i] below 0
            bottom = r[i - 1] if i > 0 else -np.inf
            cols.append(-np.clip(r[i] - y, 0.0, r[i] - bottom))
    return phi0, np.column_stack(cols) if cols else np.zeros((y.size, 0))


def _dead_zone_inverse(r: np.ndarray, sigma: np.ndarray) -> DeadZone:
    """``S^-1`` as a dead-zone operator from its slopes (1 around 0): weights are
    the differences of the slopes outward."""
    z = int(np.flatnonzero(r == 0)[0])
    w = np.empty(r.size)
    w[z] = 1.0
    s = np.insert(sigma, z, 1.0)
    w[z + 1 :] = np.diff(s[z:])
    w[:z] = -np.diff(s[: z + 1])
    return DeadZone(r, w)


def _offset_block(c: float) -> PrandtlIshlinskii:
    """``x -> x + c``: the output offset after the dead zone."""
    return PrandtlIshlinskii([0.0], [0.0], k=1.0, offset=c)


def _dead_zone_options(m, slope_min, dead_zone_thresholds):
    """The checked dead-zone options: ``(m, slope_min, thresholds or None,
    the number of slopes fitted)``."""
    m = as_int("m", m, minimum=0, maximum=64)
    slope_min = as_float("slope_min", slope_min)
    if not slope_min > 0:
        raise ParameterError(f"slope_min: expected a value > 0, got {slope_min}")
    r_dz = None
    if dead_zone_thresholds is not None:
        r_dz = as_1d("dead_zone_thresholds", dead_zone_thresholds)
        if not (r_dz == 0).any() or np.any(np.diff(r_dz) <= 0):
            raise ParameterError(
                "dead_zone_thresholds: expected strictly increasing values that include 0"
            )
    return m, slope_min, r_dz, 2 * m if r_dz is None else r_dz.size - 1


def _dead_zone_columns(p: _Problem, m: int, r_dz, center):
    """``(y_c, thresholds, phi0, columns)``: the centre, the thresholds of
    ``S^-1`` (default ``2 m + 1`` evenly over the output range) and the
    columns of ``S^-1[y - y_c]`` in its slopes (:func:`_segments`)."""
    y = p.y_fit
    y_c = 0.5 * (y.max() + y.min()) if center is None else as_float("center", center)
    if r_dz is None:
        r_dz = 0.5 * np.ptp(y) * np.arange(-m, m + 1) / (m + 1)
    phi0, seg = _segments(p.y - y_c, r_dz)
    return y_c, r_dz, phi0, seg


def fit_modified_pi(
    u,
    y,
    n: int = 8,
    m: int = 3,
    *,
    thresholds=None,
    dead_zone_thresholds=None,
    center=None,
    delay="auto",
    max_delay: int = 5,
    warmup="auto",
    validation=None,
    train=None,
    k_min: float = 1e-3,
    slope_min: float = 1e-2,
    max_rows: int = 20000,
) -> Fit:
    """Fit Kuhnen's modified Prandtl-Ishlinskii model ``y = y_c + S[H[u]]``: a P-I
    operator ``H`` (``k f + sum_j w_j P_{r_j}[f] + c``, ``f = g0 u + g1``) followed
    by a dead-zone operator ``S``, by Kuhnen's error model.

    The error ``H[u] - S^-1[y - y_c]`` is linear in the weights of ``H`` and of
    ``S^-1`` (thresholds fixed), so the fit is one bounded linear least-squares
    problem (``scipy.optimize.lsq_linear``). Its bounds are the monotonicity
    conditions: ``k >= k_min range(y)/range(u)`` and ``w_j >= 0`` make ``H``
    invertible; ``S^-1`` is parametrised by its slopes between thresholds, each at
    least ``slope_min``, with the slope around 0 fixed to 1 (this fixes the scale
    ``H`` and ``S`` share). ``S`` is the closed-form inverse of ``S^-1``
    (:meth:`~hystcomp.DeadZone.inverse`), so the model has an exact inverse.

    Parameters
    ----------
    u, y : array_like
        The recording, as in :func:`fit_pi`.
    n : int, optional
        Number of plays of ``H``, 1 to 512.
    m : int, optional
        Thresholds of ``S^-1`` on each side of 0, 0 to 64.
    thresholds : array_like, optional
        The plays' thresholds in the units of ``f`` (default as :func:`fit_pi`'s
        free form; their number replaces ``n``).
    dead_zone_thresholds : array_like, optional
        The thresholds of ``S^-1`` in output units relative to ``y_c``,
        strictly increasing, one of them 0 (default: ``2 m + 1`` evenly over the
        output range, ``b i / (m + 1)`` for ``i = -m..m``, ``b`` half the range).
    center : float, optional
        ``y_c``, the output at which ``S`` has its threshold 0 (default the
        middle of the output range).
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
        Lower bound of ``k``, in units of ``range(y) / range(u)``.
    slope_min : float, optional
        Lower bound of every slope of ``S^-1`` (relative to its central slope 1).
    max_rows : int, optional
        As in :func:`fit_pi` (the delay scan's rows).

    Returns
    -------
    Fit
        ``.model`` a :class:`~hystcomp.Series` ``(H, S)``, followed by the offset
        ``y_c`` (a P-I block ``x + y_c``) when ``y_c != 0``; its ``inverse()`` is
        exact. ``.info["H"]``, ``.info["S"]``, ``.info["center"]``.

    Raises
    ------
    ParameterError
        An invalid option, or a record too short for the fit.
    """
    n, thresholds, k_min = _pi_options(n, thresholds, k_min)
    m, slope_min, r_dz, n_dz = _dead_zone_options(m, slope_min, dead_zone_thresholds)
    max_rows = as_int("max_rows", max_rows, minimum=100)
    p = _Problem(u, y, n + 2 + n_dz, validation, warmup, delay, max_delay, train)
    info: dict = {}
    d, g, thr, basis, lower = _pi_columns(
        p, n, thresholds, k_min=k_min, max_rows=max_rows, info=info
    )
    y_c, r_dz, phi0, seg = _dead_zone_columns(p, m, r_dz, center)
    # unknowns: k, w_j, c (H) and the slopes of S^-1; H[u] - seg sigma = phi0
    A = np.column_stack([basis, -seg])
    lb = np.concatenate([lower, np.full(seg.shape[1], slope_min)])
    rows = p.rows(d)
    x, res = bounded_lstsq(A[rows], phi0[rows], lb)
    H = _pi_of(x, thr, g, lower)
    sigma = np.maximum(x[2 + thr.size :], slope_min)
    S = _dead_zone_inverse(r_dz, sigma).inverse()
    model = Series(H, S) if y_c == 0 else Series(H, S, _offset_block(y_c))
    info.update(H=H, S=S, center=y_c)
    method = f"modified P-I (n={n}, dead zone {r_dz.size})"
    return _finish_extended(p, method, model, d, res, info)


def fit_modified_pi_creep(
    u,
    y,
    dt: float,
    n: int = 8,
    m: int = 3,
    *,
    taus=None,
    rest: float = 0.0,
    thresholds=None,
    dead_zone_thresholds=None,
    center=None,
    delay="auto",
    max_delay: int = 5,
    warmup="auto",
    validation=None,
    train=None,
    k_min: float = 1e-3,
    slope_min: float = 1e-2,
    c_min: float = 1e-3,
    iterations: int = 200,
    tol: float = 1e-10,
    max_rows: int = 20000,
) -> Fit:
    """Fit Kuhnen's modified P-I model with linear creep between its P-I and
    its dead zone, ``y = y_c + S[C[H[u]]]``, creep starting from rest.

    ``H`` and ``S`` are :func:`fit_modified_pi`'s, ``C`` a
    :class:`~hystcomp.Creep` block ``1 + sum_j w_j / (tau_j s + 1)`` at ``dt``
    (``w_j >= 0``, its sampled inverse stable as in :func:`fit_creep`). The
    creep acts on ``H``'s departure from ``v_r``, its output at the input
    ``rest`` (from its initial state): before the recording the stage rested at
    ``rest`` long enough for its creep to settle, and creeps from there when the
    excitation starts. A stage driven by a periodic excitation around a level
    other than its rest creeps towards that level for many periods; a model
    without creep sees a slow trend it cannot follow. For a fixed ``C`` the
    error model ``S^-1[y - y_c] = C[H[u]]`` is linear in the weights of ``H``
    and the slopes of ``S^-1``, for a fixed ``H`` in ``C``'s weights and the
    slopes; the fit alternates the two bounded linear least-squares problems
    until the cost changes by less than ``tol`` (relative) or after
    ``iterations``.

    Parameters
    ----------
    u, y : array_like
        The recording, as in :func:`fit_pi`.
    dt : float
        Sample time, seconds.
    n : int, optional
        Number of plays of ``H``, 1 to 512.
    m : int, optional
        Thresholds of ``S^-1`` on each side of 0, 0 to 64.
    taus : array_like, optional
        The creep time constants, seconds (default as :func:`fit_creep`'s:
        one per decade from ``10 dt`` to a third of the record).
    rest : float, optional
        The input at which the stage rested before the recording, command
        units (default 0: the stage off before the recording began).
    thresholds : array_like, optional
        As in :func:`fit_modified_pi`.
    dead_zone_thresholds : array_like, optional
        As in :func:`fit_modified_pi`.
    center : float, optional
        As in :func:`fit_modified_pi`.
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
        As in :func:`fit_modified_pi`.
    slope_min : float, optional
        As in :func:`fit_modified_pi`.
    c_min : float, optional
        As in :func:`fit_creep`.
    iterations : int, optional
        As in :func:`fit_creep`.
    tol : float, optional
        As in :func:`fit_creep`.
    max_rows : int, optional
        Long records: the least squares use every m-th sample after the
        warm-up, at most ``max_rows`` of them (the model is simulated over every
        sample).

    Returns
    -------
    Fit
        ``.model`` a :class:`~hystcomp.Series` ``(H, C, Affine, S, Affine)``:
        ``H`` with the offset ``-v_r``, the creep, ``v_r`` plus the error
        model's offset, the dead zone, ``y_c``; its ``inverse()`` is exact
        (each block's in turn). ``.info["H"]``, ``.info["S"]``,
        ``.info["creep"]``, ``.info["center"]``, ``.info["rest"]``,
        ``.info["iterations"]``, ``.info["costs"]``.

    Raises
    ------
    ParameterError
        An invalid option, or a record too short for the fit.
    """
    n, thresholds, k_min = _pi_options(n, thresholds, k_min)
    m, slope_min, r_dz, n_dz = _dead_zone_options(m, slope_min, dead_zone_thresholds)
    dt, tau, c_min, iterations, tol = creep_options(u, dt, taus, c_min, iterations, tol)
    rest = as_float("rest", rest)
    max_rows = as_int("max_rows", max_rows, minimum=100)
    n_params = n + 2 + n_dz + tau.size
    p = _Problem(u, y, n_params, validation, warmup, delay, max_delay, train)
    info: dict = {"taus": tau, "rest": rest}
    d, g, thr, basis, lower = _pi_columns(
        p, n, thresholds, k_min=k_min, max_rows=max_rows, info=info
    )
    y_c, r_dz, phi0, seg = _dead_zone_columns(p, m, r_dz, center)
    # the columns [f, P_j[f]] the creep acts on (the offset does not creep), and
    # their values at the rest input, from the plays' initial state
    cols = basis[:, :-1]
    f_rest = g[0] * rest + g[1]
    at_rest = np.concatenate([[f_rest], _plays(np.array([f_rest]), thr)[0]])
    rows = p.rows(d, p.stride(d, max_rows))
    L, t = creep_sections(cols - at_rest, dt, tau, rows)
    X = np.column_stack([np.ones(cols.shape[0]), -seg])[rows]
    lb_x = np.concatenate([[-np.inf], np.full(seg.shape[1], slope_min)])
    h, cw, x, res, costs = alternate(
        cols[rows],
        L,
        phi0[rows],
        lower[:-1],
        t,
        c_min=c_min,
        iterations=iterations,
        tol=tol,
        X=X,
        lb_x=lb_x,
    )
    k, w = max(float(h[0]), lower[0]), np.maximum(h[1:], 0.0)
    v_r = k * f_rest + float(w @ at_rest[1:])
    H = PrandtlIshlinskii(thr, w, k=k, g0=g[0], g1=g[1], offset=-v_r)
    C = Creep(tau, cw, 1.0, dt)
    S = _dead_zone_inverse(r_dz, np.maximum(x[1:], slope_min)).inverse()
    model = Series(H, C, Affine(1.0, v_r + float(x[0])), S, Affine(1.0, y_c))
    info.update(H=H, S=S, creep=C, center=y_c, iterations=len(costs), costs=costs)
    method = f"modified P-I (n={n}, dead zone {r_dz.size}) + creep ({tau.size} time constants)"
    fit = fit_from(method, model, res, delay=d, warmup=p.warmup, info=info, n_params=n_params)
    return p.finish(fit, d)
