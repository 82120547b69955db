"""Discrete linear systems: :class:`DiscreteTF` (the cascade of Fig. 2(a) is in
_series.py).

Coefficients are in powers of ``z^-1``, as ``scipy.signal.lfilter`` and
``scipy.signal.freqz`` take them (python-control and ``scipy.signal.dlti`` use
positive powers of ``z``; :meth:`DiscreteTF.from_control` and
:meth:`DiscreteTF.to_control` convert). Simulation runs in the Rust core.
"""

from __future__ import annotations

import math
import warnings
from typing import Any

import numpy as np

from .. import _core
from .._errors import ParameterError
from .._validate import as_1d, as_dt, frequencies
from ..io import Model, register


def _polyval_zinv(c: np.ndarray, zinv: np.ndarray) -> np.ndarray:
    """sum_i c[i] z^-i for an array of z^-1 values (Horner)."""
    return np.polyval(c[::-1], zinv)


@register
class DiscreteTF(Model):
    """A discrete-time SISO transfer function

    ``H(z) = (num[0] + num[1] z^-1 + ...) / (den[0] + den[1] z^-1 + ...)``

    with sample time ``dt`` (seconds). Coefficients are normalised so that
    ``den[0] = 1`` and padded with zeros to a common length; ``simulate`` equals
    ``scipy.signal.lfilter(num, den, u)``.

    Parameters
    ----------
    num : array_like
        Numerator coefficients, in powers of ``z^-1``.
    den : array_like
        Denominator coefficients, in powers of ``z^-1``, ``den[0] != 0``.
    dt : float
        Sample time in seconds (1e-15 to 1e9).

    Raises
    ------
    ParameterError
        ``den[0] = 0``, a sample time out of range, or coefficients that are not
        finite numbers.

    Attributes
    ----------
    num : numpy.ndarray
        The numerator, normalised and padded (read-only).
    den : numpy.ndarray
        The denominator, ``den[0] = 1``, padded (read-only).
    dt : float
        Sample time in seconds.
    """

    kind = "DiscreteTF"

    def __init__(self, num, den, dt):
        num = as_1d("num", num)
        den = as_1d("den", den)  # the core checks den[0] != 0
        self.dt = as_dt("dt", dt)
        self._core = _core.DiscreteTF(num, den)
        self.num = self._core.num
        self.den = self._core.den
        self.num.flags.writeable = False
        self.den.flags.writeable = False

    def params(self) -> dict[str, Any]:
        return {"num": self.num, "den": self.den, "dt": self.dt}

    @property
    def order(self) -> int:
        """Number of state variables, ``len(num) - 1``."""
        return int(self.num.size - 1)

    @property
    def is_strictly_proper(self) -> bool:
        """``True`` when ``num[0] == 0`` (no direct feedthrough)."""
        return bool(self.num[0] == 0.0)

    def simulate(self, u) -> np.ndarray:
        """The response to ``u`` from rest (Rust; equals ``lfilter(num, den, u)``).

        Parameters
        ----------
        u : array_like
            Input sequence (1-D), one sample per ``dt``.

        Returns
        -------
        numpy.ndarray
            One output per input sample.
        """
        return self._core.simulate(as_1d("u", u))

    def __call__(self, z):
        """``H(z)`` at complex ``z`` (scalar or array)."""
        z = np.asarray(z, dtype=complex)
        zinv = 1.0 / z
        return _polyval_zinv(self.num, zinv) / _polyval_zinv(self.den, zinv)

    def freqresp(self, omega=None, n: int = 512):
        """Frequency response ``(omega, H(e^{j omega dt}))``, ``omega`` in rad/s.

        Without ``omega``, ``n`` points over ``[0, pi/dt)`` as
        ``scipy.signal.freqz`` spaces them.

        Parameters
        ----------
        omega : array_like, optional
            Frequencies in rad/s (1-D).
        n : int, optional
            Number of points without ``omega``, 1 to 2^24.

        Returns
        -------
        omega : numpy.ndarray
            The frequencies, rad/s.
        response : numpy.ndarray
            ``H(e^{j omega dt})``, complex.
        """
        omega = frequencies(omega, n, self.dt)
        return omega, self(np.exp(1j * omega * self.dt))

    def poles(self) -> np.ndarray:
        """Roots of the denominator in ``z``.

        Returns
        -------
        numpy.ndarray
            The poles, complex.
        """
        return np.roots(self.den)

    def zeros(self) -> np.ndarray:
        """Finite roots of the numerator in ``z``.

        Returns
        -------
        numpy.ndarray
            The zeros, complex.
        """
        return np.roots(self.num)

    def dcgain(self) -> float:
        """``H(1) = sum(num) / sum(den)``; ``inf`` (signed) at a pole at ``z = 1``.

        Returns
        -------
        float
            The static gain (``nan`` when both sums are zero).
        """
        sn, sd = float(self.num.sum()), float(self.den.sum())
        if sd == 0.0:
            return math.copysign(math.inf, sn) if sn != 0 else math.nan
        return sn / sd

    def to_control(self):
        """A python-control ``TransferFunction`` with the same ``dt``.

        Returns
        -------
        control.TransferFunction
            The same system in positive powers of ``z`` (needs python-control).
        """
        import control  # deferred: python-control is optional

        return control.tf(self.num.tolist(), self.den.tolist(), self.dt)

    def to_statespace(self):
        """A python-control ``StateSpace`` realisation (via ``control.tf2ss``).

        Returns
        -------
        control.StateSpace
            A realisation with the same ``dt`` (needs python-control).
        """
        import control  # deferred: python-control is optional

        return control.tf2ss(self.to_control())

    @classmethod
    def from_control(cls, sys) -> DiscreteTF:
        """From a discrete python-control ``TransferFunction`` or ``StateSpace``
        (SISO, with a numeric ``dt > 0``).

        Parameters
        ----------
        sys : control.TransferFunction or control.StateSpace
            The discrete system, proper (causal).

        Returns
        -------
        DiscreteTF
            The same system in powers of ``z^-1``, with ``sys.dt``.

        Raises
        ------
        ParameterError
            Not a python-control system, not SISO, not discrete, or improper.
        """
        import control  # deferred: python-control is optional

        if not isinstance(sys, control.TransferFunction | control.StateSpace):
            raise ParameterError(
                f"sys: expected a python-control TransferFunction or StateSpace, "
                f"got {type(sys).__name__}"
            )
        if sys.ninputs != 1 or sys.noutputs != 1:
            raise ParameterError(
                f"sys: expected a SISO system, got {sys.noutputs} outputs x {sys.ninputs} inputs"
            )
        dt = sys.dt
        if dt is None or isinstance(dt, bool) or dt == 0:
            raise ParameterError(
                f"sys.dt: expected a discrete system with a numeric sample time > 0, got {dt!r} "
                "(discretise continuous models with DiscreteTF.from_continuous)"
            )
        if isinstance(sys, control.StateSpace):
            sys = control.ss2tf(sys)
        num = np.atleast_1d(np.asarray(sys.num[0][0], dtype=float))
        den = np.atleast_1d(np.asarray(sys.den[0][0], dtype=float))
        num = np.trim_zeros(num, "f") if np.any(num) else np.zeros(1)
        den = np.trim_zeros(den, "f")
        if den.size == 0:
            raise ParameterError("sys: the denominator is zero")
        if num.size > den.size:
            raise ParameterError(
                f"sys: expected a proper system (numerator degree {num.size - 1} <= "
                f"denominator degree {den.size - 1}), a discrete system must be causal"
            )
        # Positive powers of z -> powers of z^-1: delay by the relative degree.
        num = np.concatenate([np.zeros(den.size - num.size), num])
        return cls(num, den, float(dt))

    @classmethod
    def convert(cls, system, name: str = "system") -> DiscreteTF:
        """``system`` as a :class:`DiscreteTF`: itself, or a discrete
        python-control system converted (what every function that takes a
        linear system accepts).

        Parameters
        ----------
        system : DiscreteTF or control.TransferFunction or control.StateSpace
            A discrete linear system.
        name : str, optional
            The parameter's name, for the error message.

        Returns
        -------
        DiscreteTF
            ``system`` itself when it is one, else the converted system.

        Raises
        ------
        ParameterError
            ``system`` is neither (the message names ``name``).
        """
        if isinstance(system, DiscreteTF):
            return system
        try:
            import control  # deferred: python-control is optional and slow to import
        except ImportError:  # pragma: no cover - control is optional
            control = None
        if control is not None and isinstance(
            system, control.TransferFunction | control.StateSpace
        ):
            return cls.from_control(system)
        raise ParameterError(
            f"{name}: expected a hystcomp.DiscreteTF, a Cascade or a discrete python-control "
            f"system, got {type(system).__name__}"
        )

    @classmethod
    def from_continuous(cls, system, dt, method: str = "zoh") -> DiscreteTF:
        """Discretise a continuous model (zero-order hold by default).

        ``system`` is ``(num, den)`` in powers of ``s`` (highest first, as
        ``scipy.signal`` writes them), a continuous python-control system, or a
        ``scipy.signal.lti``. ``method`` is passed to
        ``scipy.signal.cont2discrete`` ("zoh", "foh", "bilinear", ...).

        Parameters
        ----------
        system : tuple or control.TransferFunction or control.StateSpace or scipy.signal.lti
            The continuous SISO model, proper.
        dt : float
            Sample time in seconds.
        method : str, optional
            The discretisation method.

        Returns
        -------
        DiscreteTF
            The discrete model (strictly proper stays strictly proper under ZOH).

        Raises
        ------
        ParameterError
            An improper, non-SISO or discrete ``system``, an unknown ``method``,
            or a discretised model that is not finite.
        """
        from scipy import signal  # deferred: scipy.signal imports scipy.optimize (slow)

        dt = as_dt("dt", dt)
        num, den = _continuous_tf(system)
        if num.size > den.size:
            raise ParameterError(
                f"system: expected a proper continuous model (numerator degree {num.size - 1} "
                f"<= denominator degree {den.size - 1})"
            )
        if not isinstance(method, str):
            raise ParameterError(f"method: expected a name such as 'zoh', got {method!r}")
        try:
            # Ill-conditioned models (coefficients near 1e-300) make scipy warn and
            # overflow; the result is checked below instead.
            with np.errstate(all="ignore"), warnings.catch_warnings():
                warnings.simplefilter("ignore")
                numd, dend, _ = signal.cont2discrete((num, den), dt, method=method)
        except (ValueError, np.linalg.LinAlgError) as exc:
            raise ParameterError(f"method: {exc}") from None
        numd = np.atleast_1d(np.squeeze(numd)).astype(float)
        dend = np.atleast_1d(np.asarray(dend, dtype=float))
        if not (np.isfinite(numd).all() and np.isfinite(dend).all()):
            raise ParameterError(
                "system: the discretised model is not finite (the continuous model is too "
                "ill-conditioned for this dt; rescale its coefficients)"
            )
        if num.size < den.size and method == "zoh":
            numd[0] = 0.0  # a strictly proper model stays strictly proper under ZOH
        # Equal lengths: positive powers of z and powers of z^-1 coincide.
        return cls(numd, dend, dt)


