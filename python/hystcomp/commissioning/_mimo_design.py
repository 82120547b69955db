"""The feedback design of a stage with several actuators and sensors (a square
stage, ``m`` of each): a static decoupler, one PID per decoupled axis with each
actuator's hysteresis compensator, and the coupled periodic feedforward,
checked as one multi-axis loop.

The fitted Hammerstein model (:func:`~hystcomp.identify.fit_mimo` with
``model="hammerstein"``) is ``y = G(z) H(u - u0) + y0``, ``H`` one hysteresis
per actuator and ``G`` the ``p x m`` linear part. With its static gain ``G0 =
G(1)``, the decoupler is ``M = G0^+`` (the inverse of a square ``G0``): axis
``j`` sees ``r~ = M r`` and ``y~ = M y``, and the plant from the actuators'
outputs to ``y~`` is ``P(z) = M G(z)``, the identity at DC. Axis ``j``'s
controller is a single-axis :class:`~hystcomp.Controller` on ``(r~_j, y~_j)``
driving actuator ``j``: its PID tuned on ``P_jj`` with the actuator's slopes
(smallest, nominal, largest), its compensator ``H_j^-1`` with the operating
point, a plug-in repetitive controller, and with ``feedforward`` one period of
the coupled inversion (:func:`mimo_feedforward`, learnt on the stage when a
``stage`` callback is given) in its input units; the axes are one
:class:`~hystcomp.MimoController`. Without decoupling (``M = I``) the same
steps give three single-axis designs, each on its own diagonal term: the
baseline.

A PID per axis tuned alone says nothing about the loop they make together,
since ``P``'s off-diagonal terms are large at the resonances. The loop ``L(z) =
K(z) M G(z) S`` (``K`` the PIDs, ``S`` the actuators' slopes, broken at the
actuators) is judged whole:

- stability: the eigenvalues of the closed loop's state matrix, at every corner
  of the slopes' box and the nominal (exact, on the model);
- the simultaneous gain margin: the least factor on every PID at once that
  makes the loop unstable, by bisection on those eigenvalues;
- the characteristic loci (the eigenvalues of ``L`` along the unit circle, each
  followed by continuity): their gain and phase margins, the generalized
  Nyquist criterion's, on the model and on the measured FRF's lines;
- the peak sensitivity ``max sigma((I + L)^-1)``, on both: the singular values
  bound what any coupling of gain errors in the loops can do.

When a margin is short the PIDs' gains are scaled down together until it is
met, on the model and on the measured FRF; a phase margin that scaling cannot
restore is refused. The repetitive controllers share one ``Q``, lead and gain,
the gain half the multi-axis small-gain bound ``|Q| sigma_max(I - k z^m2 T) <
1`` (Shan & Leang's condition, the loop's largest singular value for the
modulus).

A model predicts its own inverse nearly perfectly, whatever its error, so every
predicted row of the table is also run on an independent fit of the same
recordings (the LFR by default) and the worse figure is reported; a
feedforward learnt on the stage reports the stage's measured error instead.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np

from .._errors import ParameterError
from .._validate import as_float, as_int, returned
from ..control import PID, Controller, DiscreteTF, MimoController
from ..models import Affine, Hammerstein, Series
from ._identification import _slopes
from ._mimo_feedforward import axis_errors, command_limit, mimo_feedforward
from ._tuning import _margins_grid, _tune_pid

GRID_POINTS = 4096
"""Frequencies in (0, Nyquist) of the model's loci."""
SCAN_FRACTION = 0.8
"""The scan's span on each axis, as a fraction of the recorded 5th-95th
percentile range of that output."""
SETTLE_S = 0.5
"""Least length of a predicted scan, seconds (at least :data:`SCAN_PERIODS`)."""
SCAN_PERIODS = 20
"""Least number of periods of a predicted scan; errors are over the last."""
COMMAND_HEADROOM = 0.8
"""The scan is made smaller until its open-loop command on the model uses at
most this fraction of the room between the operating point and each limit
(the rest for the model's error: the stage may need more)."""
STAGE_SHRINK = 0.85
"""When the feedforward learnt on the stage reaches a limit, the scan is made
this much smaller and learnt again (at most :data:`SCAN_ROUNDS` times)."""
SCAN_ROUNDS = 4
"""Rounds of shrinking the scan to the command's room."""
RC_CUTOFFS_HZ = (300.0, 600.0, 1000.0, 1500.0, 2200.0)
"""The cut-offs of the repetitive controllers' ``Q`` tried (below Nyquist)."""
RC_LEADS = tuple(range(0, 9))
"""The output leads ``m2`` (samples) tried."""
RC_GRID_POINTS = 1024
"""Frequencies in (0, Nyquist) of the repetitive controllers' stability test."""
RC_BISECTIONS = 16
"""Halvings of the repetitive controllers' gain bound (from 2: to 3e-5)."""
RC_FRACTION = 0.5
"""``k_rc`` as this fraction of the multi-axis stability bound."""
MIN_SCALE = 1e-3
"""The smallest common factor on the PIDs' gains tried before a margin is refused."""


def triangle_scan(lo, hi, period: int) -> np.ndarray:
    """One period of the scan: a triangle on every axis over ``[lo_i, hi_i]``,
    axis ``i`` shifted by ``i / p`` of the period (a closed path through the
    axes' box), starting at each axis's middle, rising.

    Parameters
    ----------
    lo, hi : array_like
        ``(p,)`` each axis's lowest and highest reference.
    period : int
        Samples per period (at least 4).

    Returns
    -------
    numpy.ndarray
        ``(period, p)``.
    """
    lo, hi = np.asarray(lo, float), np.asarray(hi, float)
    p = lo.size
    t = np.arange(period)[:, None] / period + np.arange(p)[None, :] / p + 0.25
    tri = 1.0 - 4.0 * np.abs(np.mod(t, 1.0) - 0.5)  # -1..1, rising through 0 at t = 0
    return 0.5 * (lo + hi) + 0.5 * (hi - lo) * tri


