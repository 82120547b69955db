"""The nonlinear multi-axis models of :func:`~hystcomp.identify.fit_mimo`: the
Hammerstein form (a Prandtl-Ishlinskii operator at each input) and the linear
fractional representation (those operators plus an amplitude-dependent
stiffness inside the structure's loop, the form that moves resonances with
amplitude).

Both start from a fitted linear part, put in real modal form
(``A = diag(A_k)``, one ``2 x 2`` block per complex pole pair): for a lightly
damped mode ``k`` the sensors see one combination of its two states (the
displacement ``z_k = c_k x_k``, ``c_k`` the leading right singular vector of
``C``'s columns of the block) and every actuator pushes it along one direction
(``f_k``, the leading left singular vector of ``B``'s rows of the block). The
model is

``x+ = A x + B u + sum_i B_i w_i + sum_k f_k s_k``,
``y = C x + D u + sum_i D_i w_i + y0``,

with ``w_i = a_i0 u_i + sum_j a_ij P_{r_ij}[u_i - c_i]`` (input ``i``'s actuator
beyond the linear part's own gain: a gain correction and its plays) and
``s_k = b_k0 z_k + sum_j b_kj clip(z_k, -t_kj, t_kj)``, an odd
piecewise-linear stiffness correction whose slope is ``b_k0 + sum_j b_kj``
about rest and ``b_k0`` beyond the last threshold: a mode's stiffness may
change with amplitude within the recorded range, and the terms that change it
are bounded, so no amplitude outside that range can make them run away.
For given ``z_k`` signals the output is linear in every ``a_ij``, ``b_kj``
and ``y0``: each basis signal passed through its path of the linear part is a
column of one least-squares problem, the stiffness coefficients bounded
(:data:`STIFFNESS_BOUND`). The actuator columns depend on ``u`` alone, so
without the stiffness one solve gives the actuators for the linear part
(:func:`~hystcomp.identify.fit_mimo` then fits the linear part again from their
outputs, and so on). With the stiffness, ``z_k`` depends on the fit: each round
takes ``z_k`` from the previous model's own simulation of the experiments (the
linear part's, first), solves, and steps toward the new solution by 1, 1/2 or
1/4, whichever gives the least training error (a model whose simulation
diverges is never taken). No Jacobian is needed: a round is one linear solve
and one core simulation per experiment.
"""

from __future__ import annotations

import time

import numpy as np

from .._errors import ParameterError
from .._modes import continuous, damping
from .._progress import bar
from .._validate import as_int
from ..models import LFR, DeadZone, Hammerstein, PrandtlIshlinskii, StateSpace
from ._mimo_frf import steady_rows
from ._mimo_ss import modal_a, modal_form
from ._pi import _default_thresholds, _plays

MODE_DAMPING_MAX = 0.03
"""Modes lighter than this damping ratio get a stiffness correction."""
STIFFNESS_THRESHOLDS = (0.5, 1.0, 1.5, 2.0, 2.5)
"""The dead zones of each mode's stiffness, in units of its displacement's std."""
STEPS = (1.0, 0.5, 0.25)
"""The fractions of the step toward a new solution tried, in order."""
STIFFNESS_BOUND = 0.1
"""The largest magnitude of a stiffness coefficient: with unit ``f_k`` and
``c_k`` it is the size of the change it makes to the mode's ``2 x 2`` block of
``A`` (whose eigenvalues have magnitude near 1), so a bound of a tenth admits
every stiffness change of a few percent and keeps poorly excited modes (a
fitted mode the recordings barely see) from taking large, divergent terms."""
RIDGE = 1e-6
"""Tikhonov term of the least squares, relative to the mean of the scaled Gram
matrix's diagonal: keeps nearly collinear dead zones from cancelling."""


