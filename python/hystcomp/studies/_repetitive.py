"""Shan & Leang's studies on the built-in stage: Table I (four controllers at three
scan rates) and the closed-loop stability study of Fig. 10."""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from .._errors import DivergenceError, ParameterError
from .._signals import triangle
from .._validate import as_float
from ..control import (
    CONTROLLERS,
    PID,
    RepetitiveControl,
    closed_loop_polynomial,
    controller_structure,
    rc_stability,
    simulate_loop,
)
from ..stages import RepetitiveStage, repetitive_stage

TABLE_I = {
    # controller: {frequency: (e_max, e_rms)}, percent of range, Shan & Leang Table I
    "PID": {5: (3.54, 2.67), 10: (6.63, 5.43), 25: (14.89, 14.29)},
    "PID+H^-1": {5: (2.28, 1.61), 10: (4.07, 3.25), 25: (9.17, 8.38)},
    "PID+RC": {5: (0.46, 0.14), 10: (0.73, 0.23), 25: (2.19, 0.79)},
    "PID+RC+H^-1": {5: (0.42, 0.13), 10: (0.62, 0.22), 25: (1.72, 0.68)},
}
"""Shan & Leang's Table I."""


@dataclass
class RepetitiveStudy:
    """Result of :func:`repetitive`: ``rows`` (one dict per controller and
    frequency: controller, frequency_hz, e_max, e_rms, converge_s, and the
    paper's paper_e_max, paper_e_rms), the loop results in ``loops`` keyed by
    (controller, frequency), and the RC's stability verdict per frequency.

    Attributes
    ----------
    rows : list of dict
        One row per controller and frequency; errors in percent of the scan
        range, ``converge_s`` in seconds (None when the error did not converge).
    loops : dict
        ``(controller, frequency_hz)`` -> :class:`~hystcomp.LoopResult`.
    stability : dict
        ``frequency_hz`` -> :class:`~hystcomp.RcStability` of the RC used there.
    settings : dict
        The arguments of the run and the PID's parameters.
    """

    rows: list[dict] = field(default_factory=list)
    loops: dict = field(default_factory=dict)
    stability: dict = field(default_factory=dict)
    settings: dict = field(default_factory=dict)

    def row(self, controller: str, frequency_hz: float) -> dict:
        """The row of one controller at one frequency.

        Parameters
        ----------
        controller : str
            ``"PID"``, ``"PID+H^-1"``, ``"PID+RC"`` or ``"PID+RC+H^-1"``.
        frequency_hz : float
            The scan frequency, Hz.

        Returns
        -------
        dict
            The row (see :attr:`rows`).

        Raises
        ------
        KeyError
            No such row.
        """
        for r in self.rows:
            if r["controller"] == controller and r["frequency_hz"] == frequency_hz:
                return r
        raise KeyError((controller, frequency_hz))

    def table(self) -> str:
        """The table as text, this run beside the paper.

        Returns
        -------
        str
            One line per row: errors in percent, convergence time in seconds.
        """
        lines = [
            f"{'controller':<13}{'Hz':>4}  {'e_max':>7} {'paper':>6}  {'e_rms':>7} "
            f"{'paper':>6}  {'conv. s':>7}"
        ]
        for r in self.rows:
            lines.append(
                f"{r['controller']:<13}{r['frequency_hz']:>4g}  {r['e_max']:7.2f} "
                f"{r['paper_e_max']:6.2f}  {r['e_rms']:7.2f} {r['paper_e_rms']:6.2f}  "
                + ("  never" if r["converge_s"] is None else f"{r['converge_s']:7.2f}")
            )
        return "\n".join(lines)


MAX_SCAN_SAMPLES = 10**8
"""Most samples a study's scan may simulate at one frequency (about 800 MB of
signals); a longer one is refused before anything is allocated."""


