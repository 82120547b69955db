"""The controller a user deploys: PID and repetitive control on the tracking error,
a hysteresis compensator as feedforward with preview, command limits with
anti-windup; one model file, the same object in the C ABI.

Every sample runs in the Rust core (crates/hystcomp/src/controller.rs), which
also builds the controller from its model file and checks every value; this
class converts the arguments. Equations and the anti-windup scheme:
docs/feedback.md.
"""

from __future__ import annotations

import json
import math
import threading
from typing import Any

import numpy as np

from .. import _core
from .._copying import CoreModelCopies, locked_state
from .._errors import ParameterError
from .._validate import UNIT_KEYS, as_1d, as_dt, as_float, as_int, as_state, as_units, same_dt
from ..io import Model, register
from ..models import Operator
from ._controllers import PID, RepetitiveControl, q_from_cutoff
from ._loop import simulate_controller


def _limit(name: str, v) -> float | None:
    return None if v is None else as_float(name, v)


def _blocks(name: str, blocks, dt: float) -> tuple:
    """A controller's list of linear blocks (``filters`` or ``damping``) as a
    tuple, each an operator at ``dt`` when it has a sample time (the core
    checks that each is of a linear kind, naming ``name``)."""
    if blocks is not None and not isinstance(blocks, list | tuple):
        raise ParameterError(
            f"{name}: expected a list of operators of linear kinds (e.g. [Biquad(...)]), "
            f"got {type(blocks).__name__}"
        )
    out = tuple(() if blocks is None else blocks)
    for i, f in enumerate(out):
        if not isinstance(f, Operator):
            raise ParameterError(
                f"{name}: expected operators of linear kinds (e.g. a Biquad), "
                f"got {type(f).__name__} at {i}"
            )
        if getattr(f, "dt", None) is not None:
            same_dt(name, f.dt, dt, "the controller")
    return out


def _restore(d: dict[str, Any], state) -> Controller:
    """A controller from its dict at ``state`` (what pickles made before
    :class:`CoreModelCopies` call)."""
    c = Controller.from_dict(d)
    c.state = state
    return c


