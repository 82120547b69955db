"""hystcomp: hysteresis models, compensators and controllers for piezo positioners.

Fit a hysteresis model (Prandtl-Ishlinskii, inverse-play, Preisach) to a
recording of a stage, invert it into a feedforward compensator, and design and
simulate feedback (PID, repetitive control) and learning (iterative control)
around it. Every per-sample computation runs in a Rust core.

The subpackages, each loaded on first use (``import hystcomp`` itself is cheap):

- :mod:`hystcomp.models`: hysteresis operators (play, Prandtl-Ishlinskii,
  inverse-play, Preisach), their inverses and steppers;
- :mod:`hystcomp.control`: discrete linear systems, PID, repetitive control,
  its stability test and the closed loop;
- :mod:`hystcomp.learning`: iterative control, its convergence bound and
  monotone sections;
- :mod:`hystcomp.identify`: fitting models to recordings (uses scipy.optimize);
- :mod:`hystcomp.io`: model files and recordings;
- :mod:`hystcomp.stages`: simulated stages that stand in for hardware;
- :mod:`hystcomp.studies`: the papers' experiments on those stages.

The names in ``__all__`` are shortcuts to the subpackages' objects
(``hystcomp.PrandtlIshlinskii is hystcomp.models.PrandtlIshlinskii``).
"""

from __future__ import annotations

import importlib

from ._errors import (
    DivergenceError,
    HystcompError,
    ModelFileError,
    NoInverseError,
    ParameterError,
    StateError,
    TrialError,
)

TYPE_CHECKING = False  # true for type checkers; saves importing typing
if TYPE_CHECKING:  # what the lazy table below resolves, spelled out for type checkers
    from . import control as control
    from . import identify as identify
    from . import io as io
    from . import learning as learning
    from . import models as models
    from . import stages, studies
    from .control import (
        PID,
        Cascade,
        DiscreteTF,
        LoopResult,
        LoopStepper,
        RcStability,
        RepetitiveControl,
        convergence_time,
        error_envelope,
        q_from_cutoff,
        rc_stability,
        simulate_loop,
    )
    from .io import SCHEMA, Model, Recording, load, load_recording, loads, save
    from .learning import (
        IlcBound,
        IterativeControl,
        IterativeResult,
        SectionReport,
        ilc_bound,
        monotone_partition,
    )
    from .models import (
        InversePlay,
        Play,
        PrandtlIshlinskii,
        Preisach,
        PreisachInverse,
        PreisachInverseStepper,
        PreisachStepper,
        RateIndependentOperator,
        Stepper,
    )

    __version__: str
del TYPE_CHECKING

_SUBPACKAGES = ("control", "identify", "io", "learning", "models", "stages", "studies")
"""The public subpackages, each imported on first attribute access."""

_SHORTCUTS = {
    **dict.fromkeys(
        [
            "InversePlay",
            "Play",
            "PrandtlIshlinskii",
            "Preisach",
            "PreisachInverse",
            "PreisachInverseStepper",
            "PreisachStepper",
            "RateIndependentOperator",
            "Stepper",
        ],
        "models",
    ),
    **dict.fromkeys(
        [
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
        ],
        "control",
    ),
    **dict.fromkeys(
        [
            "IlcBound",
            "IterativeControl",
            "IterativeResult",
            "SectionReport",
            "ilc_bound",
            "monotone_partition",
        ],
        "learning",
    ),
    **dict.fromkeys(
        ["SCHEMA", "Model", "Recording", "load", "load_recording", "loads", "save"], "io"
    ),
}
"""Top-level name -> the subpackage that defines it."""


def _version() -> str:
    from importlib.metadata import PackageNotFoundError, version  # deferred: slow to import

    try:
        return version("hystcomp")
    except PackageNotFoundError:  # pragma: no cover - running from a source tree
        from ._core import __version__  # deferred: only needed in a source tree

        return __version__


def __getattr__(name: str):
    if name in _SUBPACKAGES:
        return importlib.import_module(f".{name}", __name__)
    if name in _SHORTCUTS:
        value = getattr(importlib.import_module(f".{_SHORTCUTS[name]}", __name__), name)
    elif name == "__version__":
        value = _version()
    else:
        raise AttributeError(f"module 'hystcomp' has no attribute {name!r}")
    globals()[name] = value  # resolved once
    return value


def __dir__() -> list[str]:
    return sorted(set(globals()) | set(__all__) | set(_SUBPACKAGES))


# Of the subpackages only stages and studies are in __all__ (as before the others
# existed): `from hystcomp import *` must not rebind `io`, nor python-control's
# `control`, in the caller's namespace.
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
    "Recording",
    "RepetitiveControl",
    "SCHEMA",
    "SectionReport",
    "StateError",
    "Stepper",
    "TrialError",
    "__version__",
    "convergence_time",
    "error_envelope",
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
