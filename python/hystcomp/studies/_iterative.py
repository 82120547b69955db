"""Leang & Devasia's iterative-control experiment (section VI, Figs. 7 and 8) on the
built-in Preisach stage, and two additions beyond the paper: a model-based
start ``u_0 = H^-1[v_d]`` and a decaying learning gain."""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any

import numpy as np

from .._errors import ParameterError
from .._plot import figure_axes as _figure_axes
from .._signals import monotone_partition
from .._validate import as_dt, as_int
from ..learning import IterativeControl
from ..models import Preisach
from ..stages import iterative_stage

SENSOR_V_PER_UM = 2.70e-3 / 0.055
"""Leang & Devasia's sensor sensitivity: e_max = 0.22 % = 55 nm reads 2.70 mV, i.e.
49.1 mV/um."""

RHO_PAPER = 0.30
"""Leang & Devasia's learning gain, input volts per sensor volt."""

RHO = RHO_PAPER * SENSOR_V_PER_UM
"""The paper's gain on a stage whose output is in um: 0.30 V/V x 49.1 mV/um =
0.01473 V/um."""


def desired_trajectories(n: int = 10_000, dt: float = 2e-4) -> dict[str, np.ndarray]:
    """Leang & Devasia section VI's desired outputs (um), ``n`` samples of ``dt`` s:

    - ``"ramp"``: monotonically increasing from 0 to 25 um, linear in time;
    - ``"sine"``: 25 um amplitude at 0.5 Hz, ``25 sin(2 pi 0.5 t)``, one period
      when ``n dt = 2 s`` (the default: 10,000 samples at 5 kHz); it starts at
      ``v(t_0) = 0`` and spans the paper's 50 um "total displacement range".

    Parameters
    ----------
    n : int, optional
        Samples, ``>= 2``.
    dt : float, optional
        Sample time in seconds.

    Returns
    -------
    dict
        ``"ramp"`` and ``"sine"`` -> ``n`` samples, um.
    """
    n = as_int("n", n, minimum=2)
    dt = as_dt("dt", dt)
    t = np.arange(n) * dt
    return {
        "ramp": 25.0 * np.arange(n) / (n - 1),
        "sine": 25.0 * np.sin(2.0 * np.pi * 0.5 * t),
    }


def identification_input(amplitude: float = 5.0, steps: int = 25, n: int = 10_000) -> np.ndarray:
    """The input of the one recorded trial the model-based start is fitted to: a
    triangle from 0 whose reversals ``+a_m, -a_m`` shrink linearly,
    ``a_m = amplitude (1 - m / steps)`` for ``m = 0 .. steps - 1``, back to 0
    (first-order reversal curves at every level of a ``steps``-level grid)."""
    a = amplitude * (1.0 - np.arange(steps) / steps)
    knots = np.concatenate([[0.0], np.ravel(np.column_stack([a, -a])), [0.0]])
    seg = np.abs(np.diff(knots))
    counts = np.maximum(2, np.round(n * seg / seg.sum()).astype(int))
    parts = [
        np.linspace(x, y, c, endpoint=False)
        for x, y, c in zip(knots[:-1], knots[1:], counts, strict=True)
    ]
    return np.concatenate(parts + [[0.0]])


@dataclass(frozen=True)
class PreisachFit:
    """A Preisach model fitted to one recorded trial (see :func:`fit_preisach`).

    ``model`` starts in negative saturation; ``initial_state`` is its state
    after the stage's initialisation and ``offset`` its output there, so that
    ``inverse(v_d)`` is the input that the model says makes the stage (with
    ``v(t_0) = 0``) follow ``v_d``.
    """

    model: Any
    initial_state: np.ndarray
    offset: float
    e_max: float

    def predict(self, u) -> np.ndarray:
        """The model's output for a trial with input ``u`` (``v(t_0) = 0``)."""
        m = Preisach(
            self.model.weights, self.model.u_min, self.model.u_max, initial=self.initial_state
        )
        return m.simulate(u) - self.offset

    def inverse(self, v_d) -> np.ndarray:
        """``H^-1[v_d]`` from the state at ``t_0`` (the Preisach numerical
        inverse), clipped to the input range."""
        m = Preisach(
            self.model.weights, self.model.u_min, self.model.u_max, initial=self.initial_state
        )
        u = m.inverse().simulate(np.asarray(v_d, dtype=float) + self.offset)
        return np.clip(u, self.model.u_min, self.model.u_max)


