"""The Preisach model of Leang & Devasia and its numerical inverse.

Every per-sample computation runs in the Rust core (memory-curve simulation
with exact Everett tables); these classes validate the parameters, convert the
weight grid once and carry the model-file conventions. See docs/preisach.md.
"""

from __future__ import annotations

from typing import Any

import numpy as np

from .. import _core
from .._errors import ParameterError
from .._validate import as_1d, as_float, as_int, frozen, to_float_array
from ..io import register
from ._operators import RateIndependentOperator, Stepper

MAX_LEVELS: int = _core.MAX_LEVELS
"""Most levels ``L`` a Preisach grid may have (the core's limit)."""
SATURATION = {-1: "lower", 0: "none", 1: "upper"}


def _weights(weights) -> np.ndarray:
    """The weight grid as a read-only square float64 array. The core checks the
    values (finite, >= 0, lower-triangular, at most MAX_LEVELS levels)."""
    if isinstance(weights, str | bytes):
        raise ParameterError("weights: expected an L x L array of numbers, got a string")
    # Refuse an oversized grid from its row count before converting it: a list
    # can declare many rows cheaply, and the float64 grid is L^2 values.
    rows = len(weights) if isinstance(weights, list | tuple) else None
    if rows is not None and rows > MAX_LEVELS:
        raise ParameterError(f"weights: expected at most {MAX_LEVELS} levels, got {rows} rows")
    w = to_float_array("weights", weights, "an L x L array of numbers")
    if w.ndim != 2 or w.shape[0] != w.shape[1]:
        raise ParameterError(f"weights: expected a square L x L array, got shape {w.shape}")
    if w.shape[0] == 0:
        raise ParameterError("weights: expected at least one level (L >= 1), got an empty grid")
    return frozen(w)


def _name(name: str, value) -> str:
    """A density or initial-state name (the core checks that it is one it knows)."""
    if not isinstance(value, str):
        raise ParameterError(f"{name}: expected a string, got {type(value).__name__}")
    return value


class PreisachStepper(Stepper):
    """A :class:`~hystcomp.Stepper` that honours ``strict``: inputs outside
    ``[u_min, u_max]`` raise instead of saturating.

    Parameters
    ----------
    operator : Preisach
        The model to run (usually through ``model.stepper()``).
    """

    __slots__ = ()

    def step(self, x: float) -> float:
        x = as_float("x", x)
        if self.operator.strict:
            self.operator._check_range(np.array([x]), "x")
        with self._lock:
            return self._s.step(x)

    def simulate(self, u) -> np.ndarray:
        u = as_1d("u", u)
        if self.operator.strict:
            self.operator._check_range(u, "u")
        with self._lock:
            return self._s.simulate(u)


