"""Lightly damped simulated stages for commissioning: hysteresis, creep, structural
modes, an input delay and sensor noise, as a flexure nanopositioner has them and as
no controller here was tuned for.

The signal path, command ``u`` (V) to measurement ``y`` (um)::

    u --> Bouc-Wen H --> creep C --> z^-delay G_modes --> + noise --> y

Every number and where it comes from:

- :func:`lightly_damped_stage` (20 kHz, 0-150 V): a piezo stack amplifier's
  0-150 V range; Bouc-Wen ``d = 0.18`` um/V, ``A = 0.045`` um/V, ``beta =
  0.008``/V, ``gamma = 0.004``/V, chosen so that the full-range loop is about
  12 % of the output range wide (Leang & Devasia report 12.26 % on their stage)
  over about 25 um; creep: two lags of 0.5 s and 5 s with weights 0.02 and 0.03
  after an instantaneous gain of 0.95 (a few percent over seconds, as a PZT
  stack shows; Croft, Shed & Devasia); two structural modes in series, 800 Hz
  with damping ratio 0.02 and 2.3 kHz with 0.015 (the first bending mode of a
  serial-kinematic flexure and its next mode; an undamped flexure's modes sit at
  0.01-0.03), unit static gain; two samples of input delay after the hold's
  one (a computation sample and the DAC's); 5 nm rms white sensor noise (a
  capacitive sensor at this bandwidth).
- :func:`off_axis_stage` (10 kHz, 0-100 V): Bouc-Wen ``d = 0.12`` um/V, ``A =
  0.03``, ``beta = 0.01``, ``gamma = 0.002``; creep as above; three modes seen by
  a sensor off the actuator's axis, so their contributions add with the signs the
  mode shapes have at the sensor: 650 Hz (damping 0.02, residue 1.15), 1.7 kHz
  (0.015, residue -0.25: the rocking mode moves the sensor against the actuator)
  and 3.4 kHz (0.01, residue 0.10), residues summing to 1 (unit static gain); the
  modal sum has a zero in the right half plane (non-minimum phase); one sample of
  input delay; 3 nm rms sensor noise.

The modes are sampled by zero-order hold as one continuous system.
"""

from __future__ import annotations

from dataclasses import dataclass, fields, replace

import numpy as np

from .._errors import ParameterError
from .._validate import as_1d
from ..control import Creep, DiscreteTF
from ..models import BoucWen


@dataclass(frozen=True, eq=False)
class ModalStage:
    """A simulated positioner: ``y = z^-delay G(C(H(u))) + noise``.

    A plain value (picklable), a pure function of its fields and the seed.

    Attributes
    ----------
    name : str
        A label.
    dt : float
        Sample time, seconds.
    H : BoucWen
        The hysteresis, volts to um.
    creep : Creep
        The creep after it (unit-free, static gain ``c0 + sum(weights)``).
    modes : tuple of tuple
        ``(f_n Hz, damping ratio, residue)`` of each structural mode.
    series : bool
        ``True``: the modes multiply (each of unit static gain); ``False``: they
        add, each weighted by its residue (a sensor off the actuator's axis).
    delay : int
        Input delay, samples.
    noise_rms : float
        Sensor noise, um rms.
    input_range : tuple of float
        The amplifier's range, volts.
    """

    name: str
    dt: float
    H: BoucWen
    creep: Creep
    modes: tuple
    series: bool
    delay: int
    noise_rms: float
    input_range: tuple

    @property
    def G(self) -> DiscreteTF:
        """The structural modes with the input delay, ZOH at ``dt`` (static gain 1)."""
        return _modes_tf(self.modes, self.series, self.delay, self.dt)

    @property
    def linear(self) -> DiscreteTF:
        """Everything linear after ``H`` as one transfer function, the creep block
        then :attr:`G` (the true loop's plant per unit slope of ``H``)."""
        num, den = np.array([self.creep.c0]), np.array([1.0])
        for tau, w in zip(self.creep.taus, self.creep.weights, strict=True):
            a = float(np.exp(-self.dt / tau))  # x[k+1] = a x[k] + (1 - a) u[k]
            num, den = _add(num, den, np.array([0.0, 1.0 - a]), np.array([1.0, -a]), float(w))
        G = self.G
        return DiscreteTF(np.convolve(num, G.num), np.convolve(den, G.den), self.dt)

    def simulate(self, u) -> np.ndarray:
        """The noise-free output (um) for a command sequence (V), from rest.

        Parameters
        ----------
        u : array_like
            The command, 1-D, volts, within :attr:`input_range`.

        Returns
        -------
        numpy.ndarray
            One output per sample.

        Raises
        ------
        ParameterError
            A command outside the input range.
        """
        u = as_1d("u", u)
        lo, hi = self.input_range
        if u.min() < lo or u.max() > hi:
            raise ParameterError(
                f"u: expected commands within the input range [{lo:g}, {hi:g}] V, got "
                f"[{u.min():g}, {u.max():g}]"
            )
        return self.G.simulate(self.creep.simulate(self.H.simulate(u)))

    def record(self, u, seed: int = 0) -> np.ndarray:
        """:meth:`simulate` plus white Gaussian sensor noise of :attr:`noise_rms`
        from ``numpy.random.default_rng(seed)``.

        Parameters
        ----------
        u : array_like
            The command, volts.
        seed : int, optional
            Seed of the noise.

        Returns
        -------
        numpy.ndarray
            The measured output, um.
        """
        y = self.simulate(u)
        return y + np.random.default_rng(seed).normal(0.0, self.noise_rms, y.size)