@dataclass(frozen=True, eq=False)
class MimoDesign:
    """What :func:`design_mimo` returns.

    Attributes
    ----------
    controller : MimoController
        The controller to deploy (:class:`hystcomp.MimoController`, one model
        file, also in C): the decoupler ``M`` (``(m, p)``, the identity
        without decoupling) and axis ``j``'s single-axis controller on ``((M
        r)_j, (M y)_j)``, driving actuator ``j``.
    fit : MimoFit
        The Hammerstein fit designed on.
    check : MimoFit or None
        The independent fit the predictions were also run on.
    pids : list of PID
        The PIDs as deployed (after any common scaling).
    slopes : numpy.ndarray
        ``(m, 3)``: each actuator's smallest, nominal and largest local slope.
    margins : dict
        The multi-axis loop's figures: ``stable`` (every corner of the slopes'
        box), ``simultaneous_gain_margin``, per source (``"model"``, ``"frf"``)
        the characteristic loci's ``gain_margin`` and ``phase_margin``
        (degrees) and the ``peak_sensitivity``, each the worst over the slopes'
        corners; ``scale``, the common factor applied to the PIDs' gains.
    axis_margins : list of dict
        Each axis's own margins on ``P_jj`` alone (what a single-axis check
        sees), ``gain_margin`` and ``phase_margin``.
    feedforward : MimoFeedforward or None
        The coupled periodic feedforward, when deployed.
    reference : numpy.ndarray
        One period of the scan, ``(N, p)``.
    table : list of dict
        Per row ``controller``, ``e_max`` and ``e_rms`` (the worst axis,
        percent of its span, last period), ``axis_e_max`` (per axis) and
        ``source``: ``"model"`` for the rows predicted on the fitted model
        (``"PID+H^-1"``, the static inversion, and ``"PID+FF"``), which are no
        better than the model (``settings["model_e_rms"]``, its error on the
        recordings; a scan's can be several times that), and ``"stage"`` for
        the feedforward's error measured on the stage when it was learnt there
        (then in place of the model's ``"PID+FF"``); a predicted row is the
        worse of the fit's and the check fit's, ``models`` each one's e_max.
    settings : dict
        The arguments and figures the choices used.
    """

    controller: MimoController
    fit: object
    check: object
    pids: list
    slopes: np.ndarray
    margins: dict
    axis_margins: list
    feedforward: object
    reference: np.ndarray
    table: list = field(default_factory=list)
    settings: dict = field(default_factory=dict)

    @property
    def controllers(self) -> tuple:
        """The axes' single-axis controllers (``controller.axes``)."""
        return self.controller.axes

    @property
    def decoupler(self) -> np.ndarray:
        """``M`` (``controller.decoupler``)."""
        return self.controller.decoupler

    def summary(self) -> str:
        """The design as plain text: the loop's margins and the predicted table.

        Returns
        -------
        str
            Several lines.
        """
        m = self.margins
        lines = [
            f"multi-axis design, {len(self.controllers)} axes, "
            f"{'decoupled' if self.settings.get('decouple') else 'not decoupled'}, "
            f"PID gains x{m['scale']:.3g}",
            f"stable at every slope corner: {m['stable']}; simultaneous gain margin "
            f"{m['simultaneous_gain_margin']:.3g}",
        ]
        for src in ("model", "frf"):
            if src in m:
                r = m[src]
                lines.append(
                    f"  characteristic loci on the {src}: gain margin {r['gain_margin']:.3g}, "
                    f"phase margin {r['phase_margin']:.3g} deg, peak |S| "
                    f"{r['peak_sensitivity']:.3g}"
                )
        lines.append("controller        source  e_max %   e_rms %   per axis e_max %")
        for row in self.table:
            per = " ".join(f"{x:6.2f}" for x in row["axis_e_max"])
            lines.append(
                f"{row['controller']:<18}{row['source']:<6}{row['e_max']:8.3f}"
                f"{row['e_rms']:10.3f}   {per}"
            )
            if len(row["models"]) > 1:
                each = ", ".join(f"{k} {v:.3f} %" for k, v in row["models"].items())
                lines.append(f"    predicted on each model: {each}")
        err = max(self.settings["model_e_rms"])
        lines.append(
            f"the model's own error on the recordings: e_rms up to {err:.2f} % of range "
            "(on a scan it can be several times that); a predicted row is no better"
            + ("" if self.settings["learnt_on_stage"] else " (learn on the stage: stage=)")
        )
        return "\n".join(lines)


# ------------------------------------------------------------- frequency responses


def _response(a, b, c, d, z: np.ndarray) -> np.ndarray:
    """``G(z) = c (z I - a)^-1 b + d`` at every ``z``, ``(len(z), p, m)``, through
    ``a``'s eigen-decomposition (a fitted ``a`` has distinct poles)."""
    lam, V = np.linalg.eig(a)
    cv, vb = c @ V, np.linalg.solve(V, b)
    inv = 1.0 / (z[:, None] - lam[None, :])  # (n, states)
    return np.einsum("pi,ni,im->npm", cv, inv, vb) + d[None]


def _axis_tf(a, b, c, d, row: np.ndarray, j: int, dt: float) -> DiscreteTF:
    """``P_jj = row G(z) e_j`` as a transfer function in powers of ``z^-1``."""
    from scipy.signal import ss2tf  # deferred: scipy.signal is slow to import

    num, den = ss2tf(a, b[:, j : j + 1], row[None, :] @ c, row[None, :] @ d[:, j : j + 1])
    num = np.trim_zeros(np.real(num[0]), "f")
    pad = len(den) - len(num)
    return DiscreteTF(np.concatenate([np.zeros(pad), num]), np.real(den), dt)


def _loci(L: np.ndarray) -> np.ndarray:
    """The eigenvalues of ``L`` ``(n, m, m)`` at each frequency, each followed
    from one frequency to the next by the nearest assignment, ``(n, m)``."""
    from scipy.optimize import linear_sum_assignment  # deferred: design only

    lam = np.linalg.eigvals(L)
    for i in range(1, lam.shape[0]):
        cost = np.abs(lam[i][None, :] - lam[i - 1][:, None])
        _, col = linear_sum_assignment(cost)
        lam[i] = lam[i][col]
    return lam


