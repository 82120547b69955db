"""The operator base classes and the rate-independent hysteresis operators: play,
Prandtl-Ishlinskii, inverse-play.

Every per-sample computation runs in the Rust core (``hystcomp._core``); these
classes validate parameters, convert arrays once and carry the model-file and
python-control conventions.
"""

from __future__ import annotations

import json
import threading
from typing import Any

import numpy as np

from .. import _core
from .._copying import copy_core_stepper, deepcopy_core_stepper, locked_state
from .._errors import NoInverseError, ParameterError
from .._validate import as_1d, as_float, as_int, as_state, first_nonfinite, frozen, to_float_array
from ..io import Model, register


def _restore_stepper(cls, operator, state):
    """A stepper of ``cls`` over ``operator`` at ``state`` (what pickle calls)."""
    out = cls(operator)
    out.state = state
    return out


class Stepper:
    """A stateful runner of an operator, for loops and real time.

    ``step(x)`` advances one sample; ``simulate(u)`` a block, continuing from the
    current state; ``reset()`` returns to the operator's initial state;
    ``state`` is a copy of the state vector, and assigning one restores it
    (checked against the operator).

    ``copy.copy`` and ``copy.deepcopy`` give an independent stepper at the same
    state (the immutable operator is shared), which then runs exactly (bit for
    bit) as the original would; a pickled stepper is its operator and its
    state, and unpickles to the same. A stepper may be shared by threads: a
    lock makes each call run whole, one at a time (calls from several threads
    interleave in an order the threads decide).

    Parameters
    ----------
    operator : RateIndependentOperator
        The operator to run; the stepper starts at its initial state (usually
        made by ``operator.stepper()``).

    Attributes
    ----------
    operator : RateIndependentOperator
        The operator being run.
    """

    __slots__ = ("_lock", "_s", "operator")

    def __init__(self, operator: RateIndependentOperator):
        self.operator = operator
        self._s = operator._core.stepper()
        self._lock = threading.Lock()

    __copy__ = copy_core_stepper
    __deepcopy__ = deepcopy_core_stepper

    def __reduce__(self):
        return _restore_stepper, (type(self), self.operator, self.state)

    def step(self, x: float) -> float:
        """Advance one sample and return the output.

        Parameters
        ----------
        x : float
            The next input sample: command units for a model of the stage, output
            units for an inverse (which returns the command).

        Returns
        -------
        float
            The operator's output for it.
        """
        x = as_float("x", x)
        with self._lock:
            return self._s.step(x)

    def simulate(self, u) -> np.ndarray:
        """Advance over ``u`` from the current state; returns the outputs.

        Parameters
        ----------
        u : array_like
            The next input samples (1-D), in the operator's input units (see
            :meth:`step`).

        Returns
        -------
        numpy.ndarray
            One output per input sample.

        Raises
        ------
        ParameterError
            A sample that is not a finite number, or an output beyond the range
            of a double, named by its index; the stepper's state is then left
            as it was.
        """
        u = as_1d("u", u, finite=False)
        with self._lock:
            out, finite = self._s.simulate_finite(u)
        return _finite_run(u, out, finite)

    def reset(self) -> None:
        """Return to the operator's initial state."""
        with self._lock:
            self._s.reset()

    state = locked_state(
        "_s",
        """A copy of the state vector (JSON-ready with ``.tolist()``).

        Assigning a vector recorded from a stepper of the same operator restores
        that state; one that does not belong to the operator raises
        :class:`~hystcomp.StateError`.
        """,
        as_state,
    )


def _finite_run(u: np.ndarray, y: np.ndarray, finite: bool) -> np.ndarray:
    """``y``, the output of a core run on ``u`` that reported whether every
    input and output sample was finite; when not, the error naming the first
    sample that is not (the core's run leaves a stepper's state unchanged
    then)."""
    if not finite:
        as_1d("u", u)
        _finite_output(y)
    return y


def _finite_output(y: np.ndarray) -> np.ndarray:
    """``y``, unless a sample of it is not finite: a silent ``inf`` or NaN would
    be a wrong answer."""
    i = first_nonfinite(y)
    if i is not None:
        raise ParameterError(
            f"u: the output at sample {i} is not a finite number: the input there is "
            "outside what the model takes (the input range of a block), or the output "
            "overflows the range of a double (rescale the model or the input)"
        )
    return y


