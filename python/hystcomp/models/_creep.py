"""A linear creep block: a static gain plus first-order lags, sampled by
zero-order hold, run as a sum of first-order sections in the Rust core
(crates/hystcomp/src/creep.rs). Equations: docs/models.md, "Creep".
"""

from __future__ import annotations

import numpy as np

from .._errors import NoInverseError
from .._validate import as_1d, as_dt, as_float, frozen
from ..io import register
from ._linear import DiscreteTF
from ._operators import RateDependentOperator


@register
class Creep(RateDependentOperator):
    """A linear creep block, ``C(s) = c0 + sum_j weights[j] / (taus[j] s + 1)``,
    sampled by zero-order hold at ``dt`` and run as a sum of first-order
    sections (Croft, Shed & Devasia, "Creep, hysteresis, and vibration
    compensation for piezoactuators: atomic force microscopy application").

    Section ``j`` follows ``x_j[k+1] = a_j x_j[k] + (1 - a_j) u[k]``, ``a_j =
    exp(-dt / taus[j])``, and ``y[k] = c0 u[k] + sum_j weights[j] x_j[k]``; the
    state is ``x`` (zero at rest). The step response rises from ``c0`` to
    ``c0 + sum(weights)``. It is a :class:`~hystcomp.RateDependentOperator`:
    it shares the operators' interface (``simulate``, ``stepper``, ``inverse``,
    files), so that it can sit in a :class:`~hystcomp.Series`, but has no
    describing function.

    The sampled block has a stable causal inverse iff
    ``c0 > sum_j weights[j] tanh(dt / (2 taus[j]))`` (its leftmost zero lies
    inside the unit circle); see :meth:`inverse`.

    Parameters
    ----------
    taus : array_like
        Time constants in seconds, ``> 0`` (1 to 64 of them).
    weights : array_like
        One weight ``>= 0`` per time constant (output units per input unit).
    c0 : float
        The instantaneous gain, ``> 0``.
    dt : float
        Sample time in seconds.
    mode : str, optional
        ``"forward"`` (the block) or ``"inverse"`` (its inverse, input the
        desired output); :meth:`inverse` sets it.

    Raises
    ------
    ParameterError
        A time constant ``<= 0``, a negative weight, ``c0 <= 0``, lengths that
        differ, a bad sample time or ``mode``.
    NoInverseError
        ``mode="inverse"`` when the condition above fails.
    """

    kind = "Creep"
    _FIELDS = ("taus", "weights", "c0", "dt", "mode")

    def __init__(self, taus, weights, c0, dt, mode: str = "forward"):
        self.taus = frozen(as_1d("taus", taus))
        self.weights = frozen(as_1d("weights", weights))
        self.c0 = as_float("c0", c0)
        self.dt = as_dt("dt", dt)
        self.mode = str(mode)
        self._core = self._build_core()  # the core checks the values

    def to_tf(self) -> DiscreteTF:
        """The same system as one :class:`DiscreteTF` (for analysis; the block
        itself runs as sections):
        ``den = prod_j (1 - a_j z^-1)``,
        ``num = c0 den + sum_j weights[j] (1 - a_j) z^-1 prod_{i != j} (1 - a_i z^-1)``
        (swapped for the inverse).

        Returns
        -------
        DiscreteTF
            Numerator and denominator of order ``len(taus)``, at ``dt``.
        """
        a = np.exp(-self.dt / self.taus)
        den = np.poly(a)
        num = self.c0 * den
        for j in range(a.size):
            num = num + self.weights[j] * (1.0 - a[j]) * np.r_[0.0, np.poly(np.delete(a, j))]
        if self.mode == "inverse":
            num, den = den, num
        return DiscreteTF(num, den, self.dt)

    def inverse(self) -> Creep:
        """The stable causal inverse (or, of an inverse, the block again), run on
        the same sections: ``u[k] = (y[k] - sum_j weights[j] x_j[k]) / c0``.

        Returns
        -------
        Creep
            The same parameters with ``mode="inverse"`` (``"forward"`` for an
            inverse).

        Raises
        ------
        NoInverseError
            ``c0 <= sum_j weights[j] tanh(dt / (2 taus[j]))``: the sampled block
            has a zero at or outside ``z = -1`` (the message gives it), so its
            inverse would be unstable.
        """
        mode = "forward" if self.mode == "inverse" else "inverse"
        try:
            return Creep(self.taus, self.weights, self.c0, self.dt, mode=mode)
        except NoInverseError as exc:
            zero = float(np.min(self.to_tf().zeros().real))
            raise NoInverseError(f"{exc}; here the leftmost zero is at z = {zero:.4g}") from None

    @classmethod
    def _corpus_examples(cls) -> dict[str, Creep]:
        model = cls([0.3, 3.0, 30.0], [0.01, 0.01, 0.01], 1.0, 0.001)
        return {"creep": model, "creep_inverse": model.inverse()}
