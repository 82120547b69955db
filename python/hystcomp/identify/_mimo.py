"""Identification of a stage with several inputs and outputs: the linear part.

:func:`fit_mimo` takes experiments (``(u, y)`` pairs of ``(n, m)`` and ``(n, p)``
arrays, or Recordings), estimates the MIMO FRF at the excited lines with its
noise variance (``_mimo_frf``: periodic steady state first, H1 otherwise), fits
a discrete state space to it for each candidate order by McKelvey's subspace
algorithm (``_mimo_ss``), chooses the order by validation, refines that order by
weighted nonlinear least squares on the FRF, and reports the time-domain errors
per output and per experiment beside the noise floor. The identification guide
for multi-axis stages (docs/mimo_identification.md) gives the equations.
"""

from __future__ import annotations

import time
from dataclasses import dataclass, field
from functools import cached_property
from typing import Any

import numpy as np

from .._errors import ParameterError
from .._modes import continuous, damping
from .._plot import rendered
from .._progress import bar
from .._validate import as_int
from ..io import atomic_write
from ._methods import MIMO_MODELS
from ._mimo_frf import Experiment, MimoFRF, h1_frf, periodic_frf, read_experiments, steady_rows
from ._mimo_nonlinear import fit_nonlinear, lowest_level
from ._mimo_ss import MimoStateSpace, fit_state_space, frequency_response, frf_weights
from ._noise import noise_floor

ORDERS = tuple(range(2, 31, 2))
"""The orders :func:`fit_mimo` tries by default (those the lines allow)."""
RESONANCE_DAMPING = 0.05
"""Poles of the linear part lighter than this damping ratio are the resonances
:meth:`MimoFit.coupling` reports."""
ROUND_GAIN = 0.01
"""The Hammerstein fit's rounds stop when one lowers the training error by less
than this fraction."""
REFINE_NFEV = 30
"""Default budget of the refinement, evaluations of the residual."""
HELD_LINE_EVERY = 4
"""With validation on lines, every this-many-th line is held out."""


