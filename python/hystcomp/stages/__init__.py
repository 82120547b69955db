"""Simulated stages that stand in for hardware.

- :func:`repetitive_stage`: seed 002's positioner (its P-I model and a chosen
  flexure G at 10 kHz) for the repetitive-control study.
- :func:`iterative_stage`: seed 000's Preisach stage for the iterative-control
  study (docs/iterative.md lists every number).
- :class:`HystereticStage`: a hysteresis operator (optionally followed by linear
  dynamics) with sensor noise and a seed, initialised before every trial, with
  ``trial(u) -> v`` for :class:`~hystcomp.IterativeControl`.
- :func:`decaying_sinusoid`: seed 000's initialisation input, also for hardware.
"""

from __future__ import annotations

from ._hysteretic import HystereticStage
from ._initialization import decaying_sinusoid
from ._iterative_stage import ITERATIVE_STAGE, iterative_stage
from ._repetitive_stage import RepetitiveStage, flexure, repetitive_stage, seed002_hysteresis

__all__ = [
    "ITERATIVE_STAGE",
    "HystereticStage",
    "RepetitiveStage",
    "decaying_sinusoid",
    "flexure",
    "iterative_stage",
    "repetitive_stage",
    "seed002_hysteresis",
]
