"""The best hysteresis family for a recording: every candidate of the fit-method
table (:data:`~hystcomp.identify.METHODS`) that suits the recording, scored by
blocked cross-validation (or leave-one-recording-out over several recordings),
the simplest within one standard error of the best kept and refitted on all the
data."""

from __future__ import annotations

import importlib
import math
import time
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from .._errors import HystcompError, ParameterError
from .._metrics import percent_errors
from .._parallel import side_by_side
from .._progress import bar
from .._validate import as_int
from ._checks import check_explained, check_not_clipped
from ._common import Fit, auto_warmup, check_pair, recording_pairs
from ._methods import METHODS, fit

_CRITERIA = ("e_rms", "e_max")

FOLDS = 5
"""Folds of :func:`fit_best`'s blocked cross-validation by default."""


@dataclass(eq=False)
class BestFit:
    """What :func:`fit_best` returns: the best fit and every candidate's errors.

    Attributes
    ----------
    method : str
        The name (in :data:`~hystcomp.identify.METHODS`) of the best method.
    fit : Fit
        Its fit (``.model``, ``.predict``, errors), on all the data when the
        families were cross-validated (its ``val_e_max``/``val_e_rms`` are then
        the cross-validation means).
    rows : list of dict
        One row per method tried or skipped, in the table's order: ``method``,
        ``e_max``, ``e_rms`` (training; the mean over the folds when
        cross-validated), ``val_e_max``, ``val_e_rms`` (held out; the means over
        the folds), ``cv_mean`` and ``cv_se`` (the mean and standard error,
        sd/sqrt(k), of the criterion over the k folds; ``None`` on one split),
        ``params`` (the coefficients the method fits), ``seconds`` (every fit of
        the method), ``status`` (``"ok"``, ``"skipped"`` or ``"failed"``) and
        ``note`` (why skipped or failed).
    fits : dict
        Method name -> its :class:`Fit`: every method that fitted, on one split,
        or, when cross-validated, on all the data with the cross-validation means
        as its validation errors.
    by : str
        The criterion: ``"e_rms"`` or ``"e_max"`` on the held-out data.
    scheme : str
        How the families were scored: ``"5-fold blocked cross-validation"``,
        ``"leave-one-recording-out (3 recordings)"`` or ``"one validation split"``.
    reason : str
        Why the best won (the least held-out error, or the fewest parameters
        within one standard error of it).
    """

    method: str
    fit: Fit
    rows: list[dict[str, Any]] = field(default_factory=list)
    fits: dict[str, Fit] = field(default_factory=dict)
    by: str = "e_rms"
    scheme: str = "one validation split"
    reason: str = ""

    @property
    def model(self):
        """The best fit's model."""
        return self.fit.model

    def table(self) -> str:
        """The candidates' errors as a text table, the best marked with ``*``, then
        why it won and how it stands against the recording's noise floor.

        Returns
        -------
        str
            One line per method: training and held-out errors in percent of the
            output range (with the standard error over the folds), the fitted
            parameters, the fit time, and a note.
        """

        def pct(v):
            return f"{'-':>7}" if v is None or not math.isfinite(v) else f"{v:7.3f}"

        def se(v):
            return f"{'':>7}" if v is None or not math.isfinite(v) else f" +-{v:4.2f}"

        wide = max([14, *(len(r["method"]) for r in self.rows)])
        lines = [
            f"  {'method':<{wide}} {'e_max':>7} {'e_rms':>7}  {'val e_max':>9} {'val e_rms':>9}"
            f"{'':>7} {'params':>6}  {'s':>6}  note",
        ]
        for r in self.rows:
            mark = "*" if r["method"] == self.method else " "
            sec = f"{r['seconds']:6.2f}" if r["seconds"] is not None else f"{'-':>6}"
            k = f"{r['params']:6d}" if r["params"] else f"{'-':>6}"
            lines.append(
                f"{mark} {r['method']:<{wide}} {pct(r['e_max'])} {pct(r['e_rms'])}  "
                f"{pct(r['val_e_max']):>9} {pct(r['val_e_rms']):>9}{se(r['cv_se'])} {k}  "
                f"{sec}  {r['note']}"
            )
        lines.append(f"scored by {self.scheme} ({self.by}, % of range); {self.reason}")
        lines.append(self.fit.floor_report())
        return "\n".join(lines)

    def __str__(self) -> str:
        return self.table()

    def __repr__(self) -> str:
        return f"BestFit({self.method}: {self.fit!r}, {len(self.rows)} methods)"


