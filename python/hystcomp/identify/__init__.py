"""System identification from recordings: hysteresis models and linear dynamics.

``fit_pi`` (Shan & Leang section IV-B, exponential or free form), ``fit_inverse_play``
(section IV-C), ``fit_preisach`` and ``fit_dynamics`` each return a :class:`Fit`
with ``.model``, ``.predict(u)``, ``.e_max`` and ``.e_rms`` in percent of output
range (validation errors separately when a split is used). ``load_recording``
(from :mod:`hystcomp.io`, also here) reads CSV, whitespace text, MATLAB .mat and .npz
recordings. Conventions and measured figures: docs/identification.md.
"""

from __future__ import annotations

from ..io import Recording, load_recording
from ._common import Fit, auto_warmup, errors
from ._dynamics import fit_dynamics
from ._pi import fit_inverse_play, fit_pi
from ._preisach import fit_preisach

__all__ = [
    "Fit",
    "Recording",
    "auto_warmup",
    "errors",
    "fit_dynamics",
    "fit_inverse_play",
    "fit_pi",
    "fit_preisach",
    "load_recording",
]
