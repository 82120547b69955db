"""Simulated stages that stand in for hardware.

- :func:`repetitive_stage`: Shan & Leang's positioner (its P-I model and a chosen
  flexure G at 10 kHz) for the repetitive-control study.
- :func:`iterative_stage`: Leang & Devasia's Preisach stage for the iterative-control
  study (docs/iterative.md lists every number).
- :class:`HystereticStage`: a hysteresis operator (optionally followed by linear
  dynamics) with sensor noise and a seed, initialised before every trial, with
  ``trial(u) -> v`` for :class:`~hystcomp.IterativeControl`.
- :func:`lightly_damped_stage`, :func:`off_axis_stage`: lightly damped
  :class:`ModalStage` s (Bouc-Wen hysteresis, creep, structural modes, an input
  delay, sensor noise) that no controller here was tuned for, for commissioning.
- :class:`CoupledStage`, :func:`coupled_stage`: a three-actuator stage with
  per-axis hysteresis, coupled lightly damped modes that soften with amplitude
  and sensors between the actuators, for multi-axis identification.
- :func:`decaying_sinusoid`: Leang & Devasia's initialisation input, also for hardware.
"""

from __future__ import annotations

from ._coupled_stage import (
    COUPLED_LEVELS,
    COUPLED_MODES,
    CoupledStage,
    CoupledStageStepper,
    coupled_stage,
)
from ._hysteretic import HystereticStage
from ._initialization import decaying_sinusoid
from ._iterative_stage import ITERATIVE_STAGE, iterative_stage
from ._modal_stage import ModalStage, lightly_damped_stage, off_axis_stage
from ._repetitive_stage import (
    SHAN_LEANG_PI,
    RepetitiveStage,
    flexure,
    repetitive_stage,
    shan_leang_hysteresis,
)

__all__ = [
    "COUPLED_LEVELS",
    "COUPLED_MODES",
    "CoupledStage",
    "CoupledStageStepper",
    "coupled_stage",
    "SHAN_LEANG_PI",
    "ITERATIVE_STAGE",
    "HystereticStage",
    "ModalStage",
    "RepetitiveStage",
    "decaying_sinusoid",
    "flexure",
    "iterative_stage",
    "lightly_damped_stage",
    "off_axis_stage",
    "repetitive_stage",
    "shan_leang_hysteresis",
]