@register
class Controller(CoreModelCopies, Model):
    """A controller to deploy: feedback on the tracking error plus a hysteresis
    compensator as feedforward, with command limits.

    At each sample, with ``r`` the reference (where the stage should be now),
    ``y`` the measurement and ``r_ahead`` the reference ``delay`` samples later:

    - ``e = r - y``, through the feedback ``filters`` when there are any (``x``,
      else ``x = e``), drives the repetitive controller (output ``c``, from
      earlier errors only) and the PID: ``u_fb = PID(x + c)`` (Shan & Leang Fig.
      1(a));
    - the compensator maps ``r_ahead`` (``r`` when it is not known) to
      ``u_ff = H^-1(r_ahead)``: with the delay as preview the command leads the
      reference by the delay;
    - ``u = clamp(u_ff + u_fb, u_min, u_max)``.

    A ``damping`` loop ``D`` (linear blocks, e.g. a positive-position-feedback
    filter, a :meth:`Biquad.low_pass <hystcomp.Biquad.low_pass>` of negative
    gain) runs on the raw error and adds to the compensator's input,
    ``u_ff = H^-1(r_ahead + D(e))``: through the
    compensator, so that the stage's linear part ``G`` sees the inner loop ``1 + G
    D`` whatever the hysteresis slope, the loop that damps a resonance (without a
    compensator ``D(e)`` adds to the command).

    With a ``feedforward`` (one period of ``N`` samples, for a periodic scan) the
    compensator takes ``feedforward[k mod N]`` in place of ``r_ahead``:
    ``u_ff = H^-1(feedforward[k mod N])`` (``feedforward[k mod N]`` itself without
    a compensator), ``k`` counting the accepted samples since the last reset
    (sample 0 of the period belongs to the first sample after it; a refused
    sample does not count). A design that inverts the stage's dynamics delay
    included (:func:`~hystcomp.design` with ``feedforward=True``) already leads
    the reference by the delay, so the preview is not used.

    Anti-windup while the command is clamped: the PID's integral is held at a
    sample where integrating would push the command further out (conditional
    integration), and by the same rule the RC's delay line stores its memory
    ``A`` without the new error, so neither learns what the actuator cannot do.

    The parameters are immutable (compared, saved and loaded as one model file);
    the state is the controller's own: :meth:`step` and :meth:`run` advance it,
    :meth:`reset` returns it to rest, :attr:`state` reads and restores it. A
    lock makes each call run whole when threads share a controller. The
    parameters are kept as attributes of the same names (:attr:`units` reads the
    ``meta`` block).

    Parameters
    ----------
    pid : PID
        The feedback controller (gains per sample); its ``dt`` must be ``dt``.
    rc : RepetitiveControl, optional
        The plug-in repetitive controller; its ``dt``, when set, must be ``dt``.
    compensator : Operator, optional
        The feedforward ``H^-1`` (any operator kind: a P-I inverse, a Preisach
        inverse, ...): input in output units, output in command units.
    dt : float
        The sample time, seconds.
    delay : int, optional
        The plant's delay in samples: how far ahead :meth:`run` previews the
        reference (at most 2^24).
    u_min, u_max : float, optional
        The command limits (command units), ``None`` for an open side.
    units : dict, optional
        ``{"input_units": ..., "output_units": ...}``: the units of the command
        (the stage's input) and of the reference and the measurement (its
        output), kept in the model file's ``meta`` block.
    filters : list of Operator, optional
        Feedback filters on the tracking error, run in order before the RC and
        the PID: blocks of linear kinds (e.g. a notch,
        :meth:`Biquad.notch <hystcomp.Biquad.notch>`), each at ``dt`` when it
        has a sample time (at most 16).
    damping : list of Operator, optional
        The damping loop's blocks, run in order on the tracking error, their
        output added to the compensator's input (above): linear kinds, each at
        ``dt`` when it has a sample time (at most 16).
    feedforward : array_like, optional
        One period of feedforward (1-D, 1 to 2^20 finite samples) played back by
        sample count: in the compensator's input units (the wanted output of the
        hysteresis, as a reference), in command units without a compensator.
        Only with the compensator on the reference.
    preview_taps : array_like, optional
        A preview filter for general references (1 to 4096 finite taps): FIR
        taps over the references from ``preview_past`` samples back
        (``preview_taps[0]``) to ``len(preview_taps) - 1 - preview_past`` ahead.
        :meth:`step_window` feeds the compensator ``v_k = sum_m preview_taps[m]
        r[k + m - preview_past]`` (a stable inversion of the dynamics with
        preview: :func:`hystcomp.commissioning.preview_filter`). Not with a
        ``feedforward``.
    preview_past : int, optional
        How many taps weigh past references (the state keeps them; default 0).

    Raises
    ------
    ParameterError
        A piece of the wrong type, sample times that disagree, ``u_min >= u_max``,
        a delay out of range or a value that is not a finite number.
    """

    kind = "Controller"

    def __init__(
        self,
        pid: PID,
        rc: RepetitiveControl | None = None,
        compensator: Operator | None = None,
        *,
        dt: float,
        delay: int = 0,
        u_min: float | None = None,
        u_max: float | None = None,
        units: dict[str, str] | None = None,
        filters=None,
        feedforward=None,
        preview_taps=None,
        preview_past: int = 0,
        damping=None,
    ):
        if not isinstance(pid, PID):
            raise ParameterError(f"pid: expected a hystcomp.PID, got {type(pid).__name__}")
        if rc is not None and not isinstance(rc, RepetitiveControl):
            raise ParameterError(
                f"rc: expected a hystcomp.RepetitiveControl or None, got {type(rc).__name__}"
            )
        if compensator is not None and not isinstance(compensator, Operator):
            raise ParameterError(
                "compensator: expected a rate-independent operator (e.g. a P-I inverse) "
                f"or None, got {type(compensator).__name__}"
            )
        self.dt = as_dt("dt", dt)
        same_dt("pid", pid.dt, self.dt, "the controller")
        if rc is not None and rc.dt is not None:
            same_dt("rc", rc.dt, self.dt, "the controller")
        if getattr(compensator, "dt", None) is not None:  # a timed kind, or a Series with one
            same_dt("compensator", compensator.dt, self.dt, "the controller")
        self.filters = _blocks("filters", filters, self.dt)
        self.damping = _blocks("damping", damping, self.dt)
        self.pid = pid
        self.rc = rc
        self.compensator = compensator
        self.delay = as_int("delay", delay, minimum=0, maximum=_core.MAX_DELAY)
        self.u_min = _limit("u_min", u_min)
        self.u_max = _limit("u_max", u_max)
        if feedforward is None:
            self.feedforward = None
        else:
            ff = np.array(as_1d("feedforward", feedforward), dtype=float)
            ff.flags.writeable = False  # a parameter: immutable, as the rest
            self.feedforward = ff
        if preview_taps is None:
            self.preview_taps = None
        else:
            taps = np.array(as_1d("preview_taps", preview_taps), dtype=float)
            taps.flags.writeable = False
            self.preview_taps = taps
        self.preview_past = as_int("preview_past", preview_past, minimum=0)
        u = as_units(units)
        self._meta = None if u is None else dict(u)
        self._lock = threading.Lock()
        self._c = self._build_core()  # the core checks the values

    def _build_core(self):
        """The core controller, built from this controller's own model file by the
        core's reader (which checks every value)."""
        return _core.Controller.from_model(json.dumps(self.to_dict(), allow_nan=False).encode())

    @property
    def units(self) -> dict[str, str] | None:
        """The units of the command (``input_units``) and of the reference and
        measurement (``output_units``), or None."""
        m = self._meta or {}
        u = {k: m[k] for k in UNIT_KEYS if k in m}
        return u or None

    def params(self) -> dict[str, Any]:
        p: dict[str, Any] = {"pid": self.pid}
        if self.rc is not None:
            p["rc"] = self.rc
        if self.compensator is not None:
            p["compensator"] = self.compensator
        p["dt"] = self.dt
        p["delay"] = self.delay
        if self.u_min is not None:
            p["u_min"] = self.u_min
        if self.u_max is not None:
            p["u_max"] = self.u_max
        if self.filters:
            p["filters"] = list(self.filters)
        if self.damping:
            p["damping"] = list(self.damping)
        if self.feedforward is not None:
            p["feedforward"] = self.feedforward.tolist()
        if self.preview_taps is not None:
            p["preview_taps"] = self.preview_taps.tolist()
            p["preview_past"] = self.preview_past
        elif self.preview_past:
            p["preview_past"] = self.preview_past  # refused by the core, naming it
        return p

    @classmethod
    def _from_params(cls, params: dict[str, Any]):
        p = dict(params)
        pid = PID.from_dict(p.pop("pid"))
        rc = RepetitiveControl.from_dict(p.pop("rc")) if "rc" in p else None
        comp = Model.from_dict(p.pop("compensator")) if "compensator" in p else None
        filters = [Model.from_dict(f) for f in p.pop("filters", ())]
        damping = [Model.from_dict(f) for f in p.pop("damping", ())]
        return cls(pid, rc, comp, filters=filters or None, damping=damping or None, **p)

    def step(self, reference: float, measurement: float, reference_ahead=None) -> float:
        """Advance one sample and return the command.

        Parameters
        ----------
        reference : float
            Where the stage should be at this sample (output units).
        measurement : float
            The measured position at this sample (output units).
        reference_ahead : float, optional
            The reference ``delay`` samples later, when known: the compensator
            acts on it (on ``reference`` when None).

        Returns
        -------
        float
            The command (command units), within ``[u_min, u_max]``.

        Raises
        ------
        ParameterError
            A value that is not a finite number, or a sample whose command or
            state would not be (the message names the block: ``error`` when
            ``reference - measurement`` overflows, ``filters``, ``damping``, ``rc``,
            ``compensator`` for a reference outside its input range, ``pid``);
            the state is unchanged.
        """
        ahead = math.nan if reference_ahead is None else reference_ahead
        if not (type(reference) is float and type(measurement) is float and type(ahead) is float):
            # Anything but plain floats is converted (and refused) here; the core
            # refuses NaN and infinity, naming the argument.
            reference = as_float("reference", reference)
            measurement = as_float("measurement", measurement)
            if reference_ahead is not None:
                ahead = as_float("reference_ahead", reference_ahead)
        elif reference_ahead is not None and math.isnan(ahead):
            raise ParameterError("reference_ahead: expected a finite number, got nan")
        with self._lock:
            return self._c.step(reference, measurement, ahead)

    @property
    def window_len(self) -> int:
        """The references :meth:`step_window` takes (0 without a preview filter)."""
        if self.preview_taps is None:
            return 0
        return self.preview_taps.size - self.preview_past

    def step_window(self, window, measurement: float) -> float:
        """Advance one sample with a window of references and return the command.

        Parameters
        ----------
        window : array_like
            ``window[j]`` is the reference ``j`` samples from now (``window[0]``
            where the stage should be now), at least :attr:`window_len` of them
            (output units; the rest are not read).
        measurement : float
            The measured position at this sample (output units).

        Returns
        -------
        float
            The command: the compensator fed the preview filter's output over
            the window and the past references (``preview_taps``), plus the
            feedback, clamped, as :meth:`step`.

        Raises
        ------
        ParameterError
            No preview filter (naming ``preview_taps``), a short or non-finite
            window (naming ``window``), or a sample refused as by :meth:`step`;
            the state is unchanged.
        """
        w = as_1d("window", window)
        with self._lock:
            return self._c.step_window(w, as_float("measurement", measurement))

    def run(self, reference, measurement) -> np.ndarray:
        """Advance over a block, continuing from the current state, with the
        preview taken from the reference itself: the compensator acts on
        ``reference[k + delay]`` (the last sample held at the block's end).

        Parameters
        ----------
        reference : array_like
            The reference (1-D), output units.
        measurement : array_like
            The measurements, as long as ``reference``, output units.

        Returns
        -------
        numpy.ndarray
            One command per sample (command units).

        Raises
        ------
        ParameterError
            Arrays of different lengths, values that are not finite, or a sample
            refused as by :meth:`step` (the whole block is then undone: the state
            is unchanged).
        """
        r = as_1d("reference", reference)
        y = as_1d("measurement", measurement)
        if y.size != r.size:
            raise ParameterError(
                f"measurement: expected {r.size} samples (as many as reference), got {y.size}"
            )
        with self._lock:
            return self._c.run(r, y)

    def rezero(self, y_rest, u_rest=None) -> Controller:
        """The controller re-zeroed at start-up, from the position measured at rest.

        A sensor's zero drifts between sessions: the stage reads ``y_rest`` at
        rest where the compensator's model predicts another position, and the
        feedforward is then off by the difference. The compensator's input is
        shifted by it (:func:`hystcomp.models.rezero_compensator`: the offset of
        its first :class:`~hystcomp.Affine` block moved, or one put first), so
        that it maps a reference measured from the new zero to the command that
        reaches it. The feedback takes the measurement as it is (reference and
        measurement share the sensor's zero). The C ABI's
        ``hystcomp_controller_rezero`` does the same (with ``u_rest = 0``).

        Parameters
        ----------
        y_rest : float
            The position measured at rest (output units), e.g. the mean over a
            quiet stretch or the first period at start-up.
        u_rest : float, optional
            The command at rest (command units; 0 when None: the stage just
            powered).

        Returns
        -------
        Controller
            The re-zeroed controller (this one is not changed), its state
            carried over (the shift is memoryless).

        Raises
        ------
        ParameterError
            No compensator (nothing to re-zero), or ``y_rest``, ``u_rest`` not
            finite numbers (named), or a rest command outside the model's range.
        NoInverseError
            The compensator has no inverse (no model to predict the rest).
        """
        from ..models import rezero_compensator  # deferred: models imports io first

        if self.compensator is None:
            raise ParameterError(
                "compensator: expected a controller with a compensator to re-zero (without "
                "one, the feedback takes the measurement as it is and has no zero of its own)"
            )
        d = self.to_dict()
        d["params"]["compensator"] = rezero_compensator(self.compensator, y_rest, u_rest).to_dict()
        out = type(self).from_dict(d)
        out.state = self.state
        return out

    simulate = simulate_controller

    def reset(self) -> None:
        """Return to rest: the PID's integral and previous error at zero, the RC's
        delay line empty, the compensator at its initial state."""
        with self._lock:
            self._c.reset()

    state = locked_state(
        "_c",
        """A copy of the state vector, ``[integral, previous error, RC (A_lag,
        A_lead, delay line oldest first), compensator state, the filters' states
        in order then the damping loop's, with a feedforward its position, with a preview filter its
        past references newest first]`` (the C ABI's layout; the position is
        the sample of the feedforward's period the next sample plays).
        Assigning a vector recorded from a controller with the same parameters
        restores it; one that does not fit raises
        :class:`~hystcomp.StateError`.
        """,
        as_state,
    )

    @classmethod
    def _corpus_examples(cls) -> dict[str, Controller]:
        from ..models import Biquad, PrandtlIshlinskii  # deferred: only the corpus needs them

        dt = 1e-4
        pid = PID(0.02, 0.01, 0.0, dt)
        rc = RepetitiveControl(100, 0.5, q_from_cutoff(250.0, dt), m1=6)
        H = PrandtlIshlinskii([0.0, 0.2, 0.5], [0.6, 0.2, 0.1], offset=0.1)
        return {
            "controller_pid": cls(pid, dt=dt),
            "controller_full": cls(
                pid,
                rc,
                H.inverse(),
                dt=dt,
                delay=3,
                u_min=-1.0,
                u_max=6.0,
                units={"input_units": "V", "output_units": "um"},
            ),
            "controller_feedforward": cls(
                pid,
                rc,
                H.inverse(),
                dt=dt,
                delay=2,
                feedforward=0.5 + 0.4 * np.sin(2 * np.pi * np.arange(100) / 100),
            ),
            "controller_preview": cls(
                pid,
                rc,
                H.inverse(),
                dt=dt,
                preview_taps=[0.05, -0.2, 1.3, -0.1, 0.02],
                preview_past=2,
            ),
            "controller_filters": cls(
                pid,
                rc,
                dt=dt,
                filters=[
                    Biquad.notch(800.0, 120.0, 0.05, dt),
                    Biquad.notch(2300.0, 300.0, 0.1, dt),
                ],
            ),
            "controller_damping": cls(
                pid,
                rc,
                H.inverse(),
                dt=dt,
                delay=1,
                filters=[Biquad.notch(2300.0, 300.0, 0.1, dt)],
                damping=[Biquad.low_pass(800.0, 0.5, -0.3, dt)],
            ),
        }