def _reason(method, u, y, dt) -> str | None:
    """Why the recording does not suit ``method`` (None when it does)."""
    if method.needs_dt and dt is None:
        return "needs the sample time (dt)"
    if method.suits is None:
        return None
    check = getattr(importlib.import_module("hystcomp.identify"), method.suits)
    return check(u, y, dt)


@dataclass
class _Fold:
    """One held-out stretch: the training mask, the scored rows and the range
    the errors are percent of."""

    train: np.ndarray
    held: np.ndarray
    span: float


def _blocked_folds(u, y, k: int) -> list[_Fold]:
    """``k`` contiguous held-out blocks over the record after its warm-up (the
    warm-up always trains: the fits leave it out of their cost)."""
    n = u.size
    w = min(auto_warmup(u), n - 2 * k)
    edges = np.linspace(w, n, k + 1).round().astype(int)
    span = float(np.ptp(y[w:]))
    folds = []
    for a, b in zip(edges[:-1], edges[1:], strict=True):
        train = np.ones(n, bool)
        train[a:b] = False
        folds.append(_Fold(train, np.arange(a, b), span))
    return folds


def _recording_folds(pairs) -> tuple[np.ndarray, np.ndarray, np.ndarray, list[_Fold]]:
    """The recordings end to end, the training mask of all of them (each one's
    warm-up left out: the stage's state at its start is unknown) and one fold
    per recording held out."""
    u = np.concatenate([p[0] for p in pairs])
    y = np.concatenate([p[1] for p in pairs])
    usable = np.zeros(u.size, bool)
    spans, a = [], 0
    for ui, yi in pairs:
        w = min(auto_warmup(ui), ui.size - 2)
        usable[a + w : a + ui.size] = True
        spans.append((a + w, a + ui.size, float(np.ptp(yi[w:]))))
        a += ui.size
    folds = []
    for lo, hi, span in spans:
        train = usable.copy()
        train[lo:hi] = False
        folds.append(_Fold(train, np.arange(lo, hi), span))
    return u, y, usable, folds


def _score_folds(m, u, y, dt, folds, whole, options, tick):
    """Fit ``m`` on every fold, started from its fit on all the data
    (``whole``); each fold's ``(train e_rms, train e_max, held e_max, held
    e_rms)`` and the coefficients fitted."""
    out, n_params = [], whole.n_params
    for f in folds:
        fitted = fit(m.name, u, y, dt, train=f.train, check=False, warm=whole, **options)
        try:
            pred = fitted.predict(u)
        except ParameterError:  # a diverging model: no finite error
            pred = np.full(u.size, np.inf)
        e = pred[f.held] - y[f.held]
        held = percent_errors(e, f.span) if np.all(np.isfinite(e)) else (math.inf, math.inf)
        out.append((fitted.e_rms, fitted.e_max, *held))
        n_params = max(n_params, fitted.n_params)
        tick()
    return np.array(out), n_params


def _pick(rows, by) -> tuple[str, str]:
    """The best row by the one-standard-error rule: the fewest parameters among
    the rows whose cross-validation mean is within one standard error of the
    least; and why it won."""
    ok = [r for r in rows if r["status"] == "ok" and math.isfinite(r["cv_mean"])]
    least = min(ok, key=lambda r: r["cv_mean"])
    bound = least["cv_mean"] + (least["cv_se"] if math.isfinite(least["cv_se"]) else 0.0)
    within = [r for r in ok if r["cv_mean"] <= bound]
    best = min(within, key=lambda r: (r["params"], r["cv_mean"]))
    if best is least:
        return best["method"], f"{best['method']} has the least held-out {by}"
    return best["method"], (
        f"{best['method']} ({best['params']} parameters, {by} {best['cv_mean']:.3f} %) is "
        f"within one standard error of {least['method']} ({least['params']} parameters, "
        f"{least['cv_mean']:.3f} +- {least['cv_se']:.3f} %) with fewer parameters"
    )


def _row(m) -> dict[str, Any]:
    return dict(
        method=m.name,
        e_max=None,
        e_rms=None,
        val_e_max=None,
        val_e_rms=None,
        cv_mean=None,
        cv_se=None,
        params=0,
        seconds=None,
        status="ok",
        note=m.help,
    )


def _chosen(methods):
    if methods is None:
        return [m for m in METHODS.values() if m.is_candidate]
    chosen = []
    for name in methods:
        if name not in METHODS:
            raise ParameterError(f"methods: expected names in {', '.join(METHODS)}, got {name!r}")
        chosen.append(METHODS[name])
    return chosen


def _none_fitted(rows):
    why = "; ".join(f"{r['method']}: {r['note']}" for r in rows) or "no method given"
    return ParameterError(f"u: no hysteresis family could be fitted ({why})")


