"""Commissioning a user's own stage: excite it, record it, design its controller.

:func:`excitation` builds one input signal that identifies the hysteresis, the
dynamics and (optionally) creep (:func:`mimo_multisine`: orthogonal multisines
for a stage with several inputs); :func:`design` takes the recording, identifies
``H`` (the best hysteresis family by validation error), the delay and ``G``
(through ``H``), tunes a PID for stated margins, chooses the repetitive
controller by its predicted error, and returns a :class:`Design` with the
predicted Table I, a report and the controller to deploy; :func:`check_controller`
compares a closed-loop recording of it with what the design's plant predicts;
:meth:`Design.learn` (:func:`learn_feedforward`) corrects a design's periodic
feedforward from trials on the stage itself, through a callback;
:func:`mimo_feedforward` learns the periodic command of a stage with several
inputs and outputs from its fitted model, on the stage itself or on the model;
:func:`design_mimo` designs such a stage's decoupled multi-axis controller
(a :class:`MimoDesign`), checked as one loop, and :func:`run_mimo_scan` runs
such a controller around a stage stepped from Python.
The design guide in docs/
walks through it with the commands.
"""

from __future__ import annotations

from .._lazy import lazy_attributes as _lazy_attributes
from ._excitation import Excitation, excitation
from ._mimo_excitation import MimoExcitation, mimo_multisine

# design() fits models (scipy.optimize, slow to import): it loads on first use.
_LAZY = {
    "Design": "_design",
    "LearnedFeedforward": "_learning",
    "LoopCheck": "_check",
    "MimoDesign": "_mimo_design",
    "MimoFeedforward": "_mimo_feedforward",
    "PeriodicFeedforward": "_feedforward",
    "check_controller": "_check",
    "design": "_design",
    "design_mimo": "_mimo_design",
    "learn_feedforward": "_learning",
    "mimo_feedforward": "_mimo_feedforward",
    "periodic_feedforward": "_feedforward",
    "preview_filter": "_feedforward",
    "run_mimo_scan": "_mimo_design",
    "robustness_table": "_robust",
}

TYPE_CHECKING = False  # true for type checkers; saves importing typing
if TYPE_CHECKING:  # the names the lazy table resolves, for type checkers
    from ._check import LoopCheck, check_controller
    from ._design import Design, design
    from ._feedforward import PeriodicFeedforward, periodic_feedforward, preview_filter
    from ._learning import LearnedFeedforward, learn_feedforward
    from ._mimo_design import MimoDesign, design_mimo, run_mimo_scan
    from ._mimo_feedforward import MimoFeedforward, mimo_feedforward
    from ._robust import robustness_table
del TYPE_CHECKING


__getattr__, __dir__ = _lazy_attributes(__name__, _LAZY, globals())


__all__ = [
    "Design",
    "Excitation",
    "LearnedFeedforward",
    "LoopCheck",
    "MimoDesign",
    "MimoExcitation",
    "MimoFeedforward",
    "PeriodicFeedforward",
    "check_controller",
    "design",
    "design_mimo",
    "excitation",
    "learn_feedforward",
    "mimo_feedforward",
    "mimo_multisine",
    "periodic_feedforward",
    "preview_filter",
    "robustness_table",
    "run_mimo_scan",
]
