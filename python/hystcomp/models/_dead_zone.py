"""Kuhnen's dead-zone (superposition) operator and its exact inverse.

The evaluation, the checks and the closed-form inverse live in the Rust core
(crates/hystcomp/src/dead_zone.rs); this class converts the arguments and
carries the model-file conventions. Equations: docs/models.md.
"""

from __future__ import annotations

import numpy as np

from .._errors import NoInverseError
from .._validate import as_1d, frozen
from ..io import register
from ._operators import RateIndependentOperator


def _one_sided_df(rho: np.ndarray) -> np.ndarray:
    """Describing function of ``max(x - r, 0)`` (or ``min(x + r, 0)``) at
    ``rho = |r| / A``: half that of the symmetric dead zone of half-width ``|r|``,
    ``(1 - 2/pi (asin rho + rho sqrt(1 - rho^2))) / 2`` for ``rho < 1``, else 0."""
    r = np.minimum(rho, 1.0)
    return 0.5 * (1.0 - 2.0 / np.pi * (np.arcsin(r) + r * np.sqrt(1.0 - r * r)))


@register
class DeadZone(RateIndependentOperator):
    """Kuhnen's dead-zone (superposition) operator, memoryless:

    ``S[x] = sum_i weights[i] s_{r_i}(x)``, with ``s_r(x) = max(x - r, 0)`` for
    ``r > 0``, ``x`` for ``r = 0`` and ``min(x - r, 0)`` for ``r < 0``.

    ``S`` is piecewise linear with ``S(0) = 0``; its slope between thresholds is
    the partial sum of the weights taken outward from ``r = 0`` (starting with
    the weight at ``r = 0``). It is strictly increasing iff ``thresholds``
    contains 0 and every one of those partial sums is positive; then
    :meth:`inverse` is again a dead-zone operator, in closed form. The modified
    Prandtl-Ishlinskii model is ``Series(H, DeadZone(...))``.

    Parameters
    ----------
    thresholds : array_like
        Thresholds ``r_i``, strictly increasing, of either sign (at most 65536),
        in the units of the input.
    weights : array_like
        One weight per threshold (output units per input unit).

    Raises
    ------
    ParameterError
        Thresholds not strictly increasing, lengths that differ, or a value that
        is not a finite number.
    """

    kind = "DeadZone"
    _FIELDS = ("thresholds", "weights")

    def __init__(self, thresholds, weights):
        self.thresholds = frozen(as_1d("thresholds", thresholds))
        self.weights = frozen(as_1d("weights", weights))
        self._core = self._build_core()  # the core checks the values

    def slopes(self) -> tuple[np.ndarray, np.ndarray]:
        """The slopes of ``S`` outward from 0: on each side, the partial sums of
        the weights from the threshold at 0 (or 0 without one) outward.

        Returns
        -------
        positive : numpy.ndarray
            Slopes on ``(0, r_1), (r_1, r_2), ...`` over the positive thresholds.
        negative : numpy.ndarray
            Slopes on ``(r_{-1}, 0), (r_{-2}, r_{-1}), ...`` over the negative
            thresholds, outward.
        """
        r, w = self.thresholds, self.weights
        w0 = float(w[r == 0].sum())
        # sequential sums, in the core's order (so the inverse matches it bit for bit)
        positive = np.cumsum(np.r_[w0, w[r > 0]])
        negative = np.cumsum(np.r_[w0, w[r < 0][::-1]])
        return positive, negative

    def _describing_closed_form(self, amps: np.ndarray) -> np.ndarray:
        out = np.zeros(amps.shape, dtype=complex)
        for r, w in zip(self.thresholds, self.weights, strict=True):
            out += w * (1.0 if r == 0 else _one_sided_df(abs(r) / amps))
        return out

    def inverse(self) -> DeadZone:
        """The exact inverse, a dead-zone operator with thresholds ``S(r_i)`` and
        weights ``1 / w_0`` at 0 and ``1 / g_i - 1 / g_{i-1}`` outward (``g_i``
        the slope just outside ``r_i``); see docs/models.md.

        Returns
        -------
        DeadZone
            From output units back to input units.

        Raises
        ------
        NoInverseError
            ``S`` is not strictly increasing: no threshold at 0, or a partial sum
            of the weights outward from 0 that is not positive.
        """
        r, w = self.thresholds, self.weights
        if not (r == 0).any():
            raise NoInverseError(
                "weights: no exact inverse: a dead-zone operator needs a threshold at 0 "
                "(without one its slope is 0 around 0)"
            )
        pos, neg = self.slopes()
        if (pos <= 0).any() or (neg <= 0).any():
            raise NoInverseError(
                "weights: no exact inverse: every partial sum of the weights outward from "
                f"0 must be positive (slopes {pos.tolist()} upward, {neg.tolist()} downward)"
            )
        out = np.empty_like(w)
        thr = np.empty_like(r)
        out[r == 0] = 1.0 / pos[0]
        thr[r == 0] = 0.0
        for side, g in ((r > 0, pos), (r < 0, neg)):
            outward = r[side] if g is pos else r[side][::-1]
            # S(r_i) outward: the slopes times the steps between thresholds
            values = np.cumsum(g[:-1] * np.diff(np.r_[0.0, outward]))
            weights = 1.0 / g[1:] - 1.0 / g[:-1]
            thr[side] = values if g is pos else values[::-1]
            out[side] = weights if g is pos else weights[::-1]
        return DeadZone(thr, out)

    @classmethod
    def _corpus_examples(cls) -> dict[str, DeadZone]:
        model = cls([-1.0, -0.25, 0.0, 0.5, 1.5], [0.3, 0.2, 1.0, 0.4, -0.3])
        return {"dead_zone": model, "dead_zone_inverse": model.inverse()}