@register
class Preisach(RateIndependentOperator):
    """The Preisach model of Leang & Devasia eq. (20)-(21) on an ``L x L`` weight grid.

    ``weights[i, j]`` (``i >= j``; zeros above the diagonal) is the weight of the
    relay with ``alpha_i = u_min + (i + 0.5) d`` and ``beta_j = u_min + (j + 0.5) d``,
    ``d = (u_max - u_min) / L``, which switches to +1 when ``u > alpha_i`` and to
    -1 when ``u < beta_j``; ``v = sum w_ij R_ij``.

    ``density="relay"`` is exactly that sum (a staircase in ``u``);
    ``density="cell"`` spreads each cell's weight uniformly over the cell (over its
    upper-left half on the diagonal): continuous output, piecewise quadratic on
    monotone stretches. Simulation uses the memory curve (the stack of dominant
    extrema with wiping out) and exact Everett tables: O(1) per sample.

    ``initial`` is ``"negative"`` or ``"positive"`` saturation, ``"demagnetized"``
    (the state a sinusoid decaying from the full range to zero leaves, Leang & Devasia
    section VI: ``max(L, 16)`` cycles, centred on the middle of the range) or a
    state vector recorded from a stepper of the same model.

    ``capacity`` bounds the stack of extrema (default ``4 L + 40`` for "cell",
    ``2 L + 4`` for "relay"); ``tolerance`` (input units) ignores reversals no
    larger than it (default ``1e-6 d`` for "cell", 0 for "relay"). Inputs outside
    ``[u_min, u_max]`` saturate; with ``strict=True`` they raise ParameterError.
    docs/preisach.md gives the error bounds of both limits.

    Parameters
    ----------
    weights : array_like
        The ``L x L`` weight grid (``L <= 4096``), ``>= 0`` and lower-triangular
        (row ``alpha``, column ``beta``), in output units.
    u_min, u_max : float
        The input range, ``u_min < u_max``, in command units.
    density : {"cell", "relay"}, optional
        How a cell's weight is spread (see above).
    initial : str or array_like, optional
        ``"negative"``, ``"positive"``, ``"demagnetized"`` or a state vector.
    capacity : int, optional
        Bound of the stack of extrema, 4 to 2^20 (``None``: the default above).
    tolerance : float, optional
        Reversals ignored, ``>= 0``, in command units (``None``: the default
        above).
    strict : bool, optional
        Refuse inputs outside ``[u_min, u_max]`` instead of saturating them.

    Raises
    ------
    ParameterError
        A grid that is not square, finite, ``>= 0`` and lower-triangular,
        ``u_min >= u_max``, an unknown ``density`` or ``initial``, or a state
        vector that does not fit the model.

    Attributes
    ----------
    capacity : int
        The bound of the stack in use (the default resolved).
    tolerance : float
        The reversal tolerance in use, command units (the default resolved).
    """

    kind = "Preisach"
    _FIELDS = (
        "weights",
        "u_min",
        "u_max",
        "density",
        "initial",
        "capacity",
        "tolerance",
        "strict",
    )
    exact_inverse = False

    def __init__(
        self,
        weights,
        u_min: float,
        u_max: float,
        density: str = "cell",
        initial="negative",
        capacity: int | None = None,
        tolerance: float | None = None,
        strict: bool = False,
    ):
        self.weights = _weights(weights)
        self.u_min = as_float("u_min", u_min)
        self.u_max = as_float("u_max", u_max)
        self.density = _name("density", density)
        if capacity is not None:
            capacity = as_int("capacity", capacity, minimum=0)
        if tolerance is not None:
            tolerance = as_float("tolerance", tolerance)
        if not isinstance(strict, bool | np.bool_):
            raise ParameterError(f"strict: expected True or False, got {strict!r}")
        self.strict = bool(strict)
        state = None
        if isinstance(initial, str):
            self.initial = _name("initial", initial)
            name = self.initial
        else:
            state = frozen(as_1d("initial", initial))
            self.initial = state
            name = "negative"
        flat = np.ascontiguousarray(self.weights.ravel())
        options = (capacity, tolerance, self.strict, state)
        self._core = _core.Operator.preisach(
            flat, self.levels, self.u_min, self.u_max, self.density, name, *options
        )
        props = _core.preisach_properties(self._core)
        self._mu_min, self._mu_max = props["mu_min"], props["mu_max"]
        self._range, self._width, self._width_u = (
            props["output_range"],
            props["loop_width"],
            props["loop_width_u"],
        )
        self.capacity, self.tolerance = props["capacity"], props["tolerance"]

    @classmethod
    def gaussian(
        cls,
        levels: int,
        u_min: float,
        u_max: float,
        output_range: float,
        hysteresis_percent: float,
        center: float | None = None,
        center_spread: float | None = None,
        **options,
    ) -> Preisach:
        """Gaussian weights in ``(alpha - beta, (alpha + beta) / 2)`` with a given
        output swing between the saturations (``output_range`` = ``2 W``) and a
        major loop ``hysteresis_percent`` % of it wide (largest vertical gap
        between the branches from the two saturations).

        ``mu = exp(-r^2 / (2 s_r^2) - (c - center)^2 / (2 center_spread^2))``
        with ``r = alpha - beta``, ``c = (alpha + beta) / 2``; ``s_r`` is solved for
        by bisection; ``center`` defaults to mid-range and ``center_spread`` to
        ``u_max - u_min``. ``options`` go to the constructor (density, initial,
        capacity, tolerance, strict).

        Parameters
        ----------
        levels : int
            Grid levels ``L``, 1 to 4096.
        u_min, u_max : float
            The input range, command units.
        output_range : float
            Output swing between the saturations, ``2 W``, in output units.
        hysteresis_percent : float
            Width of the major loop, in percent of ``output_range``.
        center : float, optional
            Centre of the density along ``(alpha + beta) / 2``, command units
            (``None``: mid-range).
        center_spread : float, optional
            Spread of the density along ``(alpha + beta) / 2``, command units
            (``None``: ``u_max - u_min``).
        **options
            Keyword arguments of the constructor.

        Returns
        -------
        Preisach
            The model with those weights.

        Raises
        ------
        ParameterError
            A ``hysteresis_percent`` no Gaussian density on ``levels`` levels
            reaches, or an invalid parameter.
        """
        levels = as_int("levels", levels, minimum=1, maximum=MAX_LEVELS)
        density = _name("density", options.get("density", "cell"))
        lo, hi = as_float("u_min", u_min), as_float("u_max", u_max)
        r = as_float("output_range", output_range)
        h = as_float("hysteresis_percent", hysteresis_percent)
        c = None if center is None else as_float("center", center)
        cs = None if center_spread is None else as_float("center_spread", center_spread)
        try:
            w = _core.preisach_gaussian_weights(levels, lo, hi, r, h, density, c, cs)
        except ParameterError as exc:
            if not str(exc).startswith("hysteresis_percent"):
                raise
            raise ParameterError(
                f"hysteresis_percent: {h} % is not reachable with a Gaussian density on "
                f"{levels} levels (expected a value between the narrowest loop, all weight "
                "on the diagonal cells, about 50/L % for 'cell', and the widest, about 50 %)"
            ) from None
        return cls(w.reshape(levels, levels), lo, hi, **options)

    # ------------------------------------------------------------ properties
    @property
    def levels(self) -> int:
        """Number of grid levels ``L``."""
        return int(self.weights.shape[0])

    @property
    def cell(self) -> float:
        """The cell side ``d = (u_max - u_min) / L``, in command units."""
        return (self.u_max - self.u_min) / self.levels

    @property
    def mu_min(self) -> float:
        """Smallest density over the Preisach plane, Leang & Devasia Assumption 2.

        Per unit area (output units per command unit squared), ``w / d^2`` off the
        diagonal, ``2 w / d^2`` on it.
        """
        return self._mu_min

    @property
    def mu_max(self) -> float:
        """Largest density over the Preisach plane (see :attr:`mu_min`)."""
        return self._mu_max

    @property
    def output_range(self) -> float:
        """Output swing between negative and positive saturation, ``2 sum(w)``
        (output units)."""
        return self._range

    @property
    def hysteresis_percent(self) -> float:
        """Largest vertical width of the major loop in percent of the output range."""
        return 100.0 * self._width / self._range if self._range > 0 else 0.0

    @property
    def state_len(self) -> int:
        """Number of values in a state vector."""
        return self._core.state_len

    def everett(self, alpha, beta):
        """The Everett function ``E(alpha, beta)``: the weight of the triangle
        ``beta <= beta' <= alpha' <= alpha`` of the plane (zero if ``alpha <= beta``;
        arguments clamped to the input range). Works on scalars and arrays.

        Parameters
        ----------
        alpha, beta : float or array_like
            Corners of the triangle, command units (shapes that broadcast).

        Returns
        -------
        float or numpy.ndarray
            The weight, in output units: a float for scalars, else an array of
            the broadcast shape.

        Raises
        ------
        ParameterError
            Shapes that do not broadcast, or values that are not numbers.
        """
        a = to_float_array("alpha", alpha, "numbers")
        b = to_float_array("beta", beta, "numbers")
        try:
            a, b = np.broadcast_arrays(a, b)
        except ValueError:
            raise ParameterError(
                f"beta: expected a shape that broadcasts with alpha's {a.shape}, got {b.shape}"
            ) from None
        fa = as_1d("alpha", a.ravel(), allow_empty=True)
        fb = as_1d("beta", b.ravel(), allow_empty=True)
        out = _core.preisach_everett(self._core, fa, fb).reshape(a.shape)
        return float(out) if out.ndim == 0 else out

    def initial_state(self) -> np.ndarray:
        """The initial state vector.

        Returns
        -------
        numpy.ndarray
            :attr:`state_len` values, as a stepper's ``state`` holds them.
        """
        return self._core.initial_state()

    # -------------------------------------------------------------- running
    def _check_range(self, u: np.ndarray, name: str) -> None:
        bad = (u < self.u_min) | (u > self.u_max)
        if bad.any():
            k = int(np.flatnonzero(bad)[0])
            raise self._range_error(name, k, float(u[k]))

    def _range_error(self, name: str, k: int, value: float) -> ParameterError:
        """The error of a strict model for input ``value`` at element ``k`` of ``name``."""
        return ParameterError(
            f"{name}: expected inputs in [u_min, u_max] = [{self.u_min}, {self.u_max}] "
            f"(strict=True), element {k} is {value}"
        )

    def simulate(self, u) -> np.ndarray:
        u = as_1d("u", u)
        if self.strict:
            self._check_range(u, "u")
        return self._core.simulate(u)

    def stepper(self) -> PreisachStepper:
        """A stateful stepper at the initial state.

        Returns
        -------
        PreisachStepper
            A new stepper, honouring ``strict``.
        """
        return PreisachStepper(self)

    def inverse(self) -> PreisachInverse:
        """The numerical inverse (see :class:`PreisachInverse`).

        Returns
        -------
        PreisachInverse
            From output units to command units.
        """
        return PreisachInverse(self)