@dataclass(eq=False)
class MimoFit:
    """The result of :func:`fit_mimo`.

    Attributes
    ----------
    model : MimoStateSpace, hystcomp.models.Hammerstein or hystcomp.models.LFR
        The fitted model, ``simulate(u) -> (n, p)`` from rest: the linear part
        (``a``, ``b``, ``c``, ``d`` and ``dt``; ``to_model()`` gives the core's
        :class:`~hystcomp.models.StateSpace`), or the nonlinear model of
        ``fit_mimo(..., model=...)`` (a core model); it maps deviations from the
        operating point ``u0`` to deviations from ``y0`` (:meth:`predict` adds
        them; :attr:`deployable` is the model with them folded in, to save).
    frf : MimoFRF
        The nonparametric estimate: ``f`` (Hz), ``G`` ``(lines, p, m)`` and its
        ``variance``.
    order : int
        The chosen number of states.
    orders : list of dict
        The order table: per candidate ``order``, ``cost`` (the weighted rms FRF
        error on the fitted lines, 1 at the noise), ``validation`` (the score the
        choice minimised: the mean NRMSE, percent, on held-out experiments, or the
        weighted rms FRF error on held-out lines) and ``stable``.
    validation : str
        ``"experiments"`` or ``"lines"``: what was held out to choose the order.
    u0 : numpy.ndarray
        The operating point's input: the mean training input.
    y0 : numpy.ndarray
        The output offset at it.
    nrmse : numpy.ndarray
        Per output, RMSE over std of the output, percent, pooled over the
        experiments' steady samples.
    e_rms : numpy.ndarray
        Per output, rms error in percent of the output's range (the papers'
        definition), pooled likewise.
    experiment_nrmse : numpy.ndarray
        The NRMSE per experiment and output, ``(experiments, p)``.
    experiment_e_rms : numpy.ndarray
        The e_rms likewise.
    noise_floor : numpy.ndarray
        Per output, the sensor noise's standard deviation, output units (from the
        period-to-period spread of periodic experiments; else the smoothing
        estimate, an upper bound).
    noise_nrmse : numpy.ndarray
        The noise floor as an NRMSE, percent: what no model can beat.
    info : dict
        ``time_s``, ``frf_method``, ``subspace_cost``, ``cost``, ``nfev``, ...
    """

    model: MimoStateSpace
    frf: MimoFRF
    order: int
    orders: list
    validation: str
    u0: np.ndarray
    y0: np.ndarray
    nrmse: np.ndarray
    e_rms: np.ndarray
    experiment_nrmse: np.ndarray
    experiment_e_rms: np.ndarray
    noise_floor: np.ndarray
    noise_nrmse: np.ndarray
    info: dict[str, Any] = field(default_factory=dict)

    @property
    def nrmse_mean(self) -> float:
        """The NRMSE averaged over the outputs, percent (the headline figure)."""
        return float(np.mean(self.nrmse))

    def predict(self, u) -> np.ndarray:
        """The outputs the fit predicts for the inputs ``u``, from rest.

        Parameters
        ----------
        u : array_like
            ``(n, m)`` inputs, as recorded.

        Returns
        -------
        numpy.ndarray
            ``(n, p)``, recorded output units.
        """
        return self.model.simulate(np.asarray(u, float) - self.u0) + self.y0

    @property
    def deployable(self):
        """The model to save and deploy (a :class:`~hystcomp.models.StateSpace`,
        :class:`~hystcomp.models.Hammerstein` or :class:`~hystcomp.models.LFR`):
        :attr:`model` as a core model (a linear fit's
        :meth:`MimoStateSpace.to_model`) about the fit's operating point,
        ``input_offset = u0`` and ``output_offset = y0``, so that its
        ``simulate(u)`` is :meth:`predict` ``(u)``. It is a plain model file
        (``hystcomp.save``) that Python and C run alike, as a single-axis fit's
        :attr:`~hystcomp.identify.Fit.deployable` is; ``hystcomp fit --inputs ...
        --outputs ... --out`` writes it with its ``meta`` block.
        """
        model = self.model.to_model() if isinstance(self.model, MimoStateSpace) else self.model
        return model.with_offsets(self.u0, self.y0)

    def summary(self) -> str:
        """The fit as a plain-text report: the order table and the errors per output.

        Returns
        -------
        str
            Several lines.
        """
        method = self.info.get("method", "linear")
        rows = [
            f"MIMO {method} fit: {self.model.inputs} inputs, {self.model.outputs} outputs, "
            f"linear part of order {self.order} (chosen on held-out {self.validation}), "
            f"FRF {self.info.get('frf_method')} at {self.frf.f.size} lines, "
            f"{self.info.get('time_s', float('nan')):.1f} s",
            "order  cost      validation  stable",
        ]
        for r in self.orders:
            mark = " *" if r["order"] == self.order else ""
            rows.append(
                f"{r['order']:5d}  {r['cost']:8.3g}  {r['validation']:10.4g}  "
                f"{'yes' if r['stable'] else 'no'}{mark}"
            )
        if method != "linear":
            rows.append(
                f"{method}: {self.info['plays']} plays an input, "
                f"{self.info['modes']} modes with a stiffness; training NRMSE % by round:"
            )
            rows.append("  " + "  ".join(f"{r['nrmse']:.3f}" for r in self.info["iterations"]))
        rows.append("output  e_rms %  NRMSE %  noise NRMSE %")
        for i in range(self.model.outputs):
            rows.append(
                f"y{i + 1:<5d}  {self.e_rms[i]:7.3f}  {self.nrmse[i]:7.3f}  "
                f"{self.noise_nrmse[i]:13.3f}"
            )
        rows.append(f"mean    {np.mean(self.e_rms):7.3f}  {self.nrmse_mean:7.3f}")
        at = [
            ("DC" if c["frequency_hz"] == 0 else f"{c['frequency_hz']:.0f} Hz", c["largest"])
            for c in self.coupling()
        ]
        rows.append(
            "coupling (largest |G_ij| / |G_ii|): " + ", ".join(f"{w} {v:.2f}" for w, v in at)
        )
        return "\n".join(rows)

    @cached_property
    def linear(self) -> MimoStateSpace:
        """The fitted linear part (the whole model of a linear fit; the part
        after, or around, the nonlinearities of a Hammerstein or LFR one):
        its :meth:`MimoStateSpace.freqresp` is the response :meth:`plot` draws
        and :meth:`coupling` reads."""
        lin = getattr(self.model, "linear", self.model)
        if any(getattr(lin, "delays", None) or ()):  # fit_mimo's linear parts have none
            raise ParameterError("model: a linear part with input delays has no MimoStateSpace")
        return MimoStateSpace(lin.a, lin.b, lin.c, lin.d, self.model.dt)

    def coupling(self) -> list[dict]:
        """How much each output sees the other inputs, from the fitted linear
        part: at DC and at each lightly damped resonance in the fitted band
        (damping ratio below the module's ``RESONANCE_DAMPING``).

        Returns
        -------
        list of dict
            Per frequency ``frequency_hz`` (0 for DC), ``ratio`` (``p x m``:
            ``|G_ij|`` over ``|G_ii|``, each output's own input; over the row's
            largest term when ``p != m``) and ``largest`` (the largest
            off-diagonal ratio).
        """
        a = self.linear.a
        lam = np.linalg.eigvals(a)
        lam = lam[(lam.imag > 0) & (np.abs(lam) > 0)]
        s = continuous(lam, self.model.dt)
        zeta, fr = damping(s), s.imag / (2 * np.pi)
        band = float(np.max(self.frf.f))
        freqs = [0.0, *sorted(float(f) for f, z in zip(fr, zeta, strict=True)
                              if z < RESONANCE_DAMPING and f <= band)]  # fmt: skip
        rows = []
        for f, g in zip(freqs, np.abs(self.linear.freqresp(freqs)), strict=True):
            p, m = g.shape
            own = np.diag(g)[:, None] if p == m else g.max(axis=1, keepdims=True)
            ratio = g / np.where(own > 0, own, np.nan)
            off = ratio.copy()
            if p == m:
                off[np.diag_indices(p)] = np.nan
            rows.append({"frequency_hz": f, "ratio": ratio, "largest": float(np.nanmax(off))})
        return rows

    def plot(self, path=None, *, force: bool = False):
        """The MIMO FRF matrix: each ``|G_ij|`` measured (with its standard
        deviation) and the fitted linear part's, one panel per output and input.
        Returns the matplotlib figure; with ``path``, also saves it there.

        Parameters
        ----------
        path : str or pathlib.Path, optional
            Where to save the figure (written atomically; format from the suffix).
        force : bool, optional
            Replace a write-protected file at ``path``.

        Returns
        -------
        matplotlib.figure.Figure
            The figure, ``p x m`` axes.
        """
        from .._plot import figure_axes  # deferred: matplotlib is optional

        f, G = self.frf.f, self.frf.G
        _, p, m = G.shape
        fig, axes = figure_axes(None, (3.2 * m, 2.4 * p), p, m)
        axes = np.asarray(axes).reshape(p, m)
        fitted = self.linear.freqresp(f)
        sd = np.sqrt(np.asarray(self.frf.variance))
        for i in range(p):
            for j in range(m):
                ax = axes[i, j]
                ax.semilogy(f, np.abs(G[:, i, j]), lw=0.6, label="measured")
                ax.semilogy(f, np.abs(fitted[:, i, j]), lw=0.9, ls="--", label="fit")
                ax.semilogy(f, sd[:, i, j], lw=0.5, color="0.6", label="std")
                ax.set_title(f"y{i + 1} / u{j + 1}", fontsize=9)
                if i == p - 1:
                    ax.set_xlabel("Hz")
        axes[0, 0].legend(fontsize=7)
        fig.tight_layout()
        if path is not None:
            atomic_write(path, rendered(fig, path), force=force)
        return fig

    def __repr__(self) -> str:
        return (
            f"MimoFit(order={self.order}, inputs={self.model.inputs}, "
            f"outputs={self.model.outputs}, nrmse_mean={self.nrmse_mean:.3g} %)"
        )


