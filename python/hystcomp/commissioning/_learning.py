"""Learning a design's periodic feedforward on the stage itself.

A design's predictions are no better than its model: at the scan's harmonics
the feedforward carries the model's error (of ``H`` at the scan's amplitude, of
``G``'s scale and shape), and where the loop is slow the feedback cannot take
it. :func:`learn_feedforward` runs trials on the stage (a callback that plays
the scan with a controller: the real stage, or a simulation) and corrects the
feedforward ``v`` harmonic by harmonic from what the stage does:

1. trial 0 runs the design's controller; trial 1 the same with a small probe
   added to ``v``, a multisine of random phases on every harmonic the
   feedforward inverts (or up to ``band_hz``; ``amplitude`` times the scan's
   range at its peak);
2. the stage's own response from ``v`` to the error at each harmonic is
   ``M_k = (E1_k - E0_k) / P_k``, the error spectra ``E`` averaged over the
   trials' last periods; a harmonic whose change is below :data:`LEARN_SNR`
   times its period-to-period spread is not learnt;
3. each further trial plays ``V_k <- V_k - rho E_k / M_k`` (``E`` the error
   of the trial before) at the harmonics learnt.

In a linear loop each trial multiplies the error at a harmonic learnt by ``1 -
rho``. The response is measured, not predicted, so this holds on the stage as
it is (its modes moved, the model's error), as long as the stage's response at
a harmonic stays within 90 degrees of the one measured and below ``2 / rho``
times it (``|1 - rho m| < 1`` for their ratio ``m``). The trial of least
e_max is kept; a trial whose e_max exceeds :data:`DIVERGING` times the least
so far stops the run. The kept controller is
then played once more: the least of several noisy trials is optimistic, so its
errors are reported as that replay measured them. This is plug-in
learning of the feedforward (the loop's PID, RC and filters stay as designed),
the frequency-domain form of iterative learning control.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from .._errors import ParameterError, TrialError
from .._plot import figure_axes
from .._progress import bar
from .._validate import as_float, as_int, trial_output
from ._loop import last_period_errors

LEARN_SNR = 5.0
"""A harmonic is learnt when the probe changed the error there by at least this
many standard errors of the error's period-to-period spread."""
AVERAGE_PERIODS = 20
"""The error spectra are the mean over a trial's last periods: this many, at
most a quarter of the scan's."""
DIVERGING = 3.0
"""A learning trial whose e_max is above this many times the least so far stops
the run (the stage's response changed since it was measured)."""


