"""The thread count of long simulations (the core's time-parallel runs)."""

from __future__ import annotations

from .. import _core
from .._validate import as_int


def set_threads(n: int) -> None:
    """Set how many threads a long simulation uses.

    ``simulate`` of a play, P-I or inverse-play operator (and of their
    steppers) on 65536 samples or more splits the input between this many
    threads; the output is the same, bit for bit, whatever the count. The
    default is the ``HYSTCOMP_THREADS`` environment variable when the first
    simulation starts, else the number of cores.

    Parameters
    ----------
    n : int
        Threads, from 1 to ``hystcomp._core.MAX_THREADS``.

    Raises
    ------
    ParameterError
        When ``n`` is not an integer (booleans, floats and strings included),
        or is below 1 or above the limit.
    """
    _core.set_threads(as_int("n", n, minimum=1, maximum=_core.MAX_THREADS))


def get_threads() -> int:
    """The thread count long simulations use (see :func:`set_threads`).

    Returns
    -------
    int
        Threads, at least 1.
    """
    return _core.get_threads()
