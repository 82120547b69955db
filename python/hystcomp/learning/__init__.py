"""Learning control: Leang & Devasia's iterative control of hysteresis.

- :class:`IterativeControl` (the learning law ``u_{k+1} = u_k + rho (v_d - v_k)``,
  eq. (3)) whose ``run`` returns an :class:`IterativeResult`, with a
  :class:`SectionReport` per monotone section when run section by section;
- :func:`ilc_bound` returning :class:`IlcBound`: the convergence bound and
  iteration count the analysis guarantees (eqs. (6), (18), (31), (39)-(42));
- :func:`monotone_partition`: the cut points of a trajectory's monotone
  sections (section V, Fig. 6).

docs/iterative.md has the equations and the trial contract for hardware.
"""

from __future__ import annotations

from .._shortcuts import SHORTCUT_NAMES as _SHORTCUT_NAMES  # this subpackage's top-level names
from .._signals import monotone_partition as monotone_partition
from ._ilc import IterativeControl as IterativeControl
from ._ilc import IterativeResult as IterativeResult
from ._ilc import SectionReport as SectionReport
from ._ilc_bound import IlcBound as IlcBound
from ._ilc_bound import ilc_bound as ilc_bound

__all__ = [*_SHORTCUT_NAMES["learning"]]
