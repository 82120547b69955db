"""Multi-input multi-output models, run in the Rust core (crates/hystcomp/src/mimo/):
a discrete state space with per-input delays, the Hammerstein model (one SISO
operator per input, then a state space) and the linear fractional representation
(SISO operators inside the state space's loop). Equations: docs/mimo.md.
"""

from __future__ import annotations

import json
from typing import Any

import numpy as np

from .. import _core
from .._errors import ParameterError
from .._validate import as_columns, as_dt, first_nonfinite, frozen, to_float_array
from ..io import Model, register
from ._operators import Operator, Play, PrandtlIshlinskii

MAX_CHANNELS: int = _core.MAX_CHANNELS
"""Most inputs, outputs or nonlinearities of a model (the core's limit)."""
MAX_STATES: int = _core.MAX_STATES
"""Most states of a linear part (the core's limit)."""
MAX_INPUT_DELAY: int = _core.MAX_INPUT_DELAY
"""Longest delay of one input, in samples (the core's limit)."""


def _matrix(name: str, x) -> np.ndarray:
    """``x`` as a 2-D float64 array of finite numbers (a scalar is ``1 x 1``; an
    empty list is ``0 x 0``, for a part without states). Its shape is the core's
    to check."""
    a = to_float_array(name, x, "a 2-D array (a matrix: a list of rows)")
    if a.ndim == 0:
        a = a.reshape(1, 1)
    elif a.ndim == 1 and a.size == 0:
        a = a.reshape(0, 0)
    if a.ndim != 2:
        raise ParameterError(
            f"{name}: expected a 2-D array (a matrix: a list of rows), got shape {a.shape}"
        )
    bad = first_nonfinite(a)
    if bad is not None:
        i, j = np.unravel_index(bad, a.shape)
        raise ParameterError(f"{name}: expected finite numbers, element [{i}, {j}] is {a[i, j]}")
    return frozen(a)


def _offset(name: str, x) -> np.ndarray | None:
    """An operating point's offset as a 1-D float64 array of finite numbers (None:
    zeros). Its length is the core's to check."""
    if x is None:
        return None
    a = to_float_array(name, x, "a 1-D array of numbers (one per channel)", ndim=1)
    bad = first_nonfinite(a)
    if bad is not None:
        raise ParameterError(f"{name}: expected finite numbers, element [{bad}] is {a[bad]}")
    return frozen(a)


def _delays(delays, m: int) -> tuple[int, ...] | None:
    """The input delays as whole numbers of samples (None: no delays)."""
    if delays is None:
        return None
    d = np.asarray(delays)
    if d.ndim != 1 or d.size != m:
        raise ParameterError(
            f"delays: expected one delay (in samples) per input ({m}), got shape {d.shape}"
        )
    if d.size and (
        d.dtype.kind not in "iuf" or not np.all(np.isfinite(d)) or np.any(d != np.round(d))
    ):
        raise ParameterError(f"delays: expected whole numbers of samples, got {d.tolist()}")
    if np.any(d < 0) or np.any(d > MAX_INPUT_DELAY):
        raise ParameterError(
            f"delays: expected whole numbers of samples from 0 to {MAX_INPUT_DELAY}, "
            f"got {d.tolist()}"
        )
    return tuple(int(v) for v in d)


