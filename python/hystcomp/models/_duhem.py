"""The generalized Duhem model (Coleman-Hodgdon class) and its exact inverse.

The per-sample computation, the checks and the exact path solution live in the
Rust core (crates/hystcomp/src/duhem.rs); this class converts the arguments,
names the sample the core refused, and carries the model-file conventions.
Equations: docs/models.md.
"""

from __future__ import annotations

from typing import Any

import numpy as np

from .._errors import ParameterError
from .._validate import as_1d, as_float, frozen
from ..io import register
from ._operators import RateIndependentOperator, Stepper, _finite_output


def _coefficients(name: str, c) -> np.ndarray:
    """A private read-only copy of a polynomial's coefficients (a scalar is a
    constant); the core checks their number and values."""
    if np.ndim(c) == 0 and not isinstance(c, str | bytes):
        c = [c]
    return frozen(as_1d(name, c))


class DuhemStepper(Stepper):
    """A :class:`~hystcomp.Stepper` of a :class:`Duhem` model or its inverse that
    raises, naming the sample, where the core refuses one (an input outside
    ``u_range``, or a target the inverse reaches only outside it); the state is
    then left as it was.

    Parameters
    ----------
    operator : Duhem
        The model to run (usually through ``model.stepper()``).
    """

    __slots__ = ()

    def step(self, x: float) -> float:
        y = super().step(x)
        if np.isnan(y):
            raise self.operator._range_error("x", 0, float(x))
        return y

    def simulate(self, u) -> np.ndarray:
        u = as_1d("u", u)
        with self._lock:
            state = self._s.state
            out = self._s.simulate(u)
            bad = np.flatnonzero(np.isnan(out))
            if bad.size:
                # rerun up to the refused sample: the state is as it was after the last good one
                self._s.state = state
                self._s.simulate(u[: bad[0]])
        if bad.size:
            raise self.operator._range_error("u", int(bad[0]), float(u[bad[0]]))
        return out


