"""hystcomp: hysteresis models, compensators and controllers for piezo positioners.

Fit a hysteresis model (Prandtl-Ishlinskii, inverse-play, Preisach) to a
recording of a stage, invert it into a feedforward compensator, and design and
simulate feedback (PID, repetitive control) and learning (iterative control)
around it. Every per-sample computation runs in a Rust core.
"""

from __future__ import annotations

from importlib.metadata import PackageNotFoundError
from importlib.metadata import version as _version

from . import _model, stages, studies
from ._controllers import PID, RepetitiveControl, q_from_cutoff
from ._errors import (
    DivergenceError,
    HystcompError,
    ModelFileError,
    NoInverseError,
    ParameterError,
    StateError,
    TrialError,
)
from ._ilc import IterativeControl, IterativeResult, SectionReport
from ._ilc_bound import IlcBound, ilc_bound
from ._io import load, loads, save
from ._linear import Cascade, DiscreteTF
from ._loop import LoopResult, LoopStepper, convergence_time, error_envelope, simulate_loop
from ._model import SCHEMA, Model
from ._operators import (
    InversePlay,
    Play,
    PrandtlIshlinskii,
    RateIndependentOperator,
    Stepper,
)
from ._partition import monotone_partition
from ._preisach import Preisach, PreisachInverse, PreisachInverseStepper, PreisachStepper
from ._stability import RcStability, rc_stability

_model._check_registry()

try:
    __version__ = _version("hystcomp")
except PackageNotFoundError:  # pragma: no cover - running from a source tree
    from ._core import __version__

_LAZY = {"load_recording": "identify", "Recording": "identify"}


def __getattr__(name: str):
    # hystcomp.identify pulls in scipy.optimize; load it on first use only
    if name in _LAZY:
        import importlib

        return getattr(importlib.import_module(f".{_LAZY[name]}", __name__), name)
    raise AttributeError(f"module 'hystcomp' has no attribute {name!r}")


__all__ = [
    "Cascade",
    "DiscreteTF",
    "DivergenceError",
    "HystcompError",
    "IlcBound",
    "InversePlay",
    "IterativeControl",
    "IterativeResult",
    "LoopResult",
    "LoopStepper",
    "Model",
    "ModelFileError",
    "NoInverseError",
    "PID",
    "ParameterError",
    "Play",
    "PrandtlIshlinskii",
    "Preisach",
    "PreisachInverse",
    "PreisachInverseStepper",
    "PreisachStepper",
    "RateIndependentOperator",
    "RcStability",
    "RepetitiveControl",
    "SCHEMA",
    "SectionReport",
    "StateError",
    "Stepper",
    "TrialError",
    "__version__",
    "convergence_time",
    "error_envelope",
    "Recording",
    "ilc_bound",
    "load",
    "load_recording",
    "loads",
    "monotone_partition",
    "q_from_cutoff",
    "rc_stability",
    "save",
    "simulate_loop",
    "stages",
    "studies",
]
