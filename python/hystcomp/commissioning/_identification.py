"""The identification of a design (:func:`~hystcomp.commissioning.design`, steps 1
and 2): H by :func:`~hystcomp.identify.fit_best` on the hysteresis segment, G and
its delay by ARX, output-error and frequency-domain fits through the fitted H,
chosen by validation, H's slopes, the measured FRF and the sensor noise.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

import numpy as np

from .. import identify
from .._errors import NoInverseError, ParameterError
from .._parallel import side_by_side
from ..models import DiscreteTF, Operator
from ._excitation import multisine_period
from ._frf import fit_to_frf, measured_frf

MAX_HYSTERESIS_SAMPLES = 4_000
"""The hysteresis segment is fitted on at most this many samples (a stride: the
rate-independent models do not see the sample time and the segment is slow). A
method that needs the sample time (a rate-dependent model) is fitted on every
sample."""

FIT_OPTIONS = {"n": 10, "levels": 10}
"""Default options of the hysteresis fits (plays, Preisach levels)."""

VALIDATION = 0.25
"""Fraction of each segment held out for validation."""

G_ORDERS = [(na, nb) for na in (1, 2, 3, 4) for nb in (1, 2, 3) if nb <= na + 1]
"""The ARX orders ``(na, nb)`` tried for G."""

G_DELAYS = (1, 2, 3, 4, 5)
"""The input delays ``nk`` (samples) tried for G."""

G_HIGH_ORDERS = ((6, 6), (8, 8))
"""ARX orders tried at the best delay: room for three lightly damped modes."""

G_OE_ORDERS = ((2, 2), (4, 4))
"""Output-error orders tried at the best delay (one and two modes)."""

OE_TRAIN_S = 2.0
"""The output-error fits are trained on the dynamics segment's first seconds (its
multisine repeats: 20 periods identify as much as 75), validated on its tail."""


def _complete(fit) -> bool:
    """Whether the fitted model alone maps the recorded input to the recorded output
    (no output gain, offset or drift kept outside it)."""
    return fit._gain == 1.0 and fit._bias == 0.0 and fit.drift == 0.0


def _fit_hysteresis(u, y, seg, dt, options):
    """``(best, strides)``: :func:`~hystcomp.identify.fit_best` on the segment,
    scored by its blocked cross-validation (the simplest family within one
    standard error of the best), the methods that need the sample time on
    every sample (a rate-dependent model estimates the rate from consecutive
    samples) and the others on every ``stride``-th; ``strides`` maps each
    fitted method to its stride.

    By default only the rate-independent candidates: ``H`` is the static part of
    a Hammerstein model whose ``G`` (and the PID tuned on it) carries the
    dynamics, and a rate-dependent ``H`` would take part of that lag up before
    ``G`` is fitted. ``fit_options={"methods": [...]}`` with a rate-dependent
    method (``"rate-pi"``) tries it."""
    a, b = seg
    stride = max(1, -(-(b - a) // MAX_HYSTERESIS_SAMPLES))
    options = dict(options)
    names = options.pop("methods", None)
    if names is None:
        names = [n for n, m in identify.METHODS.items() if m.is_candidate and not m.needs_dt]
    timed = [n for n in names if n in identify.METHODS and identify.METHODS[n].needs_dt]
    runs = [(stride, [n for n in names if n not in timed]), (1, timed)]
    if stride == 1 or not timed:
        runs = [(stride, list(names))]
    results, refused = [], None
    for k, m in runs:
        if not m:
            continue
        try:
            r = identify.fit_best(u[a:b:k], y[a:b:k], dt * k, methods=m, **options)
        except ParameterError as exc:  # none of this run's methods fitted
            refused = exc
            continue
        results.append((k, r))
    if not results:
        raise refused
    if len(results) == 1:
        k, best = results[0]
        return best, dict.fromkeys(best.fits, k)
    kept = min((r for _, r in results), key=lambda r: r.fit.val_e_rms)
    best = type(kept)(
        kept.method,
        kept.fit,
        [row for _, r in results for row in r.rows],
        {name: f for _, r in results for name, f in r.fits.items()},
        kept.by,
    )
    return best, {name: k for k, r in results for name in r.fits}


def _identify_hysteresis(u, y, seg, dt, options):
    best, strides = _fit_hysteresis(u, y, seg, dt, options)
    # fit_best's choice first (the simplest family within one standard error of
    # the best cross-validated one), then the others by their held-out error
    ranked = [best.method] + sorted(
        (m for m in best.fits if m != best.method), key=lambda m: best.fits[m].val_e_rms
    )
    notes = {}
    for name in ranked:
        f = best.fits[name]
        if not _complete(f):
            notes[name] = "keeps an output gain or offset outside its model"
            continue
        try:
            inv = f.model.inverse()
        except NoInverseError as exc:
            notes[name] = f"no inverse: {exc}"
            continue
        if not isinstance(inv, Operator):
            notes[name] = "its inverse does not run in the core"
            continue
        return best, name, f, inv, notes, strides[name]
    raise ParameterError(
        "u: no fitted hysteresis model is complete and invertible: "
        + "; ".join(f"{k}: {v}" for k, v in notes.items())
    )


def _delay(G) -> int:
    """The input delay of ``G``: its leading zero numerator coefficients."""
    return int(np.flatnonzero(np.abs(G.num) > 0)[0]) if np.any(G.num) else 1


def _dynamics_row(f, method, na, nb, nk) -> dict:
    return dict(
        method=method,
        na=na,
        nb=nb,
        nk=nk,
        e_rms=f.e_rms,
        val_e_max=f.val_e_max,
        val_e_rms=f.val_e_rms,
        stable=bool(f.info["stable"]),
    )


def _frf_fit(frf, start, xd, yd, dt, nk, n_train):
    """The frequency-domain candidate of G (:func:`fit_to_frf` from ``start``),
    as a :class:`~hystcomp.identify.Fit` whose output offset and errors come
    from the time-domain record (trained on its first ``n_train`` samples, the
    rest the validation, as the others); ``None`` when the fit fails."""
    fitted = fit_to_frf(frf, dt, start.info["num"], start.info["den"], nk)
    if fitted is None:
        return None
    num, den = fitted
    G = DiscreteTF(num, den, dt)
    raw = G.simulate(xd)
    warm = min(n_train // 4, 8 * (den.size + num.size))
    offset = float(np.mean(yd[warm:n_train] - raw[warm:n_train]))
    pred = raw + offset
    f = identify.Fit(
        method=f"G(z) frf (na={den.size - 1}, nb={num.size - nk}, nk={nk})",
        model=G,
        warmup=warm,
        n_train=n_train,
        info={"num": num, "den": den, "dt": dt, "output_offset": offset, "stable": True},
        _sim=G,
        _bias=offset,
        _data=(xd, yd, warm),
    )
    f.e_max, f.e_rms = identify.errors(pred[warm:n_train], yd[warm:n_train])
    f.val_e_max, f.val_e_rms = identify.errors(pred[n_train:], yd[n_train:])
    return f


def _identify_dynamics(x, y, seg, dt, frf=None):
    """G by validation among ARX fits (``G_ORDERS`` x ``G_DELAYS``, then the
    ``G_HIGH_ORDERS`` at the best ARX delay and the one after it), output-error
    fits (``G_OE_ORDERS`` at the best delay, each started from its ARX fit) and,
    with a measured ``frf``, fits to it (the output-error fits' orders and the
    first of ``G_HIGH_ORDERS``, each started from its time-domain fit): the
    equation error of ARX biases lightly damped modes with output noise, output
    error does not, and the FRF weighs every excited line by its own noise."""
    a, b = seg
    xd, yd = x[a:b], y[a:b]
    rows, best = [], None

    n_train = xd.size - int(VALIDATION * xd.size)
    n_oe = min(n_train, max(int(round(OE_TRAIN_S / dt)), 200))

    def fitted(method, na, nb, nk):
        if method == "arx":
            return identify.fit_dynamics(xd, yd, dt, order=(na, nb), nk=nk, validation=VALIDATION)
        # trained on the segment's start, validated on the same tail as ARX
        f = identify.fit_dynamics(xd[:n_oe], yd[:n_oe], dt, order=(na, nb), nk=nk, method="oe")
        f.val_e_max, f.val_e_rms = identify.errors(f.predict(xd)[n_train:], yd[n_train:])
        return f

    def consider(method, tried):
        """The fits of ``tried`` (``(na, nb, nk)`` each) side by side, added in order."""
        fits = side_by_side(lambda t: fitted(method, *t), tried)
        for f, t in zip(fits, tried, strict=True):
            add(f, method, *t)
        return fits

    def add(f, method, na, nb, nk):
        nonlocal best
        rows.append(_dynamics_row(f, method, na, nb, nk))
        if f.info["stable"] and (best is None or f.val_e_rms < best.val_e_rms):
            best = f

    consider("arx", [(na, nb, nk) for nk in G_DELAYS for na, nb in G_ORDERS])
    if best is None:
        raise ParameterError("y: no stable linear model G fits the dynamics segment")
    nk = _delay(best.model)
    consider("arx", [(na, nb, k) for k in (nk, nk + 1) for na, nb in G_HIGH_ORDERS])
    nk = _delay(best.model)
    starts = consider("oe", [(na, nb, nk) for na, nb in G_OE_ORDERS])
    if frf is not None:
        na, nb = G_HIGH_ORDERS[0]
        starts.append(identify.fit_dynamics(xd, yd, dt, order=(na, nb), nk=nk))
        fits = side_by_side(lambda start: _frf_fit(frf, start, xd, yd, dt, nk, n_train), starts)
        for f in fits:
            if f is not None:
                add(f, "frf", f.info["den"].size - 1, f.info["num"].size - nk, nk)
    return best, rows


def _slopes(H, u, seg) -> tuple[float, float, float]:
    """Smallest, nominal (range over range) and largest local slope of ``H`` over the
    hysteresis segment (1st and 99th percentiles of the local slopes)."""
    a, b = seg
    uh = u[a:b]
    xh = H.simulate(u[:b])[a:b]
    du, dx = np.diff(uh), np.diff(xh)
    keep = np.abs(du) > 1e-9 * np.ptp(uh)
    s = dx[keep] / du[keep]
    lo, hi = np.percentile(s, [1.0, 99.0])
    nom = float(np.ptp(xh) / np.ptp(uh))
    if not lo > 0:
        lo = min(nom, hi) * 0.1
    return float(lo), nom, float(hi)


@dataclass(frozen=True)
class _Requirements:
    """The checked arguments of :func:`design`: the recording (``u``, ``y``, ``dt``),
    the scan frequency, the margins (``gm``, ``pm``), the fraction ``kf`` of the RC
    bound, the segments and the command limits (``lo``, ``hi``)."""

    u: np.ndarray
    y: np.ndarray
    dt: float
    frequency: float
    gm: float
    pm: float
    kf: float
    seg: dict
    lo: float
    hi: float
    layout: int | None = None


@dataclass(frozen=True)
class _Identified:
    """The identified model of :func:`design`: the hysteresis fits (``best``, the
    kept ``h_method`` and ``h_fit``, its inverse ``h_inv``, the notes and the
    stride), ``H`` and ``G`` with G's fit, rows, output offset and delay, the
    measured noise level, G's model error and the three local slopes of ``H``."""

    best: Any
    h_method: str
    h_fit: Any
    h_inv: Any
    h_notes: Any
    stride: int
    H: Any
    g_fit: Any
    g_rows: Any
    G: Any
    g_offset: float
    delay: int
    noise_rms: float
    model_error_rms: float
    slopes: tuple[float, float, float]
    frf: Any = None


