"""The predictions of a design (:func:`~hystcomp.commissioning.design`, step 5):
the deployed controllers built from a tuned loop, their scans simulated on the
identified model (side by side on threads), the RC candidate kept by its
predicted error and Table I.
"""

from __future__ import annotations

import warnings
from dataclasses import dataclass

import numpy as np

from .._errors import DivergenceError, ParameterError
from .._parallel import side_by_side
from .._signals import triangle
from ..control import (
    CONTROLLERS,
    Controller,
    ControllerStructure,
    RepetitiveControl,
    controller_structure,
)
from ..models import Biquad, Cascade, Series
from ._damping import split
from ._identification import _complete, _Identified, _Requirements
from ._loop import last_period_errors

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

SIMULATED_CANDIDATES = 4
"""How many of the RC candidates ranked best by the linear steady-state error
are simulated on the identified model to choose between them."""

RC_TIE = 0.05
"""A simulated RC candidate replaces a better-ranked one only when its predicted
e_max is lower by more than this fraction: closer predictions differ by the
simulation's own noise, not by what the true stage will show."""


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
    errs = side_by_side(lambda rc_: predict(build(True, o.compensator, rc_, o.feedforward))[0], rcs)
    for row, rc_, (row["e_max"], row["e_rms"]) in zip(tried, rcs, errs, strict=True):
        if best_row is None or row["e_max"] < (1 - RC_TIE) * best_row["e_max"]:
            best_row, best_rc = row, rc_
    return best_row, best_rc, build(o.rc, o.compensator, best_rc, o.feedforward)


def _predict(model: _Identified, req: _Requirements, scan: _Scan, loop, o) -> _Chosen:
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
    results = side_by_side(lambda run: run[0](run[1]), runs)
    own, spread = results[: len(ctrls)], iter(errs for errs, _ in results[len(ctrls) :])
    table, loops = [], {}
    for name, st, ((em, er), loops[name]) in zip(names, structures, own, strict=True):
        row = dict(controller=name, e_max=em, e_rms=er)
        if st[2]:
            # the worst of the nominal and the errors on the other H models
            alts = [next(spread) for _ in others]
            (row["e_max"], row["e_rms"]) = max([(em, er), *alts], key=lambda e: e[0])
            row.update(e_max_nominal=em, models=[model.h_method, *(n for n, _ in others)])
        table.append(row)
    return _Chosen(loop.row, loop.rc, table, loops, loop.controller)
