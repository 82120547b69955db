"""A simulated stage for learning trials: hysteresis, optional dynamics, sensor
noise with a seed, initialised before every trial."""

from __future__ import annotations

from typing import Any

import numpy as np

from .._errors import ParameterError
from .._signals import monotone_partition
from .._validate import as_1d, as_dt, as_float, as_int, frozen, same_dt
from ..io import Model, register
from ._initialization import decaying_sinusoid


@register
class HystereticStage(Model):
    """A simulated positioner that stands in for hardware in learning trials.

    ``trial(u)`` does what one trial on the real stage does: apply the
    ``initialization`` input (by default Leang & Devasia's decaying sinusoid from
    ``max(|u_min|, |u_max|)``), then ``u``, and return the sensor reading during
    ``u``: the ``hysteresis`` output, shifted so that the output at the end of
    the initialisation is zero (``v(t_0) = 0``, Leang & Devasia section VI), passed
    through ``dynamics`` when given (any hystcomp linear model with
    ``simulate``, started at rest; ``None`` = a rate-independent stage, as Leang &
    Devasia assume at their low frequencies), plus white Gaussian sensor noise of
    standard deviation ``noise_rms``.

    Noise is a pure function of ``seed`` and the trial number: trial ``n`` on
    this object (counting from 0, or from :meth:`reset`) draws from
    ``numpy.random.default_rng([seed, n])``. ``trial_true(u)`` is the noise-free
    output of the same input (so :class:`~hystcomp.IterativeControl` records the
    true error next to the measured one).

    The initialisation is simulated once and its final memory state reused: when
    it reaches both input limits (the default does) it wipes out all earlier
    memory, so the state it leaves does not depend on what came before and
    replaying it every trial gives the same result (tests check this).

    ``input_range`` is the amplifier's range: inputs outside it are refused.
    ``reachable`` is the output range reachable from the initial state,
    ``rho_max`` the largest admissible learning gain of Leang & Devasia eq. (6) when
    the hysteresis model reports ``mu_max``. ``dt`` is the sample time (s),
    ``units`` the output's unit (a label).

    Parameters
    ----------
    hysteresis : RateIndependentOperator or dict
        The hysteresis operator, command units to output units (a dict is read
        as a model).
    dt : float
        Sample time in seconds.
    noise_rms : float, optional
        Standard deviation of the sensor noise, ``>= 0``, output units.
    seed : int, optional
        Seed of the noise, ``>= 0``.
    input_range : tuple of float, optional
        ``(lo, hi)``, the amplifier's range, command units.
    initialization : array_like, optional
        The input applied before every trial, within ``input_range`` (``None``:
        the decaying sinusoid above).
    dynamics : DiscreteTF or dict, optional
        Linear dynamics after the hysteresis, at the same ``dt`` (``None``:
        none).
    units : str, optional
        The output's unit, a label.

    Raises
    ------
    ParameterError
        A ``hysteresis`` or ``dynamics`` of the wrong kind, sample times that
        differ, ``noise_rms < 0``, ``lo >= hi``, or an initialisation outside
        ``input_range``.

    Attributes
    ----------
    initialization : numpy.ndarray
        The initialisation input (read-only). The other parameters are kept as
        attributes of the same names (``input_range`` as a tuple).
    """

    kind = "HystereticStage"
    _PARAMS = {
        "hysteresis": True,
        "dt": True,
        "noise_rms": False,
        "seed": False,
        "input_range": False,
        "initialization": False,
        "dynamics": False,
        "units": False,
    }

    def __init__(
        self,
        hysteresis,
        dt: float,
        noise_rms: float = 0.0,
        seed: int = 0,
        input_range=(-5.0, 5.0),
        initialization=None,
        dynamics=None,
        units: str = "um",
    ):
        if isinstance(hysteresis, dict):
            hysteresis = Model.from_dict(hysteresis)
        if not (hasattr(hysteresis, "stepper") and hasattr(hysteresis, "simulate")):
            raise ParameterError(
                "hysteresis: expected a hystcomp hysteresis operator (with stepper() and "
                f"simulate()), got {type(hysteresis).__name__}"
            )
        if isinstance(dynamics, dict):
            dynamics = Model.from_dict(dynamics)
        if dynamics is not None and not hasattr(dynamics, "simulate"):
            raise ParameterError(
                f"dynamics: expected a linear model with simulate(), got {type(dynamics).__name__}"
            )
        self.hysteresis = hysteresis
        self.dynamics = dynamics
        self.dt = as_dt("dt", dt)
        if getattr(dynamics, "dt", None) is not None:
            same_dt("dynamics", float(dynamics.dt), self.dt, "the stage")
        self.noise_rms = as_float("noise_rms", noise_rms)
        if self.noise_rms < 0:
            raise ParameterError(f"noise_rms: expected a standard deviation >= 0, got {noise_rms}")
        self.seed = as_int("seed", seed, minimum=0)
        r = as_1d("input_range", input_range)
        if r.size != 2 or not r[0] < r[1]:
            raise ParameterError(f"input_range: expected (lo, hi) with lo < hi, got {r.tolist()}")
        self.input_range = (float(r[0]), float(r[1]))
        if initialization is None:
            # Leang & Devasia: from max(|u_min|, |u_max|) = 5 V down to u(t_0) = 0 on a
            # symmetric range; about the centre of an asymmetric one
            lo, hi = self.input_range
            initialization = decaying_sinusoid((hi - lo) / 2, center=(hi + lo) / 2)
        self.initialization = frozen(as_1d("initialization", initialization))
        lo, hi = self.input_range
        if self.initialization.min() < lo or self.initialization.max() > hi:
            raise ParameterError("initialization: expected a signal within input_range")
        if not isinstance(units, str):
            raise ParameterError(f"units: expected a string, got {type(units).__name__}")
        self.units = units
        self._count = 0
        self._init: tuple[np.ndarray, float] | None = None
        self._memo: tuple[np.ndarray, np.ndarray] | None = None

    # -- value semantics ---------------------------------------------------
    def params(self) -> dict[str, Any]:
        p: dict[str, Any] = {
            "hysteresis": self.hysteresis,
            "dt": self.dt,
            "noise_rms": self.noise_rms,
            "seed": self.seed,
            "input_range": list(self.input_range),
            "initialization": self.initialization,
            "units": self.units,
        }
        if self.dynamics is not None:
            p["dynamics"] = self.dynamics
        return p

    def __repr__(self) -> str:
        return (
            f"HystereticStage(hysteresis={type(self.hysteresis).__name__}, dt={self.dt}, "
            f"noise_rms={self.noise_rms}, seed={self.seed}, input_range={self.input_range})"
        )

    def __reduce__(self):
        return (_restore, (self.to_dict(), self._count))

    # -- trials -------------------------------------------------------------
    @property
    def trials_run(self) -> int:
        """Trials run on this object since it was made or :meth:`reset`."""
        return self._count

    def reset(self, seed: int | None = None) -> None:
        """Restart the trial count (and optionally change the noise seed).

        Parameters
        ----------
        seed : int, optional
            The new noise seed, ``>= 0`` (``None``: keep it).
        """
        if seed is not None:
            self.seed = as_int("seed", seed, minimum=0)
        self._count = 0

    def _initial(self) -> tuple[np.ndarray, float]:
        if self._init is None:
            st = self.hysteresis.stepper()
            y = st.simulate(self.initialization)
            self._init = (np.asarray(st.state), float(y[-1]))
        return self._init

    def initial_state(self) -> np.ndarray:
        """The hysteresis memory state at ``t_0`` (after the initialisation).

        Returns
        -------
        numpy.ndarray
            A copy of the state vector.
        """
        return self._initial()[0].copy()

    @property
    def output_offset(self) -> float:
        """The raw hysteresis output at ``t_0``, subtracted so that ``v(t_0) = 0``
        (output units)."""
        return self._initial()[1]

    def _check_u(self, u) -> np.ndarray:
        u = as_1d("u", u)
        lo, hi = self.input_range
        if u.min() < lo or u.max() > hi:
            raise ParameterError(
                f"u: spans [{u.min():.6g}, {u.max():.6g}], outside the stage's input range "
                f"[{lo:.6g}, {hi:.6g}]"
            )
        return u

    def hysteresis_output(self, u, initial_state=None) -> np.ndarray:
        """Noise-free hysteresis output (``v(t_0) = 0`` shift applied, no
        dynamics) for ``u`` from ``initial_state`` (default: the state after the
        initialisation).

        Parameters
        ----------
        u : array_like
            The input (1-D), within ``input_range``, command units.
        initial_state : array_like, optional
            A state vector of the hysteresis operator.

        Returns
        -------
        numpy.ndarray
            One output per input sample, output units.

        Raises
        ------
        ParameterError
            ``u`` outside ``input_range``.
        """
        u = self._check_u(u)
        state, v0 = self._initial()
        st = self.hysteresis.stepper()
        st.state = state if initial_state is None else initial_state
        return st.simulate(u) - v0

    def _true(self, u: np.ndarray) -> np.ndarray:
        y = self.hysteresis_output(u)
        if self.dynamics is not None:
            y = np.asarray(self.dynamics.simulate(y), dtype=np.float64)
        return y

    def trial_true(self, u) -> np.ndarray:
        """The noise-free output of one trial with input ``u`` (no trial counted):
        :meth:`hysteresis_output` from the initialised state, then the dynamics.

        Parameters
        ----------
        u : array_like
            The trial's input, as for :meth:`hysteresis_output`.

        Returns
        -------
        numpy.ndarray
            What :meth:`trial` would measure, without the noise.

        Raises
        ------
        ParameterError
            As for :meth:`hysteresis_output`.
        """
        u = self._check_u(u)
        if self._memo is not None and np.array_equal(self._memo[0], u):
            return self._memo[1].copy()
        return self._true(u)

    def trial(self, u) -> np.ndarray:
        """One trial: initialise, apply ``u``, return the measured (noisy) output.

        Parameters
        ----------
        u : array_like
            The trial's input (1-D), within ``input_range``, command units.

        Returns
        -------
        numpy.ndarray
            One measured output per input sample, output units.

        Raises
        ------
        ParameterError
            ``u`` outside ``input_range``.
        """
        u = self._check_u(u)
        y = self._true(u)
        self._memo = (u.copy(), y.copy())
        n = self._count
        self._count += 1
        if self.noise_rms > 0:
            rng = np.random.default_rng([self.seed, n])
            y = y + rng.normal(0.0, self.noise_rms, y.size)
        return y

    __call__ = trial

    @property
    def reachable(self) -> tuple[float, float]:
        """The outputs reachable from the initial state, ``(low, high)`` in output
        units.

        Moving monotonically to ``u_min`` or ``u_max`` (saturation), shifted as
        ``trial`` shifts them.
        """
        lo, hi = self.input_range
        return (float(self.hysteresis_output([lo])[0]), float(self.hysteresis_output([hi])[0]))

    @property
    def eps(self) -> float:
        """Leang & Devasia Assumption 4's ``eps`` for this stage, in input units.

        How far ``u(t_0)`` (the initialisation's last sample) lies from the
        initialisation's last turn-around point.
        """
        cuts = monotone_partition(self.initialization)
        if cuts.size < 3:
            return float(abs(self.initialization[-1] - self.initialization[0]))
        return float(abs(self.initialization[-1] - self.initialization[cuts[-2]]))

    @property
    def rho_max(self) -> float | None:
        """``1 / eta_2 = 1 / (2 mu_max (u_max - u_min))`` of Leang & Devasia eqs. (6), (31)
        when the hysteresis model reports ``mu_max``, else ``None`` (input units
        per output unit)."""
        mu_max = getattr(self.hysteresis, "mu_max", None)
        if mu_max is None:
            return None
        u_min = getattr(self.hysteresis, "u_min", self.input_range[0])
        u_max = getattr(self.hysteresis, "u_max", self.input_range[1])
        return 1.0 / (2.0 * float(mu_max) * (float(u_max) - float(u_min)))


def _restore(d: dict[str, Any], count: int) -> HystereticStage:
    stage = Model.from_dict(d)
    stage._count = count
    return stage
