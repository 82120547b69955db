"""The table of top-level names: which subpackage defines each shortcut
(``hystcomp.Play`` is ``hystcomp.models.Play``).

It sits below every subpackage, so that ``hystcomp/__init__.py`` resolves the
shortcuts lazily and each subpackage builds its ``__all__`` from its entry, and
neither imports the other: the one list of the shortcuts.
"""

from __future__ import annotations

SUBPACKAGES = (
    "commissioning",
    "control",
    "identify",
    "io",
    "learning",
    "models",
    "stages",
    "studies",
    "sweep",
)
"""The public subpackages, each imported on first attribute access."""

SHORTCUT_NAMES = {
    "models": (
        "Affine",
        "Biquad",
        "BoucWen",
        "Cascade",
        "Creep",
        "DeadZone",
        "DiscreteTF",
        "Duhem",
        "DuhemStepper",
        "Hammerstein",
        "InversePlay",
        "LFR",
        "MimoModel",
        "MimoStepper",
        "Operator",
        "Play",
        "PrandtlIshlinskii",
        "Preisach",
        "PreisachInverse",
        "PreisachInverseStepper",
        "PreisachStepper",
        "RateDependentOperator",
        "RateIndependentOperator",
        "RatePrandtlIshlinskii",
        "Series",
        "StateSpace",
        "Stepper",
        "get_threads",
        "set_threads",
    ),
    "control": (
        "PID",
        "Controller",
        "LoopResult",
        "LoopStepper",
        "MimoController",
        "MimoLoopResult",
        "RcStability",
        "RepetitiveControl",
        "convergence_time",
        "error_envelope",
        "q_from_cutoff",
        "rc_stability",
        "simulate_loop",
        "simulate_mimo_loop",
    ),
    "learning": (
        "IlcBound",
        "IterativeControl",
        "IterativeResult",
        "SectionReport",
        "ilc_bound",
        "monotone_partition",
    ),
    "io": ("SCHEMA", "Model", "Recording", "load", "load_recording", "loads", "save"),
    "commissioning": ("Design", "Excitation", "design", "excitation"),
}
"""Subpackage -> the names of its ``__all__`` that are also top-level names (each
subpackage builds its ``__all__`` from its entry)."""
