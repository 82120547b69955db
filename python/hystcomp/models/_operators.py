"""Rate-independent hysteresis operators: play, Prandtl-Ishlinskii, inverse-play.

Every per-sample computation runs in the Rust core (``hystcomp._core``); these
classes validate parameters, convert arrays once and carry the model-file and
python-control conventions.
"""

from __future__ import annotations

import json
from typing import Any

import numpy as np

from .. import _core
from .._errors import NoInverseError, ParameterError
from .._validate import as_1d, as_float, as_int, to_float_array
from ..io._model import Model, register


class Stepper:
    """A stateful runner of an operator, for loops and real time.

    ``step(x)`` advances one sample; ``simulate(u)`` a block, continuing from the
    current state; ``reset()`` returns to the operator's initial state;
    ``state`` is a copy of the state vector, and assigning one restores it
    (checked against the operator).
    """

    __slots__ = ("_s", "operator")

    def __init__(self, operator: RateIndependentOperator):
        self.operator = operator
        self._s = operator._core.stepper()

    def step(self, x: float) -> float:
        """Advance one sample and return the output."""
        return self._s.step(as_float("x", x))

    def simulate(self, u) -> np.ndarray:
        """Advance over ``u`` from the current state; returns the outputs."""
        return self._s.simulate(as_1d("u", u))

    def reset(self) -> None:
        """Return to the operator's initial state."""
        self._s.reset()

    @property
    def state(self) -> np.ndarray:
        """A copy of the state vector (JSON-ready with ``.tolist()``)."""
        return self._s.state

    @state.setter
    def state(self, value) -> None:
        self._s.state = as_1d("state", value, allow_empty=True)


class RateIndependentOperator(Model):
    """Common interface of every hysteresis operator ``H``.

    ``simulate(u)`` starts from the operator's initial state and does not change
    ``H``; ``stepper()`` gives a :class:`Stepper`; ``inverse()`` an operator that
    inverts ``H``; ``describing_function(A)`` the first-harmonic gain that
    python-control's describing-function tools use.
    """

    _core: Any
    exact_inverse: bool = True

    def simulate(self, u) -> np.ndarray:
        """Output for the input sequence ``u`` (1-D), from the initial state."""
        return self._core.simulate(as_1d("u", u))

    def _build_core(self):
        """The core operator of this model, built from its own model file by the
        core's reader, which checks every value: the one constructor a new kind
        needs (no binding code per kind)."""
        return _core.Operator.from_model(json.dumps(self.to_dict(), allow_nan=False).encode())

    def stepper(self) -> Stepper:
        """A stateful stepper at the initial state."""
        return Stepper(self)

    def inverse(self) -> RateIndependentOperator:
        """An operator that inverts this one."""
        raise NotImplementedError

    def describing_function(self, A, num_points: int = 512):
        """Describing function ``N(A)``: first harmonic of the steady response to
        ``A sin(theta)``, divided by ``A`` (python-control's convention, so that
        ``control.describing_function(H, A)`` uses this method).

        The operator is driven from its initial state through one warm-up
        period; the next period is projected onto sin and cos. Works for scalars
        and arrays of amplitudes ``A > 0``.
        """
        num_points = as_int("num_points", num_points, minimum=16, maximum=1 << 20)
        amps = np.atleast_1d(to_float_array("A", A, "amplitudes"))
        if not np.isfinite(amps).all() or (amps <= 0).any() or (amps > 1e150).any():
            raise ParameterError("A: expected finite amplitudes > 0 (and <= 1e150)")
        theta = np.linspace(0.0, 2 * np.pi, num_points, endpoint=False)
        s, c = np.sin(theta), np.cos(theta)
        out = np.empty(amps.size, dtype=complex)
        with np.errstate(over="ignore", invalid="ignore"):
            for i, a in enumerate(amps.ravel()):
                y = self.simulate(a * np.concatenate([s, s]))[num_points:]
                out[i] = (y @ s + 1j * (y @ c)) * (2.0 / num_points) / a
        if not np.isfinite(out).all():
            raise ParameterError("A: the response to this amplitude overflows")
        return out[0] if np.ndim(A) == 0 else out.reshape(np.shape(A))


@register
class Play(RateIndependentOperator):
    """The play (backlash) operator of Shan & Leang eq. (8)-(9):
    ``y_k = max(u_k - r, min(u_k + r, y_{k-1}))`` with ``y_{-1} = initial``.

    python-control's ``friction_backlash_nonlinearity(2 r)`` is the same operator.
    """

    kind = "Play"

    def __init__(self, r: float, initial: float = 0.0):
        self.r = as_float("r", r)
        self.initial = as_float("initial", initial)
        self._core = _core.Operator.play(self.r, self.initial)

    def params(self) -> dict[str, Any]:
        return {"r": self.r, "initial": self.initial}

    def inverse(self):
        raise NoInverseError(
            "Play.inverse: the play operator has no inverse (its output is constant "
            "while the input moves inside the dead band of width 2 r)"
        )


MAX_PLAYS: int = _core.MAX_PLAYS
"""Most plays a P-I or inverse-play operator may have (the core's limit)."""


def _pi_arrays(thresholds, weights, initial):
    """Convert the arrays of a P-I operator; the core checks them (thresholds
    >= 0 and strictly increasing, one weight and one initial output per play, at
    most :data:`MAX_PLAYS` plays)."""
    thr = as_1d("thresholds", thresholds)
    w = as_1d("weights", weights)
    init = np.zeros_like(thr) if initial is None else as_1d("initial", initial)
    return thr, w, init


