"""A simulated multi-axis stage: ``m`` hysteretic actuators driving one structure of
coupled, lightly damped modes that soften with amplitude, seen by ``p`` sensors
placed between the actuators.

The signal path, commands ``u`` (V, one per actuator) to measurements ``y`` (um,
one per sensor)::

    u_j --> Bouc-Wen H_j --> h_j     (one per actuator, each slightly different)
    q_k'' + 2 zeta_k w_k q_k' + w_k^2 (q_k - alpha_k q_k^3) = w_k^2 c_k sum_j phi_k(a_j) h_j
    y_i = sum_k phi_k(s_i) q_k + noise

The actuators sit on a circle at angles ``a_j = 90 + 360 j / m`` degrees and the
sensors half-way between them (``s_i = a_i + 180 / m``); mode ``k`` has the shape
``phi_k(theta) = cos(n_k theta + psi_k)`` around the circle (``n_k = 0`` is the
piston mode, 1 the two tilts, 2 the saddles) and the modal compliance ``c_k``. A
sensor between two actuators sees both as much as the one it is numbered after,
so the off-diagonal terms of the static gain are as large as the diagonal ones,
and at a resonance the mode's shape decides which terms lead.

Every number of :func:`coupled_stage` and where it comes from:

- 6.4 kHz sampling and commands of +-100 V: a three-actuator piezo steering
  mirror's benchmark and a bipolar piezo amplifier;
- Bouc-Wen ``d = 0.10`` um/V, ``A = 0.025`` um/V, ``beta = 0.008``/V, ``gamma =
  0.004``/V, scaled by 1, 1.06 and 0.95 (and ``A`` by 1, 0.92, 1.08) per actuator:
  the piezo form of the single-axis stages, rescaled to the wider range (a loop
  some 10 % of the range wide at full stroke);
- six modes: piston 620 Hz (damping 0.012), the two tilts 1.02 and 1.09 kHz
  (0.015, 0.010; split by the asymmetry of the mount), two saddles 1.87 and
  2.01 kHz (0.02, 0.012) and a three-lobed mode at 2.64 kHz (0.01), modal
  compliances 1, 1, 1, 0.3, 0.3 and 0.12; damping of 1-2 % as an undamped
  flexure has;
- softening: a cubic stiffness ``alpha_k`` per mode chosen so that at the top
  level of :data:`COUPLED_LEVELS` (20 V rms per actuator, a flat multisine to
  3 kHz) the mode's frequency is 1.2, 0.9, 0.8, 0.6, 0.45 and 0.3 % lower than
  at small amplitude (equivalent linearisation: ``1.5 alpha sigma_q^2`` for a
  modal rms ``sigma_q``, the actuators at their large-amplitude slope ``d``); the
  resonance peaks a random-phase multisine shows move less (``python
  benchmarks/mimo_identify.py`` prints them);
- 2 nm rms white sensor noise (capacitive sensors at this bandwidth).

The linear modal dynamics are sampled exactly by zero-order hold; the cubic
force is evaluated from the state at the start of each sample and held over it.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from .._errors import ParameterError
from .._validate import as_columns, as_dt, as_float, as_int
from ..models import BoucWen

COUPLED_LEVELS = (5.0, 11.0, 20.0)
"""The three excitation levels of the stage's tests and docs, V rms per actuator."""
COUPLED_MODES = (
    (620.0, 0.012, 1.0, 0, 0.0, 1.2),
    (1020.0, 0.015, 1.0, 1, 0.0, 0.9),
    (1090.0, 0.010, 1.0, 1, -math.pi / 2, 0.8),
    (1870.0, 0.020, 0.3, 2, 0.3, 0.6),
    (2010.0, 0.012, 0.3, 2, 0.3 - math.pi / 2, 0.45),
    (2640.0, 0.010, 0.12, 3, 0.4, 0.3),
)
"""``(f_n Hz, damping ratio, compliance, lobes n, phase psi, softening %)`` of each mode."""
_SOFTENING_BAND = 3000.0
"""Top of the flat multisine the softening is calibrated on, Hz."""


def _shapes(modes, angles: np.ndarray) -> np.ndarray:
    """``phi_k(theta)`` for every mode ``k`` (rows) at ``angles`` (radians)."""
    return np.array([np.cos(n * angles + psi) for _, _, _, n, psi, _ in modes])


