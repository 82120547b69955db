"""A rate-dependent Prandtl-Ishlinskii operator: plays whose thresholds grow with
the input's rate, and its exact inverse, run in the Rust core
(crates/hystcomp/src/rate_prandtl_ishlinskii.rs). Equations: docs/models.md,
"Rate-dependent P-I".
"""

from __future__ import annotations

from .._validate import as_1d, as_dt, as_float, frozen
from ..io import register
from ._operators import RateDependentOperator


@register
class RatePrandtlIshlinskii(RateDependentOperator):
    """A rate-dependent Prandtl-Ishlinskii operator at sample time ``dt``
    (Al Janaideh, Su & Rakheja, "Development of the rate-dependent
    Prandtl-Ishlinskii model for smart actuators"):

    ``f[k] = g0 u[k] + g1``,
    ``v[k] = (1 - c) v[k-1] + c (f[k] - f[k-1]) / dt`` with ``c = 1 - exp(-dt / tau)``
    (the input's rate, from consecutive samples through a first-order low-pass),
    ``r_j[k] = thresholds[j] + beta |v[k]|``,
    ``p_j[k] = min(f[k] + r_j[k], max(f[k] - r_j[k], p_j[k-1]))`` and
    ``y[k] = offset + k f[k] + sum_j weights[j] p_j[k]``.

    At rest it is the :class:`~hystcomp.PrandtlIshlinskii` of the same
    thresholds and weights; scanned at rate ``v`` every threshold is ``beta |v|``
    wider, so its loop widens with the scan rate. It starts at rest at ``f =
    0`` with its plays at zero. With ``k > 0``, ``weights >= 0`` and
    ``beta c / dt <= (1 + exp(-dt / tau)) / 2`` (checked; about ``beta <= tau``
    when ``tau >> dt``), each sample's output strictly increases with that
    sample's input, so :meth:`inverse` is exact: it solves for the input on
    every sample (a safeguarded Newton root, exact on each linear piece), and
    its own dynamics are stable.

    Parameters
    ----------
    thresholds : array_like
        Play thresholds at rest, ``>= 0``, strictly increasing, units of ``f``.
    weights : array_like
        One weight ``>= 0`` per threshold (output units per unit of ``f``).
    k : float, optional
        Gain of the linear term, ``> 0``.
    beta : float, optional
        Growth of every threshold per unit of ``|rate|``, seconds (``>= 0``;
        0 gives the rate-independent P-I).
    tau : float, optional
        Time constant of the rate estimate's low-pass, seconds (``>= 0``; 0
        uses the plain difference of consecutive samples).
    dt : float
        Sample time, seconds (keyword).
    g0 : float, optional
        Input gain, non-zero.
    g1 : float, optional
        Input offset, units of ``f``.
    offset : float, optional
        Output offset, output units.
    mode : str, optional
        ``"forward"`` (the model) or ``"inverse"`` (its exact inverse, input
        the desired output); :meth:`inverse` sets it.

    Raises
    ------
    ParameterError
        A value that is not finite, thresholds negative or not increasing,
        lengths that differ, ``k <= 0``, a negative weight, ``beta`` or
        ``tau``, ``g0 = 0``, a bad sample time or ``mode``, or ``beta`` too
        large for ``tau`` (the condition above).
    """

    kind = "RatePrandtlIshlinskii"
    _FIELDS = ("thresholds", "weights", "k", "g0", "g1", "beta", "tau", "dt", "offset", "mode")

    def __init__(
        self,
        thresholds,
        weights,
        k: float = 1.0,
        beta: float = 0.0,
        tau: float = 0.0,
        *,
        dt: float,
        g0: float = 1.0,
        g1: float = 0.0,
        offset: float = 0.0,
        mode: str = "forward",
    ):
        self.thresholds = frozen(as_1d("thresholds", thresholds))
        self.weights = frozen(as_1d("weights", weights))
        self.k = as_float("k", k)
        self.beta = as_float("beta", beta)
        self.tau = as_float("tau", tau)
        self.dt = as_dt("dt", dt)
        self.g0 = as_float("g0", g0)
        self.g1 = as_float("g1", g1)
        self.offset = as_float("offset", offset)
        self.mode = str(mode)
        self._core = self._build_core()  # the core checks the values

    def inverse(self) -> RatePrandtlIshlinskii:
        """The exact inverse (or, of an inverse, the model again): each sample's
        input solved from the desired output on the model's own state.

        Returns
        -------
        RatePrandtlIshlinskii
            The same parameters with ``mode="inverse"`` (``"forward"`` for an
            inverse).
        """
        mode = "forward" if self.mode == "inverse" else "inverse"
        return RatePrandtlIshlinskii(**{**self.params(), "mode": mode})

    @classmethod
    def _corpus_examples(cls) -> dict[str, RatePrandtlIshlinskii]:
        model = cls([0.0, 0.2, 0.5], [0.5, 0.3, 0.2], 0.4, 2e-3, 5e-3, dt=1e-3, g0=-1.5, g1=0.25)
        return {"rate_pi": model, "rate_pi_inverse": model.inverse()}