class MimoModel(Model):
    """Common interface of the multi-input multi-output models: ``m`` inputs and
    ``p`` outputs a sample, a sample time ``dt``, run in the core.

    ``simulate(u)`` takes an ``(n, m)`` array (or ``(n,)`` when ``m = 1``) and
    returns ``(n, p)``, from rest or from a recorded ``state``; ``stepper()``
    gives a :class:`MimoStepper` for loops. Models are saved and loaded as model
    files like every :class:`~hystcomp.Model`.

    Every kind runs about an operating point: with ``input_offset`` (``m``
    values) and ``output_offset`` (``p`` values) its output is ``y = F(u -
    input_offset) + output_offset``, ``F`` the model without them (None: zeros).
    """

    _core: Any
    input_offset: np.ndarray | None = None
    """The operating point's input (``m`` values), or None for zeros."""
    output_offset: np.ndarray | None = None
    """The operating point's output (``p`` values), or None for zeros."""

    def _set_offsets(self, input_offset, output_offset) -> None:
        self.input_offset = _offset("input_offset", input_offset)
        self.output_offset = _offset("output_offset", output_offset)

    def _offset_params(self) -> dict[str, Any]:
        """The offsets given, as :meth:`params` lists them."""
        pairs = (("input_offset", self.input_offset), ("output_offset", self.output_offset))
        return {name: v for name, v in pairs if v is not None}

    def with_offsets(self, input_offset=None, output_offset=None) -> MimoModel:
        """A copy about another operating point: ``y = F(u - input_offset) +
        output_offset``, ``F`` this model without its offsets (the ``meta`` block
        is kept).

        Parameters
        ----------
        input_offset : array_like, optional
            ``m`` values (None: zeros).
        output_offset : array_like, optional
            ``p`` values (None: zeros).

        Returns
        -------
        MimoModel
            A model of the same class.

        Raises
        ------
        ParameterError
            An offset of the wrong length or not finite (the message names it).
        """
        params = self.to_dict()["params"]
        params.update(input_offset=input_offset, output_offset=output_offset)
        out = type(self)._from_params(params)
        out._meta = self.meta
        return out

    def _build_core(self):
        """The core model of this one's file (the core checks every value)."""
        text = json.dumps(self.to_dict(), allow_nan=False)
        return _core.MimoOperator.from_model(text.encode())

    @property
    def inputs(self) -> int:
        """The number of inputs ``m``."""
        return self._core.inputs

    @property
    def outputs(self) -> int:
        """The number of outputs ``p``."""
        return self._core.outputs

    @property
    def dt(self) -> float:
        """The sample time in seconds."""
        return self._core.dt

    @property
    def state_len(self) -> int:
        """The number of values in the state vector."""
        return self._core.state_len

    def initial_state(self) -> np.ndarray:
        """The state at rest.

        Returns
        -------
        numpy.ndarray
            What :meth:`simulate` starts from without ``state`` (1-D, ``state_len``
            values).
        """
        return self._core.initial_state()

    def _input(self, u) -> np.ndarray:
        m = self.inputs
        a = to_float_array("u", u, f"an (n, {m}) array of inputs")
        want = f"(n, {m})" + (" or (n,)" if m == 1 else "")
        return as_columns("u", a, m, f"an {want} array (one column per input)", "input")

    def simulate(self, u, state=None) -> np.ndarray:
        """The outputs for the inputs ``u``, from rest or from ``state``.

        Parameters
        ----------
        u : array_like
            ``(n, m)``: one row per sample, one column per input (``(n,)`` when
            the model has one input).
        state : array_like, optional
            A state vector recorded from this model (:attr:`MimoStepper.state`);
            the state at rest when None. It is not changed.

        Returns
        -------
        numpy.ndarray
            ``(n, p)``: one row per sample, one column per output.

        Raises
        ------
        ParameterError
            ``u`` of the wrong shape or not finite, or an output that is not
            finite (outside what a block takes, or overflowing).
        StateError
            A ``state`` that does not belong to this model.
        """
        a = self._input(u)
        s = None
        if state is not None:
            s = to_float_array("state", state, "a 1-D state vector", ndim=1)
        y, ok = self._core.simulate_finite(a, s)
        if not ok:
            raise ParameterError(
                "u: expected inputs whose outputs are finite (a block's input range, or an "
                "overflow)"
            )
        return y

    def stepper(self) -> MimoStepper:
        """A stateful runner at the state at rest, for loops and real time.

        Returns
        -------
        MimoStepper
        """
        return MimoStepper(self)