def _continuous_tf(system) -> tuple[np.ndarray, np.ndarray]:
    if isinstance(system, tuple | list) and len(system) == 2:
        num = np.trim_zeros(as_1d("system num", system[0]), "f")
        den = np.trim_zeros(as_1d("system den", system[1]), "f")
        if den.size == 0:
            raise ParameterError("system den: expected a non-zero denominator")
        return (num if num.size else np.zeros(1)), den
    try:
        import control  # deferred: python-control is optional and slow to import
    except ImportError:  # pragma: no cover - control is optional
        control = None
    if control is not None and isinstance(system, control.TransferFunction | control.StateSpace):
        if system.dt not in (0, None):
            raise ParameterError(
                f"system: expected a continuous-time model (dt = 0), got dt = {system.dt!r}"
            )
        if system.ninputs != 1 or system.noutputs != 1:
            raise ParameterError("system: expected a SISO model")
        if isinstance(system, control.StateSpace):
            system = control.ss2tf(system)
        return _continuous_tf((system.num[0][0], system.den[0][0]))
    from scipy import signal  # deferred: scipy.signal imports scipy.optimize (slow)

    if isinstance(system, signal.lti):
        tf = system.to_tf()
        return _continuous_tf((tf.num, tf.den))
    raise ParameterError(
        f"system: expected (num, den), a python-control system or a scipy.signal.lti, "
        f"got {type(system).__name__}"
    )