@dataclass(frozen=True, eq=False)
class LearnedFeedforward:
    """What :func:`learn_feedforward` (:meth:`Design.learn
    <hystcomp.commissioning.Design.learn>`) learnt on the stage.

    Attributes
    ----------
    controller : Controller
        The controller of the trial kept (least measured e_max; the probe's
        trial 1 is never kept), to deploy: its file holds the learnt period.
    e_max : numpy.ndarray
        Each trial's measured largest error over its last period, percent of
        the scan's range: trial 0 the design's controller, trial 1 the probe,
        then the learning trials.
    e_rms : numpy.ndarray
        Each trial's rms error over the same period, percent.
    kept : int
        The trial of :attr:`controller`.
    confirmed_e_max : float
        The kept controller's largest error measured again, in a trial of its
        own after the others (percent of the scan's range): the figure to quote.
    confirmed_e_rms : float
        Its rms error in that trial, percent.
    error_before : numpy.ndarray
        The measured error ``r - y`` over trial 0's last period (the design's
        controller), output units.
    error_after : numpy.ndarray
        The same over the replay's last period (the kept controller).
    dt : float
        The sample time, seconds.
    frequency_hz : numpy.ndarray
        The harmonics learnt, Hz.
    response : numpy.ndarray
        The stage's measured response ``M_k`` from the feedforward to the error
        at those harmonics (complex, output units per output unit).
    band_harmonics : int
        The harmonics probed (``k >= 1``, up to ``band_hz``), of which
        :attr:`frequency_hz` are learnt.
    stopped : str
        ``"trials"`` (all run), ``"diverging"`` (a trial above ``DIVERGING``, 3, times
        the least so far) or
        ``"unmeasured"`` (no harmonic's change was above ``LEARN_SNR`` (5)
        times its spread: ``amplitude`` too small for the stage's noise).
    """

    controller: object
    e_max: np.ndarray
    e_rms: np.ndarray
    kept: int
    confirmed_e_max: float
    confirmed_e_rms: float
    error_before: np.ndarray
    error_after: np.ndarray
    dt: float
    frequency_hz: np.ndarray
    response: np.ndarray
    band_harmonics: int
    stopped: str

    def plot(self, fig=None):
        """The learning at a glance: each trial's e_max (the probe's hatched,
        the kept one marked, the replay's beside them), and the measured error
        over the last period before learning and after it. Returns the
        matplotlib figure.

        Parameters
        ----------
        fig : matplotlib.figure.Figure, optional
            The figure to draw in (a new one when ``None``).

        Returns
        -------
        matplotlib.figure.Figure
            The figure, two axes.
        """
        fig, (a, b) = figure_axes(fig, (10, 3.6), 1, 2)
        k = np.arange(self.e_max.size)
        bars = a.bar(k, self.e_max, color="C0")
        if self.e_max.size > 1:
            bars[1].set(hatch="//", facecolor="white", edgecolor="C0", label="probe")
        bars[self.kept].set(color="C2", label=f"kept (trial {self.kept})")
        a.bar(k.size, self.confirmed_e_max, color="C2", alpha=0.5, label="kept, played again")
        a.set(xlabel="trial", ylabel="e_max [% of scan range]", title="e_max by trial")
        a.legend()
        t = np.arange(self.error_before.size) * self.dt * 1e3
        b.plot(t, self.error_before, label=f"before ({self.e_max[0]:.3g} %)")
        b.plot(t, self.error_after, label=f"after ({self.confirmed_e_max:.3g} %)")
        b.set(xlabel="time in the period [ms]", ylabel="error r - y", title="last period")
        b.legend()
        fig.tight_layout()
        return fig

    def summary(self) -> str:
        """A few lines: the errors trial by trial, what was learnt and kept.

        Returns
        -------
        str
        """
        errs = ", ".join(f"{e:.3g}" for e in self.e_max)
        lines = [
            f"learnt on the stage: e_max {errs} % (trial 0 the design's controller, "
            "trial 1 the probe)",
            f"  {self.frequency_hz.size} of {self.band_harmonics} harmonics learnt; "
            f"kept trial {self.kept}, played again: e_max {self.confirmed_e_max:.3g} %, "
            f"e_rms {self.confirmed_e_rms:.3g} %",
        ]
        if self.stopped == "diverging":
            lines.append(f"  stopped: a trial's e_max rose above {DIVERGING:g} x the least so far")
        elif self.stopped == "unmeasured":
            lines.append(
                "  nothing learnt: the probe's change is within the noise at every harmonic "
                "(raise amplitude)"
            )
        return "\n".join(lines)


def _with_feedforward(controller, v: np.ndarray):
    """``controller`` with the period ``v`` as its feedforward (its file's other
    fields, the meta block included, as they are)."""
    d = controller.to_dict()
    d["params"]["feedforward"] = [float(x) for x in v]
    return type(controller).from_dict(d)


