"""hystcomp: hysteresis models, compensators and controllers for piezo positioners.

Fit a hysteresis model (Prandtl-Ishlinskii, inverse-play, Preisach) to a
recording of a stage, invert it into a feedforward compensator, and design and
simulate feedback (PID, repetitive control) and learning (iterative control)
around it. Every per-sample computation runs in a Rust core.
"""

from __future__ import annotations

from importlib.metadata import PackageNotFoundError
from importlib.metadata import version as _version

from . import stages, studies
from ._errors import (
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
from ._model import SCHEMA, Model
from ._operators import (
    InversePlay,
    Play,
    PrandtlIshlinskii,
    RateIndependentOperator,
    Stepper,
)
from ._partition import monotone_partition

try:
    __version__ = _version("hystcomp")
except PackageNotFoundError:  # pragma: no cover - running from a source tree
    from ._core import __version__

__all__ = [
    "SCHEMA",
    "HystcompError",
    "IlcBound",
    "InversePlay",
    "IterativeControl",
    "IterativeResult",
    "Model",
    "ModelFileError",
    "NoInverseError",
    "ParameterError",
    "Play",
    "PrandtlIshlinskii",
    "RateIndependentOperator",
    "SectionReport",
    "StateError",
    "Stepper",
    "TrialError",
    "__version__",
    "ilc_bound",
    "load",
    "loads",
    "monotone_partition",
    "save",
    "stages",
    "studies",
]