class _Start:
    """The linear part in modal form and what the bases need from it."""

    def __init__(self, model, dt: float):
        theta, blocks, b, c = modal_form(model.a, model.b, model.c)
        self.a, self.b, self.c, self.d = modal_a(theta, blocks), b, c, np.asarray(model.d)
        self.dt = dt
        self.starts = np.cumsum([0, *blocks[:-1]]).astype(int)
        self.blocks = list(blocks)
        self.linear = StateSpace(self.a, self.b, self.c, self.d, dt)
        # the same dynamics with the states as outputs (the displacements' source)
        n, m = self.a.shape[0], self.b.shape[1]
        self.states = StateSpace(self.a, self.b, np.eye(n), np.zeros((n, m)), dt)
        self.modes = [k for k, size in enumerate(blocks) if size == 2 and self._light(k)]
        self.cz, self.f = {}, {}
        for k in self.modes:
            s = self._slice(k)
            self.cz[k] = np.linalg.svd(self.c[:, s])[2][0]
            self.f[k] = np.linalg.svd(self.b[s, :])[0][:, 0]

    def _slice(self, k: int) -> slice:
        return slice(int(self.starts[k]), int(self.starts[k]) + self.blocks[k])

    def _light(self, k: int) -> bool:
        lam = np.linalg.eigvals(self.a[self._slice(k), self._slice(k)])[0]
        return float(damping(continuous(lam, self.dt))) < MODE_DAMPING_MAX

    @property
    def n(self) -> int:
        return self.a.shape[0]

    def row(self, k: int) -> np.ndarray:
        """``C_z``'s row of mode ``k``'s displacement."""
        r = np.zeros(self.n)
        r[self._slice(k)] = self.cz[k]
        return r

    def force(self, k: int) -> np.ndarray:
        """``B_w``'s column pushing mode ``k``."""
        col = np.zeros(self.n)
        col[self._slice(k)] = self.f[k]
        return col

    def mode_path(self, k: int) -> StateSpace:
        """From a force on mode ``k`` to the sensors: its block alone."""
        s = self._slice(k)
        return StateSpace(
            self.a[s, s], self.f[k][:, None], self.c[:, s], np.zeros((self.c.shape[0], 1)), self.dt
        )

    def input_path(self, i: int) -> StateSpace:
        """From input ``i`` to the sensors."""
        return StateSpace(self.a, self.b[:, i : i + 1], self.c, self.d[:, i : i + 1], self.dt)