def _frf(exps, dt, transient) -> MimoFRF:
    if all(e.period for e in exps):
        return periodic_frf(exps, dt, transient)
    return h1_frf(exps, dt, transient)


def _candidates(order, frf: MimoFRF) -> list[int]:
    M, p, m = frf.G.shape
    fits = [n for n in ORDERS if 2 * M * m >= (n + 1) * (m + p) and (n + 1) * p > n]
    if order is None:
        if not fits:
            raise ParameterError(f"experiments: {M} excited lines are too few for any order")
        return fits
    many = order if isinstance(order, list | tuple) else [order]
    if not many:
        raise ParameterError("order: expected an order or a non-empty list of orders")
    return [as_int("order", n, minimum=1, maximum=200) for n in many]


def _errors(predict, exps, transient):
    """``(nrmse, e_rms)`` per experiment ``(E, p)`` and pooled ``(p,)``, percent,
    over each experiment's steady samples."""
    per_n, per_e, err, ref = [], [], [], []
    for e in exps:
        rows = steady_rows(e, transient)
        r = predict(e.u)[rows] - e.y[rows]
        y = e.y[rows]
        rms = np.sqrt(np.mean(r**2, axis=0))
        per_n.append(100 * rms / _nonzero(np.std(y, axis=0)))
        per_e.append(100 * rms / _nonzero(np.ptp(y, axis=0)))
        err.append(r)
        ref.append(y)
    r, y = np.concatenate(err), np.concatenate(ref)
    rms = np.sqrt(np.mean(r**2, axis=0))
    pooled = (100 * rms / _nonzero(np.std(y, axis=0)), 100 * rms / _nonzero(np.ptp(y, axis=0)))
    return np.array(per_n), np.array(per_e), pooled