def fit_best(
    u,
    y=None,
    dt: float | None = None,
    *,
    folds: int = FOLDS,
    validation=None,
    by: str = "e_rms",
    methods=None,
    check: bool = True,
    progress: bool | None = None,
    **options,
) -> BestFit:
    """Fit every hysteresis family that suits the recording and keep the one
    that predicts held-out data best, the simplest when several do as well.

    The candidates are the methods of :data:`~hystcomp.identify.METHODS` whose
    ``is_candidate`` is true (every forward hysteresis model; not the
    inverse-play compensator nor the linear dynamics). Each is scored by
    blocked cross-validation: the record after its warm-up is cut into
    ``folds`` contiguous stretches, and each in turn is held out while the
    method fits the rest (:func:`~hystcomp.identify.fit` with ``train=``: the
    model is simulated over the whole record, so its memory is right when a
    held-out stretch starts, and the cost counts the training samples only).
    With several recordings, each is held out in turn instead
    (leave-one-recording-out: the test of a model that must work on another
    day). The winner is the family with the fewest fitted parameters among
    those whose mean held-out error is within one standard error (sd/sqrt(k))
    of the least; it is refitted on all the data. A method whose ``suits``
    check refuses the recording (or that needs ``dt`` when none is given) is
    listed as skipped; one whose fit raises is listed as failed.

    Parameters
    ----------
    u, y : array_like
        The recorded input (command units) and output (output units), 1-D; or,
        with ``y=None``, ``u`` a list of recordings: ``(u, y)`` pairs or
        :class:`~hystcomp.io.Recording` objects (the same stage, the same
        sample time).
    dt : float, optional
        The sample time in seconds (for methods that need it).
    folds : int, optional
        Held-out stretches of the blocked cross-validation, 2 to 20.
    validation : float or tuple, optional
        Score on one split instead, as before cross-validation: a held-out
        fraction at the end of the record, or a separate record ``(u, y)``;
        every method's fit is kept in ``fits``.
    by : {"e_rms", "e_max"}, optional
        The held-out error the families are compared by.
    methods : list of str, optional
        The methods to compare (``None``: every candidate).
    check : bool, optional
        Refuse a recording that cannot identify the stage (a clipped sensor; a
        best fit explaining less than half the output's variance), as
        :func:`~hystcomp.identify.fit` does.
    progress : bool, optional
        A progress bar on stderr (``None``: when stderr is a terminal, and
        never inside a sweep's workers).
    **options
        ``n``, ``levels``, ... as :func:`~hystcomp.identify.fit` takes them.

    Returns
    -------
    BestFit
        The best method, its fit, the table of every candidate and why it won.

    Raises
    ------
    ParameterError
        An unknown criterion or method, an invalid ``folds``, recordings that
        disagree, or no candidate fitted (the message lists why each failed).
    RecordingError
        With ``check``: the recording cannot identify the stage.
    """
    if not isinstance(by, str) or by not in _CRITERIA:
        raise ParameterError(f"by: expected one of {_CRITERIA}, got {by!r}")
    if not isinstance(check, bool):
        raise ParameterError(f"check: expected True or False, got {check!r}")
    chosen = _chosen(methods)
    if y is None:
        if validation is not None:
            raise ParameterError(
                "validation: several recordings are scored by leaving each out in turn; "
                "give validation=None"
            )
        pairs, dt = recording_pairs(u, dt)
    else:
        pairs = [check_pair(u, y, minimum=8)]
    if check:
        for i, (_, yi) in enumerate(pairs):
            check_not_clipped(yi, "y" if len(pairs) == 1 else f"y[{i}]")
    if validation is not None:
        return _one_split(pairs[0], dt, chosen, validation, by, check, options)
    if len(pairs) > 1:
        u_all, y_all, usable, fold_list = _recording_folds(pairs)
        scheme = f"leave-one-recording-out ({len(pairs)} recordings)"
        refit_train = usable
    else:
        u_all, y_all = pairs[0]
        k = as_int("folds", folds, minimum=2, maximum=20)
        if u_all.size < 16 * k:
            raise ParameterError(
                f"folds: {k} folds of {u_all.size} samples leave fewer than 16 in each; "
                "expected fewer folds or a longer recording"
            )
        fold_list = _blocked_folds(u_all, y_all, k)
        scheme = f"{k}-fold blocked cross-validation"
        refit_train = None
    ticker = bar(progress, total=len(chosen) * (len(fold_list) + 1), desc="fit_best", unit="fit")
    each: list[dict[str, Fit]] = [{} for _ in chosen]
    try:  # the families side by side; their fits kept in the families' order
        rows = side_by_side(
            lambda j: _cross_validate(
                chosen[j], u_all, y_all, dt, fold_list, refit_train, by, options, ticker, each[j]
            ),
            range(len(chosen)),
        )
    finally:
        ticker.close()
    fits = {name: f for one in each for name, f in one.items()}
    if not any(r["status"] == "ok" and math.isfinite(r["cv_mean"]) for r in rows):
        raise _none_fitted(rows)
    best, reason = _pick(rows, by)
    final = fits[best]
    if check:
        check_explained(final)
    for r in rows:  # every whole-record fit carries its family's cross-validation
        if r["method"] in fits:
            _with_cv(fits[r["method"]], r, y_all, fold_list, scheme)
    return BestFit(
        method=best, fit=final, rows=rows, fits=fits, by=by, scheme=scheme, reason=reason
    )


