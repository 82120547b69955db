"""``design``: from a recording of a user's stage to a controller to deploy.

Identification (H by :func:`~hystcomp.identify.fit_best` on the hysteresis
segment; G and its delay by ARX and output-error fits through the fitted H,
chosen by validation; the measured FRF and the sensor noise from the periodic
data), PID tuning for stated margins on the worse of G and the measured FRF, the
repetitive controller bounded on both and chosen by its predicted error, and the
predicted Table I. A recording that cannot identify is refused first. The design guide in docs/
describes each step and its defaults.
"""

from __future__ import annotations

import dataclasses
import math
import warnings
from concurrent.futures import ThreadPoolExecutor
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from .. import identify
from .._errors import DivergenceError, NoInverseError, ParameterError
from .._modes import continuous, damping
from .._signals import triangle
from .._validate import as_1d, as_dt, as_float, as_units, same_dt
from ..control import (
    CONTROLLERS,
    PID,
    Controller,
    ControllerStructure,
    RepetitiveControl,
    closed_loop_polynomial,
    controller_structure,
    q_from_cutoff,
    rc_gain_limits,
    rc_stability,
)
from ..models import Affine, Biquad, Cascade, DiscreteTF, Operator, Series, get_threads
from ._damping import (
    DAMPING_NOMINAL,
    DampingLoop,
    candidates,
    describe,
    filters_response,
    loop_frf,
    loop_plant,
    split,
)
from ._excitation import default_layout, default_segments, multisine_period
from ._frf import fit_to_frf, frf_disagreement, measured_frf, rc_bound_on_lines
from ._loop import last_period_errors
from ._recording import check_fit_options, check_recording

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
KP_RATIOS = (0.0, 0.3, 1.0, 3.0, 10.0, 30.0)
"""The PID search: ``kp / ki`` ratios tried."""
KD_RATIOS = (0.0, 0.3, 1.0, 3.0, 10.0)
"""The PID search: ``kd / ki`` ratios tried."""
NEAR_CROSSING = 0.9
"""A peak of the loop gain above this counts as a gain crossover in the PID search."""
PID_BISECTIONS = 14
"""Bisections of the PID search's gain between 1e-6 and 1 times the gain-margin
bound: the gain kept meets the margins and is within a factor ``1e6 ** (2 **
-14)``, 0.09 %, of the largest that does."""
MARGIN_HEADROOM = 0.005
"""The PID search aims this fraction above the gain margin (and 100 times it, in
degrees, above the phase margin): the margins reported are python-control's,
interpolated on another grid."""
MARGIN_POINTS = 2048
"""Frequencies of python-control's margin computation."""
M1_RANGE = tuple(range(11))
"""The RC leads m1 tried (samples)."""
CUTOFFS_HZ = (100.0, 150.0, 250.0, 400.0, 600.0, 1000.0, 1500.0)
"""The Q cut-offs tried (Hz), those below Nyquist."""
SIMULATED_CANDIDATES = 4
"""How many of the RC candidates ranked best by the linear steady-state error
are simulated on the identified model to choose between them."""
RC_TIE = 0.05
"""A simulated RC candidate replaces a better-ranked one only when its predicted
e_max is lower by more than this fraction: closer predictions differ by the
simulation's own noise, not by what the true stage will show."""
SCAN_PERCENTILES = (5.0, 95.0)
"""The scan covers the recorded output between these percentiles (80 %)."""
DURATION_S = 2.0
"""Length of the predicted scans, seconds; errors are over the last period."""
FEEDFORWARD_CONTROLLERS = ("PID+FF", "PID+RC+FF")
"""The table's rows with the periodic dynamic feedforward (the compensator fed
the scan's period inverted through G, :func:`periodic_feedforward`), without and
with the repetitive controller."""
FF_MODEL_SPREAD = 1.25
"""The feedforward rows are predicted on the chosen H and on every other complete
hysteresis model whose validation error is within this factor of the chosen
one's (families the recording cannot tell apart); the row gives the worst."""
FF_MIN_GAIN = 0.02
"""Harmonics where ``|G|`` is below this fraction of its static gain are left out
of the periodic inversion: there the command would be the model's error and the
noise amplified."""
FF_MODE_FRACTION = 0.8
"""Without a measured FRF the inversion stops at this fraction of the first
lightly damped mode's frequency (a model not checked against a measurement is
not trusted at its resonance)."""


def _control():
    try:
        import control  # deferred: python-control is optional and slow to import
    except ImportError as exc:  # pragma: no cover - depends on the environment
        raise ImportError(
            "design computes the loop margins with python-control: pip install 'hystcomp[control]'"
        ) from exc
    return control


# ------------------------------------------------------------ identification


def _segments(n: int, dt: float, segments) -> tuple[dict[str, tuple[int, int]], int | None]:
    """The segments checked, and the default layout they come from (``None``:
    given)."""
    layout = None
    if segments is None:
        layout = default_layout(n, dt)
        seg = default_segments(n, dt, layout)
    else:
        seg = dict(getattr(segments, "segments", segments))
    for name in ("hysteresis", "dynamics"):
        if name not in seg:
            raise ParameterError(f"segments: expected a {name!r} segment, got {sorted(seg)}")
        a, b = (int(v) for v in seg[name])
        if not 0 <= a < b <= n or b - a < 200:
            raise ParameterError(
                f"segments: the {name} segment ({a}, {b}) must lie inside the {n} samples "
                "of the recording and hold at least 200 of them (a recording of the "
                "default excitation is 20 s long)"
            )
        seg[name] = (a, b)
    return seg, layout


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

    def consider(method, na, nb, nk):
        nonlocal best
        if method == "arx":
            f = identify.fit_dynamics(xd, yd, dt, order=(na, nb), nk=nk, validation=VALIDATION)
        else:  # trained on the segment's start, validated on the same tail as ARX
            f = identify.fit_dynamics(xd[:n_oe], yd[:n_oe], dt, order=(na, nb), nk=nk, method="oe")
            f.val_e_max, f.val_e_rms = identify.errors(f.predict(xd)[n_train:], yd[n_train:])
        add(f, method, na, nb, nk)
        return f

    def add(f, method, na, nb, nk):
        nonlocal best
        rows.append(_dynamics_row(f, method, na, nb, nk))
        if f.info["stable"] and (best is None or f.val_e_rms < best.val_e_rms):
            best = f

    for nk in G_DELAYS:
        for na, nb in G_ORDERS:
            consider("arx", na, nb, nk)
    if best is None:
        raise ParameterError("y: no stable linear model G fits the dynamics segment")
    for nk in (_delay(best.model), _delay(best.model) + 1):
        for na, nb in G_HIGH_ORDERS:
            consider("arx", na, nb, nk)
    nk = _delay(best.model)
    starts = [consider("oe", na, nb, nk) for na, nb in G_OE_ORDERS]
    if frf is not None:
        na, nb = G_HIGH_ORDERS[0]
        starts.append(identify.fit_dynamics(xd, yd, dt, order=(na, nb), nk=nk))
        for start in starts:
            f = _frf_fit(frf, start, xd, yd, dt, nk, n_train)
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


# ------------------------------------------------------------------- PID


def _grid(dt: float, n: int = 32768):
    w = np.linspace(0.0, math.pi, n + 2)[1:-1]
    return w, np.exp(1j * w)


def _margins_grid(L: np.ndarray) -> tuple[float, float]:
    """``(gain margin, phase margin in degrees)`` of the loop ``L`` on a grid, the
    worst over every crossing, with python-control's conventions: the gain margin
    ``1/|L|`` where ``L`` crosses the negative real axis, the phase margin
    ``(angle(L) mod 360) - 180`` where ``|L|`` crosses 1 (negative when the crossing
    passes the wrong side of -1). A peak of ``|L|`` within ``NEAR_CROSSING`` below 1
    counts as a crossing: between grid points a lightly damped mode may touch 1."""
    return _scaled_margins(L)(1.0)


def _scaled_margins(L: np.ndarray):
    """:func:`_margins_grid` of ``g L`` as a function of the gain ``g > 0``: what
    does not depend on ``g`` (where ``L`` crosses the negative real axis, its
    magnitude, its phase margins, its peaks) computed once."""
    cross = np.flatnonzero((np.diff(np.sign(L.imag)) != 0) & (L.real[:-1] < 0))
    gm1 = float(np.min(1.0 / np.abs(L[cross]))) if cross.size else math.inf
    mag = np.abs(L)
    pm_all = np.remainder(np.degrees(np.angle(L)), 360.0) - 180.0
    peaks = np.flatnonzero((mag[1:-1] >= mag[:-2]) & (mag[1:-1] >= mag[2:])) + 1

    def margins(g: float) -> tuple[float, float]:
        gc = np.flatnonzero(np.diff(np.sign(mag - 1.0 / g)) != 0)
        at = np.concatenate([gc, peaks[mag[peaks] > NEAR_CROSSING / g]])
        return gm1 / g, (float(pm_all[at].min()) if at.size else math.inf)

    return margins


def _gain_test(loops: np.ndarray, slopes, gm_target: float, pm_target: float):
    """Whether ``g k L`` meets both targets by :func:`_margins_grid` for every row
    ``L`` of ``loops`` and every ``k`` of ``slopes``, as a function of ``g`` in
    ``[1e-6 top, top]``, ``top`` the gain at which the least gain margin is
    ``gm_target`` (it scales as ``1/g``), with what does not depend on ``g``
    reduced once: the crossings whose phase margin misses ``pm_target`` as
    intervals of ``|L|`` (``|g k L|`` crosses 1 in grid interval ``i`` exactly
    when ``1/(g k)`` lies between its ends) and the peaks that would count as
    crossings as their largest magnitude; where ``|L|`` is too small to cross
    at ``top`` the phase is not needed. Returns ``(top, ok)``."""
    k = np.asarray(slopes, dtype=float)
    mag = np.abs(loops)
    cross = (np.diff(np.sign(loops.imag), axis=1) != 0) & (loops.real[:, :-1] < 0)
    inv = np.where(cross, 1.0 / np.where(cross, mag[:, :-1], 1.0), math.inf).min(axis=1)
    gm1 = float((inv[:, None] / k[None, :]).min())
    top = gm1 / gm_target if math.isfinite(gm1) else 1e6 / float(k.max())
    # below half of NEAR_CROSSING / (top k): no crossing, no peak counted, at any g <= top
    floor = 0.5 * NEAR_CROSSING / (top * float(k.max()))
    near = mag >= floor
    need = near.copy()
    need[:, :-1] |= near[:, 1:]
    bad = np.zeros(mag.shape, dtype=bool)
    with np.errstate(invalid="ignore"):
        pm = np.remainder(np.degrees(np.angle(loops[need])), 360.0) - 180.0
        bad[need] = ~(pm >= pm_target)
    lo, hi = np.minimum(mag[:, :-1], mag[:, 1:]), np.maximum(mag[:, :-1], mag[:, 1:])
    keep = bad[:, :-1] & (lo < hi)
    starts, ends = _union(lo[keep], hi[keep])
    core = mag[:, 1:-1]
    peak = (core >= mag[:, :-2]) & (core >= mag[:, 2:]) & bad[:, 1:-1]
    peak_max = float(core[peak].max()) if peak.any() else -math.inf
    inv = inv[:, None]

    def ok(g: float) -> bool:
        if not np.all(inv / (g * k) >= gm_target):
            return False
        for gk in g * k:
            c = 1.0 / gk
            if peak_max > NEAR_CROSSING / gk:
                return False
            i = int(np.searchsorted(starts, c, side="right")) - 1
            if i >= 0 and c <= ends[i]:
                return False
        return True

    return top, ok