class PreisachInverseStepper(Stepper):
    """Stepper of a :class:`PreisachInverse`: ``step(v)`` returns the input and
    advances the forward model's state with it; ``saturation`` says whether the
    last desired output was out of reach (``"none"``, ``"lower"``, ``"upper"``).

    Parameters
    ----------
    operator : PreisachInverse
        The inverse to run (usually through ``inverse.stepper()``).
    """

    __slots__ = ()

    @property
    def saturation(self) -> str:
        """Whether and where the last step saturated, ``"none"``, ``"lower"`` or
        ``"upper"``."""
        with self._lock:
            return SATURATION[_core.inverse_saturation(self._s)]

    @property
    def output(self) -> float:
        """The forward model's output after the last step (output units)."""
        return float(self.state[3])


@register
class PreisachInverse(RateIndependentOperator):
    """The numerical inverse of a :class:`Preisach` model.

    Numerical, not analytic: for each desired output the core finds the input on
    the branch from the current state (the output is monotone along it, Leang & Devasia
    Property 2) by bisection over the stack of extrema and the grid, then solves
    the quadratic of the "cell" density in closed form, and advances the forward
    state with that input, so ``H[H^-1[v]] = v`` along a whole trajectory (to
    ~1e-15 of the range; within a reversal band of the forward ``tolerance`` the
    error is at most ``mu_max tolerance^2``). For "relay" it returns the input
    whose output is the nearest level. Outputs outside ``[-W, W]`` saturate at
    ``u_min``/``u_max``; :meth:`saturation` and the stepper's ``saturation`` say so.

    Parameters
    ----------
    forward : Preisach or dict
        The model to invert (a dict is read as :meth:`~hystcomp.Model.from_dict`
        output).

    Raises
    ------
    ParameterError
        ``forward`` is not a Preisach model.

    Attributes
    ----------
    forward : Preisach
        The model inverted.
    """

    kind = "PreisachInverse"
    exact_inverse = False

    def __init__(self, forward):
        if isinstance(forward, dict):
            forward = Preisach.from_dict(forward)
        if not isinstance(forward, Preisach):
            raise ParameterError(
                f"forward: expected a Preisach model, got {type(forward).__name__}"
            )
        self.forward = forward
        self._core = _core.preisach_inverse(forward._core)

    def params(self) -> dict[str, Any]:
        return {"forward": self.forward}

    def simulate(self, v) -> np.ndarray:
        """Inputs that produce the desired outputs ``v`` from the initial state.

        Parameters
        ----------
        v : array_like
            Desired outputs (1-D), output units.

        Returns
        -------
        numpy.ndarray
            One input per desired output, command units, within
            ``[u_min, u_max]``.
        """
        return self._core.simulate(as_1d("v", v))

    def inverse(self) -> Preisach:
        """The forward model.

        Returns
        -------
        Preisach
            :attr:`forward`, itself.
        """
        return self.forward

    def stepper(self) -> PreisachInverseStepper:
        """A stateful stepper at the forward model's initial state.

        Returns
        -------
        PreisachInverseStepper
            A new stepper.
        """
        return PreisachInverseStepper(self)

    def saturation(self, v) -> np.ndarray:
        """Per desired output: -1 below the reachable range, +1 above, 0 inside.

        Parameters
        ----------
        v : array_like
            As for :meth:`simulate`.

        Returns
        -------
        numpy.ndarray
            One integer per desired output.
        """
        v = as_1d("v", v)
        w = 0.5 * self.forward.output_range
        return np.where(v > w, 1, np.where(v < -w, -1, 0))