def _nonzero(x: np.ndarray) -> np.ndarray:
    return np.where(x > 0, x, np.nan)


def _held_nrmse(model: MimoStateSpace, exps, transient) -> float:
    """The mean NRMSE (percent) of ``model`` on held-out experiments, each
    prediction's and output's mean removed (the offset is one constant a
    training set fixes; the dynamics are what is validated)."""
    scores = []
    for e in exps:
        rows = steady_rows(e, transient)
        pred = model.simulate(e.u - e.u.mean(axis=0))[rows]
        y = e.y[rows]
        r = (pred - pred.mean(axis=0)) - (y - y.mean(axis=0))
        scores.append(100 * np.sqrt(np.mean(r**2, axis=0)) / _nonzero(np.std(y, axis=0)))
    return float(np.nanmean(scores))


def _split(exps, validation, dt, transient):
    """``(scheme, train FRF, score)``: ``score(model)`` is the validation figure."""
    m = exps[0].u.shape[1]
    if validation is None:
        periodic = all(e.period for e in exps)
        validation = "experiments" if periodic and len(exps) >= 2 * m else "lines"
    if isinstance(validation, list | tuple):
        held, _ = read_experiments(list(validation), dt, None)
        if (held[0].u.shape[1], held[0].y.shape[1]) != (m, exps[0].y.shape[1]):
            raise ParameterError(
                "validation: the held-out experiments have other numbers of inputs or outputs"
            )
        return "experiments", _frf(exps, dt, transient), lambda mdl: _held_nrmse(mdl, held, None)
    if validation == "experiments":
        if len(exps) < 2 * m:
            raise ParameterError(
                f"validation: 'experiments' holds out the last {m} experiments; expected at "
                f"least {2 * m}, got {len(exps)}"
            )
        train, held = exps[:-m], exps[-m:]
        return (
            "experiments",
            _frf(train, dt, transient),
            lambda mdl: _held_nrmse(mdl, held, transient),
        )
    if validation != "lines":
        raise ParameterError(
            "validation: expected None, 'experiments', 'lines' or a list of held-out "
            f"experiments, got {validation!r}"
        )
    full = _frf(exps, dt, transient)
    held = np.zeros(full.f.size, bool)
    held[HELD_LINE_EVERY - 1 :: HELD_LINE_EVERY] = True
    test = full.subset(held)
    w = frf_weights(test.G, test.weight_variance)

    def score(mdl):
        e = (frequency_response(mdl.a, mdl.b, mdl.c, mdl.d, test.z) - test.G) * w
        return float(np.sqrt(np.mean(np.abs(e) ** 2)))

    return "lines", full.subset(~held), score


def _choose(candidates, train: MimoFRF, score, feedthrough: bool) -> tuple[int, list]:
    """The order with the lowest validation score among ``candidates`` (each fitted
    by the subspace step on ``train``) and the order table."""
    table = []
    for n in candidates:
        try:
            mdl, info = fit_state_space(train, n, feedthrough=feedthrough, refine_fit=False)
        except (ParameterError, np.linalg.LinAlgError):
            continue
        stable = bool((np.abs(mdl.poles) < 1).all())
        table.append({"order": n, "cost": info["cost"], "validation": score(mdl), "stable": stable})
    ok = [r for r in table if r["stable"] and np.isfinite(r["validation"])]
    if not ok:
        raise ParameterError(
            f"order: no candidate order ({candidates}) gave a stable model the lines support"
        )
    return min(ok, key=lambda r: r["validation"])["order"], table


def _noise(exps, transient) -> np.ndarray:
    """Per output, the noise's standard deviation pooled over the experiments."""
    p = exps[0].y.shape[1]
    var = np.zeros(p)
    for e in exps:
        rows = steady_rows(e, transient)
        periodic = e.period and (rows.stop - rows.start) // e.period >= 2
        for i in range(p):
            y = e.y[rows, i]
            s = noise_floor(y, period=e.period) if periodic else noise_floor(e.y[:, i])
            var[i] += s**2
    return np.sqrt(var / len(exps))


