"""Simulated stages that stand in for hardware.

- :class:`HystereticStage`: a hysteresis operator (optionally followed by linear
  dynamics) with sensor noise and a seed, initialised before every trial, with
  ``trial(u) -> v`` for :class:`~hystcomp.IterativeControl`.
- :func:`iterative_stage`: the default stage of seed 000's iterative-control
  study (a Preisach stage; docs/iterative.md lists every number).
- :func:`decaying_sinusoid`: seed 000's initialisation input, also for hardware.
"""

from __future__ import annotations

from ._hysteretic import HystereticStage
from ._initialization import decaying_sinusoid
from ._iterative_stage import ITERATIVE_STAGE, iterative_stage

__all__ = ["ITERATIVE_STAGE", "HystereticStage", "decaying_sinusoid", "iterative_stage"]
