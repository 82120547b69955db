"""The iterative control algorithm of Leang & Devasia: ``u_{k+1} = u_k + rho (v_d - v_k)``.

See docs/iterative.md for the equations, the plant contract (simulated stages
and real hardware) and the conventions chosen.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

import numpy as np

from .._errors import ParameterError, TrialError
from .._metrics import percent_errors
from .._plot import figure_axes as _figure_axes
from .._progress import bar, use_progress
from .._signals import monotone_partition
from .._validate import as_1d, as_float, as_int, trial_output
from ..io import Model, register


@dataclass(frozen=True)
class SectionReport:
    """One monotone section of a ``sections="auto"`` run (Proposition 2).

    ``start``/``stop`` are the section's first and last sample (inclusive; the
    section shares ``start`` with the one before it), ``iterations`` the updates
    of eq. (3) applied to it, ``trials`` the trials run while learning it (the
    first section's first trial included), ``converged`` whether its measured
    e_max reached ``tol``, ``e_max`` its final measured max error (percent of
    the range of the whole ``v_d``).

    Attributes
    ----------
    index : int
        The section's number, from 0.
    start : int
        Its first sample.
    stop : int
        Its last sample (inclusive).
    iterations : int
        Updates of eq. (3) applied to it.
    trials : int
        Trials run while learning it.
    converged : bool
        Whether its measured e_max reached ``tol``.
    e_max : float
        Its final measured max error, percent of the range of ``v_d``.
    """

    index: int
    start: int
    stop: int
    iterations: int
    trials: int
    converged: bool
    e_max: float


@dataclass
class IterativeResult:
    """Outcome of :meth:`IterativeControl.run`.

    Per-trial arrays (one entry per trial; trial ``k`` used ``u_k``, trial 0 the
    start ``u_0``), in percent of the range ``max(v_d) - min(v_d)``:
    ``e_max = max|e| / range * 100``, ``e_rms = sqrt(mean(e^2)) / range * 100``
    over the whole trajectory, from the measured output; ``true_e_max`` and
    ``true_e_rms`` from the noise-free output when the plant provides one
    (``plant.trial_true``), else ``None``.

    ``u`` and ``v`` are the input of the last trial and its measured output
    (``v_true`` its noise-free output, or ``None``); ``e = v_d - v``.
    ``iterations`` counts the updates of eq. (3) applied, ``trials`` the trials
    run (``len(e_max)``). ``stopped`` says why the run ended: ``"iterations"``,
    ``"tol"`` or ``"callback"``; ``converged`` is true when ``tol`` was given
    and every section reached it. ``rho_admissible`` compares ``rho`` with the
    plant's ``rho_max`` (eq. (6)) when the plant reports one, else ``None``.
    ``cuts`` are the section boundaries (``[0, n-1]`` without sections),
    ``sections`` a :class:`SectionReport` per section, ``section_of_trial`` the
    section each trial was learning. ``u_history`` (trials x samples) when
    ``keep_history=True``.

    Attributes
    ----------
    v_d : numpy.ndarray
        The desired output, output units.
    u : numpy.ndarray
        The input of the last trial, command units.
    v : numpy.ndarray
        Its measured output, output units.
    v_true : numpy.ndarray or None
        Its noise-free output, or ``None``.
    e_max : numpy.ndarray
        Per trial, measured max error, percent of the range of ``v_d``.
    e_rms : numpy.ndarray
        Per trial, measured rms error, percent of the range of ``v_d``.
    true_e_max : numpy.ndarray or None
        Per trial, noise-free max error (percent), or ``None``.
    true_e_rms : numpy.ndarray or None
        Per trial, noise-free rms error (percent), or ``None``.
    iterations : int
        Updates of eq. (3) applied.
    trials : int
        Trials run.
    converged : bool
        ``tol`` was given and every section reached it.
    stopped : str
        ``"iterations"``, ``"tol"`` or ``"callback"``.
    rho : float
        The learning gain, command units per output unit.
    rho_max : float or None
        The plant's ``rho_max`` (eq. (6)), or ``None``.
    rho_admissible : bool or None
        ``rho <= rho_max``, or ``None`` without ``rho_max``.
    cuts : numpy.ndarray
        Section boundaries, sample indices.
    sections : list of SectionReport
        One report per section.
    section_of_trial : numpy.ndarray
        The section each trial was learning.
    u_history : numpy.ndarray or None
        Every trial's input (trials x samples), or ``None``.
    dt : float or None
        The plant's sample time in seconds, or ``None``.
    """

    v_d: np.ndarray
    u: np.ndarray
    v: np.ndarray
    v_true: np.ndarray | None
    e_max: np.ndarray
    e_rms: np.ndarray
    true_e_max: np.ndarray | None
    true_e_rms: np.ndarray | None
    iterations: int
    trials: int
    converged: bool
    stopped: str
    rho: float
    rho_max: float | None
    rho_admissible: bool | None
    cuts: np.ndarray
    sections: list[SectionReport]
    section_of_trial: np.ndarray
    u_history: np.ndarray | None = None
    dt: float | None = None

    @property
    def e(self) -> np.ndarray:
        """The last trial's measured error ``v_d - v`` (output units)."""
        return self.v_d - self.v

    @property
    def iterations_per_section(self) -> list[int]:
        """Updates applied to each section."""
        return [s.iterations for s in self.sections]

    def against_bound(self, bound) -> dict[str, Any]:
        """Compare the iterations used with an :func:`~hystcomp.ilc_bound` result:
        per-section counts against ``K`` (eq. (39)) and the total against
        ``K*`` (eq. (42)).

        Parameters
        ----------
        bound : IlcBound
            The guarantee to compare with.

        Returns
        -------
        dict
            ``iterations_per_section``, ``iterations_total``, ``K``, ``K_star``
            and ``within_bound`` (the total within ``bound.iterations_total``).
        """
        return {
            "iterations_per_section": self.iterations_per_section,
            "iterations_total": self.iterations,
            "K": bound.K,
            "K_star": bound.K_star,
            "within_bound": bool(self.iterations <= bound.iterations_total),
        }

    def plot(self, fig=None):
        """Leang & Devasia Fig. 7: output and input against time, ``e_max`` and ``e_rms``
        against the trial number (log scale). Returns the matplotlib figure.

        Parameters
        ----------
        fig : matplotlib.figure.Figure, optional
            The figure to draw in (a new one when ``None``).

        Returns
        -------
        matplotlib.figure.Figure
            The figure, four axes.
        """
        fig, axs = _figure_axes(fig, (9, 6), 2, 2)
        n = self.v_d.size
        if self.dt is None:
            t, tlabel = np.arange(n), "sample"
        else:
            t, tlabel = np.arange(n) * self.dt, "time [s]"
        axs[0, 0].plot(t, self.v_d, "k--", label="desired $v_d$")
        axs[0, 0].plot(t, self.v, label=f"measured, trial {self.trials - 1}")
        axs[0, 0].set(xlabel=tlabel, ylabel="output", title="(a) output")
        axs[0, 0].legend()
        axs[0, 1].plot(t, self.u)
        axs[0, 1].set(xlabel=tlabel, ylabel="input", title="(b) learned input")
        k = np.arange(self.trials)
        for ax, name in ((axs[1, 0], "e_max"), (axs[1, 1], "e_rms")):
            ax.semilogy(k, getattr(self, name), label="measured")
            true = getattr(self, "true_" + name)
            if true is not None:
                ax.semilogy(k, true, label="true (noise-free)")
            ax.set(
                xlabel="trial k",
                ylabel=f"{name} [% of range]",
                title=f"({'cd'[name == 'e_rms']}) {name}",
            )
            ax.legend()
        fig.tight_layout()
        return fig


def _resolve_plant(plant):
    if hasattr(plant, "trial") and callable(plant.trial):
        truth = getattr(plant, "trial_true", None)
        return plant.trial, (truth if callable(truth) else None), "plant.trial"
    if callable(plant):
        return plant, None, "plant"
    raise ParameterError(
        "plant: expected a simulated stage (an object with trial(u) -> v) or a callable "
        f"u -> v that runs one trial, got {type(plant).__name__}"
    )


@register
class IterativeControl(Model):
    """Leang & Devasia's iterative control algorithm (ICA), eq. (3):

    ``u_{k+1}(t) = u_k(t) + rho_k (v_d(t) - v_k(t))``

    ``rho`` is the learning gain (input units per output unit, e.g. V/um). Leang &
    Devasia prove convergence for ``0 < rho <= 1/eta_2`` (eq. (6)) on a monotone
    ``v_d`` and, section by section, on any ``v_d`` (Proposition 2); see
    :func:`~hystcomp.ilc_bound` for the guaranteed rate and iteration count.

    ``decay_from`` (beyond the paper): from update ``k = decay_from`` on, the
    gain falls harmonically, ``rho_k = rho * decay_from / k`` (a Robbins-Monro
    schedule). With a constant gain the sensor noise of each trial enters the
    input and the true error settles at a floor of about
    ``sqrt(g / (2 - g))`` times the noise (``g = rho`` times the local slope);
    the harmonic tail averages the noise of all trials since ``decay_from``, so
    the true error keeps falling below the noise, about as ``1 / sqrt(k)``.

    ``input_range = (lo, hi)`` clips every learned input (the amplifier's
    limits); by default the plant's ``input_range`` attribute is used when it
    has one, else the input is not clipped.

    Settings are a plain value: ``to_dict``/``from_dict``, pickling, equality.

    Parameters
    ----------
    rho : float
        The learning gain, ``> 0``, command units per output unit.
    decay_from : int, optional
        The update from which the gain decays, ``>= 1`` (``None``: constant gain).
    input_range : tuple of float, optional
        ``(lo, hi)``, command units (``None``: the plant's, if it has one).

    Raises
    ------
    ParameterError
        ``rho <= 0``, ``decay_from < 1``, or ``lo >= hi``.

    Attributes
    ----------
    input_range : tuple of float or None
        The clipping range given. ``rho`` and ``decay_from`` are kept as
        attributes too.
    """

    kind = "IterativeControl"
    _PARAMS = {"rho": True, "decay_from": False, "input_range": False}

    def __init__(self, rho: float, *, decay_from: int | None = None, input_range=None):
        self.rho = as_float("rho", rho)
        if self.rho <= 0:
            raise ParameterError(f"rho: expected a learning gain > 0, got {self.rho}")
        self.decay_from = (
            None if decay_from is None else as_int("decay_from", decay_from, minimum=1)
        )
        if input_range is None:
            self.input_range = None
        else:
            r = as_1d("input_range", input_range)
            if r.size != 2 or not r[0] < r[1]:
                raise ParameterError(
                    f"input_range: expected (lo, hi) with lo < hi, got {r.tolist()}"
                )
            self.input_range = (float(r[0]), float(r[1]))

    def params(self) -> dict[str, Any]:
        p: dict[str, Any] = {"rho": self.rho}
        if self.decay_from is not None:
            p["decay_from"] = self.decay_from
        if self.input_range is not None:
            p["input_range"] = list(self.input_range)
        return p

    def gain(self, k: int) -> float:
        """The gain ``rho_k`` of the update after trial ``k`` (``u_k -> u_{k+1}``).

        Parameters
        ----------
        k : int
            The update's number, from 0.

        Returns
        -------
        float
            ``rho_k``, command units per output unit.
        """
        if self.decay_from is None or k < self.decay_from:
            return self.rho
        return self.rho * self.decay_from / k

    def run(
        self,
        plant,
        v_d,
        iterations: int,
        u0=None,
        sections=None,
        tol: float | None = None,
        callback=None,
        *,
        progress: bool | None = None,
        keep_history: bool = False,
    ) -> IterativeResult:
        """Learn the input that makes ``plant`` track ``v_d``.

        ``plant`` is a simulated stage (an object with ``trial(u) -> v``, and
        optionally ``trial_true(u) -> v_true``, ``input_range``, ``reachable``,
        ``rho_max`` and ``dt``; see :mod:`hystcomp.stages`) or a plain callable
        ``u -> v`` that runs one trial on hardware. Each call must initialise
        the plant to the same state (Leang & Devasia uses a decaying sinusoid, see
        :func:`hystcomp.stages.decaying_sinusoid`), apply the input ``u`` at the
        sample times of ``v_d`` and return the measured output at the same
        samples (same length). The plant is called exactly once per trial. A
        :class:`~hystcomp.stages.HystereticStage` is reset first (its noise
        restarts at trial 0), so the same arguments give the same numbers.

        ``sections="auto"`` applies Proposition 2: ``v_d`` is cut at its
        extrema (:func:`~hystcomp.monotone_partition`; or pass the cut indices)
        and the sections are learned one after the other, each for up to
        ``iterations`` updates. The plant always receives the full-length input
        (prefix + section): the samples before the section hold the input
        learned for the earlier sections, so the memory state (Preisach memory
        curve) at the section's start is the one that input reaches — the
        proof's carrying-over of the memory curve, on hardware as on a
        simulation; the samples after it hold the section's last input value
        (or ``u0`` when given), which is Lemma 3's constant start ``u(t_0)`` of
        the next section.

        Parameters
        ----------
        plant : HystereticStage or callable
            A simulated stage or a callable ``u -> v`` running one trial (above).
        v_d : array_like
            The desired output (1-D, not constant), output units.
        iterations : int
            The number of updates of eq. (3): without sections,
            ``iterations + 1`` trials ``u_0 .. u_iterations`` run (fewer when
            ``tol`` or ``callback`` stops the run).
        u0 : array_like, optional
            The first input, command units, as long as ``v_d`` (zeros by default:
            Leang & Devasia starts at ``u_0 = u(t_0) = 0``).
        sections : "auto" or array_like, optional
            ``"auto"`` or the cut indices (above); ``None`` learns ``v_d`` whole.
        tol : float, optional
            Percent of range: a section stops learning once its measured
            ``e_max`` is at most ``tol``.
        callback : callable, optional
            ``callback(k, u, v)`` is called after every trial ``k`` with its input
            and measured output; returning ``False`` stops the run.
        progress : bool, optional
            Show a tqdm bar (default: only when stderr is a terminal).
        keep_history : bool, optional
            Keep every trial's input in ``u_history``.

        Returns
        -------
        IterativeResult
            The learned input and the errors of every trial.

        Raises
        ------
        ParameterError
            Bad arguments, or a ``v_d`` outside the plant's ``reachable`` range.
        TrialError
            The plant failed or returned the wrong length or non-finite values
            (with ``.trial`` and ``.result``, the trials done so far).
        """
        v_d, iterations, span = _check_target(v_d, iterations)
        u, u0_given = _first_input(u0, v_d.size)
        tol = _check_stops(tol, callback)
        measure, truth, mname = _prepare_plant(plant, v_d)
        limits = self.input_range or getattr(plant, "input_range", None)
        if limits is not None:
            limits = (float(limits[0]), float(limits[1]))
            np.clip(u, limits[0], limits[1], out=u)
        rho_max = getattr(plant, "rho_max", None)
        rho_max = None if rho_max is None else float(rho_max)
        dt = getattr(plant, "dt", None)
        cuts, sectioned = _section_cuts(sections, v_d)
        plan = _Plan(
            v_d=v_d,
            span=span,
            iterations=iterations,
            u0_given=u0_given,
            tol=tol,
            callback=callback,
            measure=measure,
            truth=truth,
            mname=mname,
            limits=limits,
            rho=self.rho,
            gain=self.gain,
            rho_max=rho_max,
            dt=None if dt is None else float(dt),
            cuts=cuts,
            sectioned=sectioned,
            keep_history=keep_history,
        )
        return _Trials(plan, u).learn(progress)


def _check_target(v_d, iterations) -> tuple[np.ndarray, int, float]:
    """``v_d`` as a float array, ``iterations`` as an int, and the range of ``v_d``
    (the unit of the percent errors), which must not be zero."""
    v_d = as_1d("v_d", v_d)
    iterations = as_int("iterations", iterations, minimum=0)
    span = float(np.max(v_d) - np.min(v_d))
    if span == 0.0:
        raise ParameterError(
            "v_d: expected a trajectory with a non-zero range (errors are reported in "
            "percent of max(v_d) - min(v_d)); got a constant"
        )
    return v_d, iterations, span


def _first_input(u0, n: int) -> tuple[np.ndarray, bool]:
    """The first input (a copy of ``u0``, or zeros) and whether ``u0`` was given."""
    if u0 is None:
        return np.zeros(n), False
    u = as_1d("u0", u0).copy()
    if u.size != n:
        raise ParameterError(f"u0: expected {n} samples (the length of v_d), got {u.size}")
    return u, True


def _check_stops(tol, callback) -> float | None:
    """``tol`` as a float (or None), after checking it and ``callback``."""
    if tol is not None:
        tol = as_float("tol", tol)
        if tol < 0:
            raise ParameterError(f"tol: expected a tolerance >= 0 (percent of range), got {tol}")
    if callback is not None and not callable(callback):
        raise ParameterError(f"callback: expected a callable (k, u, v), got {callback!r}")
    return tol


def _prepare_plant(plant, v_d: np.ndarray):
    """The plant's ``(measure, truth, name)`` (see ``_resolve_plant``), after resetting
    a simulated stage and checking that ``v_d`` is within what the plant can reach."""
    measure, truth, mname = _resolve_plant(plant)
    from ..stages import HystereticStage  # deferred: a run on a stage loads the stages

    if isinstance(plant, HystereticStage):
        plant.reset()  # trial noise from trial 0: a run is a pure function of its inputs

    reach = getattr(plant, "reachable", None)
    if reach is not None:
        lo, hi = (float(x) for x in reach)
        if v_d.min() < lo or v_d.max() > hi:
            raise ParameterError(
                f"v_d: spans [{v_d.min():.6g}, {v_d.max():.6g}], outside what the plant can "
                f"reach from its initial state, [{lo:.6g}, {hi:.6g}]"
            )
    return measure, truth, mname


def _section_cuts(sections, v_d: np.ndarray) -> tuple[np.ndarray, bool]:
    """The section boundaries for ``sections`` (None, "auto" or cut indices) and
    whether the run is sectioned."""
    n = v_d.size
    if sections is None:
        return np.array([0, n - 1], dtype=np.intp), False
    if isinstance(sections, str):
        if sections != "auto":
            raise ParameterError(
                f"sections: expected None, 'auto' or cut indices, got {sections!r}"
            )
        cuts = monotone_partition(v_d)
    else:
        cuts = np.asarray(sections)
        if (
            cuts.ndim != 1
            or cuts.size < 2
            or not np.issubdtype(cuts.dtype, np.integer)
            or cuts[0] != 0
            or cuts[-1] != n - 1
            or (np.diff(cuts) <= 0).any()
        ):
            raise ParameterError(
                "sections: expected increasing integer cut indices from 0 to "
                f"len(v_d) - 1 = {n - 1}"
            )
        cuts = cuts.astype(np.intp)
    if cuts.size < 2:  # a single sample
        cuts = np.array([0, n - 1], dtype=np.intp)
    return cuts, True


@dataclass(frozen=True)
class _Plan:
    """The checked settings of one :meth:`IterativeControl.run`: the target and its
    range, when to stop, the plant's calls (``measure``, ``truth``, ``mname`` as
    ``_resolve_plant`` gives them), the input limits, the gain schedule
    (``gain(k)``), the plant's ``rho_max`` and ``dt``, and the section cuts."""

    v_d: np.ndarray
    span: float
    iterations: int
    u0_given: bool
    tol: float | None
    callback: Any
    measure: Any
    truth: Any
    mname: str
    limits: tuple[float, float] | None
    rho: float
    gain: Any
    rho_max: float | None
    dt: float | None
    cuts: np.ndarray
    sectioned: bool
    keep_history: bool

    @property
    def total_trials(self) -> int:
        """The trials the run makes when nothing stops it early (the progress bar's
        length)."""
        if not self.sectioned:
            return self.iterations + 1
        return (self.cuts.size - 1) * self.iterations + 1


class _Trials:
    """The record of a run while it goes: the working input ``u``, the errors of every
    trial, the last trial's input and outputs, the section reports, and why the run
    stopped; :meth:`result` turns it into an :class:`IterativeResult` at any time
    (a failed trial reports the trials done so far)."""

    def __init__(self, plan: _Plan, u: np.ndarray):
        self.plan = plan
        self.u = u
        self.e_max: list[float] = []
        self.e_rms: list[float] = []
        self.true_e_max: list[float] = []
        self.true_e_rms: list[float] = []
        self.section_of_trial: list[int] = []
        self.history: list[np.ndarray] = []
        self.reports: list[SectionReport] = []
        self.last_u = u.copy()
        self.last_v: np.ndarray | None = None
        self.last_vt: np.ndarray | None = None
        self.updates = 0
        self.stopped = "iterations"
        self.bar = None

    def result(self, converged: bool = False) -> IterativeResult:
        """The run so far as an :class:`IterativeResult`."""
        plan = self.plan
        n = plan.v_d.size
        has_truth = plan.truth is not None
        return IterativeResult(
            v_d=plan.v_d,
            u=self.last_u,
            v=self.last_v if self.last_v is not None else np.full(n, np.nan),
            v_true=self.last_vt,
            e_max=np.array(self.e_max),
            e_rms=np.array(self.e_rms),
            true_e_max=np.array(self.true_e_max) if has_truth else None,
            true_e_rms=np.array(self.true_e_rms) if has_truth else None,
            iterations=self.updates,
            trials=len(self.e_max),
            converged=converged,
            stopped=self.stopped,
            rho=plan.rho,
            rho_max=plan.rho_max,
            rho_admissible=None if plan.rho_max is None else bool(plan.rho <= plan.rho_max),
            cuts=plan.cuts,
            sections=list(self.reports),
            section_of_trial=np.array(self.section_of_trial, dtype=np.intp),
            u_history=np.array(self.history) if plan.keep_history else None,
            dt=plan.dt,
        )

    def learn(self, progress) -> IterativeResult:
        """Learn every section in turn (a progress bar when ``progress`` asks for one);
        the result."""
        plan = self.plan
        if use_progress(progress):
            self.bar = bar(True, total=plan.total_trials, desc="ILC", unit="trial")
        all_converged = True
        try:
            for s in range(plan.cuts.size - 1):
                report, stop_all = self.learn_section(s)
                self.reports.append(report)
                all_converged = all_converged and report.converged
                if stop_all:
                    break
        finally:
            if self.bar is not None:
                self.bar.close()
        if self.stopped == "tol" and not all_converged:
            self.stopped = "iterations"
        converged = (
            plan.tol is not None and all_converged and len(self.reports) == plan.cuts.size - 1
        )
        return self.result(converged)

    def learn_section(self, s: int) -> tuple[SectionReport, bool]:
        """Apply eq. (3) to section ``s`` until it reaches ``tol``, its updates run out
        or the callback stops the run; its report, and whether the run stops."""
        plan, u = self.plan, self.u
        a, b = int(plan.cuts[s]), int(plan.cuts[s + 1])
        lo_i = a if s == 0 else a + 1
        k = 0
        trials0 = len(self.e_max)
        sec_conv = False
        stop_all = False
        while True:
            if self.last_v is None:
                self.run_trial(s)
                if plan.callback is not None and self.call_back() is False:
                    self.stopped = "callback"
                    stop_all = True
            e = plan.v_d - self.last_v
            sec_emax = float(np.max(np.abs(e[a : b + 1])) / plan.span * 100.0)
            if plan.tol is not None and sec_emax <= plan.tol:
                sec_conv = True
                if self.stopped != "callback":
                    self.stopped = "tol"
                break
            if stop_all or k >= plan.iterations:
                break
            u[lo_i : b + 1] += plan.gain(k) * e[lo_i : b + 1]
            if plan.sectioned and not plan.u0_given:
                u[b + 1 :] = u[b]
            if plan.limits is not None:
                np.clip(u, plan.limits[0], plan.limits[1], out=u)
            self.last_v = self.last_vt = None
            k += 1
            self.updates += 1
        report = SectionReport(
            index=s,
            start=a,
            stop=b,
            iterations=k,
            trials=len(self.e_max) - trials0,
            converged=sec_conv,
            e_max=sec_emax,
        )
        return report, stop_all

    def run_trial(self, sec: int) -> None:
        """Run one trial on the current input (learning section ``sec``) and record it."""
        plan, u = self.plan, self.u
        n = plan.v_d.size
        k = len(self.e_max)
        try:
            y = plan.measure(u.copy())
        except Exception as exc:
            raise TrialError(
                f"trial {k}: {plan.mname} raised {type(exc).__name__}: {exc}",
                trial=k,
                result=self.result(),
            ) from exc
        v = trial_output(plan.mname, y, n, k, self.result)
        vt = None
        if plan.truth is not None:
            vt = trial_output("plant.trial_true", plan.truth(u.copy()), n, k, self.result)
        em, er = percent_errors(plan.v_d - v, plan.span)
        self.e_max.append(em)
        self.e_rms.append(er)
        if vt is not None:
            tm, tr = percent_errors(plan.v_d - vt, plan.span)
            self.true_e_max.append(tm)
            self.true_e_rms.append(tr)
        self.section_of_trial.append(sec)
        if plan.keep_history:
            self.history.append(u.copy())
        self.last_u, self.last_v, self.last_vt = u.copy(), v, vt
        if self.bar is not None:
            self.bar.update(1)
            self.bar.set_postfix(e_max=f"{em:.3g}%", section=sec)

    def call_back(self):
        """Call the user's callback with the last trial; what it returns."""
        k = len(self.e_max) - 1
        try:
            return self.plan.callback(k, self.u.copy(), self.last_v)
        except Exception as exc:  # keep the trials done, as a failed trial does
            raise TrialError(
                f"trial {k}: callback raised {type(exc).__name__}: {exc}",
                trial=k,
                result=self.result(),
            ) from exc
