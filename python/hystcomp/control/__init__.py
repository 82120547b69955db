"""Feedback control: discrete linear systems, controllers and the closed loop.

- :class:`DiscreteTF` (a SISO transfer function in powers of ``z^-1``) and
  :class:`Cascade` (hysteresis ``H`` followed by linear dynamics ``G``, Shan &
  Leang Fig. 2(a));
- :class:`PID` and :class:`RepetitiveControl` (the plug-in repetitive
  controller of Shan & Leang Fig. 1(a)), with :func:`q_from_cutoff` for its
  low-pass filter ``Q``;
- :func:`rc_stability` returning :class:`RcStability`: Shan & Leang's stability
  conditions for a repetitive-control design;
- :func:`simulate_loop` returning :class:`LoopResult`, :class:`LoopStepper` (the
  same loop block by block), :func:`error_envelope` and :func:`convergence_time`.

docs/feedback.md has the conventions and the stability test.
"""

from __future__ import annotations

from ._controllers import PID, RepetitiveControl, q_from_cutoff
from ._linear import Cascade, DiscreteTF
from ._loop import LoopResult, LoopStepper, convergence_time, error_envelope, simulate_loop
from ._stability import RcStability, rc_stability

__all__ = [
    "PID",
    "Cascade",
    "DiscreteTF",
    "LoopResult",
    "LoopStepper",
    "RcStability",
    "RepetitiveControl",
    "convergence_time",
    "error_envelope",
    "q_from_cutoff",
    "rc_stability",
    "simulate_loop",
]
