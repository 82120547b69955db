"""The metrics of the predicted loops of :func:`~hystcomp.design` (the loops
themselves run in the core: :meth:`Controller.simulate
<hystcomp.Controller.simulate>`)."""

from __future__ import annotations

import numpy as np

from .._metrics import percent_errors


def last_period_errors(e: np.ndarray, r: np.ndarray, period: int) -> tuple[float, float]:
    """``(e_max, e_rms)`` over the last whole period, percent of the reference's range."""
    stop = (e.size // period) * period
    return percent_errors(e[stop - period : stop], float(np.ptp(r)))
