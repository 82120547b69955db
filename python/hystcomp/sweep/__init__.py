"""Sweeps: one task over many cases, locally or on a Dask cluster.

- :func:`grid` (every combination of parameter lists), :func:`sample` (Monte
  Carlo cases drawn from :func:`normal`, :func:`uniform`, :func:`choice`), and
  their products and sums, as :class:`Cases` (made on demand, so a grid's size
  costs nothing until it runs); :func:`replicates` repeats cases with seeds of
  their own; :func:`files` lists recordings for a grid;
- :func:`run` runs a task on every case and returns a pandas DataFrame, one
  row per case (``case`` id, parameters, ``seed``, metrics, ``status``,
  ``error``), locally in a process pool or on a ``dask.distributed.Client``,
  with the same table either way, and optionally a results file that a rerun
  resumes;
- :func:`command`: the ``hystcomp sweep SPEC`` command line;
- the built-in tasks, by name: ``"repetitive"`` (:func:`repetitive`),
  ``"iterative"`` (:func:`iterative`), ``"fit"`` (:func:`fit`).

Neither pandas nor Dask is imported until a sweep runs. docs/sweeps.md is the guide.
"""

from __future__ import annotations

from .._lazy import lazy_attributes as _lazy_attributes
from ._cases import (
    REPLICATE,
    Cases,
    Choice,
    Distribution,
    Normal,
    Uniform,
    case_id,
    case_seed,
    choice,
    derive_seed,
    files,
    grid,
    normal,
    replicates,
    sample,
    task_name,
    uniform,
)
from ._engine import run
from ._spec import command

# The built-in tasks run the studies, which sweep with this engine: they load by
# name on first use, so that the engine sits below the studies and the tasks above.
_LAZY = {
    name: "_tasks" for name in ("TASKS", "fit", "iterative", "perturbed_compensator", "repetitive")
}

TYPE_CHECKING = False  # true for type checkers; saves importing typing
if TYPE_CHECKING:  # the names the lazy table resolves, for type checkers
    from ._tasks import TASKS, fit, iterative, perturbed_compensator, repetitive
del TYPE_CHECKING


__getattr__, __dir__ = _lazy_attributes(__name__, _LAZY, globals())

__all__ = [
    "REPLICATE",
    "TASKS",
    "Cases",
    "Choice",
    "Distribution",
    "Normal",
    "Uniform",
    "case_id",
    "case_seed",
    "choice",
    "command",
    "derive_seed",
    "files",
    "fit",
    "grid",
    "iterative",
    "normal",
    "perturbed_compensator",
    "repetitive",
    "replicates",
    "run",
    "sample",
    "task_name",
    "uniform",
]
