"""Feedback controllers of Shan & Leang: the discrete PID and the plug-in repetitive
controller (RC) with its low-pass ``Q(z) = a/(z + b)`` and phase leads.

Per-sample computation runs in the Rust core; see docs/feedback.md for the
equations and the conventions chosen.
"""

from __future__ import annotations

import math
from typing import Any

import numpy as np

from .. import _core
from .._errors import ParameterError
from .._validate import as_1d, as_dt, as_float, as_int
from ..io import Model, register
from ..models import DiscreteTF


def _limit(v, side: int) -> float | None:
    """One output limit: a number, or None (or -inf/+inf on its own side) for none."""
    if v is None:
        return None
    if isinstance(v, bool) or not isinstance(v, int | float | np.floating | np.integer):
        raise ParameterError(f"limits: expected numbers or None, got {v!r}")
    try:
        x = float(v)
    except OverflowError:  # an int beyond float range
        raise ParameterError(f"limits: expected finite numbers or None, got {v!r:.40}") from None
    if math.isnan(x) or x == side * math.inf:
        raise ParameterError(f"limits: expected (lo, hi) with lo < hi, got {v!r} as a limit")
    return None if math.isinf(x) else x


@register
class PID(Model):
    """The discrete PID of Shan & Leang section IV-D,

    ``Gc(z) = kp + ki z/(z - 1) + kd (z - 1)/z``

    i.e. ``I_k = I_{k-1} + e_k``, ``D_k = e_k - e_{k-1}``,
    ``u_k = kp e_k + ki I_k + kd D_k`` (gains per sample, as in the paper; ``dt``
    is the sample time the controller runs at and is checked against the plant's).

    ``limits=(lo, hi)`` clamps the output (``None`` for an open side) with
    conditional-integration anti-windup: at a sample where the unclamped output
    is beyond a limit and the error would drive it further out, the integral is
    held. Without limits the controller is exactly ``Gc(z)``.

    Parameters
    ----------
    kp, ki, kd : float
        Proportional, integral and derivative gains, per sample (command units per
        output unit of the error).
    dt : float
        Sample time in seconds.
    limits : tuple of float, optional
        ``(lo, hi)`` output limits in command units (``None`` on a side for no
        limit); ``None`` for none.

    Raises
    ------
    ParameterError
        ``lo >= hi``, a sample time out of range, or a value that is not a finite
        number.

    Attributes
    ----------
    limits : tuple of float or None
        The limits in use, ``None`` for an open side (``None`` when neither side
        has one). The other parameters are kept as attributes of the same names.
    """

    kind = "PID"

    def __init__(self, kp: float, ki: float, kd: float, dt: float, limits=None):
        self.kp = as_float("kp", kp)
        self.ki = as_float("ki", ki)
        self.kd = as_float("kd", kd)
        self.dt = as_dt("dt", dt)
        if limits is None:
            self.limits = None
        else:
            try:
                lo, hi = limits
            except (TypeError, ValueError):
                raise ParameterError(f"limits: expected (lo, hi) or None, got {limits!r}") from None
            lo, hi = _limit(lo, +1), _limit(hi, -1)  # the core checks lo < hi
            self.limits = None if lo is None and hi is None else (lo, hi)
        lo_, hi_ = self.limits if self.limits is not None else (None, None)
        self._core = _core.Pid(
            self.kp,
            self.ki,
            self.kd,
            -math.inf if lo_ is None else lo_,
            math.inf if hi_ is None else hi_,
        )

    def continuous(self) -> dict[str, float | None]:
        """The continuous-time equivalents of the per-sample gains, for a reader
        who tunes in seconds: ``u = Kp e + Ki int e dt + Kd de/dt`` with ``Kp =
        kp``, ``Ki = ki / dt`` (per second) and ``Kd = kd dt`` (seconds), the
        discrete PID's limit for frequencies well below the sample rate
        (``z/(z - 1) -> 1/(s dt)``, ``(z - 1)/z -> s dt``); and the standard form's
        ``Ti = Kp / Ki``, ``Td = Kd / Kp`` (seconds; None where ``Kp`` or ``Ki`` is
        zero).

        Returns
        -------
        dict
            ``Kp``, ``Ki``, ``Kd``, ``Ti``, ``Td``.
        """
        Ki, Kd = self.ki / self.dt, self.kd * self.dt
        return {
            "Kp": self.kp,
            "Ki": Ki,
            "Kd": Kd,
            "Ti": self.kp / Ki if self.kp and Ki else None,
            "Td": Kd / self.kp if self.kp else None,
        }

    def params(self) -> dict[str, Any]:
        p: dict[str, Any] = {"kp": self.kp, "ki": self.ki, "kd": self.kd, "dt": self.dt}
        if self.limits is not None:
            p["limits"] = list(self.limits)
        return p

    def simulate(self, e) -> np.ndarray:
        """The controller output for the error sequence ``e``, from rest (Rust).

        Parameters
        ----------
        e : array_like
            The error (1-D), output units.

        Returns
        -------
        numpy.ndarray
            One command per error sample, command units (clamped to ``limits``).
        """
        return self._core.simulate(as_1d("e", e))

    def tf(self) -> DiscreteTF:
        """``Gc(z)`` as a :class:`DiscreteTF` (the controller without limits):
        ``[kp + ki + kd, -kp - 2 kd, kd] / [1, -1, 0]`` in powers of ``z^-1``.

        Returns
        -------
        DiscreteTF
            ``Gc(z)`` with the controller's ``dt``.
        """
        return DiscreteTF(
            [self.kp + self.ki + self.kd, -self.kp - 2 * self.kd, self.kd],
            [1.0, -1.0, 0.0],
            self.dt,
        )

    def freqresp(self, omega=None, n: int = 512):
        """``(omega, Gc(e^{j omega dt}))``, ``omega`` in rad/s.

        Parameters
        ----------
        omega : array_like, optional
            Frequencies in rad/s.
        n : int, optional
            Number of points without ``omega`` (see :meth:`DiscreteTF.freqresp`).

        Returns
        -------
        omega : numpy.ndarray
            The frequencies, rad/s.
        response : numpy.ndarray
            ``Gc(e^{j omega dt})``, complex.
        """
        return self.tf().freqresp(omega, n)