def _modes_tf(modes, series: bool, delay: int, dt: float) -> DiscreteTF:
    """The continuous modes, in series (a product of unit-gain modes) or as a modal
    sum (each weighted by its residue), ZOH at ``dt`` as one system, times
    ``z^-delay``."""
    num, den = np.array([1.0 if series else 0.0]), np.array([1.0])
    for f_n, zeta, residue in modes:
        wn2 = (2 * np.pi * f_n) ** 2
        b, a = np.array([wn2]), np.array([1.0, 2 * zeta * np.sqrt(wn2), wn2])
        if series:
            num, den = np.polymul(num, b), np.polymul(den, a)
        else:  # num/den + r b/a
            num, den = (
                np.polyadd(np.polymul(num, a), residue * np.polymul(b, den)),
                np.polymul(den, a),
            )
    G = DiscreteTF.from_continuous((num, den), dt)
    return DiscreteTF(np.concatenate([np.zeros(delay), G.num]), np.asarray(G.den), dt)


def _add(num, den, b, a, r: float) -> tuple[np.ndarray, np.ndarray]:
    """``num/den + r b/a`` as one ratio (polynomials in ``z^-1``)."""
    p, q = np.convolve(num, a), r * np.convolve(b, den)
    m = max(p.size, q.size)
    return np.pad(p, (0, m - p.size)) + np.pad(q, (0, m - q.size)), np.convolve(den, a)


def _creep(dt: float) -> Creep:
    return Creep([0.5, 5.0], [0.02, 0.03], 0.95, dt)


def _with(stage: ModalStage, overrides: dict) -> ModalStage:
    """``stage`` with ``overrides`` replaced, each name checked."""
    known = [f.name for f in fields(ModalStage)]
    for name in overrides:
        if name not in known:
            raise ParameterError(
                f"{name}: not a field of ModalStage; expected one of {', '.join(known)}"
            )
    return replace(stage, **overrides)


def lightly_damped_stage(**overrides) -> ModalStage:
    """The 20 kHz, 0-150 V stage with modes at 800 Hz and 2.3 kHz (module
    docstring: every number).

    Parameters
    ----------
    **overrides
        Fields of :class:`ModalStage` to replace (``noise_rms``, ``modes``, ...).

    Returns
    -------
    ModalStage
        The stage.
    """
    dt = 5e-5
    stage = ModalStage(
        name="lightly damped, 20 kHz",
        dt=dt,
        H=BoucWen(0.18, 0.045, 0.008, 0.004),
        creep=_creep(dt),
        modes=((800.0, 0.02, 1.0), (2300.0, 0.015, 1.0)),
        series=True,
        delay=2,
        noise_rms=0.005,
        input_range=(0.0, 150.0),
    )
    return _with(stage, overrides)


def off_axis_stage(**overrides) -> ModalStage:
    """The 10 kHz, 0-100 V stage with three modes and a non-minimum-phase sensor
    (module docstring: every number).

    Parameters
    ----------
    **overrides
        Fields of :class:`ModalStage` to replace.

    Returns
    -------
    ModalStage
        The stage.
    """
    dt = 1e-4
    stage = ModalStage(
        name="off-axis sensor, 10 kHz",
        dt=dt,
        H=BoucWen(0.12, 0.03, 0.01, 0.002),
        creep=_creep(dt),
        modes=((650.0, 0.02, 1.15), (1700.0, 0.015, -0.25), (3400.0, 0.01, 0.10)),
        series=False,
        delay=1,
        noise_rms=0.003,
        input_range=(0.0, 100.0),
    )
    return _with(stage, overrides)