def _exponential(n, rho, lam, delta):
    """Thresholds and weights of Shan & Leang's exponential density, from the
    core (which checks n, rho > 0 and that exp(-delta r) stays finite)."""
    n = as_int("n", n, minimum=0)
    rho, lam, delta = as_float("rho", rho), as_float("lam", lam), as_float("delta", delta)
    return _core.exponential_density(n, rho, lam, delta)


@register
class PrandtlIshlinskii(RateIndependentOperator):
    """The Prandtl-Ishlinskii operator (Shan & Leang eq. (10), discrete form)

    ``v = offset + k f + sum_j weights[j] * P_{thresholds[j]}[f]``, ``f = g0 u + g1``,

    each play starting at ``initial[j]`` (zero by default, as in eq. (8)).
    ``offset`` is an output offset (zero in the paper; the exact inverse of an
    operator with ``g1 != 0`` needs one).
    """

    kind = "PrandtlIshlinskii"

    def __init__(
        self,
        thresholds,
        weights,
        k: float = 1.0,
        g0: float = 1.0,
        g1: float = 0.0,
        offset: float = 0.0,
        initial=None,
    ):
        self.thresholds, self.weights, self.initial = _pi_arrays(thresholds, weights, initial)
        self.k = as_float("k", k)
        self.g0 = as_float("g0", g0)
        self.g1 = as_float("g1", g1)
        self.offset = as_float("offset", offset)
        for a in (self.thresholds, self.weights, self.initial):
            a.flags.writeable = False
        self._core = _core.Operator.prandtl_ishlinskii(
            self.thresholds, self.weights, self.k, self.g0, self.g1, self.offset, self.initial
        )

    @classmethod
    def exponential(
        cls,
        n: int,
        rho: float,
        lam: float,
        delta: float,
        k: float = 1.0,
        g0: float = 1.0,
        g1: float = 0.0,
        offset: float = 0.0,
    ) -> PrandtlIshlinskii:
        """Shan & Leang's form: ``r_j = rho j`` (j = 1..n), ``w_j = lam exp(-delta r_j) rho``.

        The factor ``rho`` is the quadrature step of the integral in eq. (10).
        """
        r, w = _exponential(n, rho, lam, delta)
        return cls(r, w, k=k, g0=g0, g1=g1, offset=offset)

    @property
    def n(self) -> int:
        """Number of plays."""
        return int(self.thresholds.size)

    def params(self) -> dict[str, Any]:
        p = {
            "thresholds": self.thresholds,
            "weights": self.weights,
            "k": self.k,
            "g0": self.g0,
            "g1": self.g1,
            "offset": self.offset,
        }
        if self.initial.any():
            p["initial"] = self.initial
        return p

    def slopes(self) -> np.ndarray:
        """Slopes of the initial loading curve in ``f``: ``k``, then ``k + w_0 + ... + w_i``."""
        return self.k + np.concatenate([[0.0], np.cumsum(self.weights)])

    def inverse(self) -> PrandtlIshlinskii:
        """The exact analytic inverse, itself a P-I operator (docs/models.md).

        Exists when the initial loading curve is strictly increasing (``k > 0``
        and every partial sum ``k + w_0 + ... + w_i > 0``) and the plays start
        at zero; :class:`~hystcomp.NoInverseError` says which condition fails.
        """
        return PrandtlIshlinskii(*self._core.pi_inverse_parameters())


@register
class InversePlay(RateIndependentOperator):
    """The inverse-play model of Shan & Leang eq. (11)-(12):

    ``u = k h + sum_j weights[j] * Pinv_{thresholds[j]}[h]``, ``h = g0 v + g1``,
    with ``Pinv_r`` the play driven by ``-h`` (each starting at zero).

    Fit it directly to data (``hystcomp.identify.fit_inverse_play``); its
    ``inverse()`` is the exact inverse, a :class:`PrandtlIshlinskii`.
    """

    kind = "InversePlay"

    def __init__(self, thresholds, weights, k: float = 1.0, g0: float = 1.0, g1: float = 0.0):
        self.thresholds, self.weights, _ = _pi_arrays(thresholds, weights, None)
        self.k = as_float("k", k)
        self.g0 = as_float("g0", g0)
        self.g1 = as_float("g1", g1)
        for a in (self.thresholds, self.weights):
            a.flags.writeable = False
        self._core = _core.Operator.inverse_play(
            self.thresholds, self.weights, self.k, self.g0, self.g1
        )

    @classmethod
    def exponential(
        cls,
        n: int,
        rho: float,
        lam: float,
        delta: float,
        k: float = 1.0,
        g0: float = 1.0,
        g1: float = 0.0,
    ) -> InversePlay:
        """Shan & Leang section IV-C's form, thresholds and weights as in
        :meth:`PrandtlIshlinskii.exponential`."""
        r, w = _exponential(n, rho, lam, delta)
        return cls(r, w, k=k, g0=g0, g1=g1)

    def params(self) -> dict[str, Any]:
        return {
            "thresholds": self.thresholds,
            "weights": self.weights,
            "k": self.k,
            "g0": self.g0,
            "g1": self.g1,
        }

    def as_prandtl_ishlinskii(self) -> PrandtlIshlinskii:
        """The same operator as a P-I operator (weights negated; the play is odd)."""
        return PrandtlIshlinskii(*self._core.pi_parameters())

    def inverse(self) -> PrandtlIshlinskii:
        """The exact inverse (a :class:`PrandtlIshlinskii`), when it exists."""
        return PrandtlIshlinskii(*self._core.pi_inverse_parameters())
