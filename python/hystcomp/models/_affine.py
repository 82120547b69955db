"""The memoryless affine map ``y = gain x + offset`` and its exact inverse.

Where a fitted model's output gain and offset live: a fit saves
``Series(model, Affine(gain, offset))``, a plain model file that reproduces its
predictions in Python and C. The map and its checks are in the Rust core
(crates/hystcomp/src/affine.rs). Equations: docs/models.md.
"""

from __future__ import annotations

import numpy as np

from .._errors import NoInverseError
from .._validate import as_float
from ..io import register
from ._operators import RateIndependentOperator


@register
class Affine(RateIndependentOperator):
    """The memoryless affine map ``y = gain x + offset``.

    A fit's output scale, sign and zero (``fit.predict`` is ``gain H[u] +
    offset``) saved with the fitted model as ``Series(H, Affine(gain, offset))``;
    re-zeroing a deployed model is a change of ``offset``. Its inverse is
    exact: ``Affine(1 / gain, -offset / gain)``.

    Parameters
    ----------
    gain : float
        Output units per input unit, finite and non-zero.
    offset : float, optional
        Output units, finite.

    Raises
    ------
    ParameterError
        A value that is not finite, or ``gain = 0``.
    """

    kind = "Affine"
    _FIELDS = ("gain", "offset")

    def __init__(self, gain, offset=0.0):
        self.gain = as_float("gain", gain)
        self.offset = as_float("offset", offset)
        self._core = self._build_core()  # the core checks the values

    def inverse(self) -> Affine:
        """The exact inverse, ``x = (y - offset) / gain``.

        Returns
        -------
        Affine
            ``Affine(1 / gain, -offset / gain)``.

        Raises
        ------
        NoInverseError
            ``1 / gain`` or ``offset / gain`` is beyond the range of a double.
        """
        with np.errstate(over="ignore"):
            g, o = 1.0 / self.gain, -self.offset / self.gain
        if not (np.isfinite(g) and np.isfinite(o)):
            raise NoInverseError(
                f"gain: the inverse of gain {self.gain:g} (offset {self.offset:g}) "
                "overflows a double"
            )
        return Affine(g, o)

    def _describing_closed_form(self, amps: np.ndarray) -> np.ndarray:
        # the first harmonic of gain * A sin(wt) + offset, over A
        return np.full(np.shape(amps), self.gain, dtype=complex)

    @classmethod
    def _corpus_examples(cls) -> dict[str, Affine]:
        model = cls(-2.5, 1.25)
        return {"affine": model, "affine_inverse": model.inverse()}
