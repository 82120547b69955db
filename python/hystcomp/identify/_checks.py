"""Whether a recording and a fit of it can identify a stage: what every fit
refuses with a :class:`~hystcomp.RecordingError` that says why (and
:func:`hystcomp.design` too, before its own checks).

- a clipped or saturated sensor: more than ``CLIPPED_FRACTION`` of the
  samples equal the output's maximum (or its minimum);
- a fit that explains less than ``EXPLAINED_MIN`` of the output's variance
  on its training samples: the output does not follow the input (an unrelated
  or disconnected sensor, the wrong column), or the family cannot describe it.
"""

from __future__ import annotations

import numpy as np

from .._errors import RecordingError

CLIPPED_FRACTION = 0.01
"""Most of the record whose samples may equal the output's maximum or minimum."""

EXPLAINED_MIN = 0.5
"""Least fraction of the output's variance a fit must explain on its training
samples."""


def check_not_clipped(y: np.ndarray, name: str = "y") -> None:
    """Refuse a constant output, or one whose extreme value holds for more than
    ``CLIPPED_FRACTION`` of the samples (a saturated or clipped sensor).

    Parameters
    ----------
    y : numpy.ndarray
        The recorded output.
    name : str, optional
        What the message calls it.

    Raises
    ------
    RecordingError
        Naming ``name``, the extreme and how many samples hold it.
    """
    if np.ptp(y) == 0:
        raise RecordingError(f"{name}: the output is constant; expected a sensor that moves")
    for which, v in (("maximum", y.max()), ("minimum", y.min())):
        count = int(np.count_nonzero(y == v))
        if count > CLIPPED_FRACTION * y.size:
            raise RecordingError(
                f"{name}: {count} samples ({100 * count / y.size:.1f} % of the record) equal "
                f"the output's {which} {v:g}: a saturated or clipped sensor; expected at most "
                f"{100 * CLIPPED_FRACTION:g} % (record within the sensor's range)"
            )


def check_explained(fit) -> None:
    """Refuse a fit that explains less than ``EXPLAINED_MIN`` of the variance
    of the output it was fitted to, over its training samples after the
    warm-up: ``1 - mse / var(y)``, the mean squared error being the fit's own
    training ``e_rms`` (so no second simulation).

    Parameters
    ----------
    fit : Fit
        A finished fit.

    Raises
    ------
    RecordingError
        Naming ``y``, with the fraction explained.
    """
    target = fit._data[1][fit._rows]
    mse = (fit.e_rms / 100.0 * float(np.ptp(target))) ** 2  # e_rms: percent of that range
    explained = 1.0 - mse / float(np.var(target)) if np.isfinite(mse) else -np.inf
    if explained < EXPLAINED_MIN:
        raise RecordingError(
            f"y: the {fit.method} fit explains {max(explained, -9.99) * 100:.1f} % of the "
            f"output's variance on its training samples; expected at least "
            f"{100 * EXPLAINED_MIN:g} %: the output does not follow the input (an unrelated "
            "or disconnected sensor, the wrong column) or this family cannot describe it "
            "(check=False fits it anyway)"
        )
