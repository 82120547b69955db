"""System identification from recordings: hysteresis models and linear dynamics.

``fit_pi`` (Shan & Leang section IV-B, exponential or free form), ``fit_inverse_play``
(section IV-C), ``fit_preisach``, ``fit_modified_pi`` (Kuhnen's modified P-I),
``fit_modified_pi_creep`` (with creep from rest), ``fit_creep`` (P-I then linear
creep) and ``fit_dynamics`` each return a :class:`Fit`
with ``.model``, ``.predict(u)``, ``.e_max`` and ``.e_rms`` in percent of output
range (validation errors separately when a split is used). ``load_recording``
(from :mod:`hystcomp.io`, also here) reads CSV, whitespace text, MATLAB .mat and .npz
recordings. ``noise_floor`` measures the sensor's noise from a quiet stretch,
from the differences of a periodic excitation's periods, or from a smoothing
residual. ``check_model`` measures a saved model on another session (raw,
re-zeroed, offset removed). ``fit_mimo`` fits the linear part of a stage with
several inputs and outputs (MIMO FRF, McKelvey's subspace fit, refinement, order
by validation) and ``check_mimo`` measures a saved one on other experiments:
docs/mimo_identification.md. Conventions and measured figures:
docs/identification.md.
"""

from __future__ import annotations

from .._lazy import lazy_attributes as _lazy_attributes
from ..io import Recording as Recording
from ..io import load_recording as load_recording
from ._checks import CLIPPED_FRACTION as CLIPPED_FRACTION
from ._checks import EXPLAINED_MIN as EXPLAINED_MIN
from ._checks import check_not_clipped as check_not_clipped
from ._methods import FIT_FUNCTIONS as _FIT_FUNCTIONS
from ._methods import METHODS as METHODS
from ._methods import MIMO_MODELS as MIMO_MODELS
from ._methods import FitMethod as FitMethod
from ._methods import fit as fit

# Everything but the table of methods needs scipy.optimize, which is slow to
# import: it loads on first use (PEP 562), so that listing the methods (the
# command line) stays fast. The fit functions come from the table of methods
# (_methods.py), one entry a method; these are the other names.
_LAZY = {
    "BestFit": "_best",
    "ModelCheck": "_check_model",
    "check_model": "_check_model",
    "Fit": "_common",
    "MimoFRF": "_mimo_frf",
    "MimoCheck": "_mimo_check",
    "MimoFit": "_mimo",
    "MimoStateSpace": "_mimo_ss",
    "auto_warmup": "_common",
    "errors": "_common",
    "fit_best": "_best",
    "check_mimo": "_mimo_check",
    "fit_mimo": "_mimo",
    "noise_floor": "_noise",
    **_FIT_FUNCTIONS,
}

TYPE_CHECKING = False  # true for type checkers; saves importing typing
if TYPE_CHECKING:  # the names of the lazy table but the fit functions, for type checkers
    from ._best import BestFit as BestFit
    from ._best import fit_best as fit_best
    from ._check_model import ModelCheck as ModelCheck
    from ._check_model import check_model as check_model
    from ._common import Fit as Fit
    from ._common import auto_warmup as auto_warmup
    from ._common import errors as errors
    from ._mimo import MimoFit as MimoFit
    from ._mimo import fit_mimo as fit_mimo
    from ._mimo_check import MimoCheck as MimoCheck
    from ._mimo_check import check_mimo as check_mimo
    from ._mimo_frf import MimoFRF as MimoFRF
    from ._mimo_ss import MimoStateSpace as MimoStateSpace
    from ._noise import noise_floor as noise_floor
del TYPE_CHECKING


__getattr__, __dir__ = _lazy_attributes(__name__, _LAZY, globals())


__all__ = sorted(
    [
        "CLIPPED_FRACTION",
        "EXPLAINED_MIN",
        "METHODS",
        "MIMO_MODELS",
        "FitMethod",
        "Recording",
        "check_not_clipped",
        "fit",
        "load_recording",
        *_LAZY,
    ]
)