@dataclass(frozen=True, eq=False)
class CoupledStage:
    """A simulated multi-axis stage (module docstring: the equations and numbers).

    A plain value (picklable), a pure function of its fields and the seed.

    Attributes
    ----------
    dt : float
        Sample time, seconds.
    actuators : tuple of BoucWen
        One hysteresis per input, volts to um.
    modes : tuple of tuple
        ``(f_n Hz, damping ratio, compliance, lobes, phase, softening %)`` of
        each mode (:data:`COUPLED_MODES`).
    outputs : int
        Number of sensors ``p``.
    noise_rms : float
        Sensor noise, um rms.
    input_range : tuple of float
        The commands' range, volts.
    reference_rms : float
        The command level (V rms per actuator) at which each mode is softened by
        its ``softening %``.
    """

    dt: float
    actuators: tuple
    modes: tuple = COUPLED_MODES
    outputs: int = 3
    noise_rms: float = 0.002
    input_range: tuple = (-100.0, 100.0)
    reference_rms: float = COUPLED_LEVELS[-1]

    @property
    def inputs(self) -> int:
        """``m``, the number of actuators."""
        return len(self.actuators)

    def _geometry(self):
        """``(B, C)``: modal forcing per unit actuator output ``(K, m)`` and the
        sensors' view of the modes ``(p, K)``."""
        m, p = self.inputs, self.outputs
        a = np.deg2rad(90.0 + 360.0 * np.arange(m) / m)
        s = np.deg2rad(90.0 + 360.0 * np.arange(p) / p + 180.0 / max(m, 1))
        c = np.array([mode[2] for mode in self.modes])
        return c[:, None] * _shapes(self.modes, a), _shapes(self.modes, s).T

    def _discrete(self):
        """Per mode the ZOH step ``(Ad (K, 2, 2), Bd (K, 2))`` of ``x = (q, q')``
        driven by ``w^2 x force``, and the cubic coefficients ``alpha`` (K,)."""
        from scipy.linalg import expm  # deferred: only simulation needs it

        Ad, Bd = [], []
        for f_n, zeta, *_ in self.modes:
            w = 2 * math.pi * f_n
            M = np.zeros((3, 3))
            M[:2, :2] = [[0.0, 1.0], [-(w**2), -2 * zeta * w]]
            M[1, 2] = w**2
            E = expm(M * self.dt)
            Ad.append(E[:2, :2])
            Bd.append(E[:2, 2])
        return np.array(Ad), np.array(Bd), self._alphas()

    def _slopes(self) -> np.ndarray:
        """Each actuator's small-amplitude slope from rest, ``d - A``, um/V."""
        return np.array([H.d - H.A for H in self.actuators])

    def _alphas(self) -> np.ndarray:
        """``alpha_k`` from the softening at :attr:`reference_rms` (module docstring):
        the modal variance of the linear stage, the actuators at their slope ``d``
        at large amplitude, under a flat multisine to 3 kHz, ``sigma_k^2 = (s^2 /
        f_top) int_0^f_top sum_j |H_kj(f)|^2 df``."""
        B, _ = self._geometry()
        f = np.linspace(0.0, _SOFTENING_BAND, 30_001)  # 0.1 Hz: ten points a half-width
        out = []
        for k, (f_n, zeta, *_, soft) in enumerate(self.modes):
            w, jw = 2 * math.pi * f_n, 2j * math.pi * f
            H = w**2 / (w**2 + 2 * zeta * w * jw + jw**2)
            gain2 = float(np.sum((B[k] * [H.d for H in self.actuators]) ** 2))
            var = self.reference_rms**2 * gain2 * float(np.mean(np.abs(H) ** 2))
            out.append(0.0 if var == 0 else soft / 100.0 / (1.5 * var))
        return np.array(out)

    def simulate(self, u) -> np.ndarray:
        """The noise-free measurement for the commands ``u`` from rest.

        Parameters
        ----------
        u : array_like
            ``(n, m)`` commands, volts, within :attr:`input_range`.

        Returns
        -------
        numpy.ndarray
            ``(n, p)`` sensor readings, um.

        Raises
        ------
        ParameterError
            ``u`` of the wrong shape, not finite or outside the input range.
        """
        u = self._check(u)
        h = np.column_stack([H.simulate(u[:, j]) for j, H in enumerate(self.actuators)])
        modes = _Modes(self)
        force = h @ modes.B.T  # (n, K)
        qs = np.empty_like(force)
        for k in range(force.shape[0]):
            qs[k] = modes.q
            modes.advance(force[k])
        return qs @ modes.C.T

    def stepper(self) -> CoupledStageStepper:
        """The stage sample by sample, from rest, for a closed loop around it.

        Returns
        -------
        CoupledStageStepper
            ``output`` is the noise-free measurement now (it depends on the
            commands before this sample only); ``step(u)`` applies this sample's
            commands and returns the next sample's measurement. A loop of
            ``step`` gives :meth:`simulate`'s output.
        """
        return CoupledStageStepper(self)

    def record(self, u, seed: int = 0) -> np.ndarray:
        """:meth:`simulate` plus white Gaussian sensor noise of :attr:`noise_rms` from
        ``numpy.random.default_rng(seed)``.

        Parameters
        ----------
        u : array_like
            ``(n, m)`` commands, volts.
        seed : int, optional
            Seed of the noise.

        Returns
        -------
        numpy.ndarray
            ``(n, p)`` measured outputs, um.
        """
        y = self.simulate(u)
        return y + np.random.default_rng(seed).normal(0.0, self.noise_rms, y.shape)

    def true_linear(self):
        """The stage at small amplitude as a discrete state space: the actuators at
        their slope from rest (``d - A``), the modes without softening.

        Returns
        -------
        scipy.signal.StateSpace
            ``2 K`` states (each mode's displacement and velocity), ``m`` inputs,
            ``p`` outputs, ``D = 0``, sampled at :attr:`dt`.
        """
        from scipy.signal import StateSpace  # deferred: scipy.signal is slow to import

        B, C = self._geometry()
        Ad, Bd, _ = self._discrete()
        K = len(self.modes)
        A = np.zeros((2 * K, 2 * K))
        Bs = np.zeros((2 * K, self.inputs))
        Cs = np.zeros((self.outputs, 2 * K))
        for k in range(K):
            A[2 * k : 2 * k + 2, 2 * k : 2 * k + 2] = Ad[k]
            Bs[2 * k : 2 * k + 2] = np.outer(Bd[k], B[k] * self._slopes())
            Cs[:, 2 * k] = C[:, k]
        return StateSpace(A, Bs, Cs, np.zeros((self.outputs, self.inputs)), dt=self.dt)

    def _check(self, u) -> np.ndarray:
        m = self.inputs
        u = as_columns("u", np.asarray(u, float), m, f"an array (n, {m}) of commands")
        lo, hi = self.input_range
        if not np.isfinite(u).all() or u.min() < lo or u.max() > hi:
            raise ParameterError(
                f"u: expected finite commands within the input range [{lo:g}, {hi:g}] V"
            )
        return u


