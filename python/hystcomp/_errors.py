"""The one exception hierarchy of hystcomp.

Every class also derives from the matching built-in, so ``except ValueError``
keeps working for callers who do not know hystcomp's classes.
"""

from __future__ import annotations


class HystcompError(Exception):
    """Base class of every error hystcomp raises on purpose."""


class ParameterError(HystcompError, ValueError):
    """A parameter or input is invalid; the message names it and what was expected."""


class RecordingError(ParameterError):
    """A recording cannot identify the stage (no coherence between input and
    output, a clipped sensor, too short, an inverted sensor, a sample time that
    does not match the excitation); the message says which and what was expected.
    A :class:`ParameterError`, so ``except ParameterError`` catches it too."""


class NoInverseError(HystcompError, ValueError):
    """The operator has no inverse (the message says which condition fails)."""


class StateError(HystcompError, ValueError):
    """A state vector does not belong to the operator it is given to."""


class ModelFileError(HystcompError, ValueError):
    """A model file is malformed, of the wrong schema, or not hystcomp's."""


class ReadOnlyFileError(HystcompError, PermissionError):
    """A file hystcomp was asked to write exists and is write-protected (no write
    bit in its mode, whoever runs hystcomp, root included); the message names it.
    Pass ``force=True`` (``--force`` on the command line) to replace it on purpose."""


class FileTypeError(HystcompError, OSError):
    """A path names a FIFO, a device, a socket or a folder where hystcomp needs a
    regular file: a model file or a recording to read, or an existing file to
    replace (only a character device, a FIFO or standard output is written into,
    never replaced). The message names the path and what it is."""


class DivergenceError(HystcompError, ArithmeticError):
    """A simulation diverged (its output left the bound or became non-finite).

    ``sample`` is the first sample past the bound and ``result`` the partial
    result (arrays NaN from ``sample`` on).

    Attributes
    ----------
    sample : int
        The first sample past the bound, counted from rest.
    result : object
        The partial result: a :class:`~hystcomp.LoopResult` from
        :func:`~hystcomp.simulate_loop`, the block's ``(y, u, e)`` from
        :meth:`~hystcomp.LoopStepper.run`.
    """

    sample: int
    result: object


__all__ = [
    "DivergenceError",
    "FileTypeError",
    "HystcompError",
    "ModelFileError",
    "NoInverseError",
    "ParameterError",
    "ReadOnlyFileError",
    "RecordingError",
    "StateError",
    "TrialError",
]


class TrialError(HystcompError, ValueError):
    """A learning trial failed (the plant returned the wrong length or non-finite
    values, or raised). ``trial`` is the index of the failed trial and
    ``result`` the :class:`~hystcomp.IterativeResult` of the trials completed
    before it.

    Parameters
    ----------
    message : str
        What failed, starting with ``"trial K: "``.
    trial : int
        The index of the failed trial, from 0.
    result : IterativeResult, optional
        The trials completed before it.

    Attributes
    ----------
    trial : int
        The index of the failed trial.
    result : IterativeResult or None
        The trials completed before it.
    """

    def __init__(self, message: str, *, trial: int, result=None):
        super().__init__(message)
        self.trial = trial
        self.result = result

    def __reduce__(self):
        return (_trial_error, (str(self), self.trial, self.result))


def _trial_error(message, trial, result):
    return TrialError(message, trial=trial, result=result)
