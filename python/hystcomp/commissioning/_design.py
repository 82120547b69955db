"""``design``: from a recording of a user's stage to a controller to deploy.

Identification (H by :func:`~hystcomp.identify.fit_best` on the hysteresis
segment; G and its delay by ARX and output-error fits through the fitted H,
chosen by validation; the measured FRF and the sensor noise from the periodic
data), PID tuning for stated margins on the worse of G and the measured FRF, the
repetitive controller bounded on both and chosen by its predicted error, and the
predicted Table I. A recording that cannot identify is refused first. The design guide in docs/
describes each step and its defaults.

This module holds :class:`Design`, :func:`design` and the choice between the
loops tried (the damping filters); the steps live beside it, each importing
only what is below it: the identification (``_identification``), the PID and
RC tuning (``_tuning``), the dynamic feedforward (``_feedforward``), the
predictions (``_prediction``) and the uncertainty set (``_robust``).
"""

from __future__ import annotations

import dataclasses
import math
import warnings
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from .._errors import ParameterError
from .._validate import as_1d, as_dt, as_float, as_units
from ..control import PID, Controller, RepetitiveControl, rc_stability
from ..models import Affine, DiscreteTF, Series
from . import _robust
from ._damping import DAMPING_NOMINAL, DampingLoop, candidates, describe, loop_plant, split
from ._excitation import default_layout, default_segments
from ._feedforward import PeriodicFeedforward, _ff_band, _preview_taps, periodic_feedforward
from ._frf import frf_disagreement
from ._identification import _Identified, _identify, _Requirements
from ._learning import LearnedFeedforward, learn_feedforward
from ._prediction import _choose_rc, _controller, _label, _predict, _scan, _structure, side_by_side
from ._recording import check_fit_options, check_recording
from ._tuning import CUTOFFS_HZ, M1_RANGE, _frf_scaled, _judged, _rc_search, _tune_pid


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

    def learn(
        self,
        trial,
        *,
        trials: int = 6,
        rho: float = 0.5,
        amplitude: float = 0.01,
        band_hz: float | None = None,
        progress=None,
    ) -> LearnedFeedforward:
        """Learn the controller's periodic feedforward on the stage itself: the
        model's error at the scan's harmonics, which the prediction cannot
        see, corrected from trials played through ``trial`` (the real stage or
        a simulation), the stage's response measured by a probe trial
        (:func:`~hystcomp.commissioning.learn_feedforward`, which has the law).

        Parameters
        ----------
        trial : callable
            ``trial(controller, reference) -> y``: plays ``reference`` (this
            design's :attr:`reference`) on the stage with ``controller`` in the
            loop, from rest, and returns the measured output at every sample.
        trials : int, optional
            Learning trials after the two that measure the response.
        rho : float, optional
            The learning gain, in (0, 1].
        amplitude : float, optional
            The probe's peak, a fraction of the scan's range, in (0, 0.1].
        band_hz : float, optional
            The highest harmonic learnt, Hz (None: the feedforward's band,
            :attr:`feedforward`; up to the Nyquist frequency learns the
            harmonics the model cannot invert too).
        progress : bool or None, optional
            A progress bar over the trials (None: when stderr is a terminal).

        Returns
        -------
        LearnedFeedforward
            Every trial's measured error and the controller of the best, to
            deploy.

        Raises
        ------
        ParameterError
            No periodic feedforward in this design's controller
            (``feedforward=True`` deploys one), or an option out of range.
        TrialError
            ``trial`` failed or returned other than one finite value per sample.
        """
        return learn_feedforward(
            self,
            trial,
            trials=trials,
            rho=rho,
            amplitude=amplitude,
            band_hz=band_hz,
            progress=progress,
        )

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
        return self._built(
            self.rc if rc else None,
            self.compensator if comp else None,
            feedforward=self.feedforward.v if ff else None,
        )

    def _built(self, rc, compensator, **extra) -> Controller:
        """A controller of this design's PID, feedback filters and limits with
        ``rc`` and ``compensator`` (each None for none) and ``extra``."""
        s = self.settings
        return _controller(
            self.pid,
            rc,
            compensator,
            s["dt"],
            self.delay,
            s["u_min"],
            s["u_max"],
            s["units"],
            self._blocks,
            self.slopes[1],
            **extra,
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
        taps = _preview_taps(self.G, self.feedforward.band_hz, past, ahead)
        return self._built(None, self.compensator, preview_taps=taps, preview_past=past)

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
    return [_robust.at(G, v) for v in _robust.vertices()[1:]]


def _ff_set(G: DiscreteTF) -> list[DiscreteTF]:
    """``G`` at every point of the feedforward's uncertainty grid but the
    nominal (:data:`~hystcomp.commissioning._robust.FF_GRID`)."""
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
    tried = [()] + (candidates(model.G, variants, model.frf) if o.damping else [])
    if len(tried) == 1:
        loop = _tune_loop(req, model, o, scan, ff, variants, ())
        return loop, _judge_loop(req, model, loop), []
    points = _robust.vertices()
    pred = (scan.r, model.noise_rms, o.seed, model.g_offset, o.preview, scan.N)

    def tuned(filters):
        try:
            loop = _tune_loop(req, model, o, scan, ff, variants, filters)
        except ParameterError as exc:
            return None, exc
        return loop, _robust.vertex_errors(loop.controller, model.H, model.G, pred, points)

    rows, loops, refused = [], [], None
    outcomes = side_by_side(tuned, tried)  # each loop's scans in the core, the GIL released
    for filters, (loop, errs) in zip(tried, outcomes, strict=True):
        row = dict(filters=_filters_text(filters), kept=False, note="")
        rows.append(row)
        loops.append(None)
        if loop is None:
            refused = refused or errs
            _refused(row, errs)
            continue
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
