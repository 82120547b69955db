"""The closed loop of Shan & Leang Fig. 2(b): ``simulate_loop`` and its result.

``r -> e = r - (y + noise) -> e + RC(e) -> PID -> u_c -> feedforward -> u ->
[H] -> G -> y``, sample by sample in the Rust core. See docs/feedback.md.
"""

from __future__ import annotations

import math
import threading

import numpy as np

from .. import _core
from .._copying import copy_core_stepper as _copy_core_stepper
from .._copying import deepcopy_core_stepper as _deepcopy_core_stepper
from .._errors import DivergenceError, ParameterError, StateError
from .._metrics import percent_errors
from .._validate import as_1d, as_float, as_int, same_dt, to_float_array
from ..models import Cascade, DiscreteTF, Operator, Series
from ._controllers import PID, RepetitiveControl
from ._stability import closed_loop_polynomial, rc_stability

DIVERGENCE_FACTOR = 1e6
"""A simulation is stopped as diverged when ``|y|`` exceeds this factor times
``max(|r|)`` (or times 1 for an all-zero reference)."""

SETTLE_FRACTION = 0.05
"""Convergence: the error envelope has covered all but this fraction of its decay."""


def error_envelope(e, period: int) -> np.ndarray:
    """``max |e|`` over each complete period of ``period`` samples.

    Parameters
    ----------
    e : array_like
        The error (1-D; NaN allowed, as in a diverged loop's partial result).
    period : int
        The period, in samples, ``>= 1``.

    Returns
    -------
    numpy.ndarray
        One value per complete period, in the units of ``e`` (empty with less
        than one period).

    Raises
    ------
    ParameterError
        A period that is not a positive integer, or ``e`` not 1-D.
    """
    period = as_int("period", period, minimum=1)
    # NaN allowed: partial results of a divergence
    e = to_float_array("e", e, "a 1-D array of numbers", ndim=1)
    p = e.size // period
    if p == 0:
        return np.zeros(0)
    return np.abs(e[: p * period]).reshape(p, period).max(axis=1)


def convergence_time(e, period: int, dt: float, fraction: float = SETTLE_FRACTION) -> float | None:
    """The time the error envelope takes to settle, in seconds, or ``None`` when
    it did not converge.

    The envelope ``env[p]`` is ``max |e|`` over period ``p``. With ``final`` the
    last period's value and ``peak`` the largest, the tolerance band is
    ``env - final <= fraction * (peak - final)``: ``(1 - fraction)`` of the
    envelope's decay is done. The loop has converged at the start of the first
    period from which the envelope stays in the band to the end of the run.
    It has not converged (``None``) when ``e`` is not finite everywhere, or
    when the envelope grows over the last fifth of its periods by more than
    the band's width (or than rounding, 1e-9 of the peak). A flat envelope
    (a decay below 1e-9 of the peak, which is rounding) converges at 0. With
    fewer than two complete periods the answer is NaN (not known).

    Parameters
    ----------
    e : array_like
        The error (1-D; NaN allowed, as in a diverged loop's partial result).
    period : int
        The period, in samples.
    dt : float
        Sample time in seconds.
    fraction : float, optional
        The part of the decay still allowed (0.05: 95 % done).

    Returns
    -------
    float or None
        The convergence time ``p * period * dt``, in seconds; ``None`` when the
        loop did not converge; NaN with fewer than two complete periods.

    Raises
    ------
    ParameterError
        An invalid ``period``, ``dt`` or ``fraction``.
    """
    period = as_int("period", period, minimum=1)
    dt = as_float("dt", dt)
    fraction = as_float("fraction", fraction)
    env = error_envelope(e, period)
    if env.size < 2:
        return math.nan
    if not np.isfinite(env).all() or not np.isfinite(np.asarray(e, dtype=float)).all():
        return None
    final, peak = env[-1], env.max()
    band = fraction * (peak - final)
    tail = min(int(0.8 * env.size), env.size - 2)  # first period of the last fifth
    if final - env[tail] > max(band, 1e-9 * abs(peak)):
        return None
    if peak - final <= 1e-9 * abs(peak):
        return 0.0
    outside = np.flatnonzero(env - final > band)
    p = 0 if outside.size == 0 else int(outside[-1]) + 1
    return p * period * dt


