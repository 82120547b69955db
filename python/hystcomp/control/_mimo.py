"""The multi-axis controller: a decoupling matrix around one :class:`Controller`
per actuator, one model file, the same object in the C ABI; and its closed loop
around a multi-input plant.

Every sample runs in the Rust core (crates/hystcomp/src/mimo/controller.rs and
closed_loop.rs), which also builds the controller from its model file and
checks every value; this module converts the arguments and shapes the arrays.
Equations: docs/mimo.md, "Multi-axis controller".
"""

from __future__ import annotations

import json
import threading
from typing import Any

import numpy as np

from .. import _core
from .._copying import CoreModelCopies
from .._errors import ParameterError
from .._metrics import percent_errors
from .._validate import (
    UNIT_KEYS,
    as_columns,
    as_int,
    as_units,
    first_nonfinite,
    frozen,
    to_float_array,
)
from ..io import Model, register
from ..models import MimoModel
from ._controller import Controller
from ._controllers import PID
from ._loop import _bound, _white_noise


def _rows(name: str, x, p: int) -> np.ndarray:
    """``x`` as a contiguous ``(n, p)`` float64 array of finite numbers (a 1-D
    array when ``p = 1``), naming it in the error."""
    a = to_float_array(name, x, f"an (n, {p}) array (one column per output)")
    want = f"an (n, {p}) array (one row per sample, one column per output)"
    return np.ascontiguousarray(as_columns(name, a, p, want, "output"))


def _vector(name: str, x, p: int) -> np.ndarray:
    """``x`` as a contiguous 1-D float64 vector of ``p`` values (a number when
    ``p = 1``); finiteness is the core's to check, naming ``name``."""
    a = to_float_array(name, x, f"{p} values (one per output)")
    a = a.reshape(-1) if a.ndim <= 1 else a
    if a.ndim != 1 or a.size != p:
        raise ParameterError(
            f"{name}: expected {p} values (one per output), got shape {np.shape(x)}"
        )
    return np.ascontiguousarray(a)