class MimoStepper:
    """Runs a :class:`MimoModel` sample by sample: :meth:`step` takes the input
    vector and returns the output vector; :meth:`simulate` continues from the
    current state; :attr:`state` reads and restores it.

    Parameters
    ----------
    model : MimoModel
        The model (its stepper() makes one).

    Raises
    ------
    ParameterError
        ``model`` is not a multi-input model.
    """

    def __init__(self, model: MimoModel):
        if not isinstance(model, MimoModel):
            raise ParameterError(
                f"model: expected a hystcomp multi-input model, got {type(model).__name__}"
            )
        self.model = model
        self._s = model._core.stepper()

    def step(self, u) -> np.ndarray:
        """One sample.

        Parameters
        ----------
        u : array_like
            The input vector (``m`` values; a number when ``m = 1``).

        Returns
        -------
        numpy.ndarray
            The output vector (``p`` values).

        Raises
        ------
        ParameterError
            A vector of the wrong length or not finite, or one whose output is not
            finite; the state is unchanged.
        """
        x = to_float_array("u", u, f"{self.model.inputs} input values").reshape(-1)
        return self._s.step(np.ascontiguousarray(x))

    def simulate(self, u) -> np.ndarray:
        """A block of samples, continuing from the current state.

        Parameters
        ----------
        u : array_like
            ``(n, m)`` inputs (``(n,)`` when ``m = 1``), as
            :meth:`MimoModel.simulate` takes them.

        Returns
        -------
        numpy.ndarray
            ``(n, p)`` outputs.

        Raises
        ------
        ParameterError
            ``u`` of the wrong shape or not finite, or an output that is not
            finite; the state is then unchanged.
        """
        y, ok = self._s.simulate_finite(self.model._input(u))
        if not ok:
            raise ParameterError(
                "u: expected inputs whose outputs are finite; the state is unchanged"
            )
        return y

    def reset(self) -> None:
        """Back to the state at rest."""
        self._s.reset()

    def copy(self) -> MimoStepper:
        """An independent copy.

        Returns
        -------
        MimoStepper
            The same model, a copy of the state.
        """
        c = MimoStepper.__new__(MimoStepper)
        c.model = self.model
        c._s = self._s.copy()
        return c

    @property
    def state(self) -> np.ndarray:
        """A copy of the state vector (the layout is the core's; docs/mimo.md)."""
        return self._s.state

    @state.setter
    def state(self, value) -> None:
        self._s.state = to_float_array("state", value, "a 1-D state vector", ndim=1)


