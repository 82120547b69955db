"""Simulated stages that stand in for hardware.

- :func:`repetitive_stage`: Shan & Leang's positioner (its P-I model and a chosen
  flexure G at 10 kHz) for the repetitive-control study.
- :func:`iterative_stage`: Leang & Devasia's Preisach stage for the iterative-control
  study (docs/iterative.md lists every number).
- :class:`HystereticStage`: a hysteresis operator (optionally followed by linear
  dynamics) with sensor noise and a seed, initialised before every trial, with
  ``trial(u) -> v`` for :class:`~hystcomp.IterativeControl`.
- :func:`decaying_sinusoid`: Leang & Devasia's initialisation input, also for hardware.
"""

from __future__ import annotations

from ._hysteretic import HystereticStage
from ._initialization import decaying_sinusoid
from ._iterative_stage import ITERATIVE_STAGE, iterative_stage
from ._repetitive_stage import (
    SHAN_LEANG_PI,
    RepetitiveStage,
    flexure,
    repetitive_stage,
    shan_leang_hysteresis,
)

__all__ = [
    "SHAN_LEANG_PI",
    "ITERATIVE_STAGE",
    "HystereticStage",
    "RepetitiveStage",
    "decaying_sinusoid",
    "flexure",
    "iterative_stage",
    "repetitive_stage",
    "shan_leang_hysteresis",
]