@register
class Duhem(RateIndependentOperator):
    """The generalized Duhem model of the Coleman-Hodgdon class:

    ``dy = alpha |du| (f(u) - y) + g(u) du``,

    with ``f`` and ``g`` polynomials (coefficients in increasing powers, degree
    at most 5) and ``y = initial``, ``u = 0`` before the first sample. The
    classical Coleman-Hodgdon model is ``f(u) = a u``, ``g(u) = b``.

    For a fixed direction of ``u`` the equation is linear in ``y`` with
    constant coefficient, so between two samples it is solved exactly along
    the monotone path from ``u_{k-1}`` to ``u_k`` (for every polynomial ``f``
    and ``g``): the output depends only on the input sequence.

    ``y`` is strictly increasing along every path when ``min g > max |g - f'|``
    and ``alpha |initial - f(0)| < min g`` over the input range (for ``f = a u``,
    ``g = b``: ``a > 0`` and ``b > a / 2``, the smallest slope being
    ``min(a, 2 b - a)``); :meth:`inverse` exists when it is so with a margin,
    ``min g - max |g - f'| > 1e-9 (max g + max |g - f'|)`` (the smallest slope
    above a billionth of the largest, as for :class:`BoucWen`). For other ``f``
    and ``g`` this is checked over ``u_range``, which the inverse then needs.

    Parameters
    ----------
    alpha : float
        ``alpha > 0``, per input unit: how fast ``y`` approaches ``f(u)``.
    f : array_like
        Coefficients of ``f`` in increasing powers (1 to 6), output units per
        power of the input unit.
    g : array_like
        Coefficients of ``g`` in increasing powers (1 to 6; a number is a
        constant), output units per input unit per power of the input unit.
    initial : float, optional
        ``y`` before the first sample (where ``u = 0``), output units.
    u_range : tuple of float, optional
        ``(lo, hi)``, ``lo < hi``, containing 0: the inputs the model takes
        (others raise ``ParameterError`` naming the sample) and where
        monotonicity is checked. ``None``: any input.
    mode : str, optional
        ``"forward"`` (the model) or ``"inverse"`` (its exact inverse, input the
        desired ``y``); :meth:`inverse` sets it.

    Raises
    ------
    ParameterError
        A value that is not a finite number, ``alpha <= 0``, no coefficients
        or more than 6, a ``u_range`` that is not ``(lo, hi)`` with ``lo < hi``
        around 0, or an unknown ``mode``.
    NoInverseError
        ``mode="inverse"`` when ``y`` is not shown strictly increasing (as for
        :meth:`inverse`).
    """

    kind = "Duhem"
    _FIELDS = ("alpha", "f", "g", "initial", "u_range", "mode")

    def __init__(
        self,
        alpha: float,
        f,
        g,
        initial: float = 0.0,
        u_range=None,
        mode: str = "forward",
    ):
        self.alpha = as_float("alpha", alpha)
        self.f = _coefficients("f", f)
        self.g = _coefficients("g", g)
        self.initial = as_float("initial", initial)
        if u_range is None:
            self.u_range = None
        else:
            r = as_1d("u_range", u_range)
            if r.size != 2:
                raise ParameterError(f"u_range: expected (lo, hi), got {r.size} values")
            self.u_range = (float(r[0]), float(r[1]))
        self.mode = str(mode)
        self._core = self._build_core()  # the core checks the values

    def params(self) -> dict[str, Any]:
        p = super().params()
        if p["u_range"] is None:
            del p["u_range"]
        return p

    def _range_error(self, name: str, k: int, value: float) -> ParameterError:
        """The error for the sample ``k`` (value ``value``) of ``name`` that the
        core refused."""
        where = f"sample {k} ({value})" if name != "x" else f"x = {value}"
        if self.u_range is None:  # no range to leave: the output overflowed
            return ParameterError(
                f"{name}: the output for {where} overflows the range of a double "
                "(rescale the model or the input)"
            )
        if self.mode == "forward":
            return ParameterError(
                f"{name}: {where} is outside u_range = {list(self.u_range or ())}"
            )
        return ParameterError(
            f"{name}: {where} is reached only by an input outside u_range = "
            f"{list(self.u_range or ())}"
        )

    def simulate(self, u) -> np.ndarray:
        """Output for the input sequence ``u`` (1-D), from the initial state.

        Parameters
        ----------
        u : array_like
            Input sequence (1-D): command units for the model, output units for
            its inverse.

        Returns
        -------
        numpy.ndarray
            One output per input sample.

        Raises
        ------
        ParameterError
            A sample outside ``u_range`` (for the inverse, a target only an input
            outside it reaches), named by its index; or an output beyond the
            range of a double.
        """
        u = as_1d("u", u)
        out = self._core.simulate(u)
        bad = np.flatnonzero(np.isnan(out))
        if bad.size:
            raise self._range_error("u", int(bad[0]), float(u[bad[0]]))
        return _finite_output(out)

    def stepper(self) -> DuhemStepper:
        """A stateful stepper at the initial state.

        Returns
        -------
        DuhemStepper
            A new stepper, raising on the samples the model refuses.
        """
        return DuhemStepper(self)

    def inverse(self) -> Duhem:
        """The exact inverse (or, of an inverse, the model again).

        On each step it solves ``y(u) = y_d`` along the path: the step in ``u``
        lies in the bracket ``[|dy| / s_max, |dy| / s_min]`` that the slope bounds
        give, where a safeguarded Newton iteration on the exact path solution
        finds it to ``1e-14`` of the bracket.

        Returns
        -------
        Duhem
            The same parameters with ``mode="inverse"`` (``"forward"`` for an
            inverse): input in output units, output in input units.

        Raises
        ------
        NoInverseError
            ``y`` is not shown strictly increasing: the message names
            ``u_range`` (``f`` not linear or ``g`` not constant, and no range to
            check them on), ``slopes`` (``min g <= max |g - f'|``) or ``initial``
            (``alpha |initial - f(0)| >= min g``).
        """
        return self._with_mode("forward" if self.mode != "forward" else "inverse")

    def _with_mode(self, mode: str) -> Duhem:
        return Duhem(self.alpha, self.f, self.g, self.initial, self.u_range, mode=mode)

    def _describing_closed_form(self, amps: np.ndarray) -> np.ndarray | None:
        """The classical form's ``N(A)`` (``f = a0 + a1 u``, ``g = b``, the model
        itself): with ``z = alpha A`` and ``kappa = (b - a1) / alpha``,
        ``N = a1 + 2 kappa I_1(z) / (A cosh z) + 4 j kappa (1 - tanh(z) / z) / (pi A)``
        (docs/models.md derives it)."""
        if self.mode != "forward" or self.f.size > 2 or self.g.size != 1:
            return None
        if self.u_range is not None and (amps > min(-self.u_range[0], self.u_range[1])).any():
            return None  # the numerical path names the refused sample
        from scipy.special import i1e  # deferred: scipy.special is slow to import

        a1 = float(self.f[1]) if self.f.size == 2 else 0.0
        kappa = (float(self.g[0]) - a1) / self.alpha
        z = self.alpha * amps
        # I_1(z) / cosh(z) = i1e(z) e^z / cosh(z) = 2 i1e(z) / (1 + e^{-2z})
        real = a1 + 2.0 * kappa * (2.0 * i1e(z) / (1.0 + np.exp(-2.0 * z))) / amps
        imag = 4.0 * kappa * (1.0 - np.tanh(z) / z) / (np.pi * amps)
        return real + 1j * imag

    @classmethod
    def _corpus_examples(cls) -> dict[str, Duhem]:
        classical = cls(alpha=2.0, f=[0.0, 1.0], g=[0.8], initial=0.1)
        general = cls(
            alpha=1.5, f=[0.1, 1.0, 0.02, -0.005], g=[0.9, 0.0, 0.02], u_range=(-3.0, 3.0)
        )
        return {
            "duhem": classical,
            "duhem_inverse": classical.inverse(),
            "duhem_polynomial_inverse": general.inverse(),
        }