@register
class StateSpace(MimoModel):
    """A discrete state space with ``m`` inputs, ``p`` outputs and per-input
    delays: ``x[k+1] = A x[k] + B u_d[k]``, ``y[k] = C x[k] + D u_d[k]``, where
    ``u_d,i[k] = u_i[k - delays[i]]``; the state and the delay lines are zero at
    rest.

    Parameters
    ----------
    a, b, c, d : array_like
        ``A`` (``n x n``), ``B`` (``n x m``), ``C`` (``p x n``), ``D`` (``p x m``);
        ``n`` may be 0 (a static gain with delays: ``a=[]``, ``b=[]``, ``c`` of
        ``p`` empty rows).
    dt : float
        Sample time in seconds.
    delays : list of int, optional
        Each input's delay in samples (0 to ``MAX_INPUT_DELAY``); none when None.
    input_offset, output_offset : array_like, optional
        The operating point (``m`` and ``p`` values; None: zeros): the output is
        ``y = F(u - input_offset) + output_offset`` (:class:`MimoModel`).

    Raises
    ------
    ParameterError
        A matrix of the wrong shape or with a non-finite entry (the message names
        it), a bad sample time, bad delays, or a bad offset (named).
    """

    kind = "StateSpace"

    def __init__(self, a, b, c, d, dt, delays=None, input_offset=None, output_offset=None):
        self.d = _matrix("d", d)
        self.a = _matrix("a", a)
        n, (p, m) = self.a.shape[0], self.d.shape
        self.b = _matrix("b", b)
        self.c = _matrix("c", c)
        if self.b.size == 0 and n == 0:
            self.b = self.b.reshape(0, m)
        if self.c.size == 0 and n == 0 and self.c.shape[0] in (0, p):
            self.c = self.c.reshape(p, 0)
        self._dt = as_dt("dt", dt)
        self.delays = _delays(delays, m)
        self._set_offsets(input_offset, output_offset)
        self._core = self._build_core()  # the core checks the shapes and the offsets' lengths

    @property
    def order(self) -> int:
        """The number of states ``n``."""
        return self.a.shape[0]

    def params(self) -> dict[str, Any]:
        out: dict[str, Any] = {"a": self.a, "b": self.b, "c": self.c, "d": self.d, "dt": self._dt}
        if self.delays is not None:
            out["delays"] = list(self.delays)
        out.update(self._offset_params())
        return out

    @classmethod
    def _corpus_examples(cls) -> dict[str, StateSpace]:
        coupled = cls(
            [[0.9, 0.1], [-0.1, 0.8]], [[1, 0], [0.2, 1]], np.eye(2), np.zeros((2, 2)), 1e-4
        )
        delayed = cls([[0.5]], [[1.0, 0.5]], [[1.0]], [[0.0, 0.1]], 1e-4, delays=[2, 0])
        moved = coupled.with_offsets([1.5, -0.5], [20.0, 3.0])
        return {"state_space": coupled, "state_space_delays": delayed, "state_space_offsets": moved}

    @classmethod
    def from_scipy(cls, sys, delays=None) -> StateSpace:
        """The state space of a discrete ``scipy.signal`` system (``StateSpace``,
        ``TransferFunction`` or ``ZerosPolesGain`` with a numeric ``dt``).

        Parameters
        ----------
        sys : scipy.signal.dlti
            A discrete linear system.
        delays : list of int, optional
            Input delays in samples to add (scipy's systems have none).

        Returns
        -------
        StateSpace

        Raises
        ------
        ParameterError
            Not a scipy system, or a continuous one.
        """
        from scipy import signal  # deferred: scipy is loaded only for its systems

        if not isinstance(sys, signal.lti | signal.dlti):
            raise ParameterError(f"sys: expected a scipy.signal system, got {type(sys).__name__}")
        ss = sys.to_ss()
        how = "discretise a continuous one first, e.g. sys.to_discrete(dt)"
        return cls._discrete(ss, getattr(sys, "dt", None), delays, how)

    def to_scipy(self):
        """The ``scipy.signal.StateSpace`` of this system at its ``dt``. The input
        delays, which scipy's systems lack, become states: input ``i`` with delay
        ``d_i`` gets a chain of ``d_i`` unit delays in front of ``B`` and ``D``.

        Returns
        -------
        scipy.signal.StateSpace
        """
        from scipy import signal  # deferred: scipy is loaded only for its systems

        a, b, c, d = self._delay_free()
        return signal.StateSpace(a, b, c, d, dt=self.dt)

    @classmethod
    def from_control(cls, sys, delays=None) -> StateSpace:
        """From a discrete python-control ``StateSpace`` or ``TransferFunction``
        (MIMO allowed, with a numeric ``dt > 0``).

        Parameters
        ----------
        sys : control.StateSpace or control.TransferFunction
            The discrete system (a transfer function is realised by
            ``control.ss``).
        delays : list of int, optional
            Input delays in samples to add.

        Returns
        -------
        StateSpace

        Raises
        ------
        ParameterError
            Not a python-control system, or not a discrete one.
        """
        import control  # deferred: python-control is optional

        if not isinstance(sys, control.TransferFunction | control.StateSpace):
            raise ParameterError(
                f"sys: expected a python-control StateSpace or TransferFunction, "
                f"got {type(sys).__name__}"
            )
        how = "control.sample_system discretises a continuous one"
        return cls._discrete(control.ss(sys), sys.dt, delays, how)

    @classmethod
    def _discrete(cls, ss, dt, delays, how: str) -> StateSpace:
        """The state space of another package's realisation ``ss`` (with ``A``,
        ``B``, ``C``, ``D``) at its sample time ``dt``, refused unless discrete
        (``how`` says how to make it so)."""
        if dt is None or isinstance(dt, bool) or dt == 0:
            raise ParameterError(
                f"sys: expected a discrete system with a numeric sample time dt ({how})"
            )
        return cls(ss.A, ss.B, ss.C, ss.D, dt, delays=delays)

    def to_control(self):
        """A python-control ``StateSpace`` at this ``dt``, the input delays as
        states (as :meth:`to_scipy`).

        Returns
        -------
        control.StateSpace
            The same system (needs python-control).
        """
        import control  # deferred: python-control is optional

        return control.ss(*self._delay_free(), self.dt)

    def _delay_free(self) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
        """``(A, B, C, D)`` of this system with its delay lines as states."""
        n, (p, m) = self.order, self.d.shape
        delays = self.delays or (0,) * m
        total = sum(delays)
        N = n + total
        A = np.zeros((N, N))
        B = np.zeros((N, m))
        C = np.zeros((p, N))
        D = np.zeros((p, m))
        A[:n, :n] = self.a
        C[:, :n] = self.c
        at = n
        for i, di in enumerate(delays):
            if di == 0:
                B[:n, i] = self.b[:, i]
                D[:, i] = self.d[:, i]
                continue
            # the line's states: the input i, 1, ..., di samples ago; the oldest feeds
            # the system as its delayed input
            B[at, i] = 1.0
            for k in range(1, di):
                A[at + k, at + k - 1] = 1.0
            oldest = at + di - 1
            A[:n, oldest] = self.b[:, i]
            C[:, oldest] = self.d[:, i]
            at += di
        return A, B, C, D