def _union(lo: np.ndarray, hi: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """The closed intervals ``[lo_i, hi_i]`` merged into sorted disjoint ones,
    as their ``(starts, ends)``."""
    order = np.argsort(lo, kind="stable")
    lo, hi = lo[order], hi[order]
    reach = np.maximum.accumulate(hi)
    new = np.ones(lo.size, dtype=bool)
    new[1:] = lo[1:] > reach[:-1]
    starts = lo[new]
    ends = reach[np.r_[np.flatnonzero(new)[1:] - 1, lo.size - 1]] if lo.size else hi
    return starts, ends


def _pid_unit(a: float, b: float, z: np.ndarray) -> np.ndarray:
    """``Gc / ki`` for ``kp = a ki``, ``kd = b ki``."""
    return a + z / (z - 1.0) + b * (z - 1.0) / z


def _stable(G: DiscreteTF, pid: PID, k: float) -> bool:
    Gk = DiscreteTF(np.asarray(G.num) * k, G.den, G.dt)
    return bool(np.abs(np.roots(closed_loop_polynomial(Gk, pid))).max() < 1.0)


def _tune_pid(
    G: DiscreteTF, slopes, frequency: float, gm_min: float, pm_min: float, variants=(), filters=()
):
    """The PID of least sensitivity at ``frequency`` on ``G`` (nominal slope) that
    meets the margins at every slope of H, on ``G`` and on each of ``variants``
    (the same stage with its modes moved, for a robust design), each behind the
    feedback ``filters`` (the loop ``C N G``)."""
    dt = G.dt
    _, z = _grid(dt)
    loops = [loop_plant(g, filters) for g in (G, *variants)]
    Gzs = np.array([g(z) for g in loops])
    zf = np.array([np.exp(1j * 2 * math.pi * frequency * dt)])
    Gf = loops[0](zf)[0]
    # a little headroom, so python-control's interpolated margins meet the targets too
    gm_target, pm_target = gm_min * (1 + MARGIN_HEADROOM), pm_min + 100 * MARGIN_HEADROOM
    found = []
    for a in KP_RATIOS:
        for b in KD_RATIOS:
            top, ok = _gain_test(_pid_unit(a, b, z) * Gzs, slopes, gm_target, pm_target)
            # the gain margin bounds g exactly; bisect below it
            lo, hi = top * 1e-6, top
            if not ok(lo):
                continue
            if ok(hi):
                lo = hi
            for _ in range(PID_BISECTIONS):
                mid = math.sqrt(lo * hi)
                lo, hi = (mid, hi) if ok(mid) else (lo, mid)
            found.append((a, b, lo))

    def sensitivity(a, b, g):
        return abs(1.0 / (1.0 + g * slopes[1] * _pid_unit(a, b, zf)[0] * Gf))

    # the least sensitivity among the stable ones (the first found of equals)
    for a, b, g in sorted(found, key=lambda f: sensitivity(*f)):
        pid = PID(a * g, g, b * g, dt)
        if all(_stable(v, pid, k) for v in loops for k in slopes):
            return pid
    raise ParameterError(
        f"gain_margin: no PID in the search meets a gain margin of {gm_min:g} and a "
        f"phase margin of {pm_min:g} degrees on the identified loop"
    )


def _pc_margins(G: DiscreteTF, pid: PID, k: float) -> tuple[float, float, float, float]:
    """python-control's margins of ``Gc k G`` (its frequency-response method, on
    ``MARGIN_POINTS`` frequencies in (0, Nyquist)), the worst over every crossing:
    ``(gain margin, phase margin in degrees, phase and gain crossover in Hz)``. Its
    polynomial method finds spurious crossings at z = 1 (the integrator) here."""
    w = np.linspace(0.0, math.pi, MARGIN_POINTS + 2)[1:-1] / G.dt
    _, g = G.freqresp(w)
    _, c = pid.freqresp(w)
    return _frd_margins(k * g * c, w)


def _frd_margins(L: np.ndarray, w: np.ndarray) -> tuple[float, float, float, float]:
    """:func:`_pc_margins` of a loop's response ``L`` at ``w`` (rad/s)."""
    control = _control()
    gms, pms, _, w180, wc, _ = control.stability_margins(control.frd(L, w), returnall=True)
    i = int(np.argmin(gms)) if len(gms) else None
    j = int(np.argmin(pms)) if len(pms) else None
    to_hz = 1.0 / (2 * math.pi)
    return (
        math.inf if i is None else float(gms[i]),
        math.inf if j is None else float(pms[j]),
        math.nan if i is None else float(w180[i]) * to_hz,
        math.nan if j is None else float(wc[j]) * to_hz,
    )


def _margin_rows(loop, slopes) -> list[dict[str, float]]:
    """One row of margins per slope of H; ``loop(k)`` -> the margins' 4-tuple."""
    out = []
    for name, k in zip(("smallest", "nominal", "largest"), slopes, strict=True):
        gm, pm, f180, fc = loop(k)
        out.append(
            dict(
                slope=name,
                k=k,
                gain_margin=gm,
                phase_margin=pm,
                phase_crossover_hz=f180,
                gain_crossover_hz=fc,
            )
        )
    return out


def _margins(G: DiscreteTF, pid: PID, slopes) -> list[dict[str, float]]:
    """The margins of the tuned loop at each slope of H, from python-control."""
    return _margin_rows(lambda k: _pc_margins(G, pid, k), slopes)


def _frf_margins(frf, pid: PID, slopes) -> list[dict[str, float]]:
    """The same rows on the measured FRF (its excited lines only)."""
    w = 2 * math.pi * frf.frequency_hz
    _, c = pid.freqresp(w)
    return _margin_rows(lambda k: _frd_margins(k * c * frf.response, w), slopes)


def _judge(G, frf, pid: PID, slopes, gm_min: float, pm_min: float, filters=()):
    """The tuned PID judged on the worse of the model ``G`` and the measured FRF,
    each behind the feedback ``filters``:
    when the FRF's gain margin is the smaller and short of ``gm_min``, the PID's
    gains are scaled down to meet it there (a gain margin scales as 1/gain); a
    phase margin short of ``pm_min`` on either is refused, naming both figures.
    Returns the PID and the margin rows on G and on the FRF."""
    pid = _frf_scaled(frf, pid, slopes, gm_min, filters)
    return (pid, *_judged(G, frf, pid, slopes, gm_min, pm_min, filters))


def _frf_scaled(frf, pid: PID, slopes, gm_min: float, filters=()) -> PID:
    """The first step of :func:`_judge`: the PID scaled down to meet ``gm_min`` on
    the measured FRF (at H's largest slope, where the gain margin is least)."""
    frf = loop_frf(frf, filters)
    if frf is None:
        return pid
    w = 2 * math.pi * frf.frequency_hz
    _, c = pid.freqresp(w)
    gm = _frd_margins(max(slopes) * c * frf.response, w)[0]
    if not gm < gm_min:
        return pid
    f = gm / (gm_min * (1 + MARGIN_HEADROOM))
    return PID(pid.kp * f, pid.ki * f, pid.kd * f, pid.dt)


def _judged(G, frf, pid: PID, slopes, gm_min: float, pm_min: float, filters=()):
    """The second step of :func:`_judge`: the margin rows of ``pid`` on G and on
    the FRF, a margin short of its least on either refused."""
    G, frf = loop_plant(G, filters), loop_frf(frf, filters)
    margins = _margins(G, pid, slopes)
    if frf is None:
        return margins, []
    rows = _frf_margins(frf, pid, slopes)
    for key, least, unit in (("gain_margin", gm_min, ""), ("phase_margin", pm_min, " degrees")):
        on_g = min(r[key] for r in margins)
        on_frf = min(r[key] for r in rows)
        if min(on_g, on_frf) < least:
            raise ParameterError(
                f"{key}: the tuned PID's {key.replace('_', ' ')} is {on_frf:.3g}{unit} on the "
                f"measured FRF and {on_g:.3g}{unit} on the identified G; expected at least "
                f"{least:g}{unit} on both"
            )
    return margins, rows


# -------------------------------------------------------------------- RC


def _steady_error(D: np.ndarray, Pz, Cz, rc_terms) -> np.ndarray:
    """One period of the linear loop's steady-state error for the periodic
    disturbance with spectrum ``D`` (FFT of one period)."""
    with np.errstate(invalid="ignore"):
        L = Pz * Cz
    if rc_terms is not None:
        L = L * (1.0 + rc_terms)
    with np.errstate(divide="ignore", invalid="ignore"):
        E = D / (1.0 + L)
    E[~np.isfinite(E)] = 0.0
    return np.fft.ifft(E).real


def _rc_search(
    G,
    frf,
    pid,
    slopes,
    r_period,
    compensate,
    k_fraction,
    cutoffs,
    m1_range,
    variants=(),
    filters=(),
):
    """The RC candidates, each bounded on ``G`` (and each of ``variants``) and on
    the measured FRF behind the feedback ``filters``, ranked by the linear
    loop's steady-state error for the periodic error ``R (1 - G)`` when
    ``compensate`` (what a static ``H^-1`` leaves), else ``R``."""
    dt = G.dt
    N = r_period.size
    zk = np.exp(2j * math.pi * np.arange(N) / N)
    Gk = G(zk)
    loops = [loop_plant(g, filters) for g in (G, *variants)]
    frf = loop_frf(frf, filters)
    Lk = loops[0](zk)
    with np.errstate(divide="ignore", invalid="ignore"):  # the integrator at z = 1
        Ck = pid.tf()(zk)
    R = np.fft.fft(r_period)
    D = R * (1.0 - Gk) if compensate else R
    span = float(np.ptp(r_period))
    cutoffs = [fc for fc in cutoffs if 0 < fc < 0.5 / dt]
    # the bound depends on Q and the loop, not on the lead m1 (m2 = 0)
    rc1s = [RepetitiveControl(N, 1.0, q_from_cutoff(fc, dt), 0, 0, dt=dt) for fc in cutoffs]
    limits = np.min(
        [
            rc_gain_limits(DiscreteTF(np.asarray(v.num) * k, v.den, dt), pid, rc1s)
            for v in loops
            for k in slopes
        ],
        axis=0,
        initial=math.inf,
    )
    rows = []
    for fc, rc1, kmax in zip(cutoffs, rc1s, limits, strict=True):
        a, b = rc1.q
        Qk = a / (zk + b)
        kmax = float(kmax)
        kfrf = math.inf
        if frf is not None:
            kfrf = min(rc_bound_on_lines(frf, pid, rc1, k, dt) for k in slopes)
        kmax = min(kmax, kfrf)
        if not (math.isfinite(kmax) and kmax > 0):
            continue
        for m1 in m1_range:
            if N < m1 + 2:
                continue
            k_rc = k_fraction * kmax
            lead = Qk * zk**m1
            with np.errstate(divide="ignore", invalid="ignore"):
                terms = k_rc * lead / (1.0 - lead)
            e = _steady_error(D, slopes[1] * Lk, Ck, terms)
            rows.append(
                dict(
                    m1=m1,
                    cutoff_hz=fc,
                    k_rc_max=kmax,
                    k_rc_max_frf=kfrf,
                    k_rc=k_rc,
                    linear_e_max=100 * float(np.abs(e).max()) / span,
                    e_max=None,
                    e_rms=None,
                )
            )
    if not rows:
        raise ParameterError("frequency: no repetitive controller in the search is stable")
    rows.sort(key=lambda r: r["linear_e_max"])
    return rows


# ---------------------------------------------------------------- design


@dataclass(eq=False)
class Design:
    """What :func:`design` returns: the identified model, the tuned controller and
    its predicted errors.

    Attributes
    ----------
    controller : Controller
        The controller to deploy (:class:`hystcomp.Controller`): the PID, the RC
        (unless ``rc=False``), the compensator ``H^-1`` (unless
        ``compensator=False``), the sample time, delay, command limits and units.
    hysteresis : BestFit
        Every hysteresis family's fit and validation errors.
    H : Operator
        The chosen hysteresis model (command units to output units, static).
    compensator : Operator
        Its inverse, the controller's feedforward.
    H_method : str
        The method that fitted it.
    dynamics : Fit
        The fit of ``G`` (through ``H``), with ``dynamics_rows`` every order tried.
    G : DiscreteTF
        The identified dynamics (DC gain near 1).
    delay : int
        The input delay of ``G``, samples (the controller's preview).
    slopes : tuple of float
        Smallest, nominal and largest local slope of ``H`` (output per command unit).
    pid : PID
        The tuned PID.
    margins : list of dict
        Gain and phase margins (python-control) of the PID loop at each slope.
    rc : RepetitiveControl
        The chosen repetitive controller (also when ``rc=False``, for the table).
    stability : RcStability
        Its :func:`~hystcomp.rc_stability` verdict at the nominal slope.
    rc_rows : list of dict
        The RC candidates: ``m1``, ``cutoff_hz``, ``k_rc_max``, ``k_rc``, the
        linear steady-state ``linear_e_max`` and, for the simulated ones, the
        predicted ``e_max``, ``e_rms``.
    table : list of dict
        The predicted Table I, then the rows ``"PID+FF"`` and ``"PID+RC+FF"``
        (``FEEDFORWARD_CONTROLLERS``): ``controller``, ``e_max``, ``e_rms`` (percent of the
        scan range, last period).
    reference : numpy.ndarray
        The predicted scan (output units).
    loops : dict
        Controller name -> ``(y, u, e)`` of its predicted scan.
    settings : dict
        The arguments and the figures the choices used.
    dynamics_rows : list of dict
        Every order of ``G`` tried: ``na``, ``nb``, ``nk``, its errors, ``stable``.
    noise_rms : float
        The measured sensor noise, output units rms (also ``settings["noise_rms"]``;
        ``settings["model_error_rms"]`` is the rms of G's validation residual).
    frf : object or None
        The measured frequency response of G at the multisine's excited lines,
        from the periodic data: arrays ``frequency_hz``, ``response`` (complex)
        and its ``std``, and ``periods`` averaged; ``None`` when the dynamics
        segment is not the multisine.
    frf_margins : list of dict
        The rows of :attr:`margins` computed on the measured FRF times each slope
        of H (empty without an FRF). The design meets the stated margins on both.
    feedforward : PeriodicFeedforward
        The periodic inversion of ``G`` for the scan (:func:`periodic_feedforward`)
        that the table's ``"PID+FF"`` and ``"PID+RC+FF"`` rows feed the
        compensator, and the deployed controller with ``feedforward=True``: its
        ``v``, band and refused harmonics.
    filters : tuple of Biquad
        The feedback filters the design chose (empty: none), on the tracking
        error before the RC and the PID of every controller it builds; the PID,
        the RC, the margins and the predictions are all on the loop ``C N G``.
    damping_loop : tuple of Biquad
        The damping loop the design chose (empty: none), the controller's
        ``damping``: its output added to the compensator's input, so that the
        feedback sees ``N G / (1 + G D)`` (every margin and prediction is on
        that loop).
    damping : list of dict
        The damping filters and loops tried (notches and a positive position
        feedback loop at G's first lightly damped mode; empty when it has none
        or with ``damping=False``),
        the first row the loop without: ``filters`` (text), ``kept``, the
        deployed controller's predicted nominal ``e_max`` and ``worst_e_max``
        over the uncertainty set of :meth:`robustness` (its nominal and
        vertices), the ``worst_at`` scales, the loop's ``pid`` (its parameters),
        its deployed ``controller`` and ``note`` (why it was not kept, or ``""``).
    """

    controller: Any
    hysteresis: Any
    H: Any
    compensator: Any
    H_method: str
    dynamics: Any
    G: DiscreteTF
    delay: int
    slopes: tuple
    pid: PID
    margins: list
    rc: RepetitiveControl
    stability: Any
    rc_rows: list
    table: list
    reference: np.ndarray
    loops: dict = field(default_factory=dict)
    settings: dict = field(default_factory=dict)
    dynamics_rows: list = field(default_factory=list)
    noise_rms: float = math.nan
    frf: Any = None
    frf_margins: list = field(default_factory=list)
    feedforward: Any = None
    filters: tuple = ()
    damping: list = field(default_factory=list)
    damping_loop: tuple = ()
    # the identification and options design() tuned from, for retarget()
    _retune: Any = field(default=None, repr=False)

    @property
    def _blocks(self) -> tuple:
        """The feedback filters then the damping loop's blocks, as the design's
        loop functions take them (:func:`loop_plant`)."""
        return (*self.filters, *(DampingLoop(b) for b in self.damping_loop))

    def retarget(self, frequency: float) -> Design:
        """The design re-tuned for triangle scans at another ``frequency`` from
        the same identification (``H``, ``G``, the FRF and the noise): a new
        PID, RC and predicted table (and, for a design with ``damping=True``,
        the damping filters chosen again), in a fraction of the
        identification's time.

        Parameters
        ----------
        frequency : float
            Triangle scan frequency, Hz (below a quarter of the sample rate).

        Returns
        -------
        Design
            The design at ``frequency``; this one is unchanged.

        Raises
        ------
        ParameterError
            A bad frequency, or no controller meeting the margins there.
        """
        if self._retune is None:
            raise ParameterError("frequency: this design holds no identification to re-tune")
        req, model, options = self._retune
        f = _frequency(frequency, req.dt)
        return _tune(dataclasses.replace(req, frequency=f), model, options)

    def robustness(self, frequency_scales=(0.8, 1.2), damping_scales=(0.5, 2.0)) -> list[dict]:
        """The deployed controller when the stage's modes move: its margins and
        predicted error with every lightly damped mode of ``G`` at each pair of
        a frequency scale and a damping scale (the zeros and the static gain
        kept), beside the nominal; the loop is ``C N G``, with the design's
        feedback :attr:`filters` ``N``.

        Each row: ``frequency_scale``, ``damping_scale`` (1, 1 for the nominal,
        first), the least ``gain_margin`` and ``phase_margin`` over the slopes of
        H, ``stable`` (at every slope, and the predicted scan bounded), and the
        predicted ``e_max``, ``e_rms`` (percent of the scan range, last period,
        the same scan and noise as :attr:`table`; infinite when it diverges).

        Parameters
        ----------
        frequency_scales : array_like, optional
            Scales of every mode's natural frequency (> 0).
        damping_scales : array_like, optional
            Scales of every mode's damping ratio (> 0; capped at 0.99).

        Returns
        -------
        list of dict
            The nominal, then every pair of scales.
        """
        from ._robust import robustness  # deferred: the analysis is on demand

        return robustness(self, frequency_scales, damping_scales)

    @property
    def frf_disagreement(self) -> dict | None:
        """Where the kept ``G`` departs from the measured FRF by more than three
        standard deviations and 10 % of it: ``lines`` (the excited lines),
        ``outside`` (how many depart), ``bands_hz`` (the consecutive ones, as
        ``(f_lo, f_hi)``), ``median_relative`` and ``median_sigmas`` (the median
        error over ``|FRF|`` and in standard deviations); None without a
        measured FRF."""
        return None if self.frf is None else frf_disagreement(self.frf, self.G)

    @property
    def plant(self) -> Series:
        """The identified plant the predictions ran on, as one model file.

        ``Series(H, G, Affine(1, output_offset))`` (command to measured output),
        at the recording's sample time; ``hystcomp design -o c.json`` writes it
        as ``c.plant.json`` for :func:`~hystcomp.commissioning.check_controller`.
        """
        offset = float(self.settings.get("output_offset", 0.0))
        return Series(self.H, self.G, Affine(1.0, offset)).with_meta(
            dt=float(self.settings["dt"]),
            provenance={"method": f"hystcomp design (H: {self.H_method})"},
        )

    def row(self, controller: str) -> dict:
        """The predicted row of one controller of the table.

        Parameters
        ----------
        controller : str
            ``"PID"``, ``"PID+H^-1"``, ``"PID+RC"``, ``"PID+RC+H^-1"``, ``"PID+FF"``
            or ``"PID+RC+FF"``.

        Returns
        -------
        dict
            ``controller``, ``e_max``, ``e_rms``; the feedforward rows also
            ``e_max_nominal`` (on the chosen H alone) and ``models`` (the
            hysteresis models their worst case is taken over).

        Raises
        ------
        ParameterError
            No such controller.
        """
        for r in self.table:
            if r["controller"] == controller:
                return r
        raise ParameterError(
            f"controller: expected one of {', '.join(r['controller'] for r in self.table)}, "
            f"got {controller!r}"
        )

    def controller_for(self, name: str) -> Controller:
        """The controller of one row of the table, built from this design's parts
        (``"PID"`` is what ``design(..., rc=False, compensator=False)`` deploys:
        the tuning does not depend on those options).

        Parameters
        ----------
        name : str
            ``"PID"``, ``"PID+H^-1"``, ``"PID+RC"``, ``"PID+RC+H^-1"``, ``"PID+FF"``
            or ``"PID+RC+FF"`` (the last two with :attr:`feedforward`'s period).

        Returns
        -------
        Controller
            A new controller at rest.

        Raises
        ------
        ParameterError
            No such controller.
        """
        rc, comp, ff = _structure(name, "name")
        s = self.settings
        return _controller(
            self.pid,
            self.rc if rc else None,
            self.compensator if comp else None,
            s["dt"],
            self.delay,
            s["u_min"],
            s["u_max"],
            s["units"],
            self._blocks,
            self.slopes[1],
            feedforward=self.feedforward.v if ff else None,
        )

    def preview_controller(self, past: int = 128, ahead: int = 128) -> Controller:
        """A controller for general (not periodic) references known ``ahead``
        samples in advance: the PID, the compensator ``H^-1`` and a preview
        filter, the stable inversion of ``G`` with preview
        (:func:`preview_filter`; band-limited as :attr:`feedforward`, or lower
        where the taps cannot hold the inverse: the first of that band times 1,
        3/4, 1/2, 3/8, 1/4 at which the filter through ``G`` is within 1 % of
        the band-limited reference, median over the band), run with
        :meth:`~hystcomp.Controller.step_window` (in C
        ``hystcomp_controller_step_window``). No RC (the reference is not
        periodic); ``G``'s output offset is left to the feedback.

        Parameters
        ----------
        past, ahead : int, optional
            Taps on past references, and on the current and future ones (the
            window it takes).

        Returns
        -------
        Controller
            A new controller at rest.

        Raises
        ------
        ParameterError
            No band in which ``past + ahead`` taps hold the inverse (named
            ``ahead``: give more taps).
        """
        s = self.settings
        taps = _preview_taps(self.G, self.feedforward.band_hz, past, ahead)
        return _controller(
            self.pid,
            None,
            self.compensator,
            s["dt"],
            self.delay,
            s["u_min"],
            s["u_max"],
            s["units"],
            self._blocks,
            self.slopes[1],
            preview_taps=taps,
            preview_past=past,
        )

    @property
    def name(self) -> str:
        """The table's name of the deployed controller (``"PID+RC+H^-1"``, ...)."""
        s = self.settings
        return _label(s["rc"], s["compensator"], s.get("feedforward", False))

    @property
    def predicted(self) -> dict:
        """The predicted row of the deployed controller."""
        return self.row(self.name)

    def summary(self) -> str:
        """The design in a few lines: H, G, PID, margins, RC and the table.

        Returns
        -------
        str
            The text (also ``str(design)``).
        """
        s = self.settings
        lines = [
            f"H: {self.H_method} (validation e_rms "
            f"{self.hysteresis.fits[self.H_method].val_e_rms:.3f} %)",
            f"G: {self.dynamics.method}, delay {self.delay} samples "
            f"(validation e_rms {self.dynamics.val_e_rms:.3f} %)",
            f"PID: kp {self.pid.kp:.4g}, ki {self.pid.ki:.4g}, kd {self.pid.kd:.4g}",
        ]
        for m, f in zip(self.margins, self.frf_margins or [None] * 3, strict=True):
            lines.append(
                f"  {m['slope']:>8} slope of H: gain margin {m['gain_margin']:.3g}, "
                f"phase margin {m['phase_margin']:.1f} deg"
                + (
                    ""
                    if f is None
                    else f" (measured FRF: {f['gain_margin']:.3g}, {f['phase_margin']:.1f} deg)"
                )
            )
        lines.append(
            f"RC: N {self.rc.period}, m1 {self.rc.m1}, Q cut-off {s['cutoff_hz']:g} Hz, "
            f"k_rc {self.rc.k_rc:.4g} = {s['k_rc_fraction']:g} x bound {s['k_rc_max']:.4g}"
        )
        tracked = s.get("rc_frequency", s["frequency"])
        if abs(tracked - s["frequency"]) > 1e-9 * s["frequency"]:
            lines.append(
                f"the RC's period is {self.rc.period} samples: it tracks {tracked:.9g} Hz, "
                f"not the {s['frequency']:g} Hz asked (not a whole number of samples)"
            )
        if self.damping:
            kept = next(r for r in self.damping if r["kept"])
            lines.append(
                f"damping kept: {kept['filters']} (worst predicted e_max over the moved "
                f"modes {kept['worst_e_max']:.4g} %; without filters "
                f"{self.damping[0]['worst_e_max']:.4g} %)"
            )
        ff = self.feedforward
        if ff is not None:
            lines.append(
                f"FF: G inverted at {ff.harmonics} harmonics of the scan up to {ff.band_hz:g} Hz "
                f"({ff.band_reason})"
                + (f"; {len(ff.refused)} refused (|G| too small)" if ff.refused else "")
                + (
                    f"; the least mean-square inversion over G and {ff.uncertainty} plants "
                    "with its modes moved"
                    if ff.uncertainty
                    else ""
                )
            )
        lines.append(f"predicted at {s['frequency']:g} Hz (last period, % of scan range):")
        for r in self.table:
            mark = "*" if r["controller"] == self.name else " "
            lines.append(
                f" {mark} {r['controller']:<12} e_max {r['e_max']:7.3f}   e_rms {r['e_rms']:7.3f}"
            )
        return "\n".join(lines)

    def __str__(self) -> str:
        return self.summary()

    def report(self, out, *, force: bool = False):
        """Write the design report (``report.html``, ``report.md`` and figures).

        Parameters
        ----------
        out : str or pathlib.Path
            The folder (created if missing).
        force : bool, optional
            Replace write-protected report files.

        Returns
        -------
        pathlib.Path
            The path of ``report.html``.
        """
        from ._design_report import write_report  # deferred: matplotlib is optional

        return write_report(self, out, force=force)


def _controller(
    pid, rc, compensator, dt, delay, lo, hi, units, filters=(), slope=1.0, **inputs
) -> Controller:
    """The design's controller of these parts: the blocks ``filters`` (its
    feedback filters and damping loop) and (``inputs``) the optional
    ``feedforward`` or preview filter. The damping loop is designed through the
    compensator (its output in the compensator's input units); without one its
    first block is divided by the nominal ``slope`` of H, the compensator's
    small-signal gain, so that the loop the linear part sees is the same."""
    filters, damping_blocks = split(filters)
    if damping_blocks and compensator is None:
        q = damping_blocks[0]
        first = Biquad(*(np.asarray(q.num) / slope), *q.den[1:], q.dt)
        damping_blocks = (first, *damping_blocks[1:])
    return Controller(
        pid,
        rc,
        compensator,
        dt=dt,
        delay=delay,
        u_min=lo,
        u_max=hi,
        units=units,
        filters=list(filters) or None,
        damping=list(damping_blocks) or None,
        **inputs,
    )


def _structure(name: str, parameter: str = "controller") -> tuple[bool, bool, bool]:
    """``(rc, compensator, feedforward)`` of a row's label: one of
    :data:`~hystcomp.control.CONTROLLERS` or :data:`FEEDFORWARD_CONTROLLERS`."""
    if name in FEEDFORWARD_CONTROLLERS:
        return "+RC" in name, True, True
    try:
        rc, comp = controller_structure(name, parameter)
    except ParameterError:
        raise ParameterError(
            f"{parameter}: expected one of {', '.join(CONTROLLERS + FEEDFORWARD_CONTROLLERS)}, "
            f"got {name!r}"
        ) from None
    return rc, comp, False


def _label(rc: bool, compensator: bool, feedforward: bool) -> str:
    """The table's label of a structure."""
    if feedforward:
        return "PID+RC+FF" if rc else "PID+FF"
    return ControllerStructure(rc, compensator).label


def _inversion_limits(G: DiscreteTF, band_hz, min_gain) -> tuple[float, float, float]:
    """An inversion's band and gain floor checked (named), and ``|G(1)|``."""
    band = as_float("band_hz", band_hz)
    if not band > 0:
        raise ParameterError(f"band_hz: expected a frequency > 0, got {band:g}")
    floor = as_float("min_gain", min_gain)
    if not floor > 0:
        raise ParameterError(f"min_gain: expected a fraction > 0, got {floor:g}")
    g0 = abs(complex(G(np.array([1.0 + 0j]))[0]))
    if not (math.isfinite(g0) and g0 > 0):
        raise ParameterError("G: expected a finite, non-zero static gain to invert")
    return band, floor, g0


@dataclass(frozen=True)
class PeriodicFeedforward:
    """What :func:`periodic_feedforward` returns.

    Attributes
    ----------
    v : numpy.ndarray
        One period of the wanted output of ``H`` (the compensator's input,
        output units), sample 0 with the reference's sample 0.
    band_hz : float
        The highest harmonic inverted may lie at this frequency (Hz).
    band_reason : str
        Why the band ends there.
    harmonics : int
        How many harmonics (above DC) were inverted.
    refused : list of dict
        The harmonics inside the band left out, each ``frequency_hz``, ``gain``
        (``|G|`` there) and ``reason``.
    uncertainty : int
        How many plants besides ``G`` the inversion is the least mean-square
        error over (0: the exact inversion of ``G``).
    """

    v: np.ndarray
    band_hz: float
    band_reason: str
    harmonics: int
    refused: list
    uncertainty: int = 0


def periodic_feedforward(
    G: DiscreteTF,
    r_period,
    *,
    output_offset: float = 0.0,
    band_hz: float,
    band_reason: str = "",
    min_gain: float = FF_MIN_GAIN,
    uncertainty=(),
    damping=(),
) -> PeriodicFeedforward:
    """The exact periodic inversion of the linear dynamics ``G`` for one period of
    a periodic reference: the wanted output ``v`` of the hysteresis such that
    ``G v + output_offset`` is the reference at every harmonic inverted.

    With ``N = len(r_period)``, ``R_k`` the DFT of ``r_period - output_offset``
    and ``w_k = 2 pi k / N``: ``V_k = R_k / G(e^{j w_k})`` at the harmonics up to
    ``band_hz`` where ``|G|`` is at least ``min_gain`` times its static gain, 0
    elsewhere; ``v = IDFT(V)``. In steady state the periodic ``v`` through ``G``
    gives exactly the band-limited reference. ``G``'s delay is in its phase, so
    ``v`` leads the reference by it: fed sample by sample from the period's start
    (:class:`~hystcomp.Controller` with ``feedforward=v``), it needs no
    preview.

    With an ``uncertainty`` set (other plants ``G_t`` the stage may be, e.g.
    ``G`` with its modes moved) each harmonic's ``V_k`` is instead the one of
    least mean-square error over ``G`` and the set: the error the loop leaves
    at a harmonic is ``(R_k - G_t V_k) / (1 + G_t D_k)`` (``D`` the controller's
    ``damping`` loop, 0 without), so ``V_k = sum_t w_t conj(G_t) R_k / sum_t w_t
    |G_t|^2`` with ``w_t = 1 / |1 + G_t D_k|^2``. Where the plants agree it is
    ``R_k / G``; near a mode whose frequency is uncertain it does not invert a
    resonance that may not be there, the case Devasia, "Should model-based
    inverse inputs be used as feedforward under plant uncertainty?", shows an
    exact inverse to be worse than none.

    Parameters
    ----------
    G : DiscreteTF
        The identified dynamics, at the reference's sample time.
    r_period : array_like
        One period of the reference (1-D, at least 4 samples), output units.
    output_offset : float, optional
        The constant the plant adds to ``G``'s output.
    band_hz : float
        The highest harmonic inverted (Hz, > 0).
    band_reason : str, optional
        Why the band ends there (kept in the result).
    min_gain : float, optional
        Harmonics where ``|G|`` is below this fraction of ``|G(1)|`` are refused.
    uncertainty : list of DiscreteTF, optional
        Other plants the stage may be, at ``G``'s sample time (above; empty:
        the exact inversion of ``G``).
    damping : list of Biquad, optional
        The controller's damping loop's blocks, which weigh the set (above).

    Returns
    -------
    PeriodicFeedforward
        ``v``, the band, the harmonics inverted and those refused with the reason.

    Raises
    ------
    ParameterError
        A reference that is too short or not finite, a band or gain floor that is
        not a positive number, or a ``G`` without static gain.
    """
    r = as_1d("r_period", r_period)
    if r.size < 4:
        raise ParameterError(f"r_period: expected at least 4 samples, got {r.size}")
    band, floor, g0 = _inversion_limits(G, band_hz, min_gain)
    N, dt = r.size, G.dt
    R = np.fft.rfft(r - as_float("output_offset", output_offset))
    k = np.arange(R.size)
    f = k / (N * dt)
    Gk = G(np.exp(2j * math.pi * k / N))
    in_band = f <= band
    tiny = in_band & (np.abs(Gk) < floor * g0)
    keep = in_band & ~tiny
    V = np.zeros_like(R)
    V[keep] = _inverted(R[keep], Gk[keep], k[keep], N, G, uncertainty, damping)
    present = np.abs(R) > 1e-12 * np.abs(R).max()  # a triangle has no even lines
    refused = [
        dict(
            frequency_hz=float(f[i]),
            gain=float(abs(Gk[i])),
            reason=f"|G| = {abs(Gk[i]):.3g} is below {floor:g} x its static gain {g0:.3g}",
        )
        for i in np.flatnonzero(tiny & present)
    ]
    return PeriodicFeedforward(
        v=np.fft.irfft(V, n=N),
        band_hz=band,
        band_reason=band_reason,
        harmonics=int(np.count_nonzero(keep & present & (k > 0))),
        refused=refused,
        uncertainty=len(uncertainty),
    )


def _inverted(R, Gk, k, N: int, G: DiscreteTF, uncertainty, loop) -> np.ndarray:
    """``V_k`` of :func:`periodic_feedforward` at the harmonics ``k``: ``R / G``,
    or the least mean-square inversion over ``G`` and the ``uncertainty`` set
    weighed by the damping ``loop``'s blocks."""
    for name, items, kinds in (
        ("uncertainty", uncertainty, (DiscreteTF,)),
        ("damping", loop, (Biquad, DiscreteTF)),
    ):
        expected = " or ".join(k.__name__ for k in kinds)
        if not isinstance(items, list | tuple):
            raise ParameterError(
                f"{name}: expected a list of {expected} blocks, got {type(items).__name__}"
            )
        for i, g in enumerate(items):
            if not isinstance(g, kinds):
                raise ParameterError(
                    f"{name}: expected {expected} blocks, got {type(g).__name__} at {i}"
                )
            same_dt(name, g.dt, G.dt, "G")
    if not len(uncertainty):
        return R / Gk
    z = np.exp(2j * math.pi * k / N)
    gs = np.array([Gk, *(g(z) for g in uncertainty)])
    weights = np.ones(gs.shape)
    if len(loop):
        dk = filters_response(loop, 2 * math.pi * k / (N * G.dt), G.dt)
        weights = 1.0 / np.abs(1.0 + gs * dk) ** 2
    return np.sum(weights * np.conj(gs), axis=0) * R / np.sum(weights * np.abs(gs) ** 2, axis=0)


PREVIEW_GRID = 8192
"""Frequencies (over the whole circle) on which :func:`preview_filter` samples
the inverse of ``G`` before its impulse response is cut to the taps."""


def preview_filter(
    G: DiscreteTF, *, band_hz: float, past: int, ahead: int, min_gain: float = FF_MIN_GAIN
) -> np.ndarray:
    """The taps of a stable inversion of ``G`` with preview, for general references:
    the FIR that a :class:`~hystcomp.Controller`'s ``preview_taps`` holds
    (``preview_past=past``) and ``step_window`` runs.

    The inverse ``W(w) / G(e^{jw})`` is sampled on ``PREVIEW_GRID`` frequencies,
    ``W`` 1 up to 0.8 ``band_hz``, a raised-cosine roll-off to 0 at ``band_hz``
    and 0 where ``|G|`` is below ``min_gain`` of its static gain; its impulse
    response is the stable, non-causal inverse (a zero outside the unit circle
    turns into a response before the reference, a delay into a lead), cut to the
    lags from ``past`` samples back to ``ahead - 1`` ahead. ``v = sum_m h_m
    r_{k+m-past}`` through ``G`` is then the band-limited reference, up to what
    the cut leaves out.

    Parameters
    ----------
    G : DiscreteTF
        The identified dynamics.
    band_hz : float
        Where the inversion ends (Hz, > 0).
    past, ahead : int
        Taps on past references, and on the current and future ones (``ahead >=
        1``: the window :meth:`~hystcomp.Controller.step_window` takes).
    min_gain : float, optional
        Frequencies where ``|G|`` is below this fraction of ``|G(1)|`` are not
        inverted.

    Returns
    -------
    numpy.ndarray
        ``past + ahead`` taps, oldest reference first.

    Raises
    ------
    ParameterError
        A band, gain floor or tap count out of range (named), or a ``G`` without
        static gain.
    """
    band, floor, g0 = _inversion_limits(G, band_hz, min_gain)
    for name, n, least in (("past", past, 0), ("ahead", ahead, 1)):
        if not (isinstance(n, int | np.integer) and least <= n <= PREVIEW_GRID // 4):
            raise ParameterError(
                f"{name}: expected a whole number of taps in [{least}, {PREVIEW_GRID // 4}], "
                f"got {n!r}"
            )
    M = PREVIEW_GRID
    k = np.arange(M // 2 + 1)
    f = k / (M * G.dt)
    Gk = G(np.exp(2j * math.pi * k / M))
    edge = 0.8 * band
    W = np.where(f <= edge, 1.0, 0.5 * (1.0 + np.cos(math.pi * (f - edge) / (band - edge))))
    W[(f > band) | (np.abs(Gk) < floor * g0)] = 0.0
    inverse = np.zeros_like(Gk)
    inverse[W > 0] = W[W > 0] / Gk[W > 0]
    g = np.fft.irfft(inverse, n=M)  # g[i]: the response at lag i, negative lags wrapped
    lags = past - np.arange(past + ahead)
    return g[lags % M]


PREVIEW_BANDS = (1.0, 0.75, 0.5, 0.375, 0.25)
"""The fractions of the feedforward's band :meth:`Design.preview_controller`
tries, in order."""
PREVIEW_RESIDUAL = 0.01
"""The largest median of ``|1 - G T|`` over a preview filter's flat band (``T``
the taps' response) that :meth:`Design.preview_controller` accepts."""


def _preview_taps(G: DiscreteTF, band_hz: float, past: int, ahead: int) -> np.ndarray:
    """The taps of :meth:`Design.preview_controller`: the widest band of
    :data:`PREVIEW_BANDS` at which the cut inverse still inverts ``G``."""
    lags = np.arange(past + ahead) - past
    worst = math.inf
    for frac in PREVIEW_BANDS:
        band = frac * band_hz
        taps = preview_filter(G, band_hz=band, past=past, ahead=ahead)
        w = np.linspace(0.0, 0.8 * band, 256)[1:] * 2 * math.pi * G.dt
        T = np.exp(1j * np.outer(w, lags)) @ taps
        residual = float(np.median(np.abs(1.0 - G(np.exp(1j * w)) * T)))
        if residual <= PREVIEW_RESIDUAL:
            return taps
        worst = min(worst, residual)
    raise ParameterError(
        f"ahead: {past} past and {ahead} ahead taps cannot hold the inverse of G in any "
        f"band down to {PREVIEW_BANDS[-1] * band_hz:g} Hz (best median |1 - G T| "
        f"{worst:.3g}); give more taps"
    )


def _ff_band(G: DiscreteTF, frf) -> tuple[float, str]:
    """Where the periodic inversion stops, and why: with a measured FRF, below the
    band of its highest lines where ``G`` departs from it for good (the model is
    trusted up to there; departures at lower lines are gains the feedback
    removes), else up to its highest line; without one, below
    ``FF_MODE_FRACTION`` of the first lightly damped mode, or half of Nyquist."""
    if frf is not None:
        f = frf.frequency_hz
        top = float(f[-1])
        bands = frf_disagreement(frf, G)["bands_hz"]
        if bands and bands[-1][1] >= top:
            lo = bands[-1][0]
            below = f[f < lo]
            if below.size:
                return float(below[-1]), (
                    f"below {lo:g} Hz, where G departs from the measured FRF up to its last "
                    f"line ({top:g} Hz)"
                )
            return float(f[0]), "G departs from the measured FRF at every line: its first only"
        return top, "the measured FRF's band, where G agrees with it at the highest lines"
    from ._robust import MODE_DAMPING_MAX  # deferred: a cycle (_robust imports _design)

    dt = G.dt
    poles = np.roots(np.asarray(G.den, float)).astype(complex)
    s = continuous(poles[np.abs(poles) > 1e-12], dt)
    modes = [
        abs(p) / (2 * math.pi)
        for p, zeta in zip(s, damping(s), strict=True)
        if abs(p) > 0 and abs(p.imag) > 1e-9 and zeta < MODE_DAMPING_MAX
    ]
    if modes:
        first = min(modes)
        return FF_MODE_FRACTION * first, (
            f"{FF_MODE_FRACTION:g} x the first lightly damped mode of G ({first:.4g} Hz): "
            "no measured FRF to trust the model at its resonance"
        )
    return 0.25 / dt, "half of Nyquist: no measured FRF and no lightly damped mode"


def design(
    u,
    y,
    dt: float,
    frequency: float,
    *,
    rc: bool = True,
    compensator: bool = True,
    gain_margin: float = 2.0,
    phase_margin: float = 45.0,
    k_rc_fraction: float = 0.5,
    segments=None,
    u_min: float | None = None,
    u_max: float | None = None,
    units=None,
    preview: bool | None = None,
    seed: int = 0,
    fit_options: dict | None = None,
    robust: bool = False,
    feedforward: bool = False,
    damping: bool = False,
) -> Design:
    """Design a controller for triangle scans at ``frequency`` from a recording of
    the stage driven by :func:`~hystcomp.excitation`.

    1. ``H``: every hysteresis family of :func:`~hystcomp.identify.fit_best` on the
       hysteresis segment; the best by validation rms error that is complete and
       invertible is kept.
    2. ``G`` and the delay: ARX fits of ``(H[u], y)`` on the dynamics segment
       (Hammerstein), for every order in ``G_ORDERS`` and delay in ``G_DELAYS``,
       then ``G_HIGH_ORDERS`` and output-error fits (``G_OE_ORDERS``) at the best
       delay; the stable one with the least validation rms error is kept. The
       FRF of G at the multisine's lines (``Design.frf``) and the sensor noise
       (``Design.noise_rms``) are measured from the periodic data.
    3. PID: ``kp/ki`` and ``kd/ki`` over a grid, ``ki`` the largest meeting
       ``gain_margin`` and ``phase_margin`` at the smallest, nominal and largest
       local slope of ``H``; the one with the least sensitivity at ``frequency``
       is kept, then judged on the measured FRF too (``Design.frf_margins``): its
       gains scaled down when the FRF's gain margin is short, refused when a
       margin is short on either. The margins reported are python-control's.
    4. RC: period ``N = 1/(frequency dt)``; for each ``m1`` and Q cut-off, ``k_rc =
       k_rc_fraction`` x the exact :func:`~hystcomp.rc_stability` bound (the least
       over the three slopes, on G and on the FRF's lines); the candidates are
       ranked by the linear loop's steady-state error (for the error ``H^-1``
       leaves, ``R (1 - G)``; with ``feedforward=True``, which leaves none on
       the model, for an error in proportion to the reference, ``R``: what the
       RC is then there to reject is the model's error), and the best few
       simulated on the identified model as deployed: the least predicted
       e_max wins, by more than ``RC_TIE`` of it (else the better-ranked).
    5. The four controllers of Shan & Leang's Table I simulated on the identified
       model with the measured sensor noise, each as deployed on a scan (with
       preview), triangle scans at ``frequency`` over the 5th to 95th percentile
       of the recorded output, ``DURATION_S`` long; then ``"PID+FF"`` and
       ``"PID+RC+FF"``, the compensator fed one period of the scan inverted
       through ``G`` at its harmonics (:func:`periodic_feedforward`, up to where
       the measured FRF trusts ``G``: ``Design.feedforward``) in place of the
       previewed reference, on the same simulation.

    Parameters
    ----------
    u, y : array_like
        The recorded command (command units) and output (output units).
    dt : float
        Sample time, seconds.
    frequency : float
        Triangle scan frequency, Hz.
    rc : bool, optional
        Deploy the repetitive controller.
    compensator : bool, optional
        Deploy the feedforward compensator ``H^-1``.
    gain_margin : float, optional
        Least gain margin of the PID loop (a factor; 2 is 6 dB).
    phase_margin : float, optional
        Least phase margin, degrees.
    k_rc_fraction : float, optional
        ``k_rc`` as this fraction of the exact stability bound, in (0, 1).
    segments : Excitation or dict, optional
        Where the ``"hysteresis"`` and ``"dynamics"`` segments lie (samples);
        ``None``: those of a default :func:`~hystcomp.excitation`.
    u_min, u_max : float, optional
        Command limits of the controller (default: the recorded command's range).
    units : dict, optional
        The units the controller carries (passed to :class:`hystcomp.Controller`).
    preview : bool, optional
        Deprecated (warns): the predictions run the controller as it is
        deployed on a scan, with the reference ``delay`` samples ahead
        (``step(r, y, r_ahead)``, as the block form does). ``False`` still
        predicts ``step(r, y)``.
    seed : int, optional
        Seed of the simulated sensor noise of the predictions.
    fit_options : dict, optional
        Options of :func:`~hystcomp.identify.fit_best` (``n``, ``levels``; default
        ``FIT_OPTIONS``, 10 plays and 10 Preisach levels).
    robust : bool, optional
        Tune the PID for the margins, and the RC gain for its stability bound,
        on the identified G and on G with every lightly damped mode moved to the
        vertices of :meth:`Design.robustness`'s default set (frequency x0.8 and
        x1.2, damping x0.5 and x2), not on the nominal alone; the periodic
        feedforward is the least mean-square inversion over G with its modes on
        a grid of that set (``uncertainty=`` of :func:`periodic_feedforward`);
        the predictions stay nominal (:meth:`Design.robustness` gives the rest).
    feedforward : bool, optional
        Deploy the periodic dynamic feedforward (the ``"PID+RC+FF"`` row, or
        ``"PID+FF"`` with ``rc=False``): the controller file holds one period of
        it, played back by sample count from the scan's start (sample 0 is
        ``Design.reference[0]``, the scan's middle, rising). Needs
        ``compensator=True``.
    damping : bool, optional
        Try damping filters and a damping loop at the first lightly damped mode
        of ``G`` (damping below 0.1, its peak above the static gain): two
        notches on the feedback path, widened to span the mode's frequency
        +-20 % (a deeper and a wider, shallower one), and a positive-position-
        feedback loop (the controller's ``damping``: a second-order low pass of
        negative gain on the error, added to the compensator's input), tuned for
        the least resonance peak of ``G / (1 + G D)`` over the uncertainty set.
        Every loop tried, the one without too, is tuned as ``robust=True``
        tunes (the PID and the RC on G at every vertex of the set, the
        feedforward the least mean-square inversion over it, weighed by the
        loop). A candidate is kept only when the deployed controller's worst
        predicted e_max over the set (nominal and vertices,
        :meth:`Design.robustness`) is below the loop's without, and its nominal
        within ``DAMPING_NOMINAL`` of that loop's; ``Design.damping`` gives
        every loop tried and why, ``Design.filters`` and
        ``Design.damping_loop`` the blocks kept (in the controller file, run in
        C unchanged).

    Returns
    -------
    Design
        The identified model, the controller and the predicted table.

    Raises
    ------
    ~hystcomp.RecordingError
        A recording that cannot identify the stage, before any fit (a clipped
        sensor, no coherence between command and output, too short, a ``dt``
        that does not match the excitation, an inverted sensor); a
        :class:`~hystcomp.ParameterError`.
    ParameterError
        Bad arguments (checked before any fit, each naming its argument), a
        recording that does not hold the segments, or no model or controller
        meeting the requirements.
    """
    req = _requirements(
        u, y, dt, frequency, gain_margin, phase_margin, k_rc_fraction, segments, u_min, u_max
    )
    preview = _preview(preview)
    if not isinstance(robust, bool):
        raise ParameterError(f"robust: expected True or False, got {robust!r}")
    if not isinstance(feedforward, bool):
        raise ParameterError(f"feedforward: expected True or False, got {feedforward!r}")
    if not isinstance(damping, bool):
        raise ParameterError(f"damping: expected True or False, got {damping!r}")
    if feedforward and not compensator:
        raise ParameterError(
            "feedforward: expected compensator=True (the feedforward is the compensator's "
            "input: the wanted output of H)"
        )
    model = _identify(req, _checked(req, fit_options, units, default=segments is None))
    options = _TuneOptions(rc, compensator, units, preview, seed, robust, feedforward, damping)
    return _tune(req, model, options)


@dataclass(frozen=True)
class _TuneOptions:
    """What :func:`design` deploys and how it predicts, kept for
    :meth:`Design.retarget`."""

    rc: bool
    compensator: bool
    units: Any
    preview: bool
    seed: int
    robust: bool = False
    feedforward: bool = False
    damping: bool = False


def _variants(G: DiscreteTF) -> list[DiscreteTF]:
    """``G`` at every vertex of the default uncertainty set of its modes
    (:meth:`Design.robustness`'s scales)."""
    from . import _robust  # deferred: a cycle (_robust imports _design)

    return [_robust.at(G, v) for v in _robust.vertices()[1:]]


def _ff_set(G: DiscreteTF) -> list[DiscreteTF]:
    """``G`` at every point of the feedforward's uncertainty grid but the
    nominal (:data:`~hystcomp.commissioning._robust.FF_GRID`)."""
    from . import _robust  # deferred: a cycle (_robust imports _design)

    return [_robust.at(G, v) for v in _robust.FF_GRID if v != (1.0, 1.0)]


@dataclass(frozen=True)
class _Loop:
    """Steps 3 and 4 of :func:`design` behind one set of feedback ``filters``:
    the PID (scaled to the measured FRF's gain margin, not yet judged), the RC
    candidates, the one kept (``row``, ``rc``), the controller to deploy and the
    periodic feedforward."""

    filters: tuple
    pid: PID
    rows: list
    row: dict
    rc: RepetitiveControl
    controller: Controller
    ff: PeriodicFeedforward


def _tune_loop(req, model, o, scan, ff, variants, filters) -> _Loop:
    """The PID and the RC of one loop ``C N G / (1 + G D)`` (``filters``: the
    feedback filters ``N`` and damping loop ``D``), with the periodic
    feedforward ``ff``; a loop with a damping loop, on the uncertainty set, has
    its own, weighed by the loop (:func:`periodic_feedforward`). Its margins are
    judged by :func:`_judged` once it is kept."""
    G, slopes = model.G, model.slopes
    if len(variants) and split(filters)[1]:
        ff = periodic_feedforward(
            G,
            scan.r[: scan.N],
            output_offset=model.g_offset,
            band_hz=ff.band_hz,
            band_reason=ff.band_reason,
            uncertainty=_ff_set(G),
            damping=split(filters)[1],
        )
    pid = _tune_pid(G, slopes, req.frequency, req.gm, req.pm, variants, filters)
    pid = _frf_scaled(model.frf, pid, slopes, req.gm, filters)
    r_period = scan.r[: scan.N]
    rows = _rc_search(
        G,
        model.frf,
        pid,
        slopes,
        r_period,
        o.compensator and not o.feedforward,
        req.kf,
        CUTOFFS_HZ,
        M1_RANGE,
        variants,
        filters,
    )
    row, rc_, controller = _choose_rc(model, req, scan, pid, rows, o, ff.v, filters)
    return _Loop(tuple(filters), pid, rows, row, rc_, controller, ff)


def _judge_loop(req, model, loop: _Loop):
    """:func:`_judged` on a loop: its margin rows on G and on the FRF."""
    return _judged(model.G, model.frf, loop.pid, model.slopes, req.gm, req.pm, loop.filters)


def _tune(req: _Requirements, model: _Identified, o: _TuneOptions) -> Design:
    """Steps 3 to 5 of :func:`design` on an identification: the damping filters,
    the PID, the RC and the predictions at ``req.frequency``."""
    G, slopes = model.G, model.slopes
    # damping filters are for the set: every loop tried is tuned on it
    variants = _variants(G) if o.robust or o.damping else ()
    scan = _scan(req)
    band, why = _ff_band(G, model.frf)
    # tuned on the uncertainty set, the feedforward is robust over it too
    ff = periodic_feedforward(
        G,
        scan.r[: scan.N],
        output_offset=model.g_offset,
        band_hz=band,
        band_reason=why,
        uncertainty=_ff_set(G) if len(variants) else [],
    )
    loop, (margins, frf_margins), damping_rows = _choose_filters(req, model, o, scan, ff, variants)
    chosen = _predict(model, req, scan, loop, o)
    lp = loop_plant(G, loop.filters)
    nominal = DiscreteTF(np.asarray(lp.num) * slopes[1], lp.den, req.dt)
    settings = _settings(req, model, scan, chosen, o)
    scanned = {"frequency_hz": req.frequency, "lo": float(scan.p_lo), "hi": float(scan.p_hi)}
    d = Design(
        controller=chosen.controller.with_meta(scan=scanned),
        hysteresis=model.best,
        H=model.H,
        compensator=model.h_inv,
        H_method=model.h_method,
        dynamics=model.g_fit,
        G=G,
        delay=model.delay,
        slopes=slopes,
        pid=loop.pid,
        margins=margins,
        rc=chosen.rc,
        stability=rc_stability(nominal, loop.pid, chosen.rc),
        rc_rows=loop.rows,
        table=chosen.table,
        reference=scan.r,
        loops=chosen.loops,
        settings=settings,
        dynamics_rows=model.g_rows,
        noise_rms=model.noise_rms,
        frf=model.frf,
        frf_margins=frf_margins,
        feedforward=loop.ff,
        filters=split(loop.filters)[0],
        damping=damping_rows,
        damping_loop=split(loop.filters)[1],
    )
    d._retune = (req, model, o)
    return d


def _choose_filters(req, model, o, scan, ff, variants) -> tuple[_Loop, tuple, list]:
    """The loop without feedback filters and, with ``o.damping``, behind each
    damping candidate (:func:`~hystcomp.commissioning._damping.candidates` on
    ``G``), every one tuned on ``variants`` (with ``o.damping`` the vertices of
    the uncertainty set: a filter is there to hold the loop when the modes move,
    and it is compared with the loop without tuned the same way), each deployed
    controller predicted at the set's nominal and vertices. The candidate with
    the least worst-case e_max is kept when that is below the loop's without
    and its nominal e_max within :data:`DAMPING_NOMINAL` of that loop's.
    The loop kept is judged (:func:`_judged`; one refused gives way to the next).
    Returns it, its margin rows on G and on the FRF and the rows of
    :attr:`Design.damping`."""
    from . import _robust  # deferred: a cycle (_robust imports _design)

    tried = [()] + (candidates(model.G, variants, model.frf) if o.damping else [])
    if len(tried) == 1:
        loop = _tune_loop(req, model, o, scan, ff, variants, ())
        return loop, _judge_loop(req, model, loop), []
    points = _robust.vertices()
    pred = (scan.r, model.noise_rms, o.seed, model.g_offset, o.preview, scan.N)
    rows, loops, refused = [], [], None
    for filters in tried:
        row = dict(filters=_filters_text(filters), kept=False, note="")
        rows.append(row)
        loops.append(None)
        try:
            loop = _tune_loop(req, model, o, scan, ff, variants, filters)
        except ParameterError as exc:
            refused = refused or exc
            _refused(row, exc)
            continue
        errs = _robust.vertex_errors(loop.controller, model.H, model.G, pred, points)
        i = max(range(len(errs)), key=lambda j: errs[j][0])
        row.update(
            e_max=errs[0][0],
            worst_e_max=errs[i][0],
            worst_at=points[i],
            pid=loop.pid.params(),
            controller=loop.controller,
        )
        loops[-1] = loop
    judged = {}
    while any(loop is not None for loop in loops):
        best = _keep(rows, loops)
        # the loop without filters bounds the others' nominal error: judged when it did
        base = loops[0] is not None and any(
            rows[j]["e_max"] > DAMPING_NOMINAL * rows[0]["e_max"]
            for j in range(1, len(loops))
            if loops[j] is not None
        )
        for j in [best] + ([0] if base else []):
            if j in judged:
                continue
            try:
                judged[j] = _judge_loop(req, model, loops[j])
            except ParameterError as exc:
                refused = refused or exc
                _refused(rows[j], exc)
                loops[j] = None
                break
        else:
            return loops[best], judged[best], rows
    raise refused


def _refused(row: dict, exc: ParameterError) -> None:
    """A row of :attr:`Design.damping` for a loop that could not be tuned."""
    row.update(
        kept=False,
        e_max=math.nan,
        worst_e_max=math.nan,
        worst_at=None,
        pid=None,
        controller=None,
        note=str(exc),
    )


def _keep(rows, loops) -> int:
    """Which of the loops tried is kept (:func:`_choose_filters`; a loop that
    could not be tuned is ``None``), each row's ``kept`` and ``note`` set."""
    tuned = [j for j, loop in enumerate(loops) if loop is not None]
    for j in tuned:
        rows[j].update(kept=False, note="")
    base = rows[0] if loops[0] is not None else None
    best = tuned[0]
    for j in tuned[1:]:
        row = rows[j]
        if base is not None and row["e_max"] > DAMPING_NOMINAL * base["e_max"]:
            row["note"] = (
                f"nominal e_max {row['e_max']:.3g} % above {DAMPING_NOMINAL:g} x the "
                f"{base['e_max']:.3g} % without filters"
            )
        elif not row["worst_e_max"] < rows[best]["worst_e_max"]:
            row["note"] = f"worst case not below the {rows[best]['worst_e_max']:.4g} % of " + (
                "the loop without filters" if best == 0 else "a candidate before it"
            )
        else:
            best = j
    rows[best]["kept"] = True
    for j in tuned:
        if j != best and not rows[j]["note"]:
            rows[j]["note"] = "a lower worst case: " + rows[best]["filters"]
    return best


def _filters_text(filters) -> str:
    """The feedback filters as text (``"none"`` without)."""
    return "; ".join(describe(f) for f in filters) or "none"


def _checked(req, fit_options, units, *, default: bool) -> dict:
    """The arguments that :func:`_requirements` leaves (``fit_options``, ``units``)
    checked, then the recording (:func:`check_recording`), before any fit; returns
    the fit options."""
    options = check_fit_options(fit_options)
    as_units(units)
    check_recording(req.u, req.y, req.dt, req.seg, default=default)
    return options


def _preview(preview) -> bool:
    """The deprecated ``preview`` argument: ``None`` (the default) is the deployed
    controller's preview; a value warns and is kept."""
    if preview is None:
        return True
    warnings.warn(
        "preview: deprecated; design predicts the controller as deployed on a scan, "
        "with the reference delay samples ahead (preview=True)",
        DeprecationWarning,
        stacklevel=3,
    )
    return bool(preview)


def _layout_note(layout) -> str:
    """What the design assumed of the segments' layout."""
    if layout is None:
        return "segments given"
    if layout == 1:
        return (
            "no segments given; the recording's length is that of the excitation's "
            "layout 1 (no ramp nor quiet hold): designed with its segments"
        )
    return "no segments given: those of the default excitation (layout 2)"


def _settings(req, model, scan, chosen, o) -> dict:
    """The settings a :class:`Design` records: what was asked (``o``: the
    :class:`_TuneOptions`) and what was chosen."""
    return dict(
        frequency=req.frequency,
        rc_frequency=1.0 / (scan.N * req.dt),
        rc=bool(o.rc),
        compensator=bool(o.compensator),
        gain_margin=req.gm,
        phase_margin=req.pm,
        k_rc_fraction=req.kf,
        k_rc_max=chosen.row["k_rc_max"],
        cutoff_hz=chosen.row["cutoff_hz"],
        u_min=req.lo,
        u_max=req.hi,
        units=o.units,
        preview=bool(o.preview),
        seed=o.seed,
        robust=bool(o.robust),
        feedforward=bool(o.feedforward),
        damping=bool(o.damping),
        segments=req.seg,
        layout=req.layout,
        layout_note=_layout_note(req.layout),
        noise_rms=model.noise_rms,
        model_error_rms=model.model_error_rms,
        output_offset=model.g_offset,
        hysteresis_stride=model.stride,
        hysteresis_notes=model.h_notes,
        scan=(float(scan.p_lo), float(scan.p_hi)),
        period=scan.N,
        dt=req.dt,
        samples=int(req.u.size),
    )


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


def _frequency(frequency, dt: float) -> float:
    """The scan frequency checked against the sample time: below a quarter of
    the sample rate (four samples a period at least)."""
    f = as_float("frequency", frequency)
    if not 0 < f < 0.25 / dt:
        raise ParameterError(
            f"frequency: expected a scan frequency in (0, {0.25 / dt:g}) Hz, got {f:g}"
        )
    return f


def _requirements(
    u, y, dt, frequency, gain_margin, phase_margin, k_rc_fraction, segments, u_min, u_max
) -> _Requirements:
    """:func:`design`'s arguments checked (each error names its parameter)."""
    dt = as_dt("dt", dt)
    u = as_1d("u", u)
    y = as_1d("y", y)
    if u.size != y.size:
        raise ParameterError(f"y: expected as many samples as u ({u.size}), got {y.size}")
    frequency = _frequency(frequency, dt)
    gm = as_float("gain_margin", gain_margin)
    pm = as_float("phase_margin", phase_margin)
    if not gm > 1:
        raise ParameterError(f"gain_margin: expected a factor > 1, got {gm:g}")
    if not 0 < pm < 90:
        raise ParameterError(f"phase_margin: expected degrees in (0, 90), got {pm:g}")
    kf = as_float("k_rc_fraction", k_rc_fraction)
    if not 0 < kf < 1:
        raise ParameterError(f"k_rc_fraction: expected a fraction in (0, 1), got {kf:g}")
    seg, layout = _segments(u.size, dt, segments)
    lo = float(np.min(u)) if u_min is None else as_float("u_min", u_min)
    hi = float(np.max(u)) if u_max is None else as_float("u_max", u_max)
    if not lo < hi:
        raise ParameterError(f"u_max: expected u_min < u_max, got {lo:g} and {hi:g}")
    return _Requirements(u, y, dt, frequency, gm, pm, kf, seg, lo, hi, layout)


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


@dataclass(frozen=True)
class _Scan:
    """The predictions' reference: a triangle over the ``SCAN_PERCENTILES`` of the
    recorded output (``p_lo`` to ``p_hi``), ``N`` samples a period."""

    p_lo: float
    p_hi: float
    N: int
    r: np.ndarray


def _scan(req: _Requirements) -> _Scan:
    """The reference of the predictions (:class:`_Scan`), ``DURATION_S`` long."""
    frequency, dt = req.frequency, req.dt
    p_lo, p_hi = np.percentile(req.y, SCAN_PERCENTILES)
    N = int(round(1.0 / (frequency * dt)))
    tracked = 1.0 / (N * dt)
    if abs(tracked - frequency) > 1e-9 * frequency:
        warnings.warn(
            f"frequency: {frequency:g} Hz is {1.0 / (frequency * dt):.6g} samples a period, "
            f"not a whole number; the repetitive controller's period is {N} samples, so it "
            f"tracks {tracked:.9g} Hz (the predictions scan at {frequency:g} Hz)",
            RuntimeWarning,
            stacklevel=4,
        )
    periods = max(2, int(round(DURATION_S * frequency)))
    r = 0.5 * (p_lo + p_hi) + triangle(frequency, 0.5 * (p_hi - p_lo), dt, periods)
    return _Scan(p_lo, p_hi, N, r)


@dataclass(frozen=True)
class _Chosen:
    """Steps 4 and 5 of :func:`design`: the RC candidate ``row`` kept and its ``rc``,
    the predicted ``table`` and ``loops`` of the controllers, and the
    ``controller`` to deploy."""

    row: dict
    rc: RepetitiveControl
    table: list
    loops: dict
    controller: Controller


def plant_of(H, G):
    """The simulated plant ``H`` then ``G`` (a rate-dependent H is a series block
    like any other, not a Cascade's H)."""
    return Cascade(H, G) if H.rate_independent else Series(H, G)


def predicted_scan(ctrl, plant, r, noise_rms: float, seed: int, offset: float, preview, N: int):
    """``((e_max, e_rms), result)`` of ``ctrl`` on ``plant`` for the scan ``r`` with
    the design's simulated sensor noise (``noise_rms``, ``seed``), the errors over
    the last period of ``N`` samples; a divergence gives its result so far."""
    noise = np.random.default_rng(seed).normal(0.0, noise_rms, r.size)
    try:
        res = ctrl.simulate(plant, r, noise, output_offset=offset, preview=preview, period=N)
    except DivergenceError as err:
        res = err.result
    return last_period_errors(res.e, r, N), res


def each_scan(fn, items) -> list:
    """``[fn(x) for x in items]`` on up to :func:`~hystcomp.models.get_threads`
    threads: each ``fn`` is a scan simulated in the core, which releases the
    GIL, so the scans run side by side (in order, the same results)."""
    items = list(items)
    n = min(get_threads(), len(items))
    if n <= 1:
        return [fn(x) for x in items]
    with ThreadPoolExecutor(n) as pool:
        return list(pool.map(fn, items))


def _alternative_plants(model: _Identified) -> list:
    """``(method, plant)`` of every complete hysteresis fit other than the chosen
    one whose validation error is within :data:`FF_MODEL_SPREAD` of its, each
    followed by the chosen G: the models the feedforward rows are also
    predicted on (a feedforward's error is first order in the model's)."""
    limit = FF_MODEL_SPREAD * model.h_fit.val_e_rms
    return [
        (name, plant_of(f.model, model.G))
        for name, f in model.best.fits.items()
        if name != model.h_method and _complete(f) and f.val_e_rms <= limit
    ]


def _builder(model: _Identified, req: _Requirements, o, pid, v, filters=()):
    """``build(with_rc, with_comp, rc, with_ff)``: a controller of the loop with
    ``pid``, the feedback ``filters`` and the periodic feedforward ``v``."""

    def build(with_rc, with_comp, rc_, with_ff=False):
        return _controller(
            pid,
            rc_ if with_rc else None,
            model.h_inv if with_comp else None,
            req.dt,
            model.delay,
            req.lo,
            req.hi,
            o.units,
            filters,
            model.slopes[1],
            feedforward=v if with_ff else None,
        )

    return build


def _predicted(model: _Identified, scan: _Scan, o, plant=None):
    """``predict(controller)``: its scan on the identified model (or ``plant``),
    ``((e_max, e_rms), (y, u, e))``."""
    plant = plant_of(model.H, model.G) if plant is None else plant

    def predict(ctrl):
        errs, res = predicted_scan(
            ctrl, plant, scan.r, model.noise_rms, o.seed, model.g_offset, o.preview, scan.N
        )
        return errs, (res.y, res.u, res.e)

    return predict


def _choose_rc(model: _Identified, req: _Requirements, scan: _Scan, pid, rows, o, v, filters=()):
    """Simulate the best RC candidates of ``rows`` on the identified model (the
    least predicted e_max wins, :data:`RC_TIE`), each deployed as ``o`` says, with
    the feedback ``filters`` and the periodic feedforward ``v``. Returns the row
    kept, its RC and the controller to deploy."""
    build, predict = _builder(model, req, o, pid, v, filters), _predicted(model, scan, o)
    best_row, best_rc = None, None
    tried = rows[:SIMULATED_CANDIDATES]
    rcs = [
        RepetitiveControl.with_cutoff(scan.N, row["k_rc"], row["cutoff_hz"], req.dt, m1=row["m1"])
        for row in tried
    ]
    errs = each_scan(lambda rc_: predict(build(True, o.compensator, rc_, o.feedforward))[0], rcs)
    for row, rc_, (row["e_max"], row["e_rms"]) in zip(tried, rcs, errs, strict=True):
        if best_row is None or row["e_max"] < (1 - RC_TIE) * best_row["e_max"]:
            best_row, best_rc = row, rc_
    return best_row, best_rc, build(o.rc, o.compensator, best_rc, o.feedforward)


def _predict(model: _Identified, req: _Requirements, scan: _Scan, loop: _Loop, o) -> _Chosen:
    """The four controllers of Table I with the kept ``loop``'s PID, RC and
    feedback filters, and the two with its periodic feedforward, predicted on the
    identified model (``o``: the :class:`_TuneOptions`); a feedforward row on
    every other H model near the chosen one too (:func:`_alternative_plants`)."""
    build = _builder(model, req, o, loop.pid, loop.ff.v, loop.filters)
    predict = _predicted(model, scan, o)
    others = [(name, _predicted(model, scan, o, alt)) for name, alt in _alternative_plants(model)]
    names = CONTROLLERS + FEEDFORWARD_CONTROLLERS
    structures = [_structure(name) for name in names]
    ctrls = [build(with_rc, comp, loop.rc, ff) for with_rc, comp, ff in structures]
    with_ff = [c for c, st in zip(ctrls, structures, strict=True) if st[2]]
    # each controller on the model; each with a feedforward on the other H models too
    runs = [(predict, c) for c in ctrls] + [(p, c) for c in with_ff for _, p in others]
    results = each_scan(lambda run: run[0](run[1]), runs)
    spread = iter(errs for errs, _ in results[len(ctrls) :])
    table, loops = [], {}
    for name, st, ((em, er), loops[name]) in zip(names, structures, results, strict=False):
        row = dict(controller=name, e_max=em, e_rms=er)
        if st[2]:
            # the worst of the nominal and the errors on the other H models
            alts = [next(spread) for _ in others]
            (row["e_max"], row["e_rms"]) = max([(em, er), *alts], key=lambda e: e[0])
            row.update(e_max_nominal=em, models=[model.h_method, *(n for n, _ in others)])
        table.append(row)
    return _Chosen(loop.row, loop.rc, table, loops, loop.controller)