def q_from_cutoff(cutoff_hz: float, dt: float) -> tuple[float, float]:
    """``(a, b)`` of ``Q(z) = a/(z + b)`` with unit DC gain (``a = 1 + b``),
    ``|a| + |b| = 1`` and ``|Q| = 1/sqrt(2)`` (-3 dB) at ``cutoff_hz``.

    With ``b = -p``: ``p = (2 - c) - sqrt((2 - c)^2 - 1)``, ``c = cos(2 pi
    cutoff_hz dt)``; needs ``0 < cutoff_hz < 1/(2 dt)``. Shan & Leang's 250 Hz at
    10 kHz gives ``(0.14508, -0.85492)``.

    Parameters
    ----------
    cutoff_hz : float
        The -3 dB frequency, in Hz, below Nyquist.
    dt : float
        Sample time in seconds.

    Returns
    -------
    tuple of float
        ``(a, b)``, the ``q`` of :class:`RepetitiveControl`.

    Raises
    ------
    ParameterError
        A cut-off not inside ``(0, 1/(2 dt))``, or an invalid sample time.
    """
    c = as_float("cutoff_hz", cutoff_hz)
    dt = as_dt("dt", dt)
    if not 0 < c < 0.5 / dt:
        raise ParameterError(
            f"cutoff_hz: expected 0 < cutoff_hz < Nyquist = {0.5 / dt:g} Hz, got {c:g}"
        )
    return _core.q_from_cutoff(c, dt)