def _offsets_of(params: dict[str, Any]) -> dict[str, Any]:
    """The offsets among a file's ``params`` (those absent are None: zeros)."""
    return {name: params.get(name) for name in ("input_offset", "output_offset")}


def _operators(name: str, blocks) -> tuple[Operator, ...]:
    if isinstance(blocks, Operator) or not isinstance(blocks, list | tuple):
        raise ParameterError(f"{name}: expected a list of hystcomp operators (one per channel)")
    for i, b in enumerate(blocks):
        if not isinstance(b, Operator):
            raise ParameterError(
                f"{name}[{i}]: expected a hystcomp operator (a SISO model), got {type(b).__name__}"
            )
    return tuple(blocks)


def _linear(linear) -> StateSpace:
    if isinstance(linear, StateSpace):
        return linear
    from scipy import signal  # deferred: scipy is loaded only for its systems

    if isinstance(linear, signal.dlti):
        return StateSpace.from_scipy(linear)
    if type(linear).__module__.startswith("control."):
        return StateSpace.from_control(linear)
    raise ParameterError(
        f"linear: expected a hystcomp.models.StateSpace (or a discrete scipy.signal or "
        f"python-control system), got {type(linear).__name__}"
    )


@register
class Hammerstein(MimoModel):
    """One SISO operator per input (the actuators' hysteresis: any operator, of
    possibly different kinds) followed by a multi-input state space (the coupled
    dynamics): ``v_i = N_i[u_i]``, ``y = G[v]``.

    Parameters
    ----------
    actuators : list of Operator
        One operator per input of ``linear``.
    linear : StateSpace or scipy.signal.dlti or control.StateSpace
        The linear part (its delays act on the actuators' outputs; without
        offsets of its own).
    input_offset, output_offset : array_like, optional
        The operating point (``m`` and ``p`` values; None: zeros): ``u -
        input_offset`` enters the actuators, ``output_offset`` is added to the
        output (:class:`MimoModel`).

    Raises
    ------
    ParameterError
        Not one operator per input, an actuator that is not an operator, a
        timed actuator (creep, biquad) at another sample time, a bad offset
        (named), or a linear part with offsets.
    """

    kind = "Hammerstein"

    def __init__(self, actuators, linear, input_offset=None, output_offset=None):
        self.actuators = _operators("actuators", actuators)
        self.linear = _linear(linear)
        self._set_offsets(input_offset, output_offset)
        self._core = self._build_core()

    def params(self) -> dict[str, Any]:
        out = {"actuators": list(self.actuators), "linear": self.linear}
        out.update(self._offset_params())
        return out

    @classmethod
    def _corpus_examples(cls) -> dict[str, Hammerstein]:
        linear = StateSpace._corpus_examples()["state_space_delays"]
        pi = PrandtlIshlinskii([0.0, 0.2], [0.5, 0.3])
        h = cls([pi, Play(0.1)], linear)
        return {"hammerstein": h, "hammerstein_offsets": h.with_offsets([2.0, 0.5], [10.0])}

    @classmethod
    def _from_params(cls, params: dict[str, Any]):
        actuators = [Model.from_dict(a) for a in params["actuators"]]
        return cls(actuators, StateSpace.from_dict(params["linear"]), **_offsets_of(params))


