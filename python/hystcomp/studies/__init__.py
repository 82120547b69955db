"""The papers' experiments on the built-in stages.

- :func:`repetitive`: Shan & Leang Table I (PID, PID+H^-1, PID+RC, PID+RC+H^-1 at
  5, 10, 25 Hz), returning ``.rows``;
- :func:`stability`: Shan & Leang Fig. 10 (hysteresis and the PID's margin);
- :func:`iterative`: Leang & Devasia section VI (iterative control on the Preisach
  stage), returning ``.runs``.
"""

from __future__ import annotations

from ._iterative import IterativeStudy, desired_trajectories, iterative
from ._repetitive import TABLE_I, RepetitiveStudy, StabilityStudy, repetitive, stability

__all__ = [
    "TABLE_I",
    "IterativeStudy",
    "RepetitiveStudy",
    "StabilityStudy",
    "desired_trajectories",
    "iterative",
    "repetitive",
    "stability",
]