def _identify(req: _Requirements, fit_options) -> _Identified:
    """Steps 1 and 2 of :func:`design`: ``H`` on the hysteresis segment, then ``G``
    and the delay through it on the dynamics segment; the measured noise
    (:func:`_noise`) and the rms of G's validation residual (the model error)."""
    u, y, seg, dt = req.u, req.y, req.seg, req.dt
    best, h_method, h_fit, h_inv, h_notes, stride = _identify_hysteresis(
        u, y, seg["hysteresis"], dt, {**FIT_OPTIONS, **fit_options}
    )
    H = h_fit.model
    x = H.simulate(u)
    frf = measured_frf(u, x, y, seg["dynamics"], dt)
    g_fit, g_rows = _identify_dynamics(x, y, seg["dynamics"], dt, frf)
    G = g_fit.model
    g_offset = float(g_fit.info["output_offset"])
    delay = _delay(G)
    a, b = seg["dynamics"]
    resid = g_fit.predict(x[a:b]) - y[a:b]
    model_error_rms = float(np.std(resid[b - a - int(VALIDATION * (b - a)) :]))
    noise_rms = _noise(y, seg["dynamics"], dt)
    slopes = _slopes(H, u, seg["hysteresis"])
    return _Identified(
        best,
        h_method,
        h_fit,
        h_inv,
        h_notes,
        stride,
        H,
        g_fit,
        g_rows,
        G,
        g_offset,
        delay,
        noise_rms,
        model_error_rms,
        slopes,
        frf,
    )


def _noise(y: np.ndarray, seg, dt: float) -> float:
    """The sensor's noise floor: from the period-to-period differences of the
    dynamics segment's multisine (its first two periods left out: the fade-in and
    the transient), or from a smoothing residual there when it holds fewer than
    four periods."""
    a, b = seg
    P = multisine_period(dt)
    n = (b - a) // P
    if n >= 4:
        return identify.noise_floor(y[a + 2 * P : a + n * P], period=P)
    return identify.noise_floor(y[a:b])
