"""A saved model against a recording it was not fitted on: how well it predicts
another session, raw, re-zeroed at start-up as a deployed model would be, and
with the whole session offset removed."""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from .._errors import ParameterError
from .._metrics import percent_errors
from .._validate import as_int
from ..models import Operator
from ._common import AT_FLOOR, auto_warmup, check_pair, shift
from ._noise import noise_floor


@dataclass(frozen=True)
class ModelCheck:
    """What :func:`check_model` measured, errors in percent of the recorded
    output's range after the warm-up.

    Attributes
    ----------
    e_max : float
        The model's raw max error (as saved).
    e_rms : float
        Its raw rms error.
    rezeroed_e_max : float
        The max error with the model's output shifted by the mean measured
        output minus its own over the first ``rezero_samples`` samples (the
        shift :func:`~hystcomp.models.rezero` gives a deployed model at
        start-up), over the samples after them and after the warm-up.
    rezeroed_e_rms : float
        The rms error, likewise.
    offset_e_max : float
        The max error with the session's whole mean error removed (the best any
        re-zeroing could do).
    offset_e_rms : float
        The rms error, likewise.
    offset : float
        The session's mean error (model minus measurement), output units.
    noise_floor : float
        The recording's noise floor, rms in percent of its range.
    warmup : int
        The samples left out at the start (the state is unknown until the
        input has visited both its extremes).
    rezero_samples : int
        The samples the offset was re-zeroed over.
    delay : int
        The delay applied (the file's ``meta.delay`` by default).
    samples : int
        The samples compared.
    """

    e_max: float
    e_rms: float
    rezeroed_e_max: float
    rezeroed_e_rms: float
    offset_e_max: float
    offset_e_rms: float
    offset: float
    noise_floor: float
    warmup: int
    rezero_samples: int
    delay: int
    samples: int

    @property
    def at_floor(self) -> bool:
        """Whether the re-zeroed e_rms is within 1.5x the noise floor."""
        return bool(self.rezeroed_e_rms <= AT_FLOOR * self.noise_floor)

    def table(self) -> str:
        """The three rows (raw, re-zeroed, offset removed) and the floor.

        Returns
        -------
        str
            A few lines of text.
        """
        return "\n".join(
            [
                f"  {'':<26} {'e_max %':>8} {'e_rms %':>8}",
                f"  {'raw':<26} {self.e_max:8.3f} {self.e_rms:8.3f}",
                f"  {f're-zeroed ({self.rezero_samples} samples)':<26} "
                f"{self.rezeroed_e_max:8.3f} {self.rezeroed_e_rms:8.3f}",
                f"  {'whole offset removed':<26} {self.offset_e_max:8.3f} {self.offset_e_rms:8.3f}",
                f"  session offset {self.offset:.6g} (model minus measured); noise floor "
                f"{self.noise_floor:.3f} % rms"
                + (" (re-zeroed: at the floor)" if self.at_floor else ""),
            ]
        )


def check_model(model, u, y, *, delay=None, rezero_samples=None) -> ModelCheck:
    """How well a model predicts a recording it was not fitted on.

    The model runs over the whole recording from its initial state, on the
    input delayed by ``delay`` samples (the file's ``meta.delay`` by default);
    the samples until the input has visited both its extremes are left out
    (the stage's state is unknown until then). It is compared raw, re-zeroed as
    a deployed model would be at start-up (its output shifted by the mean
    measured output minus its own over the first ``rezero_samples`` samples,
    the shift :func:`~hystcomp.models.rezero` makes), and with the session's
    whole mean error removed.

    Parameters
    ----------
    model : Operator
        A forward model (command to output), e.g. a loaded ``hystcomp fit -o``
        file.
    u, y : array_like
        The recorded command and output, 1-D.
    delay : int, optional
        Samples between command and output (``None``: the model's
        ``meta["delay"]``, else 0).
    rezero_samples : int, optional
        The start-up stretch the offset is measured over (``None``: the
        warm-up, about one period of a periodic scan).

    Returns
    -------
    ModelCheck
        The errors and the offset.

    Raises
    ------
    ParameterError
        Not a model, an invalid record, a delay or re-zero stretch that does
        not fit in it, or a model whose prediction does not stay finite.
    """
    if not isinstance(model, Operator):
        raise ParameterError(f"model: expected a hystcomp operator, got {type(model).__name__}")
    u, y = check_pair(u, y, minimum=16)
    saved = (model.meta or {}).get("delay", 0)
    d = as_int("delay", saved if delay is None else delay, minimum=0, maximum=u.size // 2)
    w = max(auto_warmup(u), d)
    if u.size - w < 16:
        raise ParameterError(
            f"u: {u.size - w} samples after the warm-up; expected at least 16 to compare"
        )
    k = as_int(
        "rezero_samples",
        w if rezero_samples is None else rezero_samples,
        minimum=1,
        maximum=u.size - 16,
    )
    x = shift(u, d)
    pred = model.simulate(x)
    e = pred - y
    span = float(np.ptp(y[w:]))
    raw = percent_errors(e[w:], span)
    # the deployed start-up: the output offset moved by the measured mean minus
    # the model's own over the first stretch (the shift rezero puts in the model)
    e_z = e - float(np.mean(e[:k]))
    start = max(w, k)
    zeroed = percent_errors(e_z[start:], float(np.ptp(y[start:])))
    offset = float(np.mean(e[w:]))
    removed = percent_errors(e[w:] - offset, span)
    if not all(math.isfinite(v) for v in (*raw, *zeroed, *removed)):
        raise ParameterError("model: its prediction of the recording does not stay finite")
    return ModelCheck(
        e_max=raw[0],
        e_rms=raw[1],
        rezeroed_e_max=zeroed[0],
        rezeroed_e_rms=zeroed[1],
        offset_e_max=removed[0],
        offset_e_rms=removed[1],
        offset=offset,
        noise_floor=100.0 * noise_floor(y) / span,
        warmup=w,
        rezero_samples=k,
        delay=d,
        samples=int(u.size - w),
    )