@register
class RepetitiveControl(Model):
    """The plug-in repetitive controller of Shan & Leang Fig. 1(a).

    ``period`` is N (samples), ``q = (a, b)`` gives ``Q(z) = a/(z + b)`` with
    ``|a| + |b| <= 1``, ``m1`` is the lead ``z^m1`` inside the loop and ``m2`` the
    lead ``z^m2`` on the output. The signal generator is

    ``A/E = Q z^m1 z^-N / (1 - Q z^m1 z^-N)``  (loop delay N - m1; docs/conventions.md)

    and the RC adds ``k_rc z^m2 A`` to the error entering the feedback controller.
    Causality of the leads needs ``N >= m1 + m2 + 2``. ``dt`` (optional) is the
    sample time the RC was designed for; when given it is checked against the
    plant's.

    Parameters
    ----------
    period : int
        The period ``N`` of the reference, in samples (at most 2^26).
    k_rc : float
        The RC gain, ``>= 0`` (dimensionless).
    q : tuple of float
        ``(a, b)`` of ``Q(z) = a/(z + b)``, ``|a| + |b| <= 1`` and ``|b| < 1``
        (see :func:`q_from_cutoff`).
    m1, m2 : int, optional
        The leads, in samples, ``>= 0``.
    dt : float, optional
        Sample time in seconds, or ``None``.

    Raises
    ------
    ParameterError
        ``N < m1 + m2 + 2``, ``k_rc < 0``, a ``Q`` with ``|Q| > 1`` or unstable, or
        a value that is not a finite number.

    Attributes
    ----------
    q : tuple of float
        ``(a, b)``. The other parameters are kept as attributes of the same
        names.
    """

    kind = "RepetitiveControl"

    def __init__(self, period: int, k_rc: float, q, m1: int = 0, m2: int = 0, dt=None):
        # Conversions only: the core checks N >= m1 + m2 + 2, N <= MAX_PERIOD,
        # k_rc >= 0 and |a| + |b| <= 1, |b| < 1.
        self.m1 = as_int("m1", m1, minimum=0)
        self.m2 = as_int("m2", m2, minimum=0)
        self.period = as_int("period", period, minimum=0)
        self.k_rc = as_float("k_rc", k_rc)
        try:
            a, b = q
        except (TypeError, ValueError):
            raise ParameterError(f"q: expected (a, b) of Q(z) = a/(z + b), got {q!r}") from None
        a, b = as_float("q", a), as_float("q", b)
        self.q = (a, b)
        self.dt = None if dt is None else as_dt("dt", dt)
        self._core = _core.Repetitive(self.period, self.k_rc, a, b, self.m1, self.m2)

    @classmethod
    def with_cutoff(
        cls,
        period: int,
        k_rc: float,
        cutoff_hz: float,
        dt: float,
        m1: int = 0,
        m2: int = 0,
    ) -> RepetitiveControl:
        """The RC with ``Q`` from :func:`q_from_cutoff` (and ``dt`` recorded).

        Parameters
        ----------
        period : int
            The period ``N``, in samples.
        k_rc : float
            The RC gain, ``>= 0``.
        cutoff_hz : float
            The -3 dB frequency of ``Q``, in Hz.
        dt : float
            Sample time in seconds.
        m1, m2 : int, optional
            The leads, in samples.

        Returns
        -------
        RepetitiveControl
            The controller, with ``dt`` set.

        Raises
        ------
        ParameterError
            An invalid parameter (as for the constructor and
            :func:`q_from_cutoff`).
        """
        return cls(period, k_rc, q_from_cutoff(cutoff_hz, dt), m1, m2, dt=dt)

    def params(self) -> dict[str, Any]:
        p: dict[str, Any] = {
            "period": self.period,
            "k_rc": self.k_rc,
            "q": list(self.q),
            "m1": self.m1,
            "m2": self.m2,
        }
        if self.dt is not None:
            p["dt"] = self.dt
        return p

    def simulate(self, e) -> np.ndarray:
        """The RC output ``k_rc z^m2 A`` for the error sequence ``e`` (as
        :meth:`PID.simulate`); it is added to the error entering the feedback
        controller.

        Parameters
        ----------
        e : array_like
            As for :meth:`PID.simulate`.

        Returns
        -------
        numpy.ndarray
            One value per error sample, in the units of ``e``.
        """
        return self._core.simulate(as_1d("e", e))

    def Q(self, z):
        """``Q(z) = a/(z + b)`` at complex ``z``.

        Parameters
        ----------
        z : complex or array_like
            Points of the complex plane.

        Returns
        -------
        complex or numpy.ndarray
            ``Q(z)``, of the shape of ``z``.
        """
        a, b = self.q
        return a / (np.asarray(z, dtype=complex) + b)

    def tf(self, dt: float | None = None) -> DiscreteTF:
        """The RC from ``e`` to its output as a :class:`DiscreteTF` (order
        ``N - m1 + 1``; for analysis, the simulation uses a ring buffer):
        ``k_rc a z^-(N-m1-m2+1) / (1 + b z^-1 - a z^-(N-m1+1))``.

        Parameters
        ----------
        dt : float, optional
            Sample time in seconds (``None``: the RC's own).

        Returns
        -------
        DiscreteTF
            The RC from its error input to its output.

        Raises
        ------
        ParameterError
            No ``dt`` given and none recorded in the RC.
        """
        dt = self.dt if dt is None else as_dt("dt", dt)
        if dt is None:
            raise ParameterError("dt: the RC has no sample time; pass dt")
        a, b = self.q
        L = self.period - self.m1 + 1
        num = np.zeros(L - self.m2 + 1)
        num[-1] = self.k_rc * a
        den = np.zeros(L + 1)
        den[0], den[1] = 1.0, b
        den[L] -= a
        return DiscreteTF(num, den, dt)
