"""A second-order section (biquad), such as a notch filter, run in the Rust
core (crates/hystcomp/src/biquad.rs). Equations: docs/models.md, "Biquad".

It lives in :mod:`hystcomp.models` with the other kinds of the core's registry
that are stepped as operators: the controllers of :mod:`hystcomp.control` use
it (as a feedback filter) and sit above it.
"""

from __future__ import annotations

from typing import Any

import numpy as np

from .. import _core
from .._validate import as_float, frequencies
from ..io import register
from ._operators import RateDependentOperator

_COEFFICIENTS = ("b0", "b1", "b2", "a1", "a2")
_NOTCH = ("f0", "width", "depth", "dt")
_LOW_PASS = ("f0", "zeta", "gain", "dt")


@register
class Biquad(RateDependentOperator):
    """A second-order section at sample time ``dt``,
    ``H(z) = (b0 + b1 z^-1 + b2 z^-2) / (1 + a1 z^-1 + a2 z^-2)``, run in
    transposed direct form II (``y = b0 x + s1``, ``s1 <- b1 x - a1 y + s2``,
    ``s2 <- b2 x - a2 y``; the state ``[s1, s2]`` is zero at rest).

    It is linear, not rate-independent: it shares the operators' interface
    (``simulate``, ``stepper``, ``inverse``, files) so that it can sit in a
    :class:`~hystcomp.Series`, on a controller's feedback path or in a C loop
    (the generic operator handle), but has no describing function.
    :meth:`notch` designs a notch.

    Parameters
    ----------
    b0, b1, b2 : float
        Numerator coefficients (of ``z^0``, ``z^-1``, ``z^-2``).
    a1, a2 : float
        Denominator coefficients of ``z^-1`` and ``z^-2`` (that of ``z^0`` is 1);
        the poles must be stable, ``|a2| < 1`` and ``|a1| < 1 + a2``.
    dt : float
        Sample time in seconds.
    mode : str, optional
        ``"forward"`` (the section) or ``"inverse"`` (its inverse, from the same
        coefficients); :meth:`inverse` sets it.

    Raises
    ------
    ParameterError
        A coefficient that is not finite, unstable poles (naming ``a2`` or
        ``a1``), a bad sample time or ``mode``.
    NoInverseError
        ``mode="inverse"`` for a section that is not minimum phase.
    """

    kind = "Biquad"

    def __init__(self, b0, b1, b2, a1, a2, dt, mode: str = "forward"):
        for name, value in zip(_COEFFICIENTS, (b0, b1, b2, a1, a2), strict=True):
            setattr(self, name, as_float(name, value))
        self.dt = as_float("dt", dt)
        self.mode = str(mode)
        self._core = self._build_core()  # the core checks the values

    @classmethod
    def notch(cls, f0, width, depth, dt) -> Biquad:
        """A notch at ``f0`` Hz, by the bilinear transform prewarped at ``f0``
        (the core's design; docs/models.md gives the coefficients).

        Parameters
        ----------
        f0 : float
            The notch frequency in Hz, ``0 < f0 < 1 / (2 dt)``.
        width : float
            Its bandwidth in Hz, ``> 0`` (the quality factor is ``f0 / width``);
            for ``depth = 0`` the band between the -3 dB points, on the
            prewarped frequency scale.
        depth : float
            The gain at ``f0``, ``>= 0`` (0: a full notch; above 1: a peak).
        dt : float
            Sample time in seconds.

        Returns
        -------
        Biquad
            Gain ``depth`` at ``f0``, 1 at DC and at the Nyquist frequency.

        Raises
        ------
        ParameterError
            A value outside the ranges above, named.
        """
        return cls._design("notch", _NOTCH, (f0, width, depth, dt))

    @classmethod
    def low_pass(cls, f0, zeta, gain, dt) -> Biquad:
        """The second-order low pass ``gain w0^2 / (s^2 + 2 zeta w0 s + w0^2)``
        (``w0 = 2 pi f0``) by the bilinear transform prewarped at ``f0`` (the
        core's design; docs/models.md gives the coefficients). With a negative
        ``gain``, the positive-position-feedback filter of a controller's
        damping loop (:class:`~hystcomp.Controller`'s ``damping``).

        Parameters
        ----------
        f0 : float
            The corner frequency in Hz, ``0 < f0 < 1 / (2 dt)``.
        zeta : float
            The damping ratio of its poles, ``> 0``.
        gain : float
            The gain at DC (any finite number; the gain at ``f0`` is ``gain /
            (2 zeta)``).
        dt : float
            Sample time in seconds.

        Returns
        -------
        Biquad
            Gain ``gain`` at DC, ``gain / (2 zeta)`` at ``f0``, 0 at the Nyquist
            frequency.

        Raises
        ------
        ParameterError
            A value outside the ranges above, named.
        """
        return cls._design("low_pass", _LOW_PASS, (f0, zeta, gain, dt))

    @classmethod
    def _design(cls, form: str, names: tuple[str, ...], values: tuple) -> Biquad:
        """The section of the core's design ``form`` for ``values``, each a
        number (named by ``names`` in an error); the core checks their ranges."""
        args = [as_float(name, v) for name, v in zip(names, values, strict=True)]
        return cls(**_core.design(cls.kind, form, args))

    def params(self) -> dict[str, Any]:
        out: dict[str, Any] = {name: getattr(self, name) for name in _COEFFICIENTS}
        out["dt"] = self.dt
        if self.mode != "forward":
            out["mode"] = self.mode
        return out

    @property
    def num(self) -> np.ndarray:
        """The numerator of what the block computes, in powers of ``z^-1``
        (``[1, a1, a2]`` for the inverse), as ``scipy.signal`` takes it."""
        fwd = np.array([self.b0, self.b1, self.b2])
        return np.array([1.0, self.a1, self.a2]) if self.mode == "inverse" else fwd

    @property
    def den(self) -> np.ndarray:
        """The denominator of what the block computes, in powers of ``z^-1``
        (``[b0, b1, b2]`` for the inverse)."""
        fwd = np.array([1.0, self.a1, self.a2])
        return np.array([self.b0, self.b1, self.b2]) if self.mode == "inverse" else fwd

    def freqresp(self, omega=None, n: int = 512):
        """Frequency response ``(omega, H(e^{j omega dt}))``, ``omega`` in rad/s,
        as :meth:`DiscreteTF.freqresp <hystcomp.DiscreteTF.freqresp>` gives it
        (without ``omega``, ``n`` points over ``[0, pi/dt)``).

        Parameters
        ----------
        omega : array_like, optional
            Frequencies in rad/s (1-D).
        n : int, optional
            How many frequencies without ``omega`` (1 to 2^24).

        Returns
        -------
        omega : numpy.ndarray
            The frequencies, rad/s.
        response : numpy.ndarray
            ``H(e^{j omega dt})`` of what the block computes, complex.
        """
        omega = frequencies(omega, n, self.dt)
        zinv = np.exp(-1j * omega * self.dt)
        return omega, np.polyval(self.num[::-1], zinv) / np.polyval(self.den[::-1], zinv)

    def inverse(self) -> Biquad:
        """The inverse section (or, of an inverse, the section again), from the
        same coefficients: ``(1 + a1 z^-1 + a2 z^-2) / (b0 + b1 z^-1 + b2 z^-2)``.

        Returns
        -------
        Biquad
            The same coefficients with ``mode="inverse"`` (``"forward"`` for an
            inverse).

        Raises
        ------
        NoInverseError
            The section is not minimum phase (``b0 = 0``, or a zero on or outside
            the unit circle, as a full notch has): its inverse would not be
            causal or not stable; the message gives the condition.
        """
        mode = "forward" if self.mode == "inverse" else "inverse"
        return Biquad(self.b0, self.b1, self.b2, self.a1, self.a2, self.dt, mode=mode)

    @classmethod
    def _corpus_examples(cls) -> dict[str, Biquad]:
        section = cls(0.5, -0.2, 0.1, -1.2, 0.5, 1e-3)
        return {
            "biquad_notch": cls.notch(120.0, 15.0, 0.05, 1e-4),
            "biquad_inverse": section.inverse(),
        }
