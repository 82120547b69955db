"""A deployed controller against a closed-loop recording of its stage: the error
its design's plant predicts for the recorded reference beside the error the
stage showed, and a flag when they part (the stage has changed)."""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from .._errors import ParameterError
from .._metrics import percent_errors
from .._validate import as_1d
from ..control import Controller
from ..identify import noise_floor
from ..models import Affine, Operator, Series

PART_RATIO = 0.5
"""The measured and predicted e_rms part when they differ by more than this
fraction of the predicted one (and by more than :data:`PART_NOISE` times the
sensor's noise floor): the stage no longer behaves as its plant model."""
PART_NOISE = 3.0
"""Noise floors the two e_rms may differ by before they part, whatever the ratio."""


@dataclass(frozen=True)
class LoopCheck:
    """What :func:`check_controller` measured, errors in percent of the
    reference's range.

    Attributes
    ----------
    e_max : float
        The recorded loop's max error ``r - y``.
    e_rms : float
        Its rms error.
    predicted_e_max : float
        The max error the plant model predicts for the same reference.
    predicted_e_rms : float
        The rms error it predicts.
    output_e_rms : float
        The rms of the recorded minus the predicted output.
    command_e_rms : float
        The rms of the recorded minus the predicted command, percent of the
        recorded command's range.
    noise_floor : float
        The recorded output's noise floor, rms, percent of the reference's range.
    parted : bool
        Whether the measured and predicted e_rms part (by more than
        ``PART_RATIO`` of the prediction and ``PART_NOISE`` noise floors).
    samples : int
        Samples compared.
    """

    e_max: float
    e_rms: float
    predicted_e_max: float
    predicted_e_rms: float
    output_e_rms: float
    command_e_rms: float
    noise_floor: float
    parted: bool
    samples: int

    def table(self) -> str:
        """The measured and predicted errors and the verdict.

        Returns
        -------
        str
            A few lines of text.
        """
        verdict = (
            "PARTED: the stage no longer behaves as its plant model (re-identify it)"
            if self.parted
            else "agree: the stage behaves as its plant model"
        )
        return "\n".join(
            [
                f"  {'':<22} {'e_max %':>8} {'e_rms %':>8}",
                f"  {'recorded loop':<22} {self.e_max:8.3f} {self.e_rms:8.3f}",
                f"  {'plant model predicts':<22} {self.predicted_e_max:8.3f} "
                f"{self.predicted_e_rms:8.3f}",
                f"  output differs by {self.output_e_rms:.3f} % rms, command by "
                f"{self.command_e_rms:.3f} % rms; noise floor {self.noise_floor:.3f} %",
                f"  {verdict}",
            ]
        )


def _without_offset(plant):
    """``(plant, offset)``: a series ending in ``Affine(1, offset)`` (as
    :attr:`Design.plant <hystcomp.commissioning.Design.plant>` writes it) as the
    rest of it and that output offset, which the loop adds itself."""
    blocks = list(getattr(plant, "blocks", ()))
    last = blocks[-1] if blocks else None
    if isinstance(last, Affine) and last.gain == 1.0 and len(blocks) >= 3:
        return Series(*blocks[:-1]), float(last.offset)
    return plant, 0.0


def check_controller(controller, plant, r, u, y) -> LoopCheck:
    """How a closed-loop recording of a deployed controller compares with what
    its plant model predicts.

    The controller is simulated from rest on ``plant`` (``hystcomp design -o
    c.json`` writes it as ``c.plant.json``: the identified ``H``, ``G`` and the
    output offset) with the recorded reference, as it ran (its preview of
    ``delay`` samples included), without noise; its error is compared with the
    recorded ``r - y``.

    Parameters
    ----------
    controller : Controller
        The deployed controller.
    plant : Operator
        Its design's plant model (command to measured output).
    r, u, y : array_like
        The recorded reference, command and measured output, 1-D, one sample
        per controller step.

    Returns
    -------
    LoopCheck
        The errors and the verdict.

    Raises
    ------
    ParameterError
        Not a controller or a plant, records of different lengths or shorter
        than 16 samples, or a prediction that does not stay finite.
    """
    if not isinstance(controller, Controller):
        raise ParameterError(f"controller: expected a Controller, got {type(controller).__name__}")
    if not isinstance(plant, Operator):
        raise ParameterError(f"plant: expected a hystcomp operator, got {type(plant).__name__}")
    r, u, y = as_1d("r", r), as_1d("u", u), as_1d("y", y)
    if not r.size == u.size == y.size or r.size < 16:
        raise ParameterError(
            f"y: expected r, u and y of one length of at least 16 samples, got "
            f"{r.size}, {u.size}, {y.size}"
        )
    span = float(np.ptp(r))
    if span == 0:
        raise ParameterError("r: the reference is constant; expected a scan")
    plant, offset = _without_offset(plant)
    pred = controller.simulate(plant, r, output_offset=offset, preview=True)
    measured = percent_errors(r - y, span)
    predicted = percent_errors(pred.e, span)
    out = percent_errors(y - pred.y, span)[1]
    cmd = percent_errors(u - pred.u, float(np.ptp(u)) or 1.0)[1]
    if not all(math.isfinite(v) for v in (*predicted, out, cmd)):
        raise ParameterError("plant: the predicted loop does not stay finite")
    floor = 100.0 * noise_floor(y) / span
    gap = abs(measured[1] - predicted[1])
    parted = gap > PART_RATIO * predicted[1] and gap > PART_NOISE * floor
    return LoopCheck(
        e_max=measured[0],
        e_rms=measured[1],
        predicted_e_max=predicted[0],
        predicted_e_rms=predicted[1],
        output_e_rms=out,
        command_e_rms=cmd,
        noise_floor=floor,
        parted=bool(parted),
        samples=int(r.size),
    )