def fit_mimo(
    experiments,
    dt: float | None = None,
    order=None,
    *,
    period: int | None = None,
    transient: int | None = None,
    validation=None,
    feedthrough: bool = True,
    refine: bool = True,
    model: str = "linear",
    plays: int = 8,
    iterations: int = 6,
    progress=None,
    **options,
) -> MimoFit:
    """Fit a stage with ``m`` inputs and ``p`` outputs: its linear part, or a
    Hammerstein or LFR model on it.

    The steps (docs/mimo_identification.md gives the equations): the MIMO FRF at
    the excited lines with its variance (periodic experiments: the transient
    periods dropped, the rest averaged, the variance from the period-to-period
    spread; arbitrary ones: the H1 estimate from Welch's cross spectra);
    McKelvey's frequency-domain subspace fit for each candidate order; the order
    with the lowest validation score; that order refined by weighted nonlinear
    least squares on the FRF (``scipy.optimize.least_squares``, weights one over
    the FRF's standard deviation); the time-domain errors per output and per
    experiment.

    Parameters
    ----------
    experiments : list
        ``(u, y)`` pairs of ``(n, m)`` and ``(n, p)`` arrays, or Recordings with
        such ``u`` and ``y`` (:func:`~hystcomp.io.load_recording` with lists of
        columns). Periodic experiments need ``m`` of them per realisation
        (:func:`~hystcomp.commissioning.mimo_multisine`).
    dt : float, optional
        Sample time, seconds (default: the Recordings').
    order : int or list of int, optional
        The number of states, or the candidates to choose from by validation
        (default: the even orders 2 to 30 that the lines allow).
    period : int, optional
        The excitation's period, samples (default: detected from ``u``; 0 found
        means arbitrary experiments).
    transient : int, optional
        Periods dropped at the start of each periodic experiment (default 1 when
        it has three or more), or samples for arbitrary ones (default a tenth).
    validation : {None, "experiments", "lines"} or list, optional
        What chooses the order: ``"experiments"`` holds out the last ``m``
        experiments (one realisation; the default when there are at least two),
        ``"lines"`` every fourth line, or a list of held-out experiments.
    feedthrough : bool, optional
        Fit ``d`` (else ``d = 0``).
    refine : bool, optional
        Refine the chosen order (else the subspace estimate is kept).
    model : {"linear", "hammerstein", "lfr"}, optional
        ``"linear"``: the state space alone. ``"hammerstein"``: a
        Prandtl-Ishlinskii operator at each input, then the linear part
        (:class:`~hystcomp.models.Hammerstein`). ``"lfr"``: those operators
        plus a piecewise-linear stiffness on each lightly damped mode inside
        the structure's loop (:class:`~hystcomp.models.LFR`), the form whose
        resonances move with amplitude; its linear part is fitted on the
        experiments of the lowest level (the structure nearest its
        small-signal dynamics). Both are fitted by least squares on the
        linear part's modal form (docs/mimo_identification.md).
    plays : int, optional
        Plays per input of the nonlinear models (0: none, for ``"lfr"`` only).
    iterations : int, optional
        Rounds of the nonlinear fit: the LFR's (each takes the modes'
        displacements from the previous model's simulation), or at most as many
        of the Hammerstein's (actuators, then the linear part again from their
        outputs; they stop when a round gains less than 1 %).
    progress : bool, optional
        Show a progress bar over the rounds (default: when stderr is a
        terminal).
    **options
        Passed to ``scipy.optimize.least_squares`` (``max_nfev`` default 30).

    Returns
    -------
    MimoFit
        The model, the FRF, the order table, the errors and the noise floor.

    Raises
    ------
    ParameterError
        Experiments of bad shapes or with different numbers of inputs or
        outputs, fewer periodic experiments than inputs, inputs that do not span
        the lines, a bad ``dt``, ``order``, ``period``, ``transient`` or
        ``validation``, or no stable fit.
    """
    start = time.perf_counter()
    if model not in MIMO_MODELS:
        raise ParameterError(
            f"model: expected one of {', '.join(map(repr, MIMO_MODELS))}, got {model!r}"
        )
    exps, dt = read_experiments(experiments, dt, period)
    linear = (order, transient, validation, feedthrough, refine, options)
    if model == "linear":
        return _fit_linear(exps, dt, *linear, start)
    if model == "lfr":
        fit = _fit_linear([exps[j] for j in lowest_level(exps)], dt, *linear, start)
        nonlinear, y0, extra = fit_nonlinear(
            exps,
            fit.model,
            fit.u0,
            transient,
            stiffness=True,
            plays=plays,
            iterations=iterations,
            progress=progress,
        )
    else:
        fit = _fit_linear(exps, dt, *linear, start)
        nonlinear, y0, extra = _alternate(exps, dt, fit, linear, plays, iterations, progress)
    info = dict(fit.info, **extra, method=model, time_s=time.perf_counter() - start)
    return _fitted(
        nonlinear, fit.frf, fit.order, fit.orders, fit.validation, fit.u0, y0, exps, transient, info
    )


