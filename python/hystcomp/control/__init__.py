"""Feedback control: discrete linear systems, controllers and the closed loop.

- :class:`DiscreteTF` (a SISO transfer function in powers of ``z^-1``) and
  :class:`Cascade` (hysteresis ``H`` followed by linear dynamics ``G``, Shan &
  Leang Fig. 2(a)), a :class:`Series` of any blocks (operators and linear
  systems; Kuhnen's modified Prandtl-Ishlinskii model is one), and
  :class:`Creep` (a linear creep block of first-order sections): defined in
  :mod:`hystcomp.models`, and exported here too;
- :class:`PID` and :class:`RepetitiveControl` (the plug-in repetitive
  controller of Shan & Leang Fig. 1(a)), with :func:`q_from_cutoff` for its
  low-pass filter ``Q``;
- :class:`Controller`: PID, RC and a hysteresis compensator as feedforward
  with preview and command limits, deployed as one model file (also in C);
- :class:`MimoController`: a decoupling matrix around one :class:`Controller`
  per actuator, for multi-axis stages (also in C), and
  :func:`simulate_mimo_loop` returning :class:`MimoLoopResult`: its closed
  loop around a multi-input plant;
- :func:`rc_stability` returning :class:`RcStability`: Shan & Leang's stability
  conditions for a repetitive-control design (:func:`rc_gain_limits`: its bound for
  several RCs on one loop), and :func:`closed_loop_polynomial`,
  the characteristic polynomial of the PID loop;
- :data:`CONTROLLERS`: the labels of Table I's controller structures, read by
  :func:`controller_structure` into a :class:`ControllerStructure`;
- :func:`simulate_loop` returning :class:`LoopResult`, :class:`LoopStepper` (the
  same loop block by block), :func:`error_envelope` and :func:`convergence_time`.

docs/feedback.md has the conventions and the stability test.
"""

from __future__ import annotations

from .._shortcuts import SHORTCUT_NAMES as _SHORTCUT_NAMES  # this subpackage's top-level names

# the linear blocks are defined in hystcomp.models, below control, and exported here too
from ..models import Cascade as Cascade
from ..models import Creep as Creep
from ..models import DiscreteTF as DiscreteTF
from ..models import Series as Series
from ._controller import Controller as Controller
from ._controllers import PID as PID
from ._controllers import RepetitiveControl as RepetitiveControl
from ._controllers import q_from_cutoff as q_from_cutoff
from ._labels import CONTROLLERS as CONTROLLERS
from ._labels import ControllerStructure as ControllerStructure
from ._labels import controller_structure as controller_structure
from ._loop import LoopResult as LoopResult
from ._loop import LoopStepper as LoopStepper
from ._loop import convergence_time as convergence_time
from ._loop import error_envelope as error_envelope
from ._loop import simulate_loop as simulate_loop
from ._mimo import MimoController as MimoController
from ._mimo import MimoLoopResult as MimoLoopResult
from ._mimo import simulate_mimo_loop as simulate_mimo_loop
from ._stability import RcStability as RcStability
from ._stability import closed_loop_polynomial as closed_loop_polynomial
from ._stability import rc_gain_limits as rc_gain_limits
from ._stability import rc_stability as rc_stability
from ._stability import small_gain_bounds as small_gain_bounds

__all__ = [
    "CONTROLLERS",
    "Cascade",
    "ControllerStructure",
    "Creep",
    "DiscreteTF",
    "Series",
    "closed_loop_polynomial",
    "controller_structure",
    "rc_gain_limits",
    "small_gain_bounds",
    *_SHORTCUT_NAMES["control"],
]
