"""Models: hysteresis operators, linear blocks, their inverses and steppers.

- :class:`Play` (the backlash operator), :class:`PrandtlIshlinskii` (a weighted
  sum of plays, with its exact analytic inverse) and :class:`InversePlay`
  (Shan & Leang eq. (8)-(12)); :class:`RatePrandtlIshlinskii`, plays whose
  thresholds grow with the input's rate, with its exact inverse;
- :class:`Preisach` (Leang & Devasia eq. (20)-(21)) and its numerical inverse
  :class:`PreisachInverse`, with their steppers :class:`PreisachStepper` and
  :class:`PreisachInverseStepper`;
- :class:`Operator`, the interface every operator shares (``simulate``,
  ``inverse``, ``stepper``), with :class:`RateIndependentOperator` (the
  hysteresis operators, which also have a describing function) and
  :class:`RateDependentOperator` (blocks whose output depends on time) below
  it, and :class:`Stepper`, the stateful sample-by-sample runner for loops and
  real time;
- :class:`Affine`, the memoryless map ``gain x + offset`` (a fit's output gain
  and offset, saved with the fitted model in a :class:`Series`);
- :class:`Biquad`, a second-order section (a notch filter, for one), linear,
  stepped like an operator;
- :class:`BoucWen`, the piezo Bouc-Wen model with its exact and approximate
  inverses (closed-form path solution);
- :class:`DeadZone`, Kuhnen's dead-zone (superposition) operator with its exact
  inverse (the modified P-I is ``hystcomp.Series(H, DeadZone(...))``);
- :class:`Duhem`, the generalized Duhem model (Coleman-Hodgdon class) with its
  exact inverse (exact path solution), and its stepper :class:`DuhemStepper`;
- :class:`DiscreteTF`, a discrete linear system (SISO transfer function in
  powers of ``z^-1``); :class:`Creep`, a linear creep block of first-order
  sections; :class:`Series`, a series of any blocks (operators and linear
  systems), and :class:`Cascade`, hysteresis then linear dynamics (Shan &
  Leang Fig. 2(a)); all also exported from :mod:`hystcomp.control`;
- :class:`StateSpace` (a discrete multi-input multi-output state space with
  per-input delays), :class:`Hammerstein` (one SISO operator per input, then a
  state space) and :class:`LFR` (SISO operators inside a state space's loop):
  the multi-input models of multi-axis stages, with :class:`MimoModel` (their
  interface) and :class:`MimoStepper` (docs/mimo.md);
- :func:`rezero` and :func:`rezero_compensator`: a deployed model or
  compensator re-zeroed from the position measured at rest at start-up;
- :data:`SHAN_LEANG_PI`: Shan & Leang's fitted P-I parameters;
- :func:`set_threads` and :func:`get_threads`: the thread count of long
  (time-parallel) simulations.

Every per-sample computation runs in the Rust core. Equations and conventions:
docs/models.md and docs/preisach.md.
"""

from __future__ import annotations

from .._shortcuts import SHORTCUT_NAMES as _SHORTCUT_NAMES  # this subpackage's top-level names
from ._affine import Affine as Affine
from ._biquad import Biquad as Biquad
from ._bouc_wen import BoucWen as BoucWen
from ._creep import Creep as Creep
from ._dead_zone import DeadZone as DeadZone
from ._duhem import Duhem as Duhem
from ._duhem import DuhemStepper as DuhemStepper
from ._linear import DiscreteTF as DiscreteTF
from ._mimo import LFR as LFR
from ._mimo import Hammerstein as Hammerstein
from ._mimo import MimoModel as MimoModel
from ._mimo import MimoStepper as MimoStepper
from ._mimo import StateSpace as StateSpace
from ._operators import InversePlay as InversePlay
from ._operators import Operator as Operator
from ._operators import Play as Play
from ._operators import PrandtlIshlinskii as PrandtlIshlinskii
from ._operators import RateDependentOperator as RateDependentOperator
from ._operators import RateIndependentOperator as RateIndependentOperator
from ._operators import Stepper as Stepper
from ._papers import SHAN_LEANG_PI as SHAN_LEANG_PI
from ._preisach import Preisach as Preisach
from ._preisach import PreisachInverse as PreisachInverse
from ._preisach import PreisachInverseStepper as PreisachInverseStepper
from ._preisach import PreisachStepper as PreisachStepper
from ._rate_pi import RatePrandtlIshlinskii as RatePrandtlIshlinskii
from ._series import Cascade as Cascade
from ._series import Series as Series
from ._series import rezero as rezero
from ._series import rezero_compensator as rezero_compensator
from ._threads import get_threads as get_threads
from ._threads import set_threads as set_threads

__all__ = ["SHAN_LEANG_PI", "rezero", "rezero_compensator", *_SHORTCUT_NAMES["models"]]