def _scan(name: str, f, duration, dt: float) -> tuple[float, int, int]:
    """A scan frequency checked against the sample time, with the period in
    samples and the whole number of triangle cycles that fill ``duration``."""
    f = as_float(name, f)
    duration = as_float("duration", duration)
    if not 0.0 < f < 0.25 / dt:
        raise ParameterError(
            f"{name}: expected a scan frequency in (0, {0.25 / dt:g}) Hz (at least four "
            f"samples a period at dt = {dt:g} s), got {f:g}"
        )
    if not duration > 0.0:
        raise ParameterError(f"duration: expected a duration > 0 s, got {duration:g}")
    n_per = int(round(1.0 / (f * dt)))
    cycles = max(2, int(round(duration * f)))
    if cycles * n_per > MAX_SCAN_SAMPLES:
        raise ParameterError(
            f"duration: {duration:g} s at {f:g} Hz is {cycles * n_per} samples; expected at "
            f"most {MAX_SCAN_SAMPLES}"
        )
    return f, n_per, cycles


def repetitive(
    stage: RepetitiveStage | None = None,
    frequencies=(5, 10, 25),
    amplitude: float = 4.0,
    duration: float = 3.0,
    k_rc: float = 1.5,
    m1: int = 6,
    m2: int = 0,
    cutoff_hz: float = 250.0,
    noise_rms: float = 0.0,
    seed: int = 0,
    controllers: tuple[str, ...] = CONTROLLERS,
    pid: PID | None = None,
    compensator=None,
    diverged: str = "raise",
) -> RepetitiveStudy:
    """Shan & Leang's Table I on the built-in stage.

    Triangles of ``amplitude`` um (8 um peak to peak, inside Shan & Leang's +-4 um
    validation range) at each frequency for ``duration`` seconds; PID = the
    paper's gains on the stage's sensor (:meth:`~hystcomp.stages.RepetitiveStage.paper_pid`); RC
    with the paper's settings (k_rc = 1.5, m1 = 6, m2 = 0, Q cut-off 250 Hz);
    H^-1 the exact inverse of the stage's P-I model. Errors are steady state:
    over the last period. ``converge_s`` is the convergence time of the error
    envelope (:func:`hystcomp.convergence_time`).

    Parameters
    ----------
    stage : RepetitiveStage, optional
        The stage (``None``: :func:`~hystcomp.stages.repetitive_stage`).
    frequencies : tuple of float, optional
        Scan frequencies, Hz.
    amplitude : float, optional
        Triangle amplitude, um.
    duration : float, optional
        Length of each scan, seconds.
    k_rc : float, optional
        The RC gain.
    m1, m2 : int, optional
        The RC's leads, samples.
    cutoff_hz : float, optional
        Cut-off of the RC's ``Q``, Hz.
    noise_rms : float, optional
        Sensor noise, um rms.
    seed : int, optional
        Seed of the noise.
    controllers : tuple of str, optional
        The rows to run, among ``"PID"``, ``"PID+H^-1"``, ``"PID+RC"`` and
        ``"PID+RC+H^-1"``.
    pid : PID, optional
        The PID (``None``: the paper's, ``stage.paper_pid()``).
    compensator : Operator, optional
        The feedforward ``H^-1`` (``None``: the exact inverse of the stage's
        P-I model).
    diverged : str, optional
        ``"raise"``: a diverging loop raises :class:`~hystcomp.DivergenceError`;
        ``"row"``: its row gets ``e_max = e_rms = inf`` and no convergence time.

    Returns
    -------
    RepetitiveStudy
        The rows, the loops and the RC's stability per frequency.

    Raises
    ------
    ParameterError
        A frequency outside (0, 1/(4 dt)) Hz, a duration <= 0, a scan longer
        than 10^8 samples, an unknown controller or ``diverged`` value.
    DivergenceError
        A loop diverged and ``diverged`` is ``"raise"``.
    """
    stage = stage or repetitive_stage()
    dt = stage.dt
    pid = pid or stage.paper_pid()
    Hinv = stage.H.inverse() if compensator is None else compensator
    structures = {name: controller_structure(name, "controllers") for name in controllers}
    if diverged not in ("raise", "row"):
        raise ParameterError(f"diverged: expected 'raise' or 'row', got {diverged!r}")
    out = RepetitiveStudy(
        settings=dict(
            amplitude=amplitude,
            duration=duration,
            k_rc=k_rc,
            m1=m1,
            m2=m2,
            cutoff_hz=cutoff_hz,
            noise_rms=noise_rms,
            pid=pid.params(),
        )
    )
    for f in frequencies:
        f, n_per, cycles = _scan("frequencies", f, duration, dt)
        r = triangle(f, amplitude, dt, cycles)
        rc = RepetitiveControl.with_cutoff(n_per, k_rc, cutoff_hz, dt, m1=m1, m2=m2)
        out.stability[f] = rc_stability(stage.plant, pid, rc)
        for name in controllers:
            kw = {}
            if structures[name].rc:
                kw["rc"] = rc
            if structures[name].compensator:
                kw["feedforward"] = Hinv
            try:
                res = simulate_loop(
                    stage.plant, r, pid, period=n_per, noise=noise_rms or None, seed=seed, **kw
                )
                e_max, e_rms, converge_s = res.e_max, res.e_rms, res.convergence_time
            except DivergenceError as exc:
                if diverged == "raise":
                    raise
                res, e_max, e_rms, converge_s = exc.result, np.inf, np.inf, None
            out.loops[(name, f)] = res
            paper = TABLE_I[name].get(f, (np.nan, np.nan))
            out.rows.append(
                dict(
                    controller=name,
                    frequency_hz=f,
                    e_max=e_max,
                    e_rms=e_rms,
                    converge_s=converge_s,
                    paper_e_max=paper[0],
                    paper_e_rms=paper[1],
                )
            )
    return out


