"""hystcomp: hysteresis models, compensators and controllers for piezo positioners.

Fit a hysteresis model (Prandtl-Ishlinskii, inverse-play, Preisach) to a
recording of a stage, invert it into a feedforward compensator, and design and
simulate feedback (PID, repetitive control) and learning (iterative control)
around it. Every per-sample computation runs in a Rust core.
"""

from __future__ import annotations

from importlib.metadata import PackageNotFoundError
from importlib.metadata import version as _version

from ._errors import (
    HystcompError,
    ModelFileError,
    NoInverseError,
    ParameterError,
    StateError,
)
from ._io import load, loads, save
from ._model import SCHEMA, Model
from ._operators import (
    InversePlay,
    Play,
    PrandtlIshlinskii,
    RateIndependentOperator,
    Stepper,
)
from ._preisach import Preisach, PreisachInverse, PreisachInverseStepper, PreisachStepper

try:
    __version__ = _version("hystcomp")
except PackageNotFoundError:  # pragma: no cover - running from a source tree
    from ._core import __version__

__all__ = [
    "SCHEMA",
    "HystcompError",
    "InversePlay",
    "Model",
    "ModelFileError",
    "NoInverseError",
    "ParameterError",
    "Play",
    "PrandtlIshlinskii",
    "Preisach",
    "PreisachInverse",
    "PreisachInverseStepper",
    "PreisachStepper",
    "RateIndependentOperator",
    "StateError",
    "Stepper",
    "__version__",
    "load",
    "loads",
    "save",
]