class _Basis:
    """The basis signals and their columns of the least squares."""

    def __init__(self, start: _Start, exps, u0, transient, plays: int, stiffness: bool):
        self.start, self.u0, self.transient = start, u0, transient
        du = np.concatenate([e.u - u0 for e in exps])
        lo, hi = du.min(axis=0), du.max(axis=0)
        self.centre, half = (lo + hi) / 2, (hi - lo) / 2
        self.thresholds = [_default_thresholds(plays, h) for h in half] if plays else []
        self.modes = start.modes if stiffness else []
        self.sigma = {}
        if self.modes:
            z = np.concatenate([self.displacements(start.states.simulate(e.u - u0)) for e in exps])
            self.sigma = {k: float(np.std(z[:, j])) or 1.0 for j, k in enumerate(self.modes)}

    def displacements(self, x: np.ndarray) -> np.ndarray:
        """``z_k`` of every kept mode from the states ``x`` ``(n, states)``."""
        return np.column_stack([x @ self.start.row(k) for k in self.modes])

    def stiffness_signals(self, z: np.ndarray, j: int, k: int) -> list[np.ndarray]:
        out = [z[:, j]]
        for t in STIFFNESS_THRESHOLDS:
            t = t * self.sigma[k]
            out.append(np.clip(z[:, j], -t, t))
        return out

    def fixed(self, e) -> tuple[np.ndarray, np.ndarray]:
        """The columns of experiment ``e`` that no round changes, at its steady
        rows: ``(actuators, offsets)``, each ``(rows * p, K)`` (every play of
        every input through its path; one constant per output)."""
        rows = steady_rows(e, self.transient)
        du = e.u - self.u0
        p = e.y.shape[1]
        cols = []
        for i, thr in enumerate(self.thresholds):
            f = du[:, i] - self.centre[i]
            plays = np.column_stack([f, _plays(f, thr)])
            path = self.start.input_path(i)
            cols += [path.simulate(plays[:, j : j + 1])[rows] for j in range(plays.shape[1])]
        n_rows = len(range(*rows.indices(len(e.y))))
        offsets = np.tile(np.eye(p), (n_rows, 1))
        return _flat(cols, n_rows * p), offsets

    def stiffness_columns(self, e, z: np.ndarray) -> np.ndarray:
        """Every stiffness term of every kept mode through its block, for the
        displacements ``z``, at ``e``'s steady rows, ``(rows * p, K)``."""
        rows = steady_rows(e, self.transient)
        cols = []
        for j, k in enumerate(self.modes):
            path = self.start.mode_path(k)
            cols += [path.simulate(s[:, None])[rows] for s in self.stiffness_signals(z, j, k)]
        return _flat(cols, len(range(*rows.indices(len(e.y)))) * e.y.shape[1])

    def bounds(self) -> np.ndarray:
        """Each coefficient's bound: none for the actuators and offsets,
        :data:`STIFFNESS_BOUND` for the stiffness terms."""
        p = self.start.c.shape[0]
        n_act = sum(1 + len(t) for t in self.thresholds)
        n_stiff = len(self.modes) * (1 + len(STIFFNESS_THRESHOLDS))
        return np.r_[np.full(n_act, np.inf), np.full(n_stiff, STIFFNESS_BOUND), np.full(p, np.inf)]

    def model(self, x: np.ndarray):
        """``(model, y0)`` for the coefficients ``x``."""
        st = self.start
        m, p = st.b.shape[1], st.c.shape[0]
        y0 = x[-p:]
        actuators, at = [], 0
        for i, thr in enumerate(self.thresholds):
            k, w, c = x[at], x[at + 1 : at + 1 + len(thr)], self.centre[i]
            actuators.append(PrandtlIshlinskii(thr, w, k=k, g1=-c, offset=k * c))
            at += 1 + len(thr)
        if not self.modes:
            # the whole actuator: the input itself plus its correction
            full = [
                PrandtlIshlinskii(
                    h.thresholds, h.weights, k=1.0 + h.k, g1=h.g1, offset=h.offset - h.g1
                )
                for h in actuators
            ]
            return Hammerstein(full, st.linear), y0
        nl, bw, dyw, cz, dzu = [], [], [], [], []
        for i, h in enumerate(actuators):
            nl.append(h)
            bw.append(st.b[:, i])
            dyw.append(st.d[:, i])
            cz.append(np.zeros(st.n))
            dzu.append(np.eye(m)[i])
        per = 1 + len(STIFFNESS_THRESHOLDS)
        for k in self.modes:
            coef = x[at : at + per]
            at += per
            ts = [t * self.sigma[k] for t in STIFFNESS_THRESHOLDS]
            # b0 z + sum_j c_j clip(z, -t_j, t_j) as a dead-zone operator: its
            # slope is b0 + sum_j c_j about 0 and b0 beyond the last threshold
            thr = [-t for t in reversed(ts)] + [0.0] + ts
            c = list(coef[1:])
            w = [-v for v in reversed(c)] + [coef[0] + sum(c)] + [-v for v in c]
            nl.append(DeadZone(thr, w))
            bw.append(st.force(k))
            dyw.append(np.zeros(p))
            cz.append(st.row(k))
            dzu.append(np.zeros(m))
        return LFR(st.linear, np.array(bw).T, np.array(dyw).T, np.array(cz), np.array(dzu), nl), y0


def _flat(cols: list, n: int) -> np.ndarray:
    """Columns of ``(rows, p)`` responses as one ``(rows * p, K)`` matrix."""
    return np.stack(cols, axis=-1).reshape(n, len(cols)) if cols else np.zeros((n, 0))


def _model_states(model, start: _Start, du: np.ndarray) -> np.ndarray:
    """The states of ``model`` (an LFR on ``start``'s linear part) for ``du``."""
    n = start.n
    no_w = np.zeros((n, model.b_w.shape[1]))
    twin = LFR(start.states, model.b_w, no_w, model.c_z, model.d_zu, model.nonlinearities)
    return twin.simulate(du)


def _solve(gram: np.ndarray, rhs: np.ndarray, bound: np.ndarray) -> np.ndarray:
    """``min |M x - r|`` with ``|x| <= bound`` from ``gram = M^T M`` and
    ``rhs = M^T r``: the bounded least squares on the Cholesky factor of the
    column-scaled Gram matrix (a square system with the same minimiser)."""
    from scipy.optimize import lsq_linear  # deferred: slow to import

    scale = np.sqrt(np.maximum(np.diag(gram), 1e-300))
    g = gram / np.outer(scale, scale)
    g[np.diag_indices_from(g)] += RIDGE * np.trace(g) / len(g)
    R = np.linalg.cholesky(g).T
    q = np.linalg.solve(R.T, rhs / scale)
    res = lsq_linear(R, q, bounds=(-bound * scale, bound * scale), method="bvls")
    return res.x / scale


