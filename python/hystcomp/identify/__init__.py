"""System identification from recordings: hysteresis models and linear dynamics.

``fit_pi`` (Shan & Leang section IV-B, exponential or free form), ``fit_inverse_play``
(section IV-C), ``fit_preisach``, ``fit_modified_pi`` (Kuhnen's modified P-I),
``fit_creep`` (P-I then linear creep) and ``fit_dynamics`` each return a :class:`Fit`
with ``.model``, ``.predict(u)``, ``.e_max`` and ``.e_rms`` in percent of output
range (validation errors separately when a split is used). ``load_recording``
(from :mod:`hystcomp.io`, also here) reads CSV, whitespace text, MATLAB .mat and .npz
recordings. ``noise_floor`` measures the sensor's noise from a quiet stretch,
from the differences of a periodic excitation's periods, or from a smoothing
residual. Conventions and measured figures: docs/identification.md.
"""

from __future__ import annotations

from .._lazy import lazy_attributes as _lazy_attributes
from ..io import Recording, load_recording
from ._methods import METHODS, FitMethod, fit

# The fit functions need scipy.optimize, which is slow to import: they load on
# first use (PEP 562), so that listing the methods (the command line) stays fast.
_LAZY = {
    "BestFit": "_best",
    "Fit": "_common",
    "auto_warmup": "_common",
    "errors": "_common",
    "fit_best": "_best",
    "fit_bouc_wen": "_differential",
    "fit_duhem": "_differential",
    "fit_creep": "_creep",
    "fit_dynamics": "_dynamics",
    "fit_inverse_play": "_pi",
    "fit_modified_pi": "_modified_pi",
    "fit_pi": "_pi",
    "fit_preisach": "_preisach",
    "noise_floor": "_noise",
}

TYPE_CHECKING = False  # true for type checkers; saves importing typing
if TYPE_CHECKING:  # the names the lazy table resolves, for type checkers
    from ._best import BestFit, fit_best
    from ._common import Fit, auto_warmup, errors
    from ._creep import fit_creep
    from ._differential import fit_bouc_wen, fit_duhem
    from ._dynamics import fit_dynamics
    from ._modified_pi import fit_modified_pi
    from ._noise import noise_floor
    from ._pi import fit_inverse_play, fit_pi
    from ._preisach import fit_preisach
del TYPE_CHECKING


__getattr__, __dir__ = _lazy_attributes(__name__, _LAZY, globals())


__all__ = [
    "METHODS",
    "BestFit",
    "Fit",
    "FitMethod",
    "Recording",
    "auto_warmup",
    "errors",
    "fit",
    "fit_best",
    "fit_bouc_wen",
    "fit_duhem",
    "fit_creep",
    "fit_dynamics",
    "fit_inverse_play",
    "fit_modified_pi",
    "fit_pi",
    "fit_preisach",
    "load_recording",
    "noise_floor",
]
