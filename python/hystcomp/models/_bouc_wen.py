"""The piezo Bouc-Wen model (n = 1), its exact and its approximate inverse.

The per-sample computation, the checks and the exact path solution live in the
Rust core (crates/hystcomp/src/bouc_wen.rs); this class converts the arguments
and carries the model-file conventions. Equations: docs/models.md.
"""

from __future__ import annotations

from typing import Any

from .._validate import as_float
from ..io import register
from ._operators import RateIndependentOperator

_MODES = ("forward", "inverse", "approximate_inverse")


@register
class BoucWen(RateIndependentOperator):
    """The Bouc-Wen model in its piezo form (n = 1):

    ``y = d u - h``, ``dh = A du - beta |du| h - gamma du |h|``,

    with ``h = initial`` and ``u = 0`` before the first sample. Between two
    samples the model is solved exactly along the monotone path from
    ``u_{k-1}`` to ``u_k`` (closed form in each sign region of ``h``), so the
    output depends only on the input sequence, not on a sample time.

    ``|h|`` stays at most ``A / (beta + gamma)``; ``y`` is strictly increasing
    along every path iff ``d > A max(1, 2 beta / (beta + gamma))``, and
    :meth:`inverse` exists when it is so with a margin, ``d - A max(1, 2 beta /
    (beta + gamma)) > 1e-9 d`` (closer, the inverse could not keep its round
    trip within 1e-12 of the range).

    Parameters
    ----------
    d : float
        Piezo gain, in output units per input unit (e.g. um per V).
    A : float
        Slope of ``h`` from ``h = 0``, ``A > 0``, in output units per input unit.
    beta : float
        ``beta >= 0``, per input unit.
    gamma : float
        Per input unit, with ``beta + gamma > 0``.
    initial : float, optional
        ``h`` before the first sample, in output units, with
        ``|initial| <= A / (beta + gamma)``.
    mode : str, optional
        ``"forward"`` (the model, input ``u``), ``"inverse"`` (its exact
        inverse, input the desired ``y``) or ``"approximate_inverse"``
        (``u_k = (y_k + h_{k-1}) / d``); :meth:`inverse` and
        :meth:`approximate_inverse` set it.

    Raises
    ------
    ParameterError
        A parameter that is not a finite number, ``A <= 0``, ``beta < 0``,
        ``beta + gamma <= 0``, ``|initial| > A / (beta + gamma)`` or an unknown
        ``mode``.
    NoInverseError
        ``mode="inverse"`` when ``d <= A max(1, 2 beta / (beta + gamma))``, or
        ``mode="approximate_inverse"`` when ``d <= 0``.
    """

    kind = "BoucWen"

    def __init__(
        self,
        d: float,
        A: float,
        beta: float,
        gamma: float,
        initial: float = 0.0,
        mode: str = "forward",
    ):
        self.d = as_float("d", d)
        self.A = as_float("A", A)
        self.beta = as_float("beta", beta)
        self.gamma = as_float("gamma", gamma)
        self.initial = as_float("initial", initial)
        self.mode = str(mode)
        self.exact_inverse = self.mode != "approximate_inverse"
        self._core = self._build_core()  # the core checks the values

    _FIELDS = ("d", "A", "beta", "gamma", "initial", "mode")

    def params(self) -> dict[str, Any]:
        return {name: getattr(self, name) for name in self._FIELDS}

    def _with_mode(self, mode: str) -> BoucWen:
        return BoucWen(self.d, self.A, self.beta, self.gamma, self.initial, mode=mode)

    def inverse(self) -> BoucWen:
        """The exact inverse (or, of an inverse, the model again).

        On each step it solves ``d u - h(u) = y`` along the path: Newton's
        method on the closed-form path solution, safeguarded by the bracket
        the slopes give, to ``1e-14`` of the bracket.

        Returns
        -------
        BoucWen
            The same parameters with ``mode="inverse"`` (``"forward"`` for an
            inverse): input in output units, output in input units.

        Raises
        ------
        NoInverseError
            ``d <= A max(1, 2 beta / (beta + gamma))``: ``y`` is not strictly
            increasing along every path.
        """
        return self._with_mode("forward" if self.mode != "forward" else "inverse")

    def approximate_inverse(self) -> BoucWen:
        """The approximate inverse ``u_k = (y_k + h_{k-1}) / d``: the exact
        inverse with ``h`` taken one sample late (no root finding).

        Returns
        -------
        BoucWen
            The same parameters with ``mode="approximate_inverse"``.

        Raises
        ------
        NoInverseError
            ``d <= 0``.
        """
        return self._with_mode("approximate_inverse")

    @classmethod
    def _corpus_examples(cls) -> dict[str, BoucWen]:
        model = cls(d=2.0, A=1.0, beta=0.6, gamma=0.4, initial=0.1)
        return {
            "bouc_wen": model,
            "bouc_wen_inverse": model.inverse(),
            "bouc_wen_approximate_inverse": model.approximate_inverse(),
        }