def _training_error(model, y0, exps, u0, transient) -> float:
    """Mean NRMSE (percent) over the experiments' steady rows; inf when the
    simulation diverges."""
    out = []
    for e in exps:
        rows = steady_rows(e, transient)
        try:
            pred = model.simulate(e.u - u0) + y0
        except ParameterError:
            return np.inf
        r = pred[rows] - e.y[rows]
        out.append(np.mean(np.sqrt(np.mean(r**2, axis=0)) / np.std(e.y[rows], axis=0)))
    return 100 * float(np.mean(out))


def fit_nonlinear(
    exps, linear, u0, transient, *, stiffness: bool, plays: int, iterations: int, progress=None
):
    """``(model, y0, info)``: the Hammerstein (``stiffness=False``) or LFR model
    on the linear part ``linear`` (a model from input deviations ``u - u0`` to
    output deviations; module docstring), its output offsets and
    what the iterations did (``info["iterations"]``: per iteration the step
    taken and the training NRMSE, percent)."""
    plays = as_int("plays", plays, minimum=0, maximum=64)
    iterations = as_int("iterations", iterations, minimum=1, maximum=100)
    if not stiffness and plays == 0:
        raise ParameterError("plays: a Hammerstein model needs at least one play per input")
    t0 = time.perf_counter()
    start = _Start(linear, linear.dt)
    basis = _Basis(start, exps, u0, transient, plays, stiffness)
    rounds = iterations if basis.modes else 1
    z = (
        [basis.displacements(start.states.simulate(e.u - u0)) for e in exps]
        if basis.modes
        else None
    )
    # what no round changes: the actuators' and offsets' columns, and what is
    # left of each output after the linear part (held for every experiment)
    fixed = [basis.fixed(e) for e in exps]
    left = [
        (e.y - start.linear.simulate(e.u - u0))[steady_rows(e, transient)].reshape(-1) for e in exps
    ]
    x_prev, best, table = None, None, []
    pbar = bar(progress, total=rounds, desc="fit_mimo nonlinear", unit="round")
    try:
        for it in range(rounds):
            gram, rhs = 0.0, 0.0
            for j, e in enumerate(exps):
                acts, offsets = fixed[j]
                stiff = basis.stiffness_columns(e, z[j]) if z else acts[:, :0]
                M = np.hstack([acts, stiff, offsets])
                gram, rhs = gram + M.T @ M, rhs + M.T @ left[j]
            x_new = _solve(gram, rhs, basis.bounds())
            tried = []
            for step in STEPS if x_prev is not None else (1.0,):
                x = x_new if x_prev is None else x_prev + step * (x_new - x_prev)
                model, y0 = basis.model(x)
                tried.append((_training_error(model, y0, exps, u0, transient), step, x, model, y0))
            err, step, x_prev, model, y0 = min(tried, key=lambda t: t[0])
            table.append({"iteration": it, "step": step, "nrmse": err})
            if np.isfinite(err) and (best is None or err < best[0]):
                best = (err, model, y0)
            if basis.modes and np.isfinite(err):
                z = [basis.displacements(_model_states(model, start, e.u - u0)) for e in exps]
            pbar.update(1)
    finally:
        pbar.close()
    if best is None:
        raise ParameterError("experiments: every nonlinear model's simulation diverged")
    info = {
        "iterations": table,
        "modes": len(basis.modes),
        "plays": plays,
        "nonlinear_time_s": time.perf_counter() - t0,
    }
    return best[1], best[2], info


LEVEL_TOLERANCE = 1.1
"""Experiments within this factor of the lowest input rms form the lowest level."""


def lowest_level(exps) -> list[int]:
    """The indices of the experiments at the lowest excitation level (input rms,
    the mean over the inputs, within :data:`LEVEL_TOLERANCE` of the least),
    where an amplitude-dependent structure is nearest its small-signal
    dynamics; all of them when that level has fewer experiments than inputs."""
    m = exps[0].u.shape[1]
    rms = np.array([np.mean(np.std(e.u, axis=0)) for e in exps])
    low = [j for j, r in enumerate(rms) if r <= LEVEL_TOLERANCE * rms.min()]
    return low if len(low) >= m else list(range(len(exps)))
