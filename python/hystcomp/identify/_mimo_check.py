"""A saved multi-axis model against experiments it was not fitted on: its
errors per output, as saved (operating point included) and with each output's
session offset removed, by :func:`fit_mimo`'s definitions."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from .._errors import ParameterError
from ..models import MimoModel
from ._mimo import _errors
from ._mimo_frf import Experiment, read_experiments, steady_rows
from ._mimo_ss import MimoStateSpace


@dataclass(frozen=True)
class MimoCheck:
    """What :func:`check_mimo` measured, percent, over each experiment's steady
    samples (pooled over the experiments unless per experiment).

    Attributes
    ----------
    nrmse : numpy.ndarray
        Per output, the model's RMSE over the std of the recorded output, as
        saved (its operating point included).
    e_rms : numpy.ndarray
        Per output, its rms error in percent of the output's range.
    experiment_nrmse : numpy.ndarray
        The NRMSE per experiment and output, ``(experiments, p)``.
    offset_nrmse : numpy.ndarray
        Per output, the NRMSE with each experiment's mean error removed (the
        sensors' zero of that session: what a wrong operating point costs is
        ``nrmse`` minus this).
    offset : numpy.ndarray
        Per experiment and output, that mean error (model minus measured,
        output units), ``(experiments, p)``.
    """

    nrmse: np.ndarray
    e_rms: np.ndarray
    experiment_nrmse: np.ndarray
    offset_nrmse: np.ndarray
    offset: np.ndarray

    @property
    def nrmse_mean(self) -> float:
        """The NRMSE averaged over the outputs, percent."""
        return float(np.mean(self.nrmse))

    def table(self) -> str:
        """One row per output: NRMSE and e_rms as saved, NRMSE offset removed.

        Returns
        -------
        str
            A few lines of text.
        """
        rows = ["output  NRMSE %  e_rms %  NRMSE % (offset removed)"]
        for i, (n, e, o) in enumerate(zip(self.nrmse, self.e_rms, self.offset_nrmse, strict=True)):
            rows.append(f"y{i + 1:<5d}  {n:7.3f}  {e:7.3f}  {o:7.3f}")
        rows.append(
            f"mean    {self.nrmse_mean:7.3f}  {np.mean(self.e_rms):7.3f}  "
            f"{np.mean(self.offset_nrmse):7.3f}"
        )
        return "\n".join(rows)


def check_mimo(model, experiments, *, period=None, transient=None) -> MimoCheck:
    """How well a saved multi-axis model predicts experiments it was not fitted
    on.

    The model runs over each experiment from rest (``model.simulate(u)``, its
    operating point included) and is scored over the experiment's steady
    samples as :func:`fit_mimo` scores its fit: whole periods after the
    transient ones for a periodic experiment, every sample after the first
    tenth otherwise.

    Parameters
    ----------
    model : hystcomp.models.MimoModel or MimoStateSpace
        A model of ``m`` inputs and ``p`` outputs, e.g. a loaded ``hystcomp fit
        --inputs ... --outputs ... --out`` file (a :class:`MimoStateSpace` runs
        as its :meth:`~MimoStateSpace.to_model`).
    experiments : list
        ``(u, y)`` pairs of ``(n, m)`` and ``(n, p)`` arrays, or Recordings (a
        sample time they carry must be the model's ``dt``).
    period : int, optional
        The experiments' period in samples (detected when None).
    transient : int, optional
        As :func:`fit_mimo`'s: periods (periodic experiments) or samples left
        out at the start.

    Returns
    -------
    MimoCheck

    Raises
    ------
    ParameterError
        Not a multi-input model, experiments of other sizes than the model's,
        or another sample time.
    """
    if isinstance(model, MimoStateSpace):
        model = model.to_model()
    if not isinstance(model, MimoModel):
        raise ParameterError(
            f"model: expected a multi-input model (hystcomp.models.StateSpace, Hammerstein "
            f"or LFR), got {type(model).__name__}"
        )
    exps, _ = read_experiments(experiments, model.dt, period)
    m, p = exps[0].u.shape[1], exps[0].y.shape[1]
    if (m, p) != (model.inputs, model.outputs):
        raise ParameterError(
            f"experiments: {m} inputs and {p} outputs; expected the model's "
            f"{model.inputs} and {model.outputs}"
        )
    per_n, _, (nrmse, e_rms) = _errors(model.simulate, exps, transient)
    offsets = np.array(
        [np.mean((model.simulate(e.u) - e.y)[steady_rows(e, transient)], axis=0) for e in exps]
    )
    # the recordings moved by their session's offset (the same std and range):
    # the model's errors with each experiment's mean error removed
    zeroed = [Experiment(e.u, e.y + o, e.period) for e, o in zip(exps, offsets, strict=True)]
    _, _, (offset_nrmse, _) = _errors(model.simulate, zeroed, transient)
    return MimoCheck(nrmse, e_rms, per_n, offset_nrmse, offsets)