@register
class LFR(MimoModel):
    """A linear fractional representation: a state space with SISO operators
    inside its loop, ``x[k+1] = A x + B_u u_d + B_w w``, ``y = C_y x + D_yu u_d +
    D_yw w``, ``z = C_z x + D_zu u_d``, ``w_j = N_j[z_j]``. ``z`` does not depend
    on ``w`` (``D_zw = 0``), so there is no algebraic loop; a nonlinearity inside
    the loop (an amplitude-dependent stiffness) can move a resonance with
    amplitude, which one at the inputs cannot.

    Parameters
    ----------
    linear : StateSpace or scipy.signal.dlti or control.StateSpace
        ``(A, B_u, C_y, D_yu)``, its sample time and input delays.
    b_w, d_yw, c_z, d_zu : array_like
        ``B_w`` (``n x q``), ``D_yw`` (``p x q``), ``C_z`` (``q x n``), ``D_zu``
        (``q x m``) for ``q`` nonlinearities.
    nonlinearities : list of Operator
        ``N_1 ... N_q``, static or hysteretic operators.
    input_offset, output_offset : array_like, optional
        The operating point (``m`` and ``p`` values; None: zeros): ``u_d`` above
        is that of ``u - input_offset``, ``output_offset`` is added to ``y``
        (:class:`MimoModel`); ``linear`` has none of its own.

    Raises
    ------
    ParameterError
        A loop matrix of the wrong shape (named), a nonlinearity that is not an
        operator, a bad offset (named), or a linear part with offsets.
    """

    kind = "LFR"
    _MATRICES = ("b_w", "d_yw", "c_z", "d_zu")

    def __init__(
        self, linear, b_w, d_yw, c_z, d_zu, nonlinearities, input_offset=None, output_offset=None
    ):
        self.linear = _linear(linear)
        self.nonlinearities = _operators("nonlinearities", nonlinearities)
        n, q = self.linear.order, len(self.nonlinearities)
        shapes = {"b_w": (n, q), "d_yw": (self.linear.outputs, q), "c_z": (q, n)}
        for name, value in zip(self._MATRICES, (b_w, d_yw, c_z, d_zu), strict=True):
            a = _matrix(name, value)
            if a.size == 0 and name in shapes and 0 in shapes[name]:
                a = a.reshape(shapes[name])
            setattr(self, name, a)
        self._set_offsets(input_offset, output_offset)
        self._core = self._build_core()

    def params(self) -> dict[str, Any]:
        out: dict[str, Any] = {"linear": self.linear}
        out.update({name: getattr(self, name) for name in self._MATRICES})
        out["nonlinearities"] = list(self.nonlinearities)
        out.update(self._offset_params())
        return out

    @classmethod
    def _corpus_examples(cls) -> dict[str, LFR]:
        linear = StateSpace._corpus_examples()["state_space"]
        loop = ([[0.1], [0.0]], [[0.2], [0.0]], [[1.0, 0.0]], [[0.0, 0.0]])
        lfr = cls(linear, *loop, [Play(0.05)])
        return {"lfr": lfr, "lfr_offsets": lfr.with_offsets(output_offset=[-1.0, 4.5])}

    @classmethod
    def _from_params(cls, params: dict[str, Any]):
        nl = [Model.from_dict(b) for b in params["nonlinearities"]]
        mats = [params[name] for name in cls._MATRICES]
        return cls(StateSpace.from_dict(params["linear"]), *mats, nl, **_offsets_of(params))