class _Modes:
    """The modal structure's state ``(q, q')`` per mode and its ZOH step with
    the cubic force held over the sample (the one update of :meth:`simulate` and
    the stepper)."""

    def __init__(self, stage: CoupledStage):
        self.B, self.C = stage._geometry()
        Ad, Bd, self.alpha = stage._discrete()
        self.a = (Ad[:, 0, 0], Ad[:, 0, 1], Ad[:, 1, 0], Ad[:, 1, 1])
        self.b = (Bd[:, 0], Bd[:, 1])
        self.q = np.zeros(len(stage.modes))
        self.v = np.zeros_like(self.q)

    def advance(self, force: np.ndarray) -> None:
        """One sample with the modal ``force`` (K,) of the actuators' outputs."""
        (a11, a12, a21, a22), (b1, b2) = self.a, self.b
        q, v = self.q, self.v
        g = force + self.alpha * q**3
        self.q, self.v = a11 * q + a12 * v + b1 * g, a21 * q + a22 * v + b2 * g


class CoupledStageStepper:
    """:meth:`CoupledStage.stepper`: the stage one sample at a time, from rest.

    Parameters
    ----------
    stage : CoupledStage
        The stage to simulate.

    Attributes
    ----------
    stage : CoupledStage
        The stage simulated.
    """

    def __init__(self, stage: CoupledStage):
        self.stage = stage
        self._h = [H.stepper() for H in stage.actuators]
        self._modes = _Modes(stage)

    @property
    def output(self) -> np.ndarray:
        """The noise-free measurement now, ``(p,)``, um."""
        return self._modes.C @ self._modes.q

    def step(self, u) -> np.ndarray:
        """Apply this sample's commands and return the next measurement.

        Parameters
        ----------
        u : array_like
            ``(m,)`` commands, volts, within the input range.

        Returns
        -------
        numpy.ndarray
            ``(p,)``: :attr:`output` after the sample, um.

        Raises
        ------
        ParameterError
            ``u`` of the wrong length, not finite or outside the input range.
        """
        u = self.stage._check(np.reshape(np.asarray(u, float), (1, -1)))[0]
        h = np.array([H.step(x) for H, x in zip(self._h, u, strict=True)])
        self._modes.advance(self._modes.B @ h)
        return self.output


def coupled_stage(
    inputs: int = 3, outputs: int | None = None, *, noise_rms: float = 0.002, dt=1 / 6400
) -> CoupledStage:
    """The default three-actuator coupled stage (module docstring: every number).

    Parameters
    ----------
    inputs : int, optional
        Actuators ``m`` (1 to 6; their Bouc-Wen parameters cycle through three).
    outputs : int, optional
        Sensors ``p`` (default ``m``).
    noise_rms : float, optional
        Sensor noise, um rms.
    dt : float, optional
        Sample time, seconds.

    Returns
    -------
    CoupledStage
        The stage.

    Raises
    ------
    ParameterError
        A count outside 1..6, a negative noise or a bad ``dt``.
    """
    m = as_int("inputs", inputs, minimum=1, maximum=6)
    p = m if outputs is None else as_int("outputs", outputs, minimum=1, maximum=6)
    noise = as_float("noise_rms", noise_rms)
    if noise < 0:
        raise ParameterError(f"noise_rms: expected a value >= 0 um, got {noise:g}")
    scale, a_scale = (1.0, 1.06, 0.95), (1.0, 0.92, 1.08)
    acts = tuple(
        BoucWen(0.10 * scale[j % 3], 0.025 * a_scale[j % 3], 0.008, 0.004) for j in range(m)
    )
    return CoupledStage(dt=as_dt("dt", dt), actuators=acts, outputs=p, noise_rms=noise)