class Operator(Model):
    """Common interface of every operator ``H``, hysteresis or not.

    ``simulate(u)`` starts from the operator's initial state and does not change
    ``H``; ``stepper()`` gives a :class:`Stepper`; ``inverse()`` an operator that
    inverts ``H``. Every place that takes an operator (a :class:`~hystcomp.Series`
    block, the loop's feedforward, a :class:`~hystcomp.Controller`'s compensator)
    accepts any :class:`Operator`.

    Every operator is a :class:`~hystcomp.Model`: parameters in, saved and loaded
    as a model file, compared by value; the parameters are kept as attributes of
    the same names (arrays read-only). :class:`RateIndependentOperator` (the
    hysteresis operators) and :class:`RateDependentOperator` (blocks whose output
    depends on time, such as :class:`~hystcomp.Creep`) derive from it.

    Attributes
    ----------
    exact_inverse : bool
        Whether :meth:`inverse` is exact (analytic); ``False`` for the Preisach
        model's numerical inverse.
    rate_independent : bool
        Whether the output depends only on the input sequence (not on time).
    """

    _core: Any
    exact_inverse: bool = True
    rate_independent: bool = True

    def simulate(self, u) -> np.ndarray:
        """Output for the input sequence ``u`` (1-D), from the initial state.

        Parameters
        ----------
        u : array_like
            Input sequence (1-D): command units for a model of the stage, output
            units for an inverse.

        Returns
        -------
        numpy.ndarray
            One output per input sample (output units for a model, command units
            for an inverse).

        Raises
        ------
        ParameterError
            An input the operator refuses: outside ``[u_min, u_max]`` for a
            :class:`Preisach` model made with ``strict=True``; or an output beyond
            the range of a double (huge weights times a large input).
        """
        u = as_1d("u", u, finite=False)
        return _finite_run(u, *self._core.simulate_finite(u))

    def _build_core(self):
        """The core operator of this model, built from its own model file by the
        core's reader, which checks every value: the one constructor a new kind
        needs (no binding code per kind).

        Returns
        -------
        hystcomp._core.Operator
            The compiled operator.

        Raises
        ------
        ParameterError
            A parameter is invalid (the core names it).
        """
        return _core.Operator.from_model(json.dumps(self.to_dict(), allow_nan=False).encode())

    def stepper(self) -> Stepper:
        """A stateful stepper at the initial state.

        Returns
        -------
        Stepper
            A new stepper; it does not change the operator.
        """
        return Stepper(self)

    def inverse(self) -> Operator:
        """An operator that inverts this one.

        Returns
        -------
        Operator
            Maps the output units back to the command units.

        Raises
        ------
        NoInverseError
            The operator has no inverse (a :class:`Play`), or not with these
            parameters (the message says which condition fails).
        """
        raise NotImplementedError


class RateIndependentOperator(Operator):
    """A hysteresis operator: its output depends only on the input sequence, not
    on time (play, P-I, inverse-play, Preisach, Bouc-Wen, Duhem, dead zone and
    their inverses), so it also has a describing function:
    ``describing_function(A)`` the first-harmonic gain that python-control's
    describing-function tools use.

    A :class:`~hystcomp.Series` holding a linear block or creep shares this
    class but is not rate-independent: ``rate_independent`` is false for it,
    and it has no describing function.
    """

    def _describing_closed_form(self, amps: np.ndarray) -> np.ndarray | None:
        """``N(A)`` in closed form where the operator has one (play, P-I,
        inverse-play), else None (the numerical projection is used)."""
        return None

    def describing_function(self, A, num_points: int = 512):
        """Describing function ``N(A)``: first harmonic of the steady response to
        ``A sin(theta)``, divided by ``A`` (python-control's convention, so that
        ``control.describing_function(H, A)`` uses this method).

        The operator is driven from its initial state through one warm-up
        period; the next period is projected onto sin and cos. Works for scalars
        and arrays of amplitudes ``A > 0``.

        Parameters
        ----------
        A : float or array_like
            Amplitudes of the input sinusoid, ``0 < A <= 1e150``, in input units.
        num_points : int, optional
            Samples per period, 16 to 2^20.

        Returns
        -------
        complex or numpy.ndarray
            ``N(A)`` (output units per input unit): a complex number for a scalar
            ``A``, else a complex array of ``A``'s shape.

        Raises
        ------
        ParameterError
            An amplitude that is not finite and > 0, a response that
            overflows, or an operator that is not rate-independent.
        """
        if not self.rate_independent:
            raise ParameterError(
                f"{type(self).__name__}: not rate-independent (it holds a linear block), "
                "so it has no describing function"
            )
        num_points = as_int("num_points", num_points, minimum=16, maximum=1 << 20)
        amps = np.atleast_1d(to_float_array("A", A, "amplitudes"))
        if not np.isfinite(amps).all() or (amps <= 0).any() or (amps > 1e150).any():
            raise ParameterError("A: expected finite amplitudes > 0 (and <= 1e150)")
        closed = self._describing_closed_form(amps.ravel())
        if closed is not None:
            return closed[0] if np.ndim(A) == 0 else closed.reshape(np.shape(A))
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


