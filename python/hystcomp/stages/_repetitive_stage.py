"""The built-in stage of Shan & Leang's repetitive-control study.

Every number and where it comes from (docs/repetitive.md says why):

- Hysteresis ``H``: Shan & Leang section IV-B's fitted P-I model, exactly —
  n = 8, g0 = 0.7938, g1 = 0.0295, lam = 0.0211, delta = -6.2904,
  rho = 0.0919, k = 1, with the quadrature convention of docs/conventions.md. Input in volts,
  output in the model's own units (about +-2 for +-2 V).
- Dynamics ``G``: not published by the paper, so chosen here: a flexure mode
  at 800 Hz with damping ratio 0.1 (a plausible first mode of a 10 um x 10 um
  serial-kinematic scanner), zero-order hold at 10 kHz, one sample of
  computation delay (the target computer writes its output at the next tick),
  and a static gain of 2.5 um per unit of H so that +-2 V spans about 10 um
  (section IV-B: "the range of motion was approximately 10 um").
- Sensor gain 0.015 V/um: the paper's PID gains (Kp = 1, Ki = 1, Kd = 4) act on
  a sensor signal whose scaling it does not state; with this gain they give PID
  errors within 10 % of Table I's PID row on this G (the figures:
  docs/repetitive.md), so the study uses ``paper_pid()`` = the paper's gains
  times 0.015.
"""

from __future__ import annotations

import inspect
from typing import Any

import numpy as np

from .._errors import ParameterError
from .._validate import as_dt, as_float, as_int
from ..control import PID
from ..io import register
from ..models import SHAN_LEANG_PI, Cascade, DiscreteTF, PrandtlIshlinskii
from ._hysteretic import HystereticStage

DT = 1e-4
"""Sample time of Shan & Leang's loop (10 kHz, section IV-E)."""


def shan_leang_hysteresis() -> PrandtlIshlinskii:
    """Shan & Leang's fitted P-I model (section IV-B).

    Returns
    -------
    PrandtlIshlinskii
        ``PrandtlIshlinskii.exponential(**SHAN_LEANG_PI)``: volts in, the model's
        own units out.
    """
    return PrandtlIshlinskii.exponential(**SHAN_LEANG_PI)


def flexure(
    f_n: float = 800.0, zeta: float = 0.1, gain: float = 2.5, delay: int = 1, dt: float = DT
) -> DiscreteTF:
    """A second-order flexure mode ``gain wn^2/(s^2 + 2 zeta wn s + wn^2)``,
    zero-order hold at ``dt``, times ``z^-delay`` (computation delay).

    Parameters
    ----------
    f_n : float, optional
        Natural frequency ``wn / (2 pi)``, in Hz, below Nyquist.
    zeta : float, optional
        Damping ratio, ``>= 0``.
    gain : float, optional
        Static gain, output units (um) per unit of its input.
    delay : int, optional
        Computation delay, in samples.
    dt : float, optional
        Sample time in seconds.

    Returns
    -------
    DiscreteTF
        The discrete mode, strictly proper.

    Raises
    ------
    ParameterError
        ``f_n`` not inside ``(0, 1/(2 dt))``, ``zeta < 0``, or an invalid value.
    """
    f_n, zeta, gain = as_float("f_n", f_n), as_float("zeta", zeta), as_float("gain", gain)
    delay = as_int("delay", delay, minimum=0, maximum=1 << 16)
    dt = as_dt("dt", dt)
    if not 0 < f_n < 0.5 / dt:
        raise ParameterError(f"f_n: expected 0 < f_n < Nyquist = {0.5 / dt:g} Hz, got {f_n:g}")
    if zeta < 0:
        raise ParameterError(f"zeta: expected a damping ratio >= 0, got {zeta:g}")
    wn = 2 * np.pi * f_n
    G = DiscreteTF.from_continuous(([gain * wn**2], [1.0, 2 * zeta * wn, wn**2]), dt)
    num = np.concatenate([np.zeros(delay), G.num])
    den = np.concatenate([G.den, np.zeros(delay)])
    return DiscreteTF(num, den, dt)