def fit_preisach(stage, u, v, levels: int = 25) -> PreisachFit:
    """Least-squares Preisach weights (``scipy.optimize.nnls``, weights >= 0) on
    a ``levels``-level grid over the stage's input range, from one recorded
    trial: input ``u`` (applied after the stage's initialisation) and measured
    output ``v``. Each column of the regression is the trial output of a model
    with one unit cell weight, initialisation included, so the fitted model
    starts from the same memory state as the stage. A small, self-contained fit
    for the study's model-based start (``hystcomp.identify`` has the general
    fits)."""
    from scipy.optimize import nnls  # deferred: scipy.optimize is slow to import

    lo, hi = stage.input_range
    init = stage.initialization
    full = np.concatenate([init, u])
    cols, cells = [], []
    for i in range(levels):
        for j in range(i + 1):
            w = np.zeros((levels, levels))
            w[i, j] = 1.0
            y = Preisach(w, lo, hi).simulate(full)
            cols.append(y[init.size :] - y[init.size - 1])
            cells.append((i, j))
    A = np.column_stack(cols)
    coef, _ = nnls(A, v)
    W = np.zeros((levels, levels))
    for (i, j), c in zip(cells, coef, strict=True):
        W[i, j] = c
    model = Preisach(W, lo, hi)
    st = model.stepper()
    y0 = st.simulate(init)
    e_max = float(np.max(np.abs(A @ coef - v)) / np.ptp(v) * 100.0)
    return PreisachFit(
        model=model, initial_state=np.asarray(st.state), offset=float(y0[-1]), e_max=e_max
    )


def loop_width_percent(u: np.ndarray, v_d: np.ndarray) -> float:
    """Largest vertical width of the curve ``v_d`` against the learned input
    ``u`` (Leang & Devasia Fig. 8(b)), in percent of the range of ``v_d``: the
    descending branches minus the ascending ones at the same input, compared
    where both are defined (linear interpolation in ``u``)."""
    cuts = monotone_partition(v_d)
    up, down = [], []
    for a, b in zip(cuts[:-1], cuts[1:], strict=True):
        seg_u, seg_v = u[a : b + 1], v_d[a : b + 1]
        (up if seg_v[-1] > seg_v[0] else down).append((seg_u, seg_v))
    if not up or not down:
        return 0.0
    grid = np.linspace(u.min(), u.max(), 2001)

    def branch(parts):
        out = np.full(grid.size, np.nan)
        for su, sv in parts:
            order = np.argsort(su)
            su, sv = su[order], sv[order]
            inside = (grid >= su[0]) & (grid <= su[-1])
            out[inside] = np.interp(grid[inside], su, sv)
        return out

    w = branch(down) - branch(up)
    span = float(np.ptp(v_d))
    return float(np.nanmax(np.abs(w)) / span * 100.0) if np.isfinite(w).any() else 0.0