def _with_cv(f: Fit, row, y, folds, scheme: str) -> None:
    """``f`` (a family's whole-record fit) given its row's cross-validation: the
    mean held-out errors as its validation errors, the noise floor in the folds'
    units, and the scheme and the mean and standard error in ``info``."""
    f.val_e_max, f.val_e_rms = row["val_e_max"], row["val_e_rms"]
    if f.noise_floor is not None:  # the floor in the folds' units, as their errors
        sigma = f.noise_floor * float(np.ptp(y[f._rows])) / 100.0
        f.val_noise_floor = float(np.mean([100.0 * sigma / fold.span for fold in folds]))
    f.info["validation"] = scheme
    f.info["cv_mean"], f.info["cv_se"] = row["cv_mean"], row["cv_se"]


def _cross_validate(m, u, y, dt, folds, train, by, options, ticker, fits) -> dict[str, Any]:
    """The row of method ``m`` scored over ``folds``; its fit on all the data
    (the ``train`` samples) goes into ``fits``."""
    row = _row(m)
    reason = _reason(m, u, y, dt)
    if reason is not None:
        row.update(status="skipped", note=f"skipped: {reason}")
        ticker.update(len(folds) + 1)
        return row
    t0 = time.perf_counter()
    try:
        whole = fit(m.name, u, y, dt, train=train, check=False, **options)
        ticker.update()
        scores, n_params = _score_folds(m, u, y, dt, folds, whole, options, ticker.update)
    except (HystcompError, ValueError, ArithmeticError) as exc:
        row.update(status="failed", note=f"failed: {' '.join(str(exc).split())}")
        return row
    fits[m.name] = whole
    if not whole.success:
        row["note"] = f"{m.help}; did not converge"
    mean = scores.mean(axis=0)
    crit = scores[:, 3 if by == "e_rms" else 2]
    se = float(np.std(crit, ddof=1) / math.sqrt(crit.size)) if crit.size > 1 else math.nan
    row.update(
        e_rms=float(mean[0]),
        e_max=float(mean[1]),
        val_e_max=float(mean[2]),
        val_e_rms=float(mean[3]),
        cv_mean=float(crit.mean()),
        cv_se=se,
        params=n_params,
        seconds=time.perf_counter() - t0,
    )
    return row


def _one_split(pair, dt, chosen, validation, by, check, options) -> BestFit:
    """:func:`fit_best` on one validation split: every method fitted and kept,
    the least validation error wins."""
    u, y = pair
    rows, fits = [], {}
    for m in chosen:
        row = _row(m)
        reason = _reason(m, u, y, dt)
        if reason is not None:
            row.update(status="skipped", note=f"skipped: {reason}")
            rows.append(row)
            continue
        t0 = time.perf_counter()
        try:
            f = fit(m.name, u, y, dt, validation=validation, check=False, **options)
        except (HystcompError, ValueError, ArithmeticError) as exc:
            row.update(status="failed", note=f"failed: {' '.join(str(exc).split())}")
            rows.append(row)
            continue
        row.update(
            e_max=f.e_max,
            e_rms=f.e_rms,
            val_e_max=f.val_e_max,
            val_e_rms=f.val_e_rms,
            params=f.n_params,
            seconds=time.perf_counter() - t0,
        )
        if not f.success:
            row["note"] = f"{m.help}; did not converge"
        rows.append(row)
        fits[m.name] = f

    def score(name):
        v = fits[name].val_e_rms if by == "e_rms" else fits[name].val_e_max
        return v if v is not None and math.isfinite(v) else math.inf

    if not fits:
        raise _none_fitted(rows)
    best = min(fits, key=score)
    if check:
        check_explained(fits[best])
    return BestFit(
        method=best,
        fit=fits[best],
        rows=rows,
        fits=fits,
        by=by,
        scheme="one validation split",
        reason=f"{best} has the least validation {by}",
    )
