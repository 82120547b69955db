"""Studies over families of plants and compensators, run as sweeps of the
built-in ``"repetitive"`` task: is the papers' RC design robust to resonance
drift, and what does a wrong P-I model cost PID+RC+H^-1?"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any

import numpy as np

from .._errors import ParameterError
from .._plot import figure_axes as _figure_axes
from ..sweep import grid, run, sample
from ._repetitive import TABLE_I


def _hz(frequency_hz: float) -> str:
    return f"{float(frequency_hz):g}hz"


def _run_repetitive(cases, frequency_hz, client, results, progress, workers):
    """``(table, e_max)``: the ``"repetitive"`` task over ``cases`` and the
    steady-state e_max column at ``frequency_hz``; any failed case is an error."""
    t = run("repetitive", cases, client=client, results=results, progress=progress, workers=workers)
    bad = t[t["status"] != "ok"]
    if len(bad):
        raise ParameterError(f"cases: {len(bad)} cases failed; first: {bad['error'].iloc[0]}")
    return t, t[f"e_max_{_hz(frequency_hz)}"].to_numpy(float)


@dataclass
class RobustRc:
    """Result of :func:`robust_rc`.

    Attributes
    ----------
    table : pandas.DataFrame
        One row per (``resonance_scale``, ``damping_scale``) case, from
        :func:`hystcomp.sweep.run` with the ``"repetitive"`` task.
    k_rc : float
        The RC gain tested.
    frequency_hz : float
        The scan frequency.
    k_rc_max_min : float
        The smallest exact bound ``k_rc_max`` over the family.
    e_max_max : float
        The largest steady-state e_max over the family, percent of range.
    safe : bool
        ``k_rc`` is inside every plant's bound and every loop ran stable.
    """

    table: Any
    k_rc: float
    frequency_hz: float
    k_rc_max_min: float
    e_max_max: float
    safe: bool

    def maps(self) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
        """The family as grids.

        Returns
        -------
        tuple of numpy.ndarray
            ``(resonance_scale, damping_scale, k_rc_max, e_max)``: the two axes
            and the two maps, indexed ``[damping, resonance]``.
        """
        t = self.table.pivot(index="damping_scale", columns="resonance_scale", values="k_rc_max")
        e = self.table.pivot(
            index="damping_scale",
            columns="resonance_scale",
            values=f"e_max_{_hz(self.frequency_hz)}",
        )
        return (
            t.columns.to_numpy(float),
            t.index.to_numpy(float),
            t.to_numpy(float),
            e.to_numpy(float),
        )

    def plot(self, fig=None):
        """Heat maps of ``k_rc_max`` (with the tested ``k_rc`` as a contour) and
        of e_max over the family.

        Parameters
        ----------
        fig : matplotlib.figure.Figure, optional
            The figure to draw in (``None``: a new one).

        Returns
        -------
        matplotlib.figure.Figure
            The figure, two axes.
        """
        fig, axs = _figure_axes(fig, (10, 4), 1, 2)
        rs, ds, kmax, emax = self.maps()
        for ax, data, title, label in (
            (axs[0], kmax, f"exact bound k_rc_max (k_rc = {self.k_rc:g} dashed)", "k_rc_max"),
            (axs[1], emax, f"e_max at {self.frequency_hz:g} Hz, PID+RC+H^-1", "e_max [%]"),
        ):
            im = ax.pcolormesh(rs, ds, data, shading="nearest", cmap="viridis")
            fig.colorbar(im, ax=ax, label=label)
            ax.set(xlabel="resonance frequency / 800 Hz", ylabel="damping / 0.1", title=title)
        if min(kmax.shape) > 1 and kmax.min() < self.k_rc < kmax.max():
            axs[0].contour(rs, ds, kmax, levels=[self.k_rc], colors="w", linestyles="--")
        fig.tight_layout()
        return fig


def robust_rc(
    resonance_scale=None,
    damping_scale=None,
    k_rc: float = 1.5,
    frequency_hz: float = 25.0,
    client=None,
    results=None,
    progress: bool = False,
    workers: int | None = None,
) -> RobustRc:
    """Is the papers' RC design (k_rc = 1.5) stable over a family of plants?

    The built-in repetitive stage with its flexure's resonance frequency and
    damping ratio scaled over a grid (default +-30 %, 7 x 7), under the papers'
    PID+RC+H^-1 settings: the exact stability bound ``k_rc_max`` of each
    plant (:func:`hystcomp.rc_stability`) and its steady-state e_max at
    ``frequency_hz``.

    Parameters
    ----------
    resonance_scale, damping_scale : list of float, optional
        The factors on the stage's 800 Hz and 0.1 (``None``: 0.7 to 1.3 in
        steps of 0.1).
    k_rc : float, optional
        The RC gain tested.
    frequency_hz : float, optional
        The triangle scan's frequency, Hz.
    client : dask.distributed.Client or str, optional
        As for :func:`hystcomp.sweep.run` (``None``: local processes).
    results : str, optional
        A results file (resumable), as for :func:`hystcomp.sweep.run`.
    progress : bool, optional
        Show a progress bar.
    workers : int, optional
        Local processes.

    Returns
    -------
    RobustRc
        The table, the smallest bound and the verdict.

    Raises
    ------
    ParameterError
        A bad grid, or a case the stage refuses (a scale that puts the
        resonance past Nyquist, a negative damping).
    """
    family = [round(0.7 + 0.1 * i, 10) for i in range(7)]
    cases = grid(
        resonance_scale=family if resonance_scale is None else list(resonance_scale),
        damping_scale=family if damping_scale is None else list(damping_scale),
        k_rc=k_rc,
        frequency_hz=frequency_hz,
    )
    t, e = _run_repetitive(cases, frequency_hz, client, results, progress, workers)
    return RobustRc(
        table=t,
        k_rc=float(k_rc),
        frequency_hz=float(frequency_hz),
        k_rc_max_min=float(t["k_rc_max"].min()),
        e_max_max=float(e.max()),
        safe=bool(t["ok"].all()),
    )


@dataclass
class Mismatch:
    """Result of :func:`mismatch`.

    Attributes
    ----------
    table : pandas.DataFrame
        One row per perturbed compensator (its ``seed`` draws the weights).
    pi_error : float
        The largest relative error of a weight.
    frequency_hz : float
        The scan frequency.
    e_max : numpy.ndarray
        The steady-state e_max of each case, percent of range.
    exact_e_max : float
        e_max with the exact inverse.
    paper_e_max : float
        Shan & Leang's Table I value for PID+RC+H^-1 at that frequency (NaN
        when the table has none).
    quantiles : dict
        ``5``, ``50``, ``95`` -> the percentiles of ``e_max``.
    """

    table: Any
    pi_error: float
    frequency_hz: float
    e_max: np.ndarray
    exact_e_max: float
    paper_e_max: float
    quantiles: dict = field(default_factory=dict)

    def plot(self, fig=None):
        """A histogram of e_max, with the exact inverse's and the paper's values.

        Parameters
        ----------
        fig : matplotlib.figure.Figure, optional
            The figure to draw in (``None``: a new one).

        Returns
        -------
        matplotlib.figure.Figure
            The figure, one axis.
        """
        fig, ax = _figure_axes(fig, (6, 4), 1, 1)
        ax.hist(self.e_max, bins=min(40, max(5, self.e_max.size // 5)), color="C0", alpha=0.8)
        ax.axvline(self.exact_e_max, color="k", ls="--", label="exact H^-1")
        if np.isfinite(self.paper_e_max):
            ax.axvline(self.paper_e_max, color="C3", ls=":", label="Shan & Leang Table I")
        ax.set(
            xlabel=f"e_max at {self.frequency_hz:g} Hz [% of range]",
            ylabel="cases",
            title=f"PID+RC+H^-1, P-I weights wrong by up to {100 * self.pi_error:g} %",
        )
        ax.legend()
        fig.tight_layout()
        return fig


def mismatch(
    n: int = 200,
    pi_error: float = 0.2,
    seed: int = 0,
    frequency_hz: float = 25.0,
    client=None,
    results=None,
    progress: bool = False,
    workers: int | None = None,
) -> Mismatch:
    """Shan & Leang's Table I row PID+RC+H^-1 with a wrong compensator: each of
    ``n`` cases inverts the stage's P-I model with every weight scaled by
    ``1 + pi_error x_j``, ``x_j`` uniform on [-1, 1], drawn from the case's seed
    (:func:`hystcomp.sweep.perturbed_compensator`); the plant stays exact.

    Parameters
    ----------
    n : int, optional
        Number of perturbed compensators.
    pi_error : float, optional
        The largest relative error of a weight.
    seed : int, optional
        Seed of the set.
    frequency_hz : float, optional
        The triangle scan's frequency, Hz.
    client : dask.distributed.Client or str, optional
        As for :func:`hystcomp.sweep.run` (``None``: local processes).
    results : str, optional
        A results file (resumable), as for :func:`hystcomp.sweep.run`.
    progress : bool, optional
        Show a progress bar.
    workers : int, optional
        Local processes.

    Returns
    -------
    Mismatch
        The table and the distribution of e_max.

    Raises
    ------
    ParameterError
        A bad ``n``, ``seed`` or ``pi_error``, or a failed case.
    """
    from ..sweep import repetitive  # deferred: loads the core

    cases = sample(n, seed, pi_error=pi_error, frequency_hz=frequency_hz)
    t, e = _run_repetitive(cases, frequency_hz, client, results, progress, workers)
    exact = repetitive(frequency_hz=frequency_hz)[f"e_max_{_hz(frequency_hz)}"]
    paper = TABLE_I["PID+RC+H^-1"].get(frequency_hz, (np.nan, np.nan))[0]
    return Mismatch(
        table=t,
        pi_error=float(pi_error),
        frequency_hz=float(frequency_hz),
        e_max=e,
        exact_e_max=float(exact),
        paper_e_max=float(paper),
        quantiles={q: float(np.percentile(e, q)) for q in (5, 50, 95)},
    )