@dataclass
class IterativeStudy:
    """Result of :func:`iterative`.

    ``runs``: one dict per run with ``trajectory`` ("ramp", "sine"), ``u0``
    ("zero", "model"), ``gain`` ("eq6", "paper" or "harmonic", see
    :func:`iterative`), ``rho``, and per-trial arrays ``e_max``, ``e_rms`` (measured, sensor
    noise included) and ``true_e_max``, ``true_e_rms`` (noise-free), all in
    percent of the range of ``v_d``; also ``u`` (the last learned input),
    ``v_d`` and ``result`` (the :class:`~hystcomp.IterativeResult`).
    ``hysteresis_percent``: Fig. 8(b) — the width of ``v_d`` against the
    sine's learned input (Leang & Devasia: 12.26 % of 50 um). ``model_fit_e_max``: the
    fitted Preisach model's max error on its (noisy) identification trial,
    percent of its range.

    Attributes
    ----------
    runs : list of dict
        One dict per run (above).
    stage : HystereticStage
        The stage the runs were made on.
    settings : dict
        The arguments and the gains used (V/um, V/V, V/um of the sensor).
    hysteresis_percent : float or None
        Fig. 8(b)'s width, percent of the range of ``v_d``.
    model_fit_e_max : float or None
        The identified model's max error, percent.
    extra : dict
        ``"fit"``: the model fitted for the model-based start (or ``None``).
    """

    runs: list[dict[str, Any]]
    stage: Any
    settings: dict[str, Any]
    hysteresis_percent: float | None = None
    model_fit_e_max: float | None = None
    extra: dict[str, Any] = field(default_factory=dict)

    def run(self, trajectory: str, u0: str = "zero", gain: str = "eq6") -> dict[str, Any]:
        """The run with these labels.

        Parameters
        ----------
        trajectory : str
            ``"ramp"`` or ``"sine"``.
        u0 : str, optional
            ``"zero"`` or ``"model"``.
        gain : str, optional
            ``"eq6"``, ``"paper"`` or ``"harmonic"``.

        Returns
        -------
        dict
            The run (see :attr:`runs`).

        Raises
        ------
        KeyError
            No run has these labels.
        """
        for r in self.runs:
            if (r["trajectory"], r["u0"], r["gain"]) == (trajectory, u0, gain):
                return r
        raise KeyError((trajectory, u0, gain))

    def table(self, at=(0, 10, 70, 100)) -> str:
        """A markdown table: measured and true e_max / e_rms at the given trials.

        Parameters
        ----------
        at : tuple of int, optional
            The trial numbers (those past a run's last trial are left out).

        Returns
        -------
        str
            The table, errors in percent of the range of ``v_d``.
        """
        head = "| trajectory | u0 | gain | k | e_max % | e_rms % | true e_max % | true e_rms % |"
        lines = [head, "|" + "---|" * 8]
        for r in self.runs:
            for k in at:
                if k >= len(r["e_max"]):
                    continue
                lines.append(
                    f"| {r['trajectory']} | {r['u0']} | {r['gain']} | {k} | "
                    f"{r['e_max'][k]:.3f} | {r['e_rms'][k]:.3f} | "
                    f"{r['true_e_max'][k]:.3f} | {r['true_e_rms'][k]:.3f} |"
                )
        return "\n".join(lines)

    def plot(self, fig=None):
        """Leang & Devasia Fig. 7(c)-(d) for every run, and Fig. 8(b).

        Parameters
        ----------
        fig : matplotlib.figure.Figure, optional
            As in :meth:`~hystcomp.learning.IterativeResult.plot`.

        Returns
        -------
        matplotlib.figure.Figure
            The figure, three axes.
        """
        fig, axs = _figure_axes(fig, (12, 4), 1, 3)
        for r in self.runs:
            label = f"{r['trajectory']}, u0 {r['u0']}, {r['gain']}"
            (line,) = axs[0].semilogy(r["e_max"], label=label)
            axs[0].semilogy(r["true_e_max"], "--", color=line.get_color())
            axs[1].semilogy(r["e_rms"], color=line.get_color())
            axs[1].semilogy(r["true_e_rms"], "--", color=line.get_color())
        axs[0].set(xlabel="trial k", ylabel="e_max [%] (dashed: true)", title="(c) e_max")
        axs[1].set(xlabel="trial k", ylabel="e_rms [%] (dashed: true)", title="(d) e_rms")
        axs[0].legend(fontsize="small")
        try:
            s = self.run("sine")
            axs[2].plot(s["u"], s["v_d"])
            axs[2].set(
                xlabel="learned input u [V]",
                ylabel="desired output v_d [um]",
                title=f"Fig. 8(b): hysteresis {self.hysteresis_percent:.2f} %",
            )
        except KeyError:
            axs[2].set_visible(False)
        fig.tight_layout()
        return fig


