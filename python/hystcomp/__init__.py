"""hystcomp: hysteresis models, compensators and controllers for piezo positioners.

Fit a hysteresis model (Prandtl-Ishlinskii, inverse-play, Preisach) to a
recording of a stage, invert it into a feedforward compensator, and design and
simulate feedback (PID, repetitive control) and learning (iterative control)
around it. Every per-sample computation runs in a Rust core.

The subpackages, each loaded on first use (``import hystcomp`` itself is cheap):

- :mod:`hystcomp.models`: hysteresis operators (play, Prandtl-Ishlinskii,
  inverse-play, Preisach, Bouc-Wen, Duhem, dead zone), their inverses and
  steppers, and the linear blocks (discrete linear systems, series of blocks,
  creep, the biquad: a second-order section such as a notch);
- :mod:`hystcomp.control`: PID, repetitive control, its stability test and the
  closed loop (the linear blocks are exported here too);
- :mod:`hystcomp.learning`: iterative control, its convergence bound and
  monotone sections;
- :mod:`hystcomp.identify`: fitting models to recordings (uses scipy.optimize);
- :mod:`hystcomp.io`: model files and recordings;
- :mod:`hystcomp.commissioning`: a user's own stage from excitation to a
  designed controller (excitation, design);
- :mod:`hystcomp.stages`: simulated stages that stand in for hardware;
- :mod:`hystcomp.studies`: the papers' experiments on those stages;
- :mod:`hystcomp.sweep`: one task over many cases (grids, Monte Carlo), locally
  or on a Dask cluster, as a table.

The names in ``__all__`` are shortcuts to the subpackages' objects
(``hystcomp.PrandtlIshlinskii is hystcomp.models.PrandtlIshlinskii``).
"""

from __future__ import annotations

import importlib

from . import _errors, _shortcuts
from ._errors import DivergenceError as DivergenceError
from ._errors import FileTypeError as FileTypeError
from ._errors import HystcompError as HystcompError
from ._errors import ModelFileError as ModelFileError
from ._errors import NoInverseError as NoInverseError
from ._errors import ParameterError as ParameterError
from ._errors import ReadOnlyFileError as ReadOnlyFileError
from ._errors import RecordingError as RecordingError
from ._errors import StateError as StateError
from ._errors import TrialError as TrialError

TYPE_CHECKING = False  # true for type checkers; saves importing typing
if TYPE_CHECKING:  # what the lazy table below resolves, spelled out for type checkers
    from . import commissioning as commissioning
    from . import control as control
    from . import identify as identify
    from . import io as io
    from . import learning as learning
    from . import models as models
    from . import stages as stages
    from . import studies as studies
    from . import sweep as sweep
    from .commissioning import Design as Design
    from .commissioning import Excitation as Excitation
    from .commissioning import design as design
    from .commissioning import excitation as excitation
    from .control import PID as PID
    from .control import Controller as Controller
    from .control import LoopResult as LoopResult
    from .control import LoopStepper as LoopStepper
    from .control import MimoController as MimoController
    from .control import MimoLoopResult as MimoLoopResult
    from .control import RcStability as RcStability
    from .control import RepetitiveControl as RepetitiveControl
    from .control import convergence_time as convergence_time
    from .control import error_envelope as error_envelope
    from .control import q_from_cutoff as q_from_cutoff
    from .control import rc_stability as rc_stability
    from .control import simulate_loop as simulate_loop
    from .control import simulate_mimo_loop as simulate_mimo_loop
    from .io import SCHEMA as SCHEMA
    from .io import Model as Model
    from .io import Recording as Recording
    from .io import load as load
    from .io import load_recording as load_recording
    from .io import loads as loads
    from .io import save as save
    from .learning import IlcBound as IlcBound
    from .learning import IterativeControl as IterativeControl
    from .learning import IterativeResult as IterativeResult
    from .learning import SectionReport as SectionReport
    from .learning import ilc_bound as ilc_bound
    from .learning import monotone_partition as monotone_partition
    from .models import LFR as LFR
    from .models import Affine as Affine
    from .models import Biquad as Biquad
    from .models import BoucWen as BoucWen
    from .models import Cascade as Cascade
    from .models import Creep as Creep
    from .models import DeadZone as DeadZone
    from .models import DiscreteTF as DiscreteTF
    from .models import Duhem as Duhem
    from .models import DuhemStepper as DuhemStepper
    from .models import Hammerstein as Hammerstein
    from .models import InversePlay as InversePlay
    from .models import MimoModel as MimoModel
    from .models import MimoStepper as MimoStepper
    from .models import Operator as Operator
    from .models import Play as Play
    from .models import PrandtlIshlinskii as PrandtlIshlinskii
    from .models import Preisach as Preisach
    from .models import PreisachInverse as PreisachInverse
    from .models import PreisachInverseStepper as PreisachInverseStepper
    from .models import PreisachStepper as PreisachStepper
    from .models import RateDependentOperator as RateDependentOperator
    from .models import RateIndependentOperator as RateIndependentOperator
    from .models import RatePrandtlIshlinskii as RatePrandtlIshlinskii
    from .models import Series as Series
    from .models import StateSpace as StateSpace
    from .models import Stepper as Stepper
    from .models import get_threads as get_threads
    from .models import set_threads as set_threads

    __version__: str
del TYPE_CHECKING

_SUBPACKAGES = _shortcuts.SUBPACKAGES
"""The public subpackages, each imported on first attribute access."""

_SHORTCUT_NAMES = _shortcuts.SHORTCUT_NAMES
"""Subpackage -> the names of its ``__all__`` that are also top-level names."""

_SHORTCUTS = {name: sub for sub, names in _SHORTCUT_NAMES.items() for name in names}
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


# Of the subpackages only stages and studies are in __all__: `from hystcomp import *`
# must not rebind `io`, nor python-control's `control`, in the caller's namespace.
__all__ = sorted([*_errors.__all__, *_SHORTCUTS, "__version__", "stages", "studies"])