class LoopResult:
    """What :func:`simulate_loop` returns.

    Arrays ``t`` (s), ``r``, ``y`` (plant output, noise-free), ``u`` (actuator
    command: after the feedforward, before the hysteresis), ``e`` (measured
    error ``r - (y + noise)``, what the controller sees), ``noise``.

    ``e_max``, ``e_rms``: percent of the reference's range (``max r - min r``),
    over ``window`` — the last complete period when the period is known (from
    the RC, or the ``period`` argument), else the whole record. ``envelope``:
    ``max |e|`` per period; ``convergence_time``: see :func:`convergence_time`.
    ``stability``: the :func:`~hystcomp.rc_stability` verdict when an RC is in
    the loop (for the linear part of the plant), else ``None``.

    Parameters
    ----------
    t : numpy.ndarray
        Sample times, seconds.
    r : numpy.ndarray
        The reference, output units.
    y : numpy.ndarray
        The plant output (noise-free), output units.
    u : numpy.ndarray
        The actuator command, command units.
    e : numpy.ndarray
        The measured error ``r - (y + noise)``, output units.
    noise : numpy.ndarray
        The sensor noise added to ``y``, output units.
    dt : float
        Sample time, seconds.
    period : int or None
        The reference period in samples, or ``None``.
    stability : RcStability or None
        The RC's stability verdict, or ``None`` without an RC.

    Attributes
    ----------
    e_max : float
        Max error over ``window``, percent of ``range``.
    e_rms : float
        Rms error over ``window``, percent of ``range``.
    range : float
        ``max r - min r``, output units.
    window : tuple of int
        ``(start, stop)`` samples of the metrics.
    envelope : numpy.ndarray
        ``max |e|`` per complete period, output units (empty without a period).
    convergence_time : float or None
        Seconds until the envelope settled; ``None`` when it did not converge
        (see :func:`convergence_time`); NaN without a period.
    """

    def __init__(self, t, r, y, u, e, noise, dt, period, stability):
        self.t, self.r, self.y, self.u, self.e, self.noise = t, r, y, u, e, noise
        self.dt = dt
        self.period = period
        self.stability = stability
        self.range = float(np.ptp(r)) if r.size else 0.0
        n = r.size
        if period is not None and n >= period:
            stop = (n // period) * period
            self.window = (stop - period, stop)
        else:
            self.window = (0, n)
        self.e_max, self.e_rms = self.metrics(*self.window)
        if period is not None:
            self.envelope = error_envelope(e, period)
            self.convergence_time = convergence_time(e, period, dt)
        else:
            self.envelope = np.zeros(0)
            self.convergence_time = math.nan

    def metrics(self, start: int | None = None, stop: int | None = None) -> tuple[float, float]:
        """``(e_max, e_rms)`` in percent of the reference's range over ``e[start:stop]``.

        Parameters
        ----------
        start, stop : int or None, optional
            Sample indices, as in ``e[start:stop]`` (the whole record by default).

        Returns
        -------
        tuple of float
            ``(e_max, e_rms)``, percent of ``max r - min r`` (NaN for an empty
            window or a constant reference).
        """
        return percent_errors(self.e[start:stop], self.range)

    def __repr__(self) -> str:
        ct = self.convergence_time
        conv = "did not converge" if ct is None else f"convergence_time={ct:.4g} s"
        return (
            f"LoopResult(n={self.t.size}, dt={self.dt:g}, e_max={self.e_max:.4g} %, "
            f"e_rms={self.e_rms:.4g} %, {conv})"
        )

    def plot(self, ax=None):
        """Reference/output and error against time (matplotlib, imported here).
        Returns the two axes.

        Parameters
        ----------
        ax : tuple of matplotlib.axes.Axes, optional
            Two axes to draw on (a new figure when ``None``).

        Returns
        -------
        tuple of matplotlib.axes.Axes
            The two axes: output, then error in percent of the range.
        """
        import matplotlib.pyplot as plt  # deferred: matplotlib is optional

        if ax is None:
            _, ax = plt.subplots(2, 1, sharex=True, figsize=(8, 5))
        ax0, ax1 = ax
        ax0.plot(self.t, self.r, "k--", lw=1, label="r")
        ax0.plot(self.t, self.y, lw=1, label="y")
        ax0.set_ylabel("position")
        ax0.legend(loc="upper right")
        ax1.plot(self.t, self.e / self.range * 100 if self.range else self.e, lw=0.8)
        if self.envelope.size:
            te = (np.arange(self.envelope.size) + 0.5) * self.period * self.dt
            env = self.envelope / self.range * 100 if self.range else self.envelope
            ax1.plot(te, env, "r.-", lw=1, label="envelope")
            ax1.legend(loc="upper right")
        ax1.set_ylabel("error (% of range)" if self.range else "error")
        ax1.set_xlabel("time (s)")
        return ax0, ax1


def _loop_cores(rc, feedforward, H) -> dict:
    """The compiled parts of a loop beside the plant's G and the PID, by the
    keyword the core takes them under."""
    return {
        "rc": None if rc is None else rc._core,
        "feedforward": None if feedforward is None else _operator_core("feedforward", feedforward),
        "hysteresis": None if H is None else _operator_core("plant.H", H),
    }


def _operator_core(name: str, op):
    core = getattr(op, "_core", None)
    if not isinstance(op, Operator) or not isinstance(core, _core.Operator):
        raise ParameterError(
            f"{name}: expected a hystcomp hysteresis operator that runs in the core loop "
            f"(e.g. H.inverse()), got {type(op).__name__}"
        )
    return core


def _out_of_range(H, where: str, sample: int, value: float, result) -> ParameterError:
    """The error of a strict ``H`` for the loop's command ``value`` at ``sample``
    (counted from rest): the one ``H.simulate`` raises for that input, prefixed
    with ``where`` and carrying ``sample`` and the partial ``result`` as
    :class:`~hystcomp.DivergenceError` does."""
    err = H._range_error("u", sample, float(value))
    err = ParameterError(
        f"{where}: the loop drove plant.H outside its input range at sample {sample}: {err}"
    )
    err.parameter = "u"
    err.sample = sample
    err.result = result
    return err


def _plant_parts(plant):
    """``(G, H)`` of a loop's plant (``H`` None for a linear plant), ``G``
    strictly proper."""
    if isinstance(plant, Cascade):
        G, H = plant.G, plant.H
    elif isinstance(plant, Series):
        *front, G = plant.blocks
        if not isinstance(G, DiscreteTF) or not front:
            raise ParameterError(
                "plant: a Series plant must end in its linear dynamics G (a DiscreteTF) "
                f"after at least one other block, got {type(G).__name__} last"
            )
        H = front[0] if len(front) == 1 else Series(*front)
    else:
        G, H = DiscreteTF.convert(plant, "plant"), None
    if not isinstance(G, DiscreteTF):  # pragma: no cover - DiscreteTF.convert guarantees it
        raise ParameterError("plant: expected a DiscreteTF")
    if not G.is_strictly_proper:
        raise ParameterError(
            f"plant: expected a strictly proper G (num[0] = 0, no direct feedthrough, so the "
            f"loop has no algebraic loop), got num[0] = {G.num[0]:g}"
        )
    return G, H


def _check_parts(plant, pid, rc):
    """Validate the loop's pieces; returns ``(G, H)`` (``H`` None for a linear plant)."""
    G, H = _plant_parts(plant)
    if not isinstance(pid, PID):
        raise ParameterError(f"pid: expected a hystcomp.PID, got {type(pid).__name__}")
    same_dt("pid", pid.dt, G.dt)
    if rc is not None:
        if not isinstance(rc, RepetitiveControl):
            raise ParameterError(
                f"rc: expected a hystcomp.RepetitiveControl, got {type(rc).__name__}"
            )
        if rc.dt is not None:
            same_dt("rc", rc.dt, G.dt)
    return G, H


def _period(period, rc) -> int | None:
    """The metrics' period: ``period`` checked, else the RC's, else None."""
    if period is None:
        return rc.period if rc is not None else None
    if isinstance(period, bool) or not isinstance(period, int | np.integer) or period < 1:
        raise ParameterError(f"period: expected a positive number of samples, got {period!r}")
    return int(period)


def _noise(noise, seed, n: int) -> np.ndarray | None:
    """The sensor noise of ``n`` samples: None, an array, or white Gaussian
    noise of the given standard deviation drawn from ``seed``."""
    if noise is None:
        return None
    if np.ndim(noise) == 0:
        return _white_noise(noise, seed, n)
    w = as_1d("noise", noise)
    if w.size != n:
        raise ParameterError(f"noise: expected one value per reference sample ({n}), got {w.size}")
    return w


def _white_noise(std, seed, shape) -> np.ndarray | None:
    """White Gaussian noise of standard deviation ``std`` (checked, naming
    ``noise``) and the given shape, drawn from ``numpy.random.default_rng(seed)``;
    None for a zero deviation."""
    std = as_float("noise", std)
    if std < 0:
        raise ParameterError(f"noise: expected a standard deviation >= 0, got {std}")
    if seed is not None:
        seed = as_int("seed", seed, minimum=0)
    return np.random.default_rng(seed).normal(0.0, std, shape) if std > 0 else None


def _bound(divergence_bound, r: np.ndarray) -> float:
    """The divergence bound: the given one, else ``DIVERGENCE_FACTOR * max |r|``."""
    if divergence_bound is None:
        scale = float(np.abs(r).max())
        return DIVERGENCE_FACTOR * (scale if scale > 0 else 1.0)
    bound = as_float("divergence_bound", divergence_bound)
    if bound <= 0:
        raise ParameterError(f"divergence_bound: expected a value > 0, got {bound}")
    return bound


def _loop_result(where, block, r, w, G, H, period, stability, bound, verdict) -> LoopResult:
    """The :class:`LoopResult` of the core's ``(y, u, e, diverged_at,
    out_of_range_at)``, or the error of a strict ``H``'s range or of a
    divergence (``verdict()``: the stability verdict its message ends with)."""
    y, u, e, diverged_at, out_at = block
    n = r.size
    t = np.arange(n) * G.dt
    result = LoopResult(t, r, y, u, e, np.zeros(n) if w is None else w, G.dt, period, stability)
    if out_at is not None:
        raise _out_of_range(H, where, out_at, u[out_at], result)
    if diverged_at is not None:
        err = DivergenceError(
            f"{where}: the loop diverged at t = {diverged_at * G.dt:.6g} s "
            f"(sample {diverged_at}): |y| left {bound:.3g} or became non-finite{verdict()}"
        )
        err.sample = diverged_at
        err.result = result
        raise err
    return result


def simulate_loop(
    plant,
    reference,
    pid,
    rc=None,
    feedforward=None,
    noise=None,
    seed=None,
    *,
    period: int | None = None,
    divergence_bound: float | None = None,
) -> LoopResult:
    """Simulate the feedback loop of Shan & Leang Fig. 2(b) from rest.

    An RC that violates the stability conditions is allowed (the result's
    ``stability`` says so); a simulation whose output leaves
    ``divergence_bound`` (default ``1e6 * max |r|``) or stops being finite
    raises :class:`~hystcomp.DivergenceError` carrying the partial result.

    Parameters
    ----------
    plant : DiscreteTF or Cascade or Series or control.TransferFunction
        A strictly proper :class:`DiscreteTF` (or discrete python-control
        system), a :class:`Cascade` ``(H, G)``, or a :class:`Series` whose last
        block is ``G`` (the blocks before it, e.g. hysteresis and creep, run as
        ``H``): command units in, output units out.
    reference : array_like
        The reference ``r`` (1-D), output units; with an RC, at least two of its
        periods.
    pid : PID
        The feedback controller.
    rc : RepetitiveControl, optional
        Its output added to the error entering the PID.
    feedforward : Operator, optional
        Operator between controller and plant (e.g. ``H.inverse()``).
    noise : float or array_like, optional
        ``None``, an array added to the measured output, or a standard deviation
        for white Gaussian noise drawn from ``numpy.random.default_rng(seed)``;
        output units.
    seed : int, optional
        Seed of that noise (used only then).
    period : int, optional
        The reference period in samples for the metrics (defaults to
        ``rc.period``).
    divergence_bound : float, optional
        Largest ``|y|`` before the loop counts as diverged, output units.

    Returns
    -------
    LoopResult
        The signals and the metrics over the last complete period.

    Raises
    ------
    ParameterError
        A part of the wrong kind, sample times that differ, a ``G`` with direct
        feedthrough, a reference shorter than two RC periods, or bad noise. Or
        the loop drove a strict ``plant.H`` (``Preisach(..., strict=True)``)
        outside its input range: the error ``H.simulate`` raises for that
        command, with ``.sample`` and ``.result`` (the partial
        :class:`LoopResult`, NaN after ``sample``) as DivergenceError has.
    DivergenceError
        The output left ``divergence_bound`` or stopped being finite
        (``.sample``, and ``.result`` the partial :class:`LoopResult`).
    """
    G, H = _check_parts(plant, pid, rc)
    r = as_1d("reference", reference)
    n = r.size
    if rc is not None and n < 2 * rc.period:
        raise ParameterError(
            f"reference: expected at least two RC periods (2 x {rc.period} samples) "
            f"so the RC can act, got {n} samples"
        )
    period = _period(period, rc)
    w = _noise(noise, seed, n)
    bound = _bound(divergence_bound, r)
    cores = _loop_cores(rc, feedforward, H)
    block = _core.simulate_loop(G._core, pid._core, r, noise=w, bound=bound, dt=G.dt, **cores)
    stability = None if rc is None else rc_stability(G, pid, rc)

    def verdict() -> str:
        if stability is not None:
            return f"; {stability}"
        radius = float(np.abs(np.roots(closed_loop_polynomial(G, pid))).max())
        return (
            f"; the linear loop 1 + Gc G has spectral radius {radius:.6f} "
            f"({'stable' if radius < 1 else 'UNSTABLE'})"
        )

    return _loop_result("simulate_loop", block, r, w, G, H, period, stability, bound, verdict)


def simulate_controller(
    controller,
    plant,
    reference,
    noise=None,
    seed=None,
    *,
    output_offset: float = 0.0,
    preview: bool = True,
    period: int | None = None,
    divergence_bound: float | None = None,
) -> LoopResult:
    """Simulate the controller around a plant, from rest; its own state is
    neither used nor changed (``Controller.simulate``, whose ``self`` is
    ``controller``). At each sample the
    plant's output ``y`` (plus ``output_offset``) and the noise make the
    measurement, the controller's step gives the command ``u``, the plant
    advances: the loop of :func:`simulate_loop` with the controller's
    structure (compensator on the reference, command limits), run in the core.

    Parameters
    ----------
    plant : DiscreteTF or Cascade or Series or control.TransferFunction
        As in :func:`simulate_loop`; its ``dt`` must be the controller's.
    reference : array_like
        The reference ``r`` (1-D), output units.
    noise : float or array_like, optional
        As in :func:`simulate_loop`: an array added to the measurement, or a
        standard deviation for white Gaussian noise.
    seed : int, optional
        Seed of that noise.
    output_offset : float, optional
        A constant added to the plant's output (an identified model's offset).
    preview : bool, optional
        The compensator acts on the reference ``delay`` samples ahead, as in
        ``Controller.run``; ``False``: on the reference itself, as
        ``Controller.step`` without ``reference_ahead``.
    period : int, optional
        The reference period in samples for the metrics (default: the RC's).
    divergence_bound : float, optional
        Largest ``|y|`` before the loop counts as diverged (default
        ``1e6 * max |r|``).

    Returns
    -------
    LoopResult
        The signals ``t, r, y, u, e`` and the metrics (``stability`` None).

    Raises
    ------
    ParameterError
        A plant that is not strictly proper or runs at another sample time,
        or bad noise.
    DivergenceError
        The output left ``divergence_bound`` or stopped being finite
        (``.result`` the partial :class:`LoopResult`).
    """
    G, H = _plant_parts(plant)
    same_dt("controller", controller.dt, G.dt)
    r = as_1d("reference", reference)
    period = _period(period, controller.rc)
    w = _noise(noise, seed, r.size)
    bound = _bound(divergence_bound, r)
    offset = as_float("output_offset", output_offset)
    h = None if H is None else _operator_core("plant.H", H)
    with controller._lock:
        block = controller._c.simulate(
            G._core, r, hysteresis=h, noise=w, offset=offset, preview=bool(preview), bound=bound
        )
    return _loop_result("Controller.simulate", block, r, w, G, H, period, None, bound, _no_verdict)


def _no_verdict() -> str:
    """No stability verdict: a divergence's message ends with the bound."""
    return ""


class LoopStepper:
    """The loop of :func:`simulate_loop`, run block by block: each
    :meth:`run` continues from where the last one stopped, and the blocks
    together give exactly (bit for bit) what one :func:`simulate_loop` over
    the concatenated reference and noise gives. For references too long to hold
    in memory (hours at 10 kHz) and for soak tests.

    ``plant``, ``pid``, ``rc``, ``feedforward`` as in :func:`simulate_loop`.
    ``divergence_bound``: stop when ``|y|`` exceeds it (default: only when a
    signal stops being finite). A block that diverges raises
    :class:`~hystcomp.DivergenceError` (``sample`` counts from rest, ``result``
    is the block's ``(y, u, e)``, NaN from the divergence on); every later block
    raises too, until :meth:`reset`. A strict ``plant.H`` is honoured as in
    :func:`simulate_loop`.

    ``copy.copy`` and ``copy.deepcopy`` give an independent stepper at the same
    state (the immutable pieces shared) that continues exactly (bit for bit) as
    the original would. Pickling raises :class:`~hystcomp.StateError` (the RC's
    delay line has no public setter). A stepper may be shared by threads: a
    lock runs each call whole, one at a time.

    Parameters
    ----------
    plant : DiscreteTF or Cascade or Series or control.TransferFunction
        As in :func:`simulate_loop`.
    pid : PID
        The feedback controller.
    rc : RepetitiveControl, optional
        The repetitive controller.
    feedforward : Operator, optional
        Operator between controller and plant.
    divergence_bound : float, optional
        Largest ``|y|``, output units (``None``: no bound).

    Raises
    ------
    ParameterError
        As in :func:`simulate_loop`, or ``divergence_bound <= 0``.

    Attributes
    ----------
    dt : float
        Sample time of the plant, seconds. ``plant``, ``pid``, ``rc`` and
        ``feedforward`` are kept as attributes too.
    """

    __slots__ = ("_H", "_lock", "_s", "dt", "feedforward", "pid", "plant", "rc")

    def __init__(self, plant, pid, rc=None, feedforward=None, *, divergence_bound=None):
        G, H = _check_parts(plant, pid, rc)
        if divergence_bound is None:
            bound = math.inf
        else:
            bound = as_float("divergence_bound", divergence_bound)
            if bound <= 0:
                raise ParameterError(f"divergence_bound: expected a value > 0, got {bound}")
        self.plant, self.pid, self.rc, self.feedforward = plant, pid, rc, feedforward
        self.dt = G.dt
        self._H = H
        cores = _loop_cores(rc, feedforward, H)
        self._s = _core.LoopStepper(G._core, pid._core, bound=bound, dt=G.dt, **cores)
        self._lock = threading.Lock()

    __copy__ = _copy_core_stepper
    __deepcopy__ = _deepcopy_core_stepper

    def __reduce__(self):
        raise StateError(
            "LoopStepper: a loop stepper cannot be pickled (the state of its RC and "
            "operators is not restorable); pickle its plant, pid, rc and feedforward "
            "and build a new one, or use copy.copy within the process"
        )

    @property
    def samples(self) -> int:
        """Samples run since rest."""
        with self._lock:
            return int(self._s.samples)

    @property
    def diverged(self) -> bool:
        """Whether the loop has diverged (or stopped at a strict model's range)."""
        with self._lock:
            return bool(self._s.diverged)

    def states(self) -> dict:
        """Copies of the blocks' states: ``plant``, ``feedforward`` and
        ``hysteresis`` vectors and the PID's ``(integral, previous error)``.

        Returns
        -------
        dict
            ``{"plant", "feedforward", "hysteresis"}`` arrays and ``"pid"``.
        """
        with self._lock:
            g, ff, h, p = self._s.states()
        return {
            "plant": np.array(g),
            "feedforward": np.array(ff),
            "hysteresis": np.array(h),
            "pid": p,
        }

    def reset(self) -> None:
        """Back to rest (every state initial)."""
        with self._lock:
            self._s.reset()

    def run(self, reference, noise=None) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """The next block: ``(y, u, e)`` for this stretch of the reference
        (``noise``: ``None`` or an array as long, added to the measurement).

        Parameters
        ----------
        reference : array_like
            The next samples of the reference (1-D, may be empty), output units.
        noise : array_like, optional
            Sensor noise, one value per reference sample, output units.

        Returns
        -------
        y : numpy.ndarray
            Plant output, output units.
        u : numpy.ndarray
            Actuator command, command units.
        e : numpy.ndarray
            Measured error, output units.

        Raises
        ------
        ParameterError
            ``noise`` of another length than ``reference``.
            The loop drove a strict ``plant.H`` outside its input range: the
            error ``H.simulate`` raises for that command, with ``.sample``
            (from rest) and ``.result`` the block's ``(y, u, e)`` (NaN after
            ``sample``); later blocks raise DivergenceError until :meth:`reset`.
        DivergenceError
            The loop diverged in this block or before it (``.sample`` counts
            from rest).
        """
        r = as_1d("reference", reference, allow_empty=True)
        w = None
        if noise is not None:
            w = as_1d("noise", noise, allow_empty=True)
            if w.size != r.size:
                raise ParameterError(
                    f"noise: expected one value per reference sample ({r.size}), got {w.size}"
                )
        with self._lock:
            start = int(self._s.samples)
            y, u, e, at, out_at = self._s.run(r, w)
        if out_at is not None:
            raise _out_of_range(self._H, "LoopStepper.run", start + out_at, u[out_at], (y, u, e))
        if at is not None:
            err = DivergenceError(
                f"LoopStepper.run: the loop diverged at sample {start + at} "
                f"(t = {(start + at) * self.dt:.6g} s): |y| left the bound or a signal "
                "became non-finite"
            )
            err.sample = start + at
            err.result = (y, u, e)
            raise err
        return y, u, e