def _alternate(exps, dt, fit, linear, plays, iterations, progress):
    """The Hammerstein model: the actuators for the linear part, then the linear
    part (at ``fit``'s order) again from the actuators' outputs, at most
    ``iterations`` rounds, stopping when a round lowers the training error by
    less than :data:`ROUND_GAIN` of it; the round of least error is kept."""
    order, transient, validation, feedthrough, refine, options = linear
    iterations = as_int("iterations", iterations, minimum=1, maximum=100)
    lin, best, rounds, t0 = fit.model, None, [], time.perf_counter()
    pbar = bar(progress, total=iterations, desc="fit_mimo hammerstein", unit="round")
    try:
        for it in range(iterations):
            mdl, y0, extra = fit_nonlinear(
                exps, lin, fit.u0, transient, stiffness=False, plays=plays, iterations=1
            )
            err = extra["iterations"][0]["nrmse"]
            rounds.append({"iteration": it, "order": lin.order, "nrmse": err})
            if best is not None and not err < (1 - ROUND_GAIN) * best[0]:
                pbar.update(iterations - it)
                break
            best = (err, mdl, y0, extra)
            if it + 1 < iterations:
                z = [Experiment(_actuated(mdl, e.u - fit.u0), e.y, e.period) for e in exps]
                again = (fit.order, transient, validation, feedthrough, refine, options)
                lin = _fit_linear(z, dt, *again, time.perf_counter()).model
            pbar.update(1)
    finally:
        pbar.close()
    _, mdl, y0, extra = best
    return mdl, y0, dict(extra, iterations=rounds, nonlinear_time_s=time.perf_counter() - t0)


def _actuated(model, du: np.ndarray) -> np.ndarray:
    """The actuators' outputs of a Hammerstein ``model`` for input deviations ``du``."""
    return np.column_stack([h.simulate(du[:, i]) for i, h in enumerate(model.actuators)])


def _fit_linear(exps, dt, order, transient, validation, feedthrough, refine, options, start):
    """:func:`fit_mimo`'s linear part on read experiments."""
    scheme, train, score = _split(exps, validation, dt, transient)
    candidates = _candidates(order, train)
    chosen, table = _choose(candidates, train, score, feedthrough)
    frf = _frf(exps, dt, transient)
    opts = {"max_nfev": REFINE_NFEV, **options}
    model, info = fit_state_space(frf, chosen, feedthrough=feedthrough, refine_fit=refine, **opts)
    u0 = np.mean(np.concatenate([e.u[steady_rows(e, transient)] for e in exps]), axis=0)
    offsets = [(e.y - model.simulate(e.u - u0))[steady_rows(e, transient)] for e in exps]
    y0 = np.mean(np.concatenate(offsets), axis=0)
    info = dict(info, method="linear", frf_method=frf.method, time_s=time.perf_counter() - start)
    return _fitted(model, frf, chosen, table, scheme, u0, y0, exps, transient, info)


def _fitted(model, frf, order, table, scheme, u0, y0, exps, transient, info) -> MimoFit:
    """The :class:`MimoFit` of ``model`` (deviations from ``u0`` to deviations
    from ``y0``), its errors and noise floor on the experiments."""
    per_n, per_e, pooled = _errors(lambda u: model.simulate(u - u0) + y0, exps, transient)
    sigma = _noise(exps, transient)
    std = np.std(np.concatenate([e.y[steady_rows(e, transient)] for e in exps]), axis=0)
    return MimoFit(
        model,
        frf,
        order,
        table,
        scheme,
        u0,
        y0,
        *pooled,
        per_n,
        per_e,
        sigma,
        100 * sigma / _nonzero(std),
        info,
    )