@register
class RepetitiveStage(HystereticStage):
    """Shan & Leang's positioner: the cascade ``Cascade(H, G)`` of Fig. 2(a) as a
    :class:`HystereticStage` (so it also has ``trial(u)``, a seeded noise model,
    an input range and the decaying-sinusoid initialisation, and saves and
    loads as a model file).

    ``H`` (= ``hysteresis``): V -> model units; ``G`` (= ``dynamics``): model
    units -> um; ``sensor_gain`` (V/um) scales the paper's controller gains
    (:meth:`paper_pid`); ``noise_rms`` (um) is the sensor noise of
    :meth:`record` and :meth:`~HystereticStage.trial`. ``input_range`` is the
    amplifier's input range (+-5 V; the paper's P-I model was identified within
    +-2 V).

    Parameters
    ----------
    hysteresis : RateIndependentOperator, optional
        ``H`` (``None``: :func:`shan_leang_hysteresis`).
    dt : float, optional
        Sample time in seconds (10 kHz).
    noise_rms : float, optional
        Sensor noise, um rms.
    seed : int, optional
        Seed of the noise of :meth:`~HystereticStage.trial`.
    input_range : tuple of float, optional
        ``(lo, hi)`` in volts.
    initialization : array_like, optional
        As for :class:`HystereticStage`.
    dynamics : DiscreteTF, optional
        ``G`` (``None``: :func:`flexure` at ``dt``).
    units : str, optional
        The output's unit, a label.
    sensor_gain : float, optional
        Sensor gain, ``> 0``, V/um.

    Raises
    ------
    ParameterError
        ``dynamics`` not a :class:`~hystcomp.DiscreteTF`, ``sensor_gain <= 0``, or
        a parameter :class:`HystereticStage` refuses.

    Attributes
    ----------
    sensor_gain : float
        Sensor gain, V/um. The other parameters are kept as for
        :class:`HystereticStage`.
    """

    kind = "RepetitiveStage"
    _PARAMS = {**HystereticStage._PARAMS, "hysteresis": False, "dt": False, "sensor_gain": False}

    def __init__(
        self,
        hysteresis=None,
        dt: float = DT,
        noise_rms: float = 0.0,
        seed: int = 0,
        input_range=(-5.0, 5.0),
        initialization=None,
        dynamics=None,
        units: str = "um",
        sensor_gain: float = 0.015,
    ):
        if hysteresis is None:
            hysteresis = shan_leang_hysteresis()
        if dynamics is None:
            dynamics = flexure(dt=dt)
        super().__init__(
            hysteresis,
            dt,
            noise_rms=noise_rms,
            seed=seed,
            input_range=input_range,
            initialization=initialization,
            dynamics=dynamics,
            units=units,
        )
        if not isinstance(self.dynamics, DiscreteTF):
            raise ParameterError(
                f"dynamics: expected a hystcomp.DiscreteTF, got {type(self.dynamics).__name__}"
            )
        self.sensor_gain = as_float("sensor_gain", sensor_gain)
        if self.sensor_gain <= 0:
            raise ParameterError(f"sensor_gain: expected a gain > 0 (V/um), got {sensor_gain}")

    def params(self) -> dict[str, Any]:
        return {**super().params(), "sensor_gain": self.sensor_gain}

    def __repr__(self) -> str:
        return (
            f"RepetitiveStage(dt={self.dt}, sensor_gain={self.sensor_gain}, "
            f"noise_rms={self.noise_rms}, seed={self.seed})"
        )

    @property
    def H(self) -> PrandtlIshlinskii:
        """The hysteresis operator."""
        return self.hysteresis

    @property
    def G(self) -> DiscreteTF:
        """The linear dynamics."""
        return self.dynamics

    @property
    def plant(self) -> Cascade:
        """The cascade ``H`` then ``G``."""
        return Cascade(self.H, self.G)

    def paper_pid(self, kp: float = 1.0, ki: float = 1.0, kd: float = 4.0):
        """Shan & Leang's PID gains (section IV-E: Kp = 1, Ki = 1, Kd = 4) acting on
        the sensor signal: each gain times ``sensor_gain``.

        Parameters
        ----------
        kp, ki, kd : float, optional
            The paper's gains, per sample, on the sensor's volts.

        Returns
        -------
        PID
            The gains times ``sensor_gain`` (V per um of error), at ``dt``.
        """
        s = self.sensor_gain
        return PID(kp * s, ki * s, kd * s, self.dt)

    def simulate(self, u) -> np.ndarray:
        """Open-loop output (um) for a voltage sequence, from rest (H virgin,
        G at rest) — the state a closed loop starts from.

        Parameters
        ----------
        u : array_like
            The input (1-D), volts.

        Returns
        -------
        numpy.ndarray
            One output per input sample, um.
        """
        return self.plant.simulate(u)

    def record(self, u, seed: int = 0, noise_rms: float | None = None) -> np.ndarray:
        """A simulated measurement: :meth:`simulate` plus white sensor noise
        drawn from ``numpy.random.default_rng(seed)``.

        Parameters
        ----------
        u : array_like
            The input (1-D), volts.
        seed : int, optional
            Seed of the noise.
        noise_rms : float, optional
            Sensor noise, um rms (``None``: the stage's ``noise_rms``).

        Returns
        -------
        numpy.ndarray
            One measured output per input sample, um.
        """
        y = self.simulate(u)
        sd = self.noise_rms if noise_rms is None else as_float("noise_rms", noise_rms)
        if sd > 0:
            y = y + np.random.default_rng(seed).normal(0.0, sd, y.size)
        return y


def repetitive_stage(**overrides) -> RepetitiveStage:
    """The default stage of the repetitive-control study (fields can be overridden).

    Parameters
    ----------
    **overrides
        Keyword arguments of :class:`RepetitiveStage`.

    Returns
    -------
    RepetitiveStage
        The stage.

    Raises
    ------
    ParameterError
        A value the stage refuses.
    """
    known = inspect.signature(RepetitiveStage).parameters
    for name in overrides:
        if name not in known:
            raise ParameterError(
                f"{name}: not a parameter of the repetitive stage; expected one of "
                f"{', '.join(known)}"
            )
    return RepetitiveStage(**overrides)