def iterative(
    stage=None,
    iterations: int = 100,
    trajectories: tuple[str, ...] = ("ramp", "sine"),
    starts: tuple[str, ...] = ("zero", "model"),
    paper_gain: bool = True,
    decay_from: int | None = 10,
    seed: int = 0,
    progress: bool | None = False,
) -> IterativeStudy:
    """Leang & Devasia section VI on the built-in Preisach stage.

    Trajectories (10,000 samples each, :func:`desired_trajectories`): ``"ramp"``,
    0 to 25 um; ``"sine"``, 25 um amplitude at 0.5 Hz, one period. Starts:
    ``"zero"``, ``u_0 = 0`` as in the paper; ``"model"``, ``u_0 = H^-1[v_d]``
    with ``H`` a Preisach model fitted to one recorded (noisy) trial (a triangle
    from 0 whose reversals shrink linearly, first-order reversal curves at every
    level of a 25-level grid) by non-negative least squares, and inverted
    numerically.

    Gains (the runs' ``gain`` key):

    - ``"eq6"``: ``rho = 1 / eta_2 = 1 / (2 mu_max (u_max - u_min))``, the
      largest gain Leang & Devasia eq. (6) admits on this stage (0.0242 V/um), for
      every trajectory and start;
    - ``"paper"`` (``paper_gain=True``): the paper's ``rho = 0.30`` read as input
      volts per sensor volt and scaled by its sensor's 49.1 mV/um (2.70 mV for
      55 nm), 0.0147 V/um, from ``u_0 = 0`` on both trajectories;
    - ``"harmonic"`` (``decay_from`` not ``None``): the ramp from the model-based
      start with the ``"eq6"`` gain decaying as ``rho decay_from / k`` after
      ``decay_from`` updates, which takes the true error further below the
      sensor noise.

    ``stage`` defaults to :func:`hystcomp.stages.iterative_stage` with ``seed``;
    each run gets a fresh copy (noise stream restarted at trial 0), the
    identification trial its own noise stream. Pure: the same arguments give
    the same numbers.

    Parameters
    ----------
    stage : HystereticStage, optional
        A stage whose hysteresis reports ``mu_max`` (``None``:
        :func:`~hystcomp.stages.iterative_stage` with ``seed``).
    iterations : int, optional
        Updates of eq. (3) per run.
    trajectories : tuple of str, optional
        ``"ramp"`` and/or ``"sine"``.
    starts : tuple of str, optional
        ``"zero"`` and/or ``"model"``.
    paper_gain : bool, optional
        Add the ``"paper"`` runs.
    decay_from : int, optional
        The update from which the ``"harmonic"`` run's gain decays (``None``:
        no such run).
    seed : int, optional
        Seed of the default stage's noise.
    progress : bool, optional
        Show a progress bar per run (``None``: when stderr is a terminal).

    Returns
    -------
    IterativeStudy
        The runs and Fig. 8(b)'s width.

    Raises
    ------
    ParameterError
        An unknown trajectory or start, or a stage without ``mu_max``.
    """
    if stage is None:
        stage = iterative_stage(seed=seed)
    iterations = as_int("iterations", iterations, minimum=0)
    paths = desired_trajectories(dt=stage.dt)
    for name in trajectories:
        if name not in paths:
            raise ParameterError(f"trajectories: unknown trajectory {name!r}; known: ramp, sine")
    for s in starts:
        if s not in ("zero", "model"):
            raise ParameterError(f"starts: unknown start {s!r}; known: zero, model")
    rho_eq6 = stage.rho_max
    if rho_eq6 is None:
        raise ParameterError("stage: expected a stage whose hysteresis model reports mu_max")

    fit = None
    if "model" in starts or decay_from is not None:
        u_id = identification_input(max(abs(x) for x in stage.input_range))
        fit = fit_preisach(stage, u_id, _fresh(stage, seed_offset=10_000).trial(u_id))

    plan = [(name, s, "eq6", rho_eq6, None) for name in trajectories for s in starts]
    if paper_gain:
        plan += [(name, "zero", "paper", RHO, None) for name in trajectories]
    if decay_from is not None and "ramp" in trajectories:
        plan.append(("ramp", "model", "harmonic", rho_eq6, int(decay_from)))

    runs = []
    for name, s, gain, rho, decay in plan:
        v_d = paths[name]
        u0 = fit.inverse(v_d) if s == "model" else None
        ctl = IterativeControl(rho, decay_from=decay)
        res = ctl.run(_fresh(stage), v_d, iterations, u0=u0, progress=progress)
        runs.append(
            {
                "trajectory": name,
                "u0": s,
                "gain": gain,
                "rho": rho,
                "decay_from": decay,
                "e_max": res.e_max,
                "e_rms": res.e_rms,
                "true_e_max": res.true_e_max,
                "true_e_rms": res.true_e_rms,
                "u": res.u,
                "v_d": v_d,
                "result": res,
            }
        )
    width = None
    for r in runs:
        if (r["trajectory"], r["u0"], r["gain"]) == ("sine", "zero", "eq6"):
            width = loop_width_percent(r["u"], r["v_d"])
    return IterativeStudy(
        runs=runs,
        stage=stage,
        settings={
            "iterations": iterations,
            "rho_eq6": rho_eq6,
            "rho_paper": RHO,
            "rho_paper_v_per_v": RHO_PAPER,
            "sensor_v_per_um": SENSOR_V_PER_UM,
            "decay_from": decay_from,
            "seed": seed,
        },
        hysteresis_percent=width,
        model_fit_e_max=None if fit is None else fit.e_max,
        extra={"fit": fit},
    )


def _fresh(stage, seed_offset: int = 0):
    """A copy of ``stage`` with its trial count at 0 (and, for the
    identification trial, a different noise stream)."""
    d = stage.to_dict()
    d["params"]["seed"] = int(stage.seed) + seed_offset
    return type(stage).from_dict(d)
