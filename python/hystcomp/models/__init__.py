"""Hysteresis models: rate-independent operators, their inverses and steppers.

- :class:`Play` (the backlash operator), :class:`PrandtlIshlinskii` (a weighted
  sum of plays, with its exact analytic inverse) and :class:`InversePlay`
  (Shan & Leang eq. (8)-(12));
- :class:`Preisach` (Leang & Devasia eq. (20)-(21)) and its numerical inverse
  :class:`PreisachInverse`, with their steppers :class:`PreisachStepper` and
  :class:`PreisachInverseStepper`;
- :class:`RateIndependentOperator`, the interface every operator shares
  (``simulate``, ``inverse``, ``stepper``), and :class:`Stepper`, the stateful
  sample-by-sample runner for loops and real time;
- :data:`SHAN_LEANG_PI`: Shan & Leang's fitted P-I parameters.

Every per-sample computation runs in the Rust core. Equations and conventions:
docs/models.md and docs/preisach.md.
"""

from __future__ import annotations

from ._operators import InversePlay, Play, PrandtlIshlinskii, RateIndependentOperator, Stepper
from ._papers import SHAN_LEANG_PI
from ._preisach import Preisach, PreisachInverse, PreisachInverseStepper, PreisachStepper

__all__ = [
    "SHAN_LEANG_PI",
    "InversePlay",
    "Play",
    "PrandtlIshlinskii",
    "Preisach",
    "PreisachInverse",
    "PreisachInverseStepper",
    "PreisachStepper",
    "RateIndependentOperator",
    "Stepper",
]