def _spectra(e: np.ndarray, N: int, periods: int) -> tuple[np.ndarray, np.ndarray]:
    """The mean spectrum of ``e``'s last ``periods`` whole periods and its
    standard error at each harmonic."""
    stop = (e.size // N) * N
    blocks = e[stop - periods * N : stop].reshape(periods, N)
    S = np.fft.rfft(blocks, axis=1)
    return S.mean(axis=0), S.std(axis=0) / math.sqrt(periods)


def _checked(design, trial, trials, rho, amplitude, band_hz):
    c = design.controller
    if c.feedforward is None:
        raise ParameterError(
            f"design: its controller ({design.name}) has no periodic feedforward to learn; "
            "design(..., feedforward=True) deploys one"
        )
    if not callable(trial):
        raise ParameterError(
            "trial: expected a callable trial(controller, reference) -> the measured output "
            f"at every sample of the reference, got {type(trial).__name__}"
        )
    trials = as_int("trials", trials, minimum=1, maximum=1000)
    rho = as_float("rho", rho)
    if not 0.0 < rho <= 1.0:
        raise ParameterError(f"rho: expected a learning gain in (0, 1], got {rho}")
    amplitude = as_float("amplitude", amplitude)
    if not 0.0 < amplitude <= 0.1:
        raise ParameterError(
            f"amplitude: expected the probe's peak as a fraction of the scan's range, in "
            f"(0, 0.1], got {amplitude}"
        )
    if band_hz is not None:
        band_hz = as_float("band_hz", band_hz)
        if not band_hz > 0:
            raise ParameterError(f"band_hz: expected a frequency > 0 (Hz) or None, got {band_hz}")
    return trials, rho, amplitude, band_hz


def _probe(N: int, dt: float, band_hz: float, peak: float, seed: int):
    """The harmonics ``k >= 1`` below the Nyquist frequency and up to ``band_hz``,
    and a multisine of random phases on them, ``peak`` at its largest:
    ``(in_band, P)``, ``P`` its spectrum."""
    k = np.arange(N // 2 + 1)
    in_band = (k >= 1) & (k < N / 2) & (k / (N * dt) <= band_hz * (1 + 1e-12))
    P = np.zeros(k.size, complex)
    P[in_band] = np.exp(2j * np.pi * np.random.default_rng(seed).random(int(in_band.sum())))
    p = np.fft.irfft(P, n=N)
    scale = peak / float(np.abs(p).max()) if in_band.any() else 0.0
    return in_band, P * scale


def learn_feedforward(
    design,
    trial,
    *,
    trials: int = 6,
    rho: float = 0.5,
    amplitude: float = 0.01,
    band_hz: float | None = None,
    progress=None,
) -> LearnedFeedforward:
    """Learn ``design``'s periodic feedforward on the stage (the module
    docstring has the law).

    Parameters
    ----------
    design : Design
        A design whose controller has a periodic feedforward
        (``design(..., feedforward=True)``, or its :meth:`~Design.retarget`).
    trial : callable
        ``trial(controller, reference) -> y``: plays ``reference`` (the
        design's scan, :attr:`Design.reference`, many periods) on the stage
        with ``controller`` in the loop from the same state each time (at rest,
        the controller reset), and returns the measured output at every sample
        of it (the sensor, as the controller measures it). Called
        ``trials + 3`` times at most (the last replays the controller kept).
    trials : int, optional
        Learning trials after the two that measure the response, 1 to 1000.
    rho : float, optional
        The learning gain, in (0, 1].
    amplitude : float, optional
        The probe's peak, a fraction of the scan's range, in (0, 0.1].
    band_hz : float, optional
        The highest harmonic probed and learnt, Hz (None: the design's
        feedforward band, where the model is trusted). The response is
        measured, so a wider band (up to the Nyquist frequency) learns the
        harmonics the model cannot invert too: a lower error on the stage as
        it is, but a feedforward that inverts the stage's resonances as they
        are, which costs more when the modes move afterwards (the commissioning
        guide, section 6, has both).
    progress : bool or None, optional
        A progress bar over the trials on stderr (None: when stderr is a
        terminal).

    Returns
    -------
    LearnedFeedforward

    Raises
    ------
    ParameterError
        A design without a periodic feedforward, a ``trial`` that is not
        callable, or an option out of range (named).
    TrialError
        ``trial`` raised or returned something other than one finite value per
        sample; its ``result`` holds what the trials before it learnt.
    """
    trials, rho, amplitude, band_hz = _checked(design, trial, trials, rho, amplitude, band_hz)
    c0, r = design.controller, design.reference
    N, dt = int(design.settings["period"]), float(c0.dt)
    span = float(np.ptp(r))
    periods = max(1, min(AVERAGE_PERIODS, (r.size // N) // 4))
    band = design.feedforward.band_hz if band_hz is None else band_hz
    in_band, P = _probe(N, dt, band, amplitude * span, design.settings["seed"])
    run = _Run(trial, r, N, c0, in_band)
    meter = bar(progress, total=trials + 3, desc="learning on the stage", unit="trial")
    try:
        E0, s0 = _spectra(run.play(c0, meter), N, periods)
        V = np.fft.rfft(c0.feedforward)
        E1, s1 = _spectra(
            run.play(_with_feedforward(c0, np.fft.irfft(V + P, n=N)), meter), N, periods
        )
        dE = E1 - E0
        with np.errstate(invalid="ignore"):
            run.learnt = in_band & (np.abs(dE) >= LEARN_SNR * np.hypot(s0, s1)) & (dE != 0)
        if not run.learnt.any():
            return run.confirmed("unmeasured", meter)
        run.M = dE[run.learnt] / P[run.learnt]
        E = E0
        for _ in range(trials):
            V[run.learnt] -= rho * E[run.learnt] / run.M
            E, _ = _spectra(
                run.play(_with_feedforward(c0, np.fft.irfft(V, n=N)), meter), N, periods
            )
            if run.e_max[-1] > DIVERGING * min(run.e_max[i] for i in run.keepable()):
                return run.confirmed("diverging", meter)
        return run.confirmed("trials", meter)
    finally:
        meter.close()


class _Run:
    """The trials of one :func:`learn_feedforward`: each one played and checked,
    its errors kept, and the result so far."""

    def __init__(self, trial, r: np.ndarray, N: int, c0, in_band: np.ndarray):
        self.trial, self.r, self.N, self.in_band = trial, r, N, in_band
        self.controllers: list = []
        self.e_max: list[float] = []
        self.e_rms: list[float] = []
        self.learnt = np.zeros(in_band.size, bool)
        self.confirmation = (math.nan, math.nan)
        self.before = self.after = np.zeros(0)
        self.M = np.zeros(0, complex)
        self.dt = float(c0.dt)

    def play(self, controller, meter, *, keep: bool = True) -> np.ndarray:
        """One trial: the measured error ``r - y`` (its errors kept unless
        ``keep`` is false: the replay of the controller kept)."""
        k = len(self.e_max)
        controller.reset()
        try:
            y = self.trial(controller, self.r.copy())
        except Exception as exc:  # the user's callback: any failure is the trial's
            raise TrialError(
                f"trial {k}: trial raised {type(exc).__name__}: {exc}",
                trial=k,
                result=self.result("trials") if self.controllers else None,
            ) from exc
        partial = (lambda: self.result("trials")) if self.controllers else (lambda: None)
        e = self.r - trial_output("trial", y, self.r.size, k, partial)
        e_max, e_rms = last_period_errors(e, self.r, self.N)
        stop = (e.size // self.N) * self.N
        if not self.controllers:
            self.before = e[stop - self.N : stop].copy()
        if not keep:
            self.after = e[stop - self.N : stop].copy()
        if keep:
            self.controllers.append(controller)
            self.e_max.append(float(e_max))
            self.e_rms.append(float(e_rms))
        else:
            self.confirmation = (float(e_max), float(e_rms))
        meter.update()
        meter.set_postfix_str(f"e_max {e_max:.3g} %")
        return e

    def confirmed(self, stopped: str, meter) -> LearnedFeedforward:
        """The result, the controller kept played once more."""
        self.play(self.result(stopped).controller, meter, keep=False)
        return self.result(stopped)

    def keepable(self) -> list[int]:
        """The trials that may be kept: every one but the probe's."""
        return [i for i in range(len(self.e_max)) if i != 1]

    def result(self, stopped: str) -> LearnedFeedforward:
        kept = min(self.keepable(), key=lambda i: self.e_max[i])
        k = np.flatnonzero(self.learnt)
        return LearnedFeedforward(
            controller=self.controllers[kept],
            e_max=np.array(self.e_max),
            e_rms=np.array(self.e_rms),
            kept=kept,
            confirmed_e_max=self.confirmation[0],
            confirmed_e_rms=self.confirmation[1],
            error_before=self.before,
            error_after=self.after,
            dt=self.dt,
            frequency_hz=k / (self.N * self.dt),
            response=self.M.copy(),
            band_harmonics=int(self.in_band.sum()),
            stopped=stopped,
        )
