"""The PID and the repetitive controller of a design, tuned on the loop's frequency
response: the PID search for stated margins on G and its moved modes behind the
feedback filters, its judgement on python-control's margins on G and on the
measured FRF, and the RC candidates bounded on both and ranked by the linear
loop's steady-state error (:func:`~hystcomp.commissioning.design`, steps 3 and 4).
"""

from __future__ import annotations

import math

import numpy as np

from .._errors import ParameterError
from ..control import PID, RepetitiveControl, closed_loop_polynomial, q_from_cutoff, rc_gain_limits
from ..models import DiscreteTF
from ._damping import loop_frf, loop_plant
from ._frf import rc_bound_on_lines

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


def _control():
    try:
        import control  # deferred: python-control is optional and slow to import
    except ImportError as exc:  # pragma: no cover - depends on the environment
        raise ImportError(
            "design computes the loop margins with python-control: pip install 'hystcomp[control]'"
        ) from exc
    return control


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
    cross = np.flatnonzero((np.diff(np.sign(L.imag)) != 0) & (L.real[:-1] < 0))
    gm = float(np.min(1.0 / np.abs(L[cross]))) if cross.size else math.inf
    mag = np.abs(L)
    peaks = np.flatnonzero((mag[1:-1] >= mag[:-2]) & (mag[1:-1] >= mag[2:])) + 1
    gc = np.flatnonzero(np.diff(np.sign(mag - 1.0)) != 0)
    at = np.concatenate([gc, peaks[mag[peaks] > NEAR_CROSSING]])
    pm = np.remainder(np.degrees(np.angle(L[at])), 360.0) - 180.0
    return gm, (float(pm.min()) if at.size else math.inf)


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


def _frf_scaled(frf, pid: PID, slopes, gm_min: float, filters=()) -> PID:
    """The tuned PID judged on the measured FRF behind the feedback ``filters``:
    when the FRF's gain margin (at H's largest slope, where it is least) is
    short of ``gm_min``, the PID's gains are scaled down to meet it there (a gain
    margin scales as 1/gain). :func:`_judged` then checks both margins."""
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
    """The margin rows of ``pid`` on G and on the measured FRF, each behind the
    feedback ``filters``: a margin short of its least (``gm_min``, ``pm_min``) on
    either is refused, naming both figures."""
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
