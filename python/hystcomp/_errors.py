"""The one exception hierarchy of hystcomp.

Every class also derives from the matching built-in, so ``except ValueError``
keeps working for callers who do not know hystcomp's classes.
"""

from __future__ import annotations


class HystcompError(Exception):
    """Base class of every error hystcomp raises on purpose."""


class ParameterError(HystcompError, ValueError):
    """A parameter or input is invalid; the message names it and what was expected."""


class NoInverseError(HystcompError, ValueError):
    """The operator has no inverse (the message says which condition fails)."""


class StateError(HystcompError, ValueError):
    """A state vector does not belong to the operator it is given to."""


class ModelFileError(HystcompError, ValueError):
    """A model file is malformed, of the wrong schema, or not hystcomp's."""


class DivergenceError(HystcompError, ArithmeticError):
    """A simulation diverged (its output left the bound or became non-finite).

    ``sample`` is the first sample past the bound and ``result`` the partial
    result (arrays NaN from ``sample`` on)."""

    sample: int
    result: object


__all__ = [
    "DivergenceError",
    "HystcompError",
    "ModelFileError",
    "NoInverseError",
    "ParameterError",
    "StateError",
]
