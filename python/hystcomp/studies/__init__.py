"""The papers' experiments on the built-in stages.

- :func:`iterative`: seed 000 section VI (iterative control on the Preisach
  stage), returning ``.runs``.
"""

from __future__ import annotations

from ._iterative import IterativeStudy, desired_trajectories, iterative

__all__ = ["IterativeStudy", "desired_trajectories", "iterative"]