def gain_margin(G, pid: PID, hi: float = 100.0) -> float:
    """Largest factor by which the loop gain of ``pid`` on ``G`` can grow before
    ``1 + g Gc G`` has a root outside the unit circle (bisection on g)."""

    def stable(g: float) -> bool:
        scaled = PID(pid.kp * g, pid.ki * g, pid.kd * g, pid.dt)
        return np.abs(np.roots(closed_loop_polynomial(G, scaled))).max() < 1.0

    if not stable(1.0):
        return 0.0
    lo = 1.0
    if stable(hi):
        return hi
    for _ in range(60):
        mid = 0.5 * (lo + hi)
        lo, hi = (mid, hi) if stable(mid) else (lo, mid)
    return lo


def describing_margins(G, pid: PID, H, amplitudes, n: int = 1 << 16) -> np.ndarray:
    """Gain margin of the loop ``N_H(A) Gc G`` for each oscillation amplitude
    ``A`` at the input of ``H`` (``N_H`` its describing function, python-control's
    convention): ``1/|N L|`` where the phase of ``N L`` crosses -180 degrees.
    A margin below 1 predicts a limit cycle of that amplitude."""
    w = np.linspace(np.pi / n, np.pi, n)
    z = np.exp(1j * w)
    L = pid.tf()(z) * G(z)
    out = []
    for a in np.atleast_1d(amplitudes):
        NL = H.describing_function(float(a)) * L
        cross = np.flatnonzero((np.diff(np.sign(NL.imag)) != 0) & (NL.real[:-1] < 0))
        out.append(min(1.0 / np.abs(NL[cross])) if cross.size else np.inf)
    return np.array(out)


@dataclass
class StabilityStudy:
    """Result of :func:`stability`: the PID used, its gain margin on G alone
    (``margin``), the describing-function margins with H in the loop over
    ``amplitudes`` (V at H's input; ``df_margins``, their minimum
    ``margin_with_hysteresis``; with H^-1 in front the loop is G again, margin
    ``margin``), and for each case ("G", "H+G", "H^-1+H+G") the loop result (or
    the divergence), the peak error in the first and last 0.2 s, and whether it
    diverged.

    Attributes
    ----------
    pid : PID
        The PID used.
    margin : float
        Its gain margin on ``G`` alone.
    amplitudes : numpy.ndarray
        Oscillation amplitudes at the input of ``H``, volts.
    df_margins : numpy.ndarray
        The describing-function margin at each amplitude.
    cases : dict
        ``"G"``, ``"H+G"``, ``"H^-1+H+G"`` -> ``result``, ``diverged``, ``first``
        and ``last`` (peak errors, percent of the scan range).
    """

    pid: PID
    margin: float
    amplitudes: np.ndarray = field(default_factory=lambda: np.zeros(0))
    df_margins: np.ndarray = field(default_factory=lambda: np.zeros(0))
    cases: dict = field(default_factory=dict)

    @property
    def margin_with_hysteresis(self) -> float:
        """The smallest describing-function margin over :attr:`amplitudes`."""
        return float(self.df_margins.min())