class MimoLoopResult:
    """What :func:`simulate_mimo_loop` returns.

    Arrays ``t`` (s), ``r`` (``(n, p)``), ``y`` (the plant's outputs, noise-free,
    ``(n, p)``), ``u`` (the commands, ``(n, m)``), ``e`` (the measured errors
    ``r - (y + noise)``, ``(n, p)``) and ``noise`` (``(n, p)``). After a
    divergence the rows from ``diverged_at`` on are NaN.

    Parameters
    ----------
    t : numpy.ndarray
        Sample times, seconds.
    r, y, u, e, noise : numpy.ndarray
        The signals above.
    dt : float
        Sample time, seconds.
    period : int or None
        The reference period in samples for the metrics, or None.
    diverged_at : int or None
        The first sample of NaN rows, or None.

    Attributes
    ----------
    diverged : bool
        Whether the loop diverged (``|y_i|`` left the bound or a signal stopped
        being finite).
    e_max : numpy.ndarray
        Per output, the largest error in percent of that output's reference
        range, over ``window``: the last complete period when ``period`` is
        known, else the whole record (up to the divergence).
    e_rms : numpy.ndarray
        Per output, the rms error in percent of that output's reference range,
        over ``window``.
    window : tuple of int
        ``(start, stop)`` samples of the metrics.
    """

    def __init__(self, t, r, y, u, e, noise, dt, period, diverged_at):
        self.t, self.r, self.y, self.u, self.e, self.noise = t, r, y, u, e, noise
        self.dt, self.period, self.diverged_at = dt, period, diverged_at
        self.diverged = diverged_at is not None
        n = r.shape[0] if diverged_at is None else diverged_at
        if period is not None and n >= period:
            stop = (n // period) * period
            self.window = (stop - period, stop)
        else:
            self.window = (0, n)
        a, b = self.window
        span = np.ptp(r, axis=0) if r.size else np.zeros(r.shape[1])
        errors = [percent_errors(e[a:b, i], float(span[i])) for i in range(r.shape[1])]
        self.e_max = np.array([x for x, _ in errors])
        self.e_rms = np.array([x for _, x in errors])

    def __repr__(self) -> str:
        state = f"diverged at sample {self.diverged_at}" if self.diverged else "stayed bounded"
        e_max = ", ".join(f"{v:.4g}" for v in self.e_max)
        return f"MimoLoopResult(n={self.t.size}, dt={self.dt:g}, e_max=[{e_max}] %, {state})"


def _noise_rows(noise, seed, shape: tuple[int, int]) -> np.ndarray | None:
    """The sensor noise: None, an ``(n, p)`` array, or white Gaussian noise of the
    given standard deviation drawn from ``seed``."""
    if noise is None:
        return None
    if np.ndim(noise) == 0:
        return _white_noise(noise, seed, shape)
    w = _rows("noise", noise, shape[1])
    if w.shape != shape:
        raise ParameterError(f"noise: expected shape {shape} (as reference), got {w.shape}")
    return w


def simulate_mimo_loop(
    controller: MimoController,
    plant: MimoModel,
    reference,
    noise=None,
    seed=None,
    *,
    preview: bool = True,
    period: int | None = None,
    divergence_bound: float | None = None,
) -> MimoLoopResult:
    """Simulate the multi-axis controller around a multi-input plant, from rest,
    in the core (the controller's own state is neither used nor changed).

    At each sample the plant's outputs ``y_k`` (which depend only on earlier
    commands: the plant may have no direct feedthrough) plus the noise make the
    measurement, the controller's step gives the ``m`` commands ``u_k``, and the
    plant advances with them: the timing of :func:`simulate_loop`.

    Parameters
    ----------
    controller : MimoController
        The controller (``m`` axes, ``p`` outputs).
    plant : StateSpace or Hammerstein or LFR
        A multi-input model of ``m`` inputs and ``p`` outputs at the controller's
        sample time, without direct feedthrough (its actuators' hysteresis
        inside it).
    reference : array_like
        ``(n, p)`` references, output units.
    noise : float or array_like, optional
        None, an ``(n, p)`` array added to the measurements, or a standard
        deviation for white Gaussian noise drawn from
        ``numpy.random.default_rng(seed)``.
    seed : int, optional
        Seed of that noise.
    preview : bool, optional
        Each axis's compensator acts on its decoupled reference its own delay
        ahead (as :meth:`MimoController.run`); ``False``: on the reference now.
    period : int, optional
        The reference period in samples for the metrics (the last complete
        period); the whole record when None.
    divergence_bound : float, optional
        Largest ``|y_i|`` before the loop counts as diverged (default
        ``1e6 * max |r|``).

    Returns
    -------
    MimoLoopResult
        The signals, the divergence flag and the per-output metrics.

    Raises
    ------
    ParameterError
        A controller or plant of the wrong kind, shapes that do not match, a
        plant with direct feedthrough or at another sample time (naming
        ``plant``), or bad noise.
    """
    if not isinstance(controller, MimoController):
        raise ParameterError(
            f"controller: expected a hystcomp.control.MimoController, "
            f"got {type(controller).__name__}"
        )
    if not isinstance(plant, MimoModel):
        raise ParameterError(
            f"plant: expected a multi-input model (StateSpace, Hammerstein, LFR), "
            f"got {type(plant).__name__}"
        )
    m, p = controller.outputs, controller.inputs
    if (plant.inputs, plant.outputs) != (m, p):
        raise ParameterError(
            f"plant: expected {m} inputs (one per axis) and {p} outputs, got "
            f"{plant.inputs} and {plant.outputs}"
        )
    r = _rows("reference", reference, p)
    w = _noise_rows(noise, seed, r.shape)
    bound = _bound(divergence_bound, r)
    if period is not None:
        period = as_int("period", period, minimum=1)
    flat_w = None if w is None else w.reshape(-1)
    with controller._lock:
        y, u, e, at = controller._c.simulate_vec(
            plant._core, r.reshape(-1), flat_w, preview=bool(preview), bound=bound
        )
    n = r.shape[0]
    t = np.arange(n) * controller.dt
    noise_rows = np.zeros_like(r) if w is None else w
    return MimoLoopResult(
        t,
        r,
        y.reshape(n, p),
        u.reshape(n, m),
        e.reshape(n, p),
        noise_rows,
        controller.dt,
        period,
        at,
    )


@register
class MimoController(CoreModelCopies, Model):
    """A multi-axis controller to deploy: a decoupling matrix ``M`` (``m x p``)
    around ``m`` single-axis :class:`Controller` objects, axis ``j`` driving
    actuator ``j``.

    At each sample, with ``r`` the reference and ``y`` the measurement (``p``
    values each) and ``r_ahead`` the reference some samples later:

    - ``r~ = M r``, ``y~ = M y``, ``r~_ahead = M r_ahead``;
    - ``u_j = axes[j].step(r~_j, y~_j, r~_ahead_j)`` for each axis: each a whole
      controller (PID, RC, compensator ``H_j^-1`` on the reference, filters,
      feedforward, limits with anti-windup, delay), unchanged.

    ``M`` is typically the pseudo-inverse of the stage's DC gain, so that axis
    ``j`` sees the error in the coordinates of actuator ``j``. A sample is
    refused as a whole: on any error every axis's state is as before.

    The parameters are immutable (compared, saved and loaded as one model file,
    ``{"decoupler": [[...]], "axes": [Controller, ...]}``); the state is the
    controller's own: :meth:`step` and :meth:`run` advance it, :meth:`reset`
    returns it to rest, :attr:`state` reads and restores it. A lock makes each
    call run whole when threads share a controller.

    Parameters
    ----------
    decoupler : array_like
        ``M``, ``(m, p)``: one row per axis, one column per output (``p >= m``),
        finite.
    axes : list of Controller
        The ``m`` axes (1 to 64), all at one sample time.
    units : dict, optional
        ``{"input_units": ..., "output_units": ...}``: the units of the commands
        and of the references and measurements, kept in the model file's
        ``meta`` block.

    Raises
    ------
    ParameterError
        A decoupler that is not a finite ``(m, p)`` matrix with ``p >= m``, axes
        that are not controllers, or axes of different sample times.
    """

    kind = "MimoController"

    def __init__(self, decoupler, axes, *, units: dict[str, str] | None = None):
        axes = list(axes) if isinstance(axes, list | tuple) else axes
        if not isinstance(axes, list) or not axes:
            raise ParameterError(
                f"axes: expected a non-empty list of hystcomp.Controller, got {axes!r}"
            )
        for i, a in enumerate(axes):
            if not isinstance(a, Controller):
                raise ParameterError(
                    f"axes: expected hystcomp.Controller objects, got {type(a).__name__} at {i}"
                )
        m_ = to_float_array("decoupler", decoupler, "an (m, p) matrix (one row per axis)")
        if m_.ndim == 0:
            m_ = m_.reshape(1, 1)
        if m_.ndim != 2 or m_.shape[0] != len(axes):
            raise ParameterError(
                f"decoupler: expected an (m, p) matrix with one row per axis ({len(axes)}), "
                f"got shape {m_.shape}"
            )
        bad = first_nonfinite(m_)
        if bad is not None:  # a model file holds finite numbers only
            i, j = np.unravel_index(bad, m_.shape)
            raise ParameterError(
                f"decoupler: expected finite numbers, element [{i}, {j}] is {m_[i, j]}"
            )
        self.decoupler = frozen(np.array(m_, dtype=float))
        self.axes = tuple(axes)
        u = as_units(units)
        self._meta = None if u is None else dict(u)
        self._lock = threading.Lock()
        self._c = _core.Controller.from_model(json.dumps(self.to_dict(), allow_nan=False).encode())

    @property
    def units(self) -> dict[str, str] | None:
        """The units of the commands (``input_units``) and of the references and
        measurements (``output_units``), or None."""
        m = self._meta or {}
        return {k: m[k] for k in UNIT_KEYS if k in m} or None

    def params(self) -> dict[str, Any]:
        return {"decoupler": self.decoupler, "axes": list(self.axes)}

    @classmethod
    def _from_params(cls, params: dict[str, Any]):
        p = dict(params)
        axes = [Controller.from_dict(a) for a in p.pop("axes")]
        return cls(p.pop("decoupler"), axes, **p)

    @property
    def inputs(self) -> int:
        """The number of outputs ``p`` of the stage (the length of a reference and
        of a measurement)."""
        return self._c.inputs

    @property
    def outputs(self) -> int:
        """The number of axes ``m`` (the length of a command)."""
        return self._c.outputs

    @property
    def dt(self) -> float:
        """The sample time in seconds (every axis's)."""
        return self.axes[0].dt

    def step(self, reference, measurement, reference_ahead=None) -> np.ndarray:
        """Advance one sample and return the commands.

        Parameters
        ----------
        reference : array_like
            Where the stage should be at this sample: ``p`` values (output units).
        measurement : array_like
            The measured position at this sample: ``p`` values (output units).
        reference_ahead : array_like, optional
            The reference some samples later (``p`` values), when known: each
            axis's compensator acts on its row of ``M r_ahead`` (on its row of
            ``M r`` when None). One vector serves axes that share a delay;
            :meth:`run` previews each axis by its own.

        Returns
        -------
        numpy.ndarray
            The ``m`` commands (command units), each within its axis's limits.

        Raises
        ------
        ParameterError
            A vector of the wrong length or not finite, ``M r`` or ``M y``
            overflowing (naming ``decoupler``), or a sample an axis refuses (named
            as :meth:`Controller.step` names it); every axis's state is unchanged.
        """
        p = self.inputs
        r = _vector("reference", reference, p)
        y = _vector("measurement", measurement, p)
        a = None if reference_ahead is None else _vector("reference_ahead", reference_ahead, p)
        with self._lock:
            return self._c.step_vec(r, y, a)

    def run(self, reference, measurement) -> np.ndarray:
        """Advance over a block, continuing from the current state, each axis
        previewed by its own delay: axis ``j``'s compensator acts on its row of
        ``M reference[k + delay_j]`` (the last sample held at the block's end).

        Parameters
        ----------
        reference : array_like
            ``(n, p)``: one row per sample, output units.
        measurement : array_like
            ``(n, p)``, as ``reference``, output units.

        Returns
        -------
        numpy.ndarray
            ``(n, m)`` commands (command units).

        Raises
        ------
        ParameterError
            Arrays of the wrong shape or not finite, or a sample refused as by
            :meth:`step` (the whole block is then undone: the state is unchanged).
        """
        p = self.inputs
        r = _rows("reference", reference, p)
        y = _rows("measurement", measurement, p)
        if y.shape != r.shape:
            raise ParameterError(
                f"measurement: expected shape {r.shape} (as reference), got {y.shape}"
            )
        with self._lock:
            u = self._c.run(r.reshape(-1), y.reshape(-1))
        return u.reshape(r.shape[0], self.outputs)

    def reset(self) -> None:
        """Return every axis to rest (:meth:`Controller.reset`)."""
        with self._lock:
            self._c.reset()

    @property
    def state(self) -> np.ndarray:
        """A copy of the state vector, each axis's :attr:`Controller.state` with
        axis 0 first (the C ABI's layout). Assigning a vector recorded from a controller
        with the same parameters restores it (checked whole first); one that does
        not fit raises :class:`~hystcomp.StateError`."""
        with self._lock:
            return self._c.state

    @state.setter
    def state(self, value) -> None:
        v = np.ascontiguousarray(to_float_array("state", value, "a 1-D state vector", ndim=1))
        with self._lock:
            self._c.state = v

    @classmethod
    def _corpus_examples(cls) -> dict[str, MimoController]:
        from ..models import PrandtlIshlinskii  # deferred: only the corpus needs it

        dt = 1e-4
        H = PrandtlIshlinskii([0.0, 0.2, 0.5], [0.6, 0.2, 0.1], offset=0.1)
        axes = [
            Controller(PID(0.02, 0.01, 0.0, dt), None, H.inverse(), dt=dt, delay=2),
            Controller(PID(0.03, 0.01, 0.0, dt), dt=dt, delay=1, u_min=-1.0, u_max=6.0),
        ]
        return {
            "mimo_controller": cls([[1.0, -0.1], [0.05, 0.9]], axes),
            "mimo_controller_3x2": cls(
                [[1.0, -0.1, 0.2], [0.05, 0.9, -0.3]],
                axes,
                units={"input_units": "V", "output_units": "um"},
            ),
        }