class RateDependentOperator(Operator):
    """An operator whose output depends on time as well as on the input sequence
    (:class:`~hystcomp.Creep`): it runs at a sample time ``dt`` and shares the
    operators' interface (``simulate``, ``stepper``, ``inverse``, files), so it
    steps in a :class:`~hystcomp.Series`, in the loop and in a controller's
    compensator like any operator, but it has no describing function.

    Attributes
    ----------
    dt : float
        The sample time, seconds.
    """

    rate_independent = False
    dt: float

    def describing_function(self, A, num_points: int = 512):
        """Refused: a rate-dependent block's first-harmonic gain depends on the
        frequency, not only on the amplitude.

        Parameters
        ----------
        A : float or array_like
            Amplitudes of the input sinusoid (as for a rate-independent operator).
        num_points : int, optional
            Samples per period.

        Returns
        -------
        complex
            Never: the call raises.

        Raises
        ------
        ParameterError
            Always.
        """
        raise ParameterError(
            f"{type(self).__name__}: not rate-independent (its output depends on time), "
            "so it has no describing function"
        )


def _backlash_df(a: np.ndarray, b: float) -> np.ndarray:
    """Describing function of a play (backlash) of total width ``b = 2 r`` at
    amplitudes ``a > 0``: 0 for ``a <= b / 2`` (the output does not move), else
    ``(1 + f(1 - b/a)) / 2 - j (2 b/a - (b/a)^2) / pi`` with ``f(x) = 2/pi (asin x +
    x sqrt(1 - x^2))`` (the closed form python-control's
    ``friction_backlash_nonlinearity`` uses)."""
    out = np.zeros(a.shape, dtype=complex)
    moving = a > b / 2
    q = b / a[moving]
    x = 1.0 - q
    f = 2.0 / np.pi * (np.arcsin(x) + x * np.sqrt(np.maximum(1.0 - x * x, 0.0)))
    out[moving] = (1.0 + f) / 2.0 - 1j * (2.0 * q - q * q) / np.pi
    return out


def _pi_df(thresholds, weights, k: float, g0: float, amps: np.ndarray) -> np.ndarray:
    """Describing function of ``v = offset + k f + sum_j w_j P_{r_j}[f]``,
    ``f = g0 u + g1``: the offset and ``g1`` shift the plays' steady response, not
    its first harmonic, and each play contributes ``g0 w_j N_{2 r_j}(|g0| A)``."""
    a = abs(g0) * amps
    out = np.full(amps.shape, complex(k * g0))
    for r, w in zip(thresholds, weights, strict=True):
        if w != 0.0:
            out += g0 * w * _backlash_df(a, 2.0 * float(r))
    return out


@register
class Play(RateIndependentOperator):
    """The play (backlash) operator of Shan & Leang eq. (8)-(9):
    ``y_k = max(u_k - r, min(u_k + r, y_{k-1}))`` with ``y_{-1} = initial``.

    python-control's ``friction_backlash_nonlinearity(2 r)`` is the same operator.

    Parameters
    ----------
    r : float
        The threshold ``r >= 0`` (half the width of the dead band), in input units.
    initial : float, optional
        The output before the first sample, ``y_{-1}``, in input units (the play
        has unit slope).

    Raises
    ------
    ParameterError
        ``r < 0``, or a parameter that is not a finite number.
    """

    kind = "Play"
    _FIELDS = ("r", "initial")

    def __init__(self, r: float, initial: float = 0.0):
        self.r = as_float("r", r)
        self.initial = as_float("initial", initial)
        self._core = _core.Operator.play(self.r, self.initial)

    def _describing_closed_form(self, amps: np.ndarray) -> np.ndarray:
        return _backlash_df(amps, 2.0 * self.r)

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
    thr = frozen(as_1d("thresholds", thresholds))
    w = frozen(as_1d("weights", weights))
    init = frozen(np.zeros_like(thr) if initial is None else as_1d("initial", initial))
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

    Parameters
    ----------
    thresholds : array_like
        Play thresholds ``r_j >= 0``, strictly increasing (at most 65536 plays),
        in the units of ``f``.
    weights : array_like
        Play weights ``w_j``, one per threshold (output units per unit of ``f``).
    k : float, optional
        Gain of the linear term (output units per unit of ``f``).
    g0 : float, optional
        Input gain, non-zero (units of ``f`` per command unit, e.g. per volt).
    g1 : float, optional
        Input offset, in the units of ``f``.
    offset : float, optional
        Output offset, in output units.
    initial : array_like, optional
        The plays' initial outputs, one per threshold, in the units of ``f``
        (zeros when ``None``).

    Raises
    ------
    ParameterError
        Thresholds negative or not strictly increasing, lengths that differ,
        ``g0 = 0``, or a value that is not a finite number.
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

        Parameters
        ----------
        n : int
            Number of plays, 1 to 65536.
        rho : float
            Threshold step ``> 0``, in the units of ``f``.
        lam : float
            Weight density scale (output units per unit of ``f`` squared).
        delta : float
            Decay rate of the weights, per unit of ``f`` (negative: rising).
        k, g0, g1, offset : float, optional
            As in the class.

        Returns
        -------
        PrandtlIshlinskii
            The operator with those thresholds and weights.

        Raises
        ------
        ParameterError
            ``rho <= 0``, weights that overflow, or an invalid parameter.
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
        """Slopes of the initial loading curve in ``f``: ``k``, then ``k + w_0 + ... + w_i``.

        Returns
        -------
        numpy.ndarray
            ``n + 1`` slopes, output units per unit of ``f``.
        """
        return self.k + np.concatenate([[0.0], np.cumsum(self.weights)])

    def _describing_closed_form(self, amps: np.ndarray) -> np.ndarray:
        return _pi_df(self.thresholds, self.weights, self.k, self.g0, amps)

    def inverse(self) -> PrandtlIshlinskii:
        """The exact analytic inverse, itself a P-I operator (docs/models.md).

        Exists when the initial loading curve is strictly increasing (``k > 0``
        and every partial sum ``k + w_0 + ... + w_i > 0``) and the plays start
        at zero; :class:`~hystcomp.NoInverseError` says which condition fails.

        Returns
        -------
        PrandtlIshlinskii
            The inverse, from output units to command units.

        Raises
        ------
        NoInverseError
            The plays do not start at zero, or a slope of the initial loading
            curve is not positive.
        """
        return PrandtlIshlinskii(*self._core.pi_inverse_parameters())