def stability(
    stage: RepetitiveStage | None = None,
    frequency_hz: float = 25.0,
    amplitude: float = 4.0,
    duration: float = 1.0,
    margin: float = 1.08,
) -> StabilityStudy:
    """Shan & Leang Fig. 10: hysteresis eats the margin of a PID tuned on G alone.

    The paper's Ziegler-Nichols gains (Kp = 8.5, Ki = 1, Kd = 4) left a small
    margin on its G; on this stage's G the equivalent is the proportional gain
    that leaves a gain margin of ``margin`` (1.08) with Ki = 1, Kd = 4 on the
    sensor (:meth:`~hystcomp.stages.RepetitiveStage.paper_pid`). With H in the loop the
    describing-function margin falls below 1 for large oscillations (H's first
    harmonic lags and, past about 1.5 V, its gain exceeds 1): the margin is lost.
    With H^-1 in front the loop is G again, exactly. The time simulations show
    the tracking cost; docs/repetitive.md discusses why they do not diverge.

    Parameters
    ----------
    stage : RepetitiveStage, optional
        The stage (``None``: :func:`~hystcomp.stages.repetitive_stage`).
    frequency_hz : float, optional
        Frequency of the triangle scan, Hz.
    amplitude : float, optional
        Its amplitude, um.
    duration : float, optional
        Length of the scan, seconds.
    margin : float, optional
        The gain margin the PID leaves on ``G`` alone.

    Returns
    -------
    StabilityStudy
        The margins and the three loops.

    Raises
    ------
    ParameterError
        ``margin`` is not in (0, the paper PID's own margin), or the scan
        frequency or duration is out of range.
    """
    stage = stage or repetitive_stage()
    G, dt = stage.G, stage.dt
    base = stage.paper_pid()

    def margin_of(kp: float) -> float:
        return gain_margin(G, PID(kp, base.ki, base.kd, dt))

    margin = as_float("margin", margin)
    own = margin_of(base.kp)
    if not 0.0 < margin < own:
        raise ParameterError(
            f"margin: expected a gain margin in (0, {own:.4g}), below the paper PID's own "
            f"on this stage's G (the search raises kp to lower it), got {margin:g}"
        )
    lo, hi = base.kp, base.kp
    while margin_of(hi) > margin:
        hi *= 2
    for _ in range(50):
        mid = 0.5 * (lo + hi)
        lo, hi = (mid, hi) if margin_of(mid) > margin else (lo, mid)
    pid = PID(lo, base.ki, base.kd, dt)
    amps = np.linspace(0.05, 2.0, 40)
    study = StabilityStudy(
        pid=pid,
        margin=margin_of(lo),
        amplitudes=amps,
        df_margins=describing_margins(G, pid, stage.H, amps),
    )
    frequency_hz, n_per, cycles = _scan("frequency_hz", frequency_hz, duration, dt)
    r = triangle(frequency_hz, amplitude, dt, cycles)
    span = np.ptp(r)
    k02 = int(round(0.2 / dt))
    for name, plant, ff in (
        ("G", G, None),
        ("H+G", stage.plant, None),
        ("H^-1+H+G", stage.plant, stage.H.inverse()),
    ):
        try:
            res = simulate_loop(
                plant, r, pid, feedforward=ff, period=n_per, divergence_bound=100 * amplitude
            )
            diverged = False
        except DivergenceError as exc:
            res, diverged = exc.result, True
        e = res.e[np.isfinite(res.e)]  # a diverged run is NaN from the divergence on
        study.cases[name] = dict(
            result=res,
            diverged=diverged,
            first=100 * float(np.abs(e[:k02]).max()) / span,
            last=100 * float(np.abs(e[-k02:]).max()) / span,
        )
    return study