class _Loci:
    """The characteristic loci of a loop ``L`` ``(n, m, m)`` on a frequency grid,
    followed once: a common factor ``scale`` on every PID scales every
    eigenvalue by it, so each scale's margins come from the same loci.
    ``nyquist`` is ``L`` at ``z = -1``, the end of the grid: a locus that
    reaches the negative real axis there (as a derivative-heavy PID's can) has
    its gain margin there, which no sign change on the grid shows."""

    def __init__(self, L: np.ndarray, nyquist: np.ndarray | None = None):
        self.L = L
        self.lam = _loci(L)
        end = np.zeros(0) if nyquist is None else np.linalg.eigvals(nyquist)
        self.end = end[(np.abs(end.imag) <= 1e-9 * np.abs(end)) & (end.real < 0)].real

    def margins(self, scale: float = 1.0) -> tuple[float, float]:
        """``(gain margin, phase margin in degrees)``, the worst locus's."""
        lam = scale * self.lam
        gms, pms = zip(*(_margins_grid(lam[:, i]) for i in range(lam.shape[1])), strict=True)
        gm = min(gms)
        if self.end.size:
            gm = min(gm, float(np.min(1.0 / np.abs(scale * self.end))))
        return float(gm), float(min(pms))

    def figures(self, scale: float = 1.0) -> dict:
        """The margins and the peak sensitivity ``max sigma((I + L)^-1)``."""
        gm, pm = self.margins(scale)
        eye = np.eye(self.L.shape[1])[None]
        s = np.linalg.svd(np.linalg.inv(eye + scale * self.L), compute_uv=False)
        return {"gain_margin": gm, "phase_margin": pm, "peak_sensitivity": float(s[:, 0].max())}


def _loop_figures(L: np.ndarray, nyquist: np.ndarray | None = None) -> dict:
    """The characteristic loci's worst gain and phase margins and the peak
    sensitivity of the loop ``L`` ``(n, m, m)`` on a frequency grid
    (:class:`_Loci`; ``nyquist``: ``L`` at ``z = -1``)."""
    return _Loci(L, nyquist).figures()


def _worst(rows: list[dict]) -> dict:
    return {
        "gain_margin": min(r["gain_margin"] for r in rows),
        "phase_margin": min(r["phase_margin"] for r in rows),
        "peak_sensitivity": max(r["peak_sensitivity"] for r in rows),
    }


def _corners(slopes: np.ndarray) -> list[np.ndarray]:
    """The nominal slopes and every corner of the box of smallest and largest."""
    m = slopes.shape[0]
    out = [slopes[:, 1]]
    for bits in range(2**m):
        out.append(np.array([slopes[j, 2 if bits >> j & 1 else 0] for j in range(m)]))
    return out


# ---------------------------------------------------------------- the loop's checks


def _closed_loop_radius(a, b, c, M, pids, s, scale: float) -> float:
    """Spectral radius of the closed loop of the linear part (actuator slopes
    ``s``) under ``scale`` x the PIDs on ``M (r - y)``: below 1 is stable."""
    m = len(pids)
    kp = np.array([p.kp for p in pids]) * scale
    ki = np.array([p.ki for p in pids]) * scale
    kd = np.array([p.kd for p in pids]) * scale
    # the PID's states: the integral of earlier errors and the previous error
    Ac = np.zeros((2 * m, 2 * m))
    Ac[:m, :m] = np.eye(m)
    Bc = np.vstack([np.eye(m), np.eye(m)])
    Cc = np.hstack([np.diag(ki), np.diag(-kd)])
    Dc = np.diag(kp + ki + kd)
    BS = b * s[None, :]
    MC = M @ c
    A = np.block([[a - BS @ Dc @ MC, BS @ Cc], [-Bc @ MC, Ac]])  # (n + 2m) square
    return float(np.abs(np.linalg.eigvals(A)).max())


def _simultaneous_gain_margin(a, b, c, M, pids, corners) -> float:
    """The least common factor above 1 on every PID that makes the loop
    unstable at some corner (bisection on the closed loop's eigenvalues)."""

    def stable(k):
        return all(_closed_loop_radius(a, b, c, M, pids, s, k) < 1.0 for s in corners)

    if not stable(1.0):
        return 0.0
    lo, hi = 1.0, 2.0
    while stable(hi):
        lo, hi = hi, 2 * hi
        if hi > 1e6:
            return math.inf
    for _ in range(40):
        mid = math.sqrt(lo * hi)
        lo, hi = (mid, hi) if stable(mid) else (lo, mid)
    return lo


def _loops(G: np.ndarray, z: np.ndarray, M, pids, corners) -> list[np.ndarray]:
    """``L = K M G S`` at ``z`` for every slope corner, each ``(n, m, m)``."""
    K = np.stack([p.tf()(z) for p in pids], axis=1)  # (n, m)
    KMG = K[:, :, None] * np.einsum("ij,njk->nik", M, G)
    return [KMG * s[None, None, :] for s in corners]


# ----------------------------------------------------------- repetitive control


def _complementary(G: np.ndarray, z: np.ndarray, M, pids, s) -> np.ndarray:
    """``T = (I + P K)^-1 P K`` at ``z`` (``P = M G S``, ``K`` the PIDs): the
    response from the repetitive controllers' outputs (added to the decoupled
    errors before the PIDs) to the decoupled outputs, ``(n, m, m)``."""
    K = np.stack([p.tf()(z) for p in pids], axis=1)  # (n, m)
    PK = np.einsum("ij,njk->nik", M, G) * (s * K)[:, None, :]
    eye = np.eye(PK.shape[1])[None]
    return np.linalg.solve(eye + PK, PK)


def _rc_bound(Ts: list[np.ndarray], qmag: np.ndarray, lead: np.ndarray) -> float:
    """The largest ``k`` with ``|Q| sigma_max(I - k z^m2 T) < 1`` at every
    frequency and every ``T`` of ``Ts``: Shan & Leang's small-gain condition
    with the loop's singular value for the modulus of a single loop (0 when
    not even a small gain meets it)."""
    eye = np.eye(Ts[0].shape[1])[None]
    LT = [lead[:, None, None] * T for T in Ts]

    def ok(k):
        for C in LT:
            A = eye - k * C
            # sigma_max^2: the largest eigenvalue of A^H A
            top = np.linalg.eigvalsh(np.conj(np.swapaxes(A, 1, 2)) @ A)[:, -1]
            if not np.all(qmag**2 * top < 1):
                return False
        return True

    lo, hi = 0.0, 2.0
    if not ok(1e-6):
        return 0.0
    lo = 1e-6
    if ok(hi):
        return hi
    for _ in range(RC_BISECTIONS):
        mid = 0.5 * (lo + hi)
        lo, hi = (mid, hi) if ok(mid) else (lo, mid)
    return lo