@register
class InversePlay(RateIndependentOperator):
    """The inverse-play model of Shan & Leang eq. (11)-(12):

    ``u = k h + sum_j weights[j] * Pinv_{thresholds[j]}[h]``, ``h = g0 v + g1``,
    with ``Pinv_r`` the play driven by ``-h`` (each starting at zero).

    Fit it directly to data (:func:`hystcomp.identify.fit_inverse_play`); its
    ``inverse()`` is the exact inverse, a :class:`PrandtlIshlinskii`.

    Parameters
    ----------
    thresholds, weights, k : array_like, array_like, float
        As for :class:`PrandtlIshlinskii`, in the units of ``h`` (weights and
        ``k`` in command units per unit of ``h``; ``k`` optional).
    g0 : float, optional
        Gain on the output, non-zero (units of ``h`` per output unit).
    g1 : float, optional
        Offset, in the units of ``h``.

    Raises
    ------
    ParameterError
        As for :class:`PrandtlIshlinskii`.
    """

    kind = "InversePlay"
    _FIELDS = ("thresholds", "weights", "k", "g0", "g1")

    def __init__(self, thresholds, weights, k: float = 1.0, g0: float = 1.0, g1: float = 0.0):
        self.thresholds, self.weights, _ = _pi_arrays(thresholds, weights, None)
        self.k = as_float("k", k)
        self.g0 = as_float("g0", g0)
        self.g1 = as_float("g1", g1)
        self._core = self._build_core()  # the core checks the values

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
        :meth:`PrandtlIshlinskii.exponential`.

        Parameters
        ----------
        n : int
            Number of plays, 1 to 65536.
        rho : float
            Threshold step ``> 0``, in the units of ``h``.
        lam : float
            Weight density scale (command units per unit of ``h`` squared).
        delta : float
            Decay rate of the weights, per unit of ``h``.
        k, g0, g1 : float, optional
            As in the class.

        Returns
        -------
        InversePlay
            The model with those thresholds and weights.

        Raises
        ------
        ParameterError
            ``rho <= 0``, weights that overflow, or an invalid parameter.
        """
        r, w = _exponential(n, rho, lam, delta)
        return cls(r, w, k=k, g0=g0, g1=g1)

    def as_prandtl_ishlinskii(self) -> PrandtlIshlinskii:
        """The same operator as a P-I operator (weights negated; the play is odd).

        Returns
        -------
        PrandtlIshlinskii
            From output units to command units, like this model.
        """
        return PrandtlIshlinskii(*self._core.pi_parameters())

    def _describing_closed_form(self, amps: np.ndarray) -> np.ndarray:
        t, w, k, g0, _, _ = self._core.pi_parameters()
        return _pi_df(np.asarray(t), np.asarray(w), k, g0, amps)

    def inverse(self) -> PrandtlIshlinskii:
        """The exact inverse (a :class:`PrandtlIshlinskii`), when it exists.

        Returns
        -------
        PrandtlIshlinskii
            The forward model, from command units to output units.

        Raises
        ------
        NoInverseError
            A slope of the loading curve is not positive (see
            :meth:`PrandtlIshlinskii.inverse`).
        """
        return PrandtlIshlinskii(*self._core.pi_inverse_parameters())