def _choose_rc(plant: _Plant, pids, r_period: np.ndarray) -> tuple[dict, list[dict]]:
    """Every ``(cut-off, m2)`` candidate's multi-axis stability bound (on the
    model at the nominal slopes and the box's two extreme corners, and on the
    measured FRF), and the one whose steady-state error for the scan's
    spectrum is least at :data:`RC_FRACTION` of its bound: ``(chosen, rows)``."""
    from ..control import q_from_cutoff  # deferred: design only

    a, b, c, d = plant.abcd
    M, dt, S = plant.M, plant.dt, plant.slopes
    z = np.exp(1j * np.linspace(0.0, math.pi, RC_GRID_POINTS + 2)[1:-1])
    Gz = _response(a, b, c, d, z)
    Ts = [_complementary(Gz, z, M, pids, S[:, i]) for i in range(3)]
    frf = plant.fit.frf
    zf = np.exp(2j * math.pi * np.asarray(frf.f) * dt)
    Tf = _complementary(frf.G, zf, M, pids, np.ones(plant.m))
    N = r_period.shape[0]
    zk = np.exp(2j * math.pi * np.arange(1, N // 2) / N)
    Tk = _complementary(_response(a, b, c, d, zk), zk, M, pids, S[:, 1])
    eye = np.eye(plant.m)[None]
    Sk = eye - Tk  # the sensitivity at the harmonics
    R = np.fft.fft(r_period @ M.T, axis=0)[1 : N // 2]  # (harmonics, m)
    rows = []
    for fc in RC_CUTOFFS_HZ:
        if not fc < 0.5 / dt:
            continue
        qa, qb = q_from_cutoff(fc, dt)
        for m2 in RC_LEADS:
            if N < m2 + 2:
                continue
            k_model = _rc_bound(Ts, np.abs(qa / (z + qb)), z**m2)
            k_frf = _rc_bound([Tf], np.abs(qa / (zf + qb)), zf**m2)
            kmax = min(k_model, k_frf)
            if not kmax > 0:
                continue
            k = RC_FRACTION * kmax
            W = (qa / (zk + qb)) / (1.0 - qa / (zk + qb))  # z^-N = 1 at a harmonic
            E = np.linalg.solve(eye + k * (zk**m2 * W)[:, None, None] * Tk, Sk)
            err = float(np.linalg.norm(np.einsum("nij,nj->ni", E, R)))
            rows.append(
                dict(cutoff_hz=fc, m2=m2, k_rc_max=kmax, k_rc_max_frf=k_frf, k_rc=k, score=err)
            )
    if not rows:
        raise ParameterError("frequency: no repetitive controller in the search is stable")
    return min(rows, key=lambda r: r["score"]), rows


# ------------------------------------------------------------------- the design


def _compensator(H, u0: float, shift: float):
    """The command of actuator ``j`` for the wanted input of the linear part
    plus ``shift``: ``u0 + H^-1(x - shift)``."""
    return Series(Affine(1.0, -shift), H.inverse(), Affine(1.0, u0))


def _hammerstein(fit):
    model = getattr(fit, "model", None)
    if not isinstance(model, Hammerstein):
        raise ParameterError(
            "fit: expected a Hammerstein fit of hystcomp.identify.fit_mimo(..., "
            f"model='hammerstein', feedthrough=False), got a model of type {type(model).__name__}"
        )
    linear = model.linear
    a, b, c, d = linear._delay_free()  # its delays as states
    if c.shape[0] != b.shape[1]:
        raise ParameterError(
            f"fit: expected a square stage (as many outputs as inputs), got {c.shape[0]} "
            f"outputs and {b.shape[1]} inputs"
        )
    if np.any(d != 0):
        raise ParameterError(
            "fit: the linear part has a direct feedthrough (d != 0); a sampled loop needs a "
            "sample of delay: fit with feedthrough=False"
        )
    return model, (a, b, c, d)


def _experiments(experiments):
    if not isinstance(experiments, list | tuple):
        raise ParameterError(
            f"experiments: expected a list of (u, y) pairs or Recordings, got "
            f"{type(experiments).__name__}"
        )
    out = []
    for i, e in enumerate(experiments):
        try:
            u, y = (e.u, e.y) if hasattr(e, "u") else e
            u, y = np.asarray(u, float), np.asarray(y, float)
        except (TypeError, ValueError):
            raise ParameterError(
                f"experiments: expected (u, y) pairs of arrays or Recordings, got "
                f"{type(e).__name__} at {i}"
            ) from None
        if u.ndim != 2 or y.ndim != 2 or u.shape[0] != y.shape[0]:
            raise ParameterError(
                f"experiments: expected (u (n, m), y (n, p)) pairs, got shapes "
                f"{u.shape} and {y.shape} at {i}"
            )
        if not (np.isfinite(u).all() and np.isfinite(y).all()):
            raise ParameterError(f"experiments: expected finite numbers, not so at {i}")
        out.append((u, y))
    if not out:
        raise ParameterError("experiments: expected at least one (u, y) pair")
    return out


def design_mimo(
    experiments,
    frequency: float,
    *,
    dt: float | None = None,
    fit=None,
    check=None,
    decouple: bool = True,
    feedforward: bool = True,
    rc: bool = True,
    gain_margin: float = 2.0,
    phase_margin: float = 45.0,
    u_min=None,
    u_max=None,
    stage=None,
    seed: int = 0,
) -> MimoDesign:
    """Design a multi-axis controller for a periodic scan at ``frequency`` from
    multi-axis recordings: a triangle on every axis, axis ``i`` a ``i / p``
    period later, starting at its middle, rising.

    The structure: a decoupler ``M = G0^+`` (``G0`` the fitted linear part's
    static gain), and per actuator ``j`` a single-axis
    :class:`~hystcomp.Controller` on ``((M r)_j, (M y)_j)``: a PID tuned on
    the decoupled diagonal term with the actuator's slopes, the compensator
    ``H_j^-1`` and one period of the coupled feedforward. The PIDs are then
    judged as one loop ``L = K M G S``: stability at every corner of the
    actuators' slopes, the generalized Nyquist (characteristic loci) gain and
    phase margins and the peak sensitivity (largest singular value of ``(I +
    L)^-1``), on the model and on the measured FRF; their gains are scaled
    down together until both meet the margins.

    Parameters
    ----------
    experiments : list
        The recordings, ``(u (n, m), y (n, p))`` pairs or ``Recording``s, as
        :func:`~hystcomp.identify.fit_mimo` takes them (orthogonal multisines of
        :func:`mimo_multisine`): fitted unless ``fit`` is given, and the scan's
        range (80 % of each output's 5th-95th percentile range, smaller when
        its command would use more than 90 % of the room to the limits) and
        the actuators' slopes are read from them.
    frequency : float
        The scan's frequency, Hz: a whole number of samples per period.
    dt : float, optional
        Sample time, seconds (needed unless ``fit`` is given).
    fit : MimoFit, optional
        A Hammerstein fit of these experiments (``fit_mimo(experiments, dt,
        model="hammerstein", feedthrough=False)``, made when not given).
    check : MimoFit or bool, optional
        An independent fit of the same recordings the predictions are also run
        on, each row's figure the worse of the two: a figure one model predicts
        for its own inverse says nothing of the model's error, a second model
        shows it (default: the LFR fit, ``fit_mimo(..., model="lfr",
        feedthrough=False)``, when the design fits; none when ``fit`` is given;
        ``False``: none).
    decouple : bool, optional
        Decouple with ``M = G0^+`` (default), or not: one single-axis design
        per axis on its own diagonal term, the baseline.
    feedforward : bool, optional
        Deploy the coupled periodic feedforward (with ``decouple=False``: each
        axis inverted alone).
    rc : bool, optional
        Deploy a plug-in repetitive controller on every decoupled axis (one
        ``Q`` cut-off, lead and gain for all), its gain half the multi-axis
        small-gain bound ``|Q| sigma_max(I - k z^m2 T) < 1`` on the model and
        on the measured FRF: it learns, in the loop, the periodic error the
        model leaves.
    gain_margin : float, optional
        Least gain margin of every characteristic locus and of each axis.
    phase_margin : float, optional
        Least phase margin, degrees.
    u_min, u_max : float or array_like, optional
        Command limits, one for all actuators or one each (default: the
        recorded commands' range).
    stage : callable, optional
        ``stage(u) -> y``, as :func:`mimo_feedforward` takes it (the hardware,
        or a simulation of it): the feedforward is then learnt on the stage,
        its errors measured (``MimoDesign.feedforward.rounds``); without it,
        on the fitted model, its errors predicted.
    seed : int, optional
        Seed of the predictions' simulated sensor noise.

    Returns
    -------
    MimoDesign
        The controllers, the decoupler, the loop's margins and the predicted table.

    Raises
    ------
    ParameterError
        Bad arguments, a fit that is not a square Hammerstein fit without
        feedthrough, or no PIDs meeting the margins on the model and the FRF.
    """
    exps = _experiments(experiments)
    frequency = _check_arguments(frequency, gain_margin, phase_margin, decouple, feedforward, rc)
    seed = as_int("seed", seed, minimum=0)
    if stage is not None and not callable(stage):
        raise ParameterError(
            f"stage: expected a callable stage(u) -> y or None, got {type(stage).__name__}"
        )
    fit, check = _fits(exps, dt, fit, check)
    plant = _plant(fit, exps, decouple)
    _check_fit(check, plant)
    N = round(1.0 / (frequency * plant.dt))
    if not (frequency > 0 and N >= 4 and abs(N * frequency * plant.dt - 1.0) < 1e-6):
        raise ParameterError(
            f"frequency: expected a scan frequency with a whole number (at least 4) of "
            f"samples per period at dt = {plant.dt:g} s, got {frequency!r} Hz"
        )
    lo_u, hi_u = _limits(exps, plant.m, u_min, u_max)
    pids, axis_margins = _tune_axes(plant, frequency, gain_margin, phase_margin)
    pids, margins = _judge_loop(plant, pids, gain_margin, phase_margin)
    r_period, ff, scan_scale = _scan(plant, exps, N, feedforward, decouple, lo_u, hi_u)
    if feedforward and stage is not None:
        r_period, ff, scan_scale = _learn_on_stage(
            plant, r_period, scan_scale, stage, decouple, lo_u, hi_u
        )
    rc_rows, rcs = [], None
    if rc:
        chosen, rc_rows = _choose_rc(plant, pids, r_period)
        rcs = _rc_of(chosen, N, plant.dt)
    controller, plain = _controllers(plant, pids, lo_u, hi_u, _table(plant, ff, N), rcs)
    settings = {
        "frequency_hz": frequency,
        "decouple": decouple,
        "feedforward": feedforward,
        "gain_margin": gain_margin,
        "phase_margin": phase_margin,
        "u_min": lo_u.tolist(),
        "u_max": hi_u.tolist(),
        "period": N,
        "seed": seed,
        "scan_scale": scan_scale,
        "learnt_on_stage": stage is not None and feedforward,
        "model_e_rms": np.asarray(fit.e_rms, float).tolist(),
        "rc_rows": rc_rows,
    }
    table = _rows(plant, controller, plain, ff, r_period, seed, check)
    controller.reset()  # the predictions ran it: deployed at rest
    return MimoDesign(
        controller=controller,
        fit=fit,
        check=check,
        pids=pids,
        slopes=plant.slopes,
        margins=margins,
        axis_margins=axis_margins,
        feedforward=ff,
        reference=r_period,
        table=table,
        settings=settings,
    )


def _fits(exps, dt, fit, check):
    """The fit designed on and the check fit: both fitted when ``fit`` is not
    given (the check unless ``False``), else as given."""
    if fit is None:
        from ..identify import fit_mimo  # deferred: identify sits beside commissioning

        if dt is None:
            raise ParameterError("dt: expected the sample time in seconds (or a fit=)")
        fit = fit_mimo(exps, dt, model="hammerstein", feedthrough=False)
        if check is None:
            check = fit_mimo(exps, dt, model="lfr", feedthrough=False)
    return fit, (None if check is False else check)


def _check_fit(check, plant: _Plant) -> None:
    if check is not None and not (
        hasattr(check, "model")
        and hasattr(check, "noise_floor")
        and getattr(check.model, "inputs", None) == plant.m
        and getattr(check.model, "dt", None) == plant.dt
    ):
        raise ParameterError(
            f"check: expected a MimoFit of the same stage ({plant.m} inputs, dt = "
            f"{plant.dt:g} s) or False, got {type(check).__name__}"
        )


def _check_arguments(frequency, gain_margin, phase_margin, decouple, feedforward, rc) -> float:
    frequency = as_float("frequency", frequency)
    for name, v in (("gain_margin", gain_margin), ("phase_margin", phase_margin)):
        if not (isinstance(v, (int, float)) and math.isfinite(v) and v > 0):
            raise ParameterError(f"{name}: expected a positive number, got {v!r}")
    if gain_margin <= 1:
        raise ParameterError(f"gain_margin: expected above 1, got {gain_margin!r}")
    for name, v in (("decouple", decouple), ("feedforward", feedforward), ("rc", rc)):
        if not isinstance(v, bool):
            raise ParameterError(f"{name}: expected True or False, got {v!r}")
    return frequency


@dataclass(frozen=True, eq=False)
class _Plant:
    """The fitted stage as the design uses it: the Hammerstein model, its
    delay-free linear part, the decoupler and the actuators' slopes."""

    fit: object
    model: Hammerstein
    abcd: tuple
    M: np.ndarray
    slopes: np.ndarray

    @property
    def dt(self) -> float:
        return self.model.dt

    @property
    def m(self) -> int:
        return self.slopes.shape[0]

    @property
    def corners(self) -> list[np.ndarray]:
        return _corners(self.slopes)

    @property
    def shift(self) -> np.ndarray:
        """``M y0``: where the decoupled reference of the operating point lies."""
        return self.M @ self.fit.y0


def _plant(fit, exps, decouple: bool) -> _Plant:
    model, (a, b, c, d) = _hammerstein(fit)
    m = b.shape[1]
    if exps[0][0].shape[1] != m or exps[0][1].shape[1] != c.shape[0]:
        raise ParameterError(
            f"experiments: expected {m} inputs and {c.shape[0]} outputs as the fit has, got "
            f"{exps[0][0].shape[1]} and {exps[0][1].shape[1]}"
        )
    G0 = c @ np.linalg.solve(np.eye(a.shape[0]) - a, b)
    u_all = np.vstack([u for u, _ in exps])
    slopes = np.array(
        [
            _slopes(H, u_all[:, j] - fit.u0[j], (0, u_all.shape[0]))
            for j, H in enumerate(model.actuators)
        ]
    )
    M = np.linalg.pinv(G0) if decouple else np.eye(m)
    return _Plant(fit, model, (a, b, c, d), M, slopes)


def _limits(exps, m: int, u_min, u_max) -> tuple[np.ndarray, np.ndarray]:
    u_all = np.vstack([u for u, _ in exps])
    lo = command_limit("u_min", u_all.min(axis=0) if u_min is None else u_min, m)
    hi = command_limit("u_max", u_all.max(axis=0) if u_max is None else u_max, m)
    if not (lo < hi).all():
        raise ParameterError(f"u_min, u_max: expected u_min < u_max, got {lo} and {hi}")
    return lo, hi


def _grid() -> np.ndarray:
    return np.exp(1j * np.linspace(0.0, math.pi, GRID_POINTS + 2)[1:-1])


def _tune_axes(plant: _Plant, frequency, gain_margin, phase_margin):
    """Each axis's PID tuned alone on its diagonal term of ``P = M G``, and the
    margins that single-axis check sees."""
    a, b, c, d = plant.abcd
    z = _grid()
    pids, rows = [], []
    for j in range(plant.m):
        Pjj = _axis_tf(a, b, c, d, plant.M[j], j, plant.dt)
        pid = _tune_pid(Pjj, tuple(plant.slopes[j]), frequency, gain_margin, phase_margin)
        gm, pm = _margins_grid(plant.slopes[j, 1] * pid.tf()(z) * Pjj(z))
        rows.append({"axis": j, "gain_margin": gm, "phase_margin": pm})
        pids.append(pid)
    return pids, rows


def _scaled(pids, scale: float) -> list[PID]:
    return [PID(p.kp * scale, p.ki * scale, p.kd * scale, p.dt) for p in pids]


def _judge_loop(plant: _Plant, pids, gain_margin, phase_margin):
    """The loop the PIDs make together, on the model (with its Nyquist end) and
    on the measured FRF, at every slope corner; the gains scaled down together
    until the margins hold on both. Returns the PIDs and the margins."""
    a, b, c, d = plant.abcd
    M, corners = plant.M, plant.corners
    z, zn = _grid(), np.array([-1.0 + 0j])
    Gz, Gn = _response(a, b, c, d, z), _response(a, b, c, d, zn)
    frf = plant.fit.frf
    zf = np.exp(2j * math.pi * np.asarray(frf.f) * plant.dt)
    # the measured FRF is the stage at the multisine's level: its nominal slope
    rel = [s / plant.slopes[:, 1] for s in corners]

    model = [
        _Loci(L, end[0])
        for L, end in zip(
            _loops(Gz, z, M, pids, corners), _loops(Gn, zn, M, pids, corners), strict=True
        )
    ]
    measured = [_Loci(L) for L in _loops(frf.G, zf, M, pids, rel)]

    def meets(scale):
        return all(
            gm >= gain_margin and pm >= phase_margin
            for loci in model + measured
            for gm, pm in [loci.margins(scale)]
        ) and all(_closed_loop_radius(a, b, c, M, pids, s, scale) < 1 for s in corners)

    scale = 1.0
    if not meets(scale):
        lo, hi = MIN_SCALE, 1.0
        if not meets(lo):
            both = [loci.margins() for loci in model + measured]
            gm, pm = min(x[0] for x in both), min(x[1] for x in both)
            raise ParameterError(
                f"gain_margin: the axes' PIDs together do not meet a gain margin of "
                f"{gain_margin:g} and a phase margin of {phase_margin:g} degrees on the "
                f"coupled loop even at {MIN_SCALE:g} x their gains (at 1 x, on the model "
                f"and the FRF: {gm:.3g} and {pm:.3g} degrees)"
            )
        for _ in range(30):
            mid = math.sqrt(lo * hi)
            lo, hi = (mid, hi) if meets(mid) else (lo, mid)
        scale = lo
    fig = {
        "model": _worst([loci.figures(scale) for loci in model]),
        "frf": _worst([loci.figures(scale) for loci in measured]),
        "stable": all(_closed_loop_radius(a, b, c, M, pids, s, scale) < 1 for s in corners),
    }
    pids = _scaled(pids, scale)
    sgm = _simultaneous_gain_margin(a, b, c, M, pids, corners)
    return pids, {**fig, "scale": scale, "simultaneous_gain_margin": sgm}


def _scan(plant: _Plant, exps, N: int, feedforward: bool, decouple: bool, lo_u, hi_u):
    """One period of the scan, its feedforward (on the model) and the factor the
    scan was shrunk by so that its command leaves room to the limits."""
    y_all = np.vstack([y for _, y in exps])
    q5, q95 = np.percentile(y_all, [5.0, 95.0], axis=0)
    mid, half = 0.5 * (q5 + q95), 0.5 * SCAN_FRACTION * (q95 - q5)
    scale = 1.0
    for _ in range(SCAN_ROUNDS):
        r_period = triangle_scan(mid - scale * half, mid + scale * half, N)
        ff, u_scan = _scan_command(plant, r_period, feedforward, decouple)
        need = _headroom(u_scan, plant.fit.u0, lo_u, hi_u)
        if need <= COMMAND_HEADROOM:
            return r_period, ff, scale
        scale *= 0.95 * COMMAND_HEADROOM / need  # a little below, as H is not linear
    raise ParameterError(
        f"u_min, u_max: the scan's command needs {100 * need:.0f} % of the room between "
        f"the operating point and the limits even at {scale:.2g} x the scan; expected "
        f"at most {100 * COMMAND_HEADROOM:.0f} %"
    )


def _learn_on_stage(plant: _Plant, r_period, scale: float, stage, decouple, lo_u, hi_u):
    """The feedforward learnt on the stage itself (its errors measured); a
    command that reaches a limit cannot follow the scan, so the scan is made
    :data:`STAGE_SHRINK` smaller and learnt again, and refused when it still
    does after :data:`SCAN_ROUNDS` rounds."""
    mid = 0.5 * (r_period.max(axis=0) + r_period.min(axis=0))
    for _ in range(SCAN_ROUNDS):
        ff = mimo_feedforward(
            plant.fit, r_period, per_axis=not decouple, stage=stage, u_min=lo_u, u_max=hi_u
        )
        at_limit = np.any(ff.u <= lo_u[None, :]) or np.any(ff.u >= hi_u[None, :])
        if not at_limit:
            return r_period, ff, scale
        scale *= STAGE_SHRINK
        r_period = mid + STAGE_SHRINK * (r_period - mid)
    raise ParameterError(
        f"u_min, u_max: the feedforward learnt on the stage still reaches the command "
        f"limits with the scan at {scale / STAGE_SHRINK:.2g} x its range"
    )


def _table(plant: _Plant, ff, N: int):
    """One period of each axis's feedforward in its compensator's input units:
    the actuator's output in the feedforward's periodic steady state, plus the
    shift (None without a feedforward)."""
    if ff is None:
        return None
    u0 = plant.fit.u0
    h = np.column_stack(
        [
            H.simulate(np.tile(ff.u[:, j] - u0[j], 3))[-N:]
            for j, H in enumerate(plant.model.actuators)
        ]
    )
    return h + plant.shift[None, :]


def _controllers(plant: _Plant, pids, lo_u, hi_u, table, rcs):
    """The controller to deploy and the same without its feedforward (itself
    when it has none)."""
    controller = MimoController(plant.M, _axes(plant, pids, lo_u, hi_u, table, rcs))
    if table is None:
        return controller, controller
    return controller, MimoController(plant.M, _axes(plant, pids, lo_u, hi_u, None, rcs))


def _rc_of(row: dict, N: int, dt: float):
    from ..control import RepetitiveControl, q_from_cutoff  # deferred: design only

    q = q_from_cutoff(row["cutoff_hz"], dt)
    return RepetitiveControl(N, row["k_rc"], q, 0, row["m2"], dt=dt)


def _axes(plant: _Plant, pids, lo_u, hi_u, table, rc=None) -> list[Controller]:
    u0, shift = plant.fit.u0, plant.shift
    return [
        Controller(
            pids[j],
            rc,
            compensator=_compensator(H, float(u0[j]), float(shift[j])),
            dt=plant.dt,
            delay=1,
            u_min=float(lo_u[j]),
            u_max=float(hi_u[j]),
            feedforward=None if table is None else table[:, j],
        )
        for j, H in enumerate(plant.model.actuators)
    ]


def _rows(plant: _Plant, controller, plain, ff, r_period, seed: int, check) -> list[dict]:
    """The table: ``plain`` (the controller without feedforward) and the
    deployed ones predicted on the model and on the ``check`` fit (an
    independent model of the same recordings, e.g. the LFR: the worse of the
    two is the row's figure), or the feedforward's error measured on the stage
    when it was learnt there (no model can predict what corrects its own
    error)."""
    fits = [plant.fit] + ([] if check is None else [check])
    rc = "+RC" if controller.axes[0].rc is not None else ""
    rows = [_predicted(plain, fits, r_period, f"PID{rc}+H^-1", seed)]
    if ff is None:
        return rows
    if not ff.measured:
        rows.append(_predicted(controller, fits, r_period, f"PID{rc}+FF", seed))
        return rows
    best = min(ff.rounds, key=lambda x: x["e_rms"])
    rows.append(
        {
            "controller": "FF on the stage",
            "e_max": best["e_max"],
            "e_rms": best["e_rms"],
            "axis_e_max": [],
            "source": "stage",
            "models": {},
        }
    )
    return rows


def _scan_command(plant: _Plant, r_period, feedforward: bool, decouple: bool):
    """``(feedforward or None, one period of the command (N, m))`` the scan needs
    open loop: the feedforward's, or the compensators' static inversion."""
    fit, model = plant.fit, plant.model
    if feedforward:
        ff = mimo_feedforward(fit, r_period, per_axis=not decouple)
        return ff, ff.u
    wanted = (r_period @ plant.M.T) - plant.shift[None, :]
    u = np.column_stack(
        [
            fit.u0[j] + H.inverse().simulate(np.tile(wanted[:, j], 3))[-len(r_period) :]
            for j, H in enumerate(model.actuators)
        ]
    )
    return None, u


def _headroom(u, u0, lo, hi) -> float:
    """The largest fraction of the room from the operating point to a limit the
    command ``u`` (N, m) uses."""
    up = (u - u0[None, :]).max(axis=0) / (hi - u0)
    down = (u0[None, :] - u).max(axis=0) / (u0 - lo)
    return float(max(up.max(), down.max()))


# -------------------------------------------------------------------- predictions


class _ModelPlant:
    """The fitted model sample by sample, in the :class:`CoupledStageStepper`
    form (``output`` now, ``step(u)`` to the next); the linear part has no
    feedthrough, so the output now is the model's answer to any input."""

    def __init__(self, fit):
        self._fit = fit
        self._s = fit.model.stepper()
        self._zero = np.zeros(fit.model.inputs)
        self.output = self._peek()

    def _peek(self) -> np.ndarray:
        s = self._s.copy()
        return s.step(self._zero) + self._fit.y0

    def step(self, u) -> np.ndarray:
        self._s.step(np.asarray(u, float) - self._fit.u0)
        self.output = self._peek()
        return self.output


def run_mimo_scan(controller, plant, reference, *, noise=None):
    """A multi-axis controller around a plant stepped from Python (hardware, or
    a simulation such as :meth:`hystcomp.stages.CoupledStage.stepper`): at each
    sample the measurement ``y_k`` (``plant.output``, plus ``noise``), the
    controller's step on ``(r_k, y_k)`` with the reference its delay ahead
    (:meth:`hystcomp.MimoController.step`, the core's vector step), and the
    commands applied (``plant.step(u)``). For a plant the core holds (a
    ``Hammerstein`` or ``LFR`` model) :func:`hystcomp.control.simulate_mimo_loop`
    runs the same loop in the core.

    Parameters
    ----------
    controller : MimoController
        The controller (reset first).
    plant : object
        ``output`` (``(p,)``, the measurement now) and ``step(u)`` (apply the
        ``(m,)`` commands, return the next output).
    reference : array_like
        ``(n, p)``.
    noise : array_like, optional
        ``(n, p)`` added to the measurements.

    Returns
    -------
    tuple of numpy.ndarray
        ``(y, u)``: the plant's outputs ``(n, p)`` and the commands ``(n, m)``.

    Raises
    ------
    ParameterError
        A reference or noise of the wrong shape, or what the controller or the
        plant refuse.
    """
    if not isinstance(controller, MimoController):
        raise ParameterError(
            f"controller: expected a hystcomp.MimoController, got {type(controller).__name__}"
        )
    r = np.asarray(reference, float)
    if r.ndim != 2 or r.shape[1] != controller.inputs:  # the controller's inputs: p
        raise ParameterError(
            f"reference: expected an (n, {controller.inputs}) array, got shape {r.shape}"
        )
    if noise is not None and np.shape(noise) != r.shape:
        raise ParameterError(f"noise: expected the reference's shape {r.shape}")
    n = r.shape[0]
    controller.reset()
    ys, us = np.empty_like(r), np.empty((n, controller.outputs))
    ahead = max(a.delay for a in controller.axes)
    p, each = (controller.inputs,), "one value an output"
    y = returned("plant.output", plant.output, p, each)
    for k in range(n):
        ys[k] = y
        meas = y if noise is None else y + noise[k]
        us[k] = controller.step(r[k], meas, r[min(k + ahead, n - 1)])
        try:
            y = returned("plant.step", plant.step(us[k]), p, each)
        except ParameterError as exc:
            raise ParameterError(f"{exc} (step {k})") from None
    return ys, us


def scan_errors(y: np.ndarray, r: np.ndarray, period: int) -> dict:
    """``e_max``, ``e_rms`` (the worst axis) and ``axis_e_max`` over the last
    period, percent of each axis's span of the reference.

    Parameters
    ----------
    y, r : numpy.ndarray
        ``(n, p)`` output and reference.
    period : int
        Samples per period.

    Returns
    -------
    dict
        The three figures.
    """
    e_max, e_rms = axis_errors(r[-period:], y[-period:])
    return {
        "e_max": float(e_max.max()),
        "e_rms": float(e_rms.max()),
        "axis_e_max": e_max.tolist(),
    }


def scan_length(period: int, dt: float) -> int:
    """Samples of a predicted (or measured) scan: whole periods, at least
    :data:`SCAN_PERIODS` and :data:`SETTLE_S` (a repetitive controller has
    learnt by then).

    Parameters
    ----------
    period : int
        Samples per period.
    dt : float
        Sample time, seconds.

    Returns
    -------
    int
        A multiple of ``period``.
    """
    return period * max(SCAN_PERIODS, math.ceil(SETTLE_S / (period * dt)))


def _predicted(controller, fits, r_period, name: str, seed: int) -> dict:
    """A row of the table: ``controller`` over the scan on each fitted model
    of ``fits``, with its noise floor as sensor noise; the row's figures are
    the worst model's, ``models`` each model's ``e_max``."""
    N = r_period.shape[0]
    n = scan_length(N, fits[0].model.dt)
    r = np.tile(r_period, (n // N, 1))
    out, per = None, {}
    for fit in fits:
        sd = np.asarray(fit.noise_floor, float)
        w = np.random.default_rng(seed).normal(0.0, 1.0, r.shape) * sd[None, :]
        y, _ = run_mimo_scan(controller, _ModelPlant(fit), r, noise=w)
        got = scan_errors(y, r, N)
        per[type(fit.model).__name__] = got["e_max"]
        if out is None or got["e_max"] > out["e_max"]:
            out = got
    return {"controller": name, **out, "source": "model", "models": per}
