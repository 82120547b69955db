"""The nonparametric MIMO frequency response of :func:`~hystcomp.identify.fit_mimo`:
the experiments read and checked, their period found, and the FRF matrix at the
excited lines with its noise variance.

Periodic experiments (Pintelon & Schoukens, *System Identification: A Frequency
Domain Approach*): the first ``transient`` periods are dropped, the DFT of each
remaining period is taken, and per experiment ``e`` the spectra are averaged over
the ``P`` periods, ``U_e(k)``, ``Y_e(k)``, with the variance of that mean from the
period-to-period spread, ``var Y_e(k) = sum_l |Y_{e,l}(k) - Y_e(k)|^2 / (P (P-1))``.
At each excited line ``k`` the ``E >= m`` experiments give ``Y = G U`` with ``U``
``m x E`` and ``Y`` ``p x E``; its least-squares solution ``G = Y W``, ``W = U^H (U
U^H)^-1``, has ``var G_ij = sum_e var Y_{e,i} |W_ej|^2``. When the experiments are
``R >= 2`` realisations of ``m`` each, ``G`` is solved per realisation and
averaged (each realisation weighs the same, whatever its amplitude), and the
spread of the ``R`` estimates gives the total variance, noise and nonlinear
distortions together (Pintelon & Schoukens' robust method).

Arbitrary experiments: the H1 estimate ``G = S_yu S_uu^-1`` from Welch's cross
spectra (``scipy.signal.csd``) summed over the experiments, with ``var G_ij =
S_vv,ii [S_uu^-1]_jj / n_avg``, ``S_vv = S_yy - G S_uu G^H`` the spectrum of what
the inputs do not explain and ``n_avg`` the number of averaged segments.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from .._errors import ParameterError
from .._validate import as_dt, as_int, to_float_array
from ._common import common_dt, unpack_recordings

EXCITED = 1e-6
"""A line is excited when its input power is above this fraction of the largest."""
SPANNED = 1e-8
"""The inputs span a line when the smallest singular value of its ``m x E``
input matrix is above this fraction of the largest over the lines."""
H1_SEGMENT = 1024
"""Samples of a Welch segment of the H1 estimate (at most the record's length)."""


@dataclass(frozen=True, eq=False)
class Experiment:
    """One experiment: ``u`` ``(n, m)``, ``y`` ``(n, p)``, and its period in
    samples (0 when it is not periodic)."""

    u: np.ndarray
    y: np.ndarray
    period: int


@dataclass(frozen=True, eq=False)
class MimoFRF:
    """The nonparametric frequency response of a MIMO recording.

    Attributes
    ----------
    f : numpy.ndarray
        The lines, Hz, ``(n_lines,)``.
    G : numpy.ndarray
        The response at each line, ``(n_lines, p, m)``, output units per input unit.
    variance : numpy.ndarray
        The noise variance of each element of ``G``, ``(n_lines, p, m)`` (NaN
        when no period-to-period spread is available).
    dt : float
        Sample time, seconds.
    method : str
        ``"periodic"`` or ``"H1"``.
    total_variance : numpy.ndarray or None
        With several realisations, the variance of ``G`` from their spread: the
        noise and the nonlinear distortions the phases randomise (Pintelon &
        Schoukens' robust method); ``None`` otherwise.
    """

    f: np.ndarray
    G: np.ndarray
    variance: np.ndarray
    dt: float
    method: str
    total_variance: np.ndarray | None = None

    @property
    def weight_variance(self) -> np.ndarray:
        """The variance the fits weight by, :attr:`total_variance` when known (with
        the noise's as a floor), else :attr:`variance`."""
        if self.total_variance is None:
            return self.variance
        return np.fmax(self.total_variance, self.variance)

    @property
    def z(self) -> np.ndarray:
        """``exp(j 2 pi f dt)`` at each line."""
        return np.exp(2j * np.pi * self.f * self.dt)

    def subset(self, keep) -> MimoFRF:
        """The lines ``keep`` (a mask or indices) selects.

        Parameters
        ----------
        keep : array_like of bool or int
            Which lines to keep.

        Returns
        -------
        MimoFRF
            The same estimate at those lines.
        """
        total = None if self.total_variance is None else self.total_variance[keep]
        return MimoFRF(self.f[keep], self.G[keep], self.variance[keep], self.dt, self.method, total)


def _as_2d(name: str, x) -> np.ndarray:
    a = to_float_array(name, x, "an array of samples (n,) or (n, channels)")
    if a.ndim == 1:
        a = a[:, None]
    if a.ndim != 2 or a.shape[0] < 8 or a.shape[1] < 1:
        raise ParameterError(
            f"{name}: expected an array (n, channels) with n >= 8 samples, got shape {a.shape}"
        )
    if not np.isfinite(a).all():
        raise ParameterError(f"{name}: expected finite samples; it holds NaN or inf")
    return a


def detect_period(u: np.ndarray) -> int:
    """The shortest period ``P`` (a divisor of ``n`` with at least two periods) in
    which ``u`` repeats to within ``1e-9`` of its range, or 0 when there is none."""
    n = u.shape[0]
    scale = 1e-9 * max(float(np.ptp(u)), 1e-300)
    divisors = sorted({d for i in range(1, int(n**0.5) + 1) if n % i == 0 for d in (i, n // i)})
    for P in divisors:
        if P >= 8 and n // P >= 2 and float(np.max(np.abs(u[P:] - u[:-P]))) <= scale:
            return P
    return 0


def read_experiments(experiments, dt, period) -> tuple[list[Experiment], float]:
    """The experiments of ``experiments`` (a list of ``(u, y)`` pairs or objects
    with ``u``, ``y`` and ``dt``), checked, each with its period (``period`` when
    given, else detected), and their common sample time."""
    if isinstance(experiments, tuple) and len(experiments) == 2 and np.ndim(experiments[0]) == 2:
        experiments = [experiments]
    raw, dts = unpack_recordings(
        experiments,
        "experiments",
        "expected a list of (u, y) pairs of (n, m) and (n, p) arrays, or Recordings;",
    )
    out = []
    for i, (ui, yi) in enumerate(raw):
        u, y = _as_2d(f"experiments[{i}].u", ui), _as_2d(f"experiments[{i}].y", yi)
        if u.shape[0] != y.shape[0]:
            raise ParameterError(
                f"experiments[{i}].y: expected {u.shape[0]} samples (as many as u), "
                f"got {y.shape[0]}"
            )
        if out and (u.shape[1], y.shape[1]) != (out[0].u.shape[1], out[0].y.shape[1]):
            raise ParameterError(
                f"experiments[{i}]: {u.shape[1]} inputs and {y.shape[1]} outputs; expected "
                f"{out[0].u.shape[1]} and {out[0].y.shape[1]} as in experiments[0]"
            )
        if period is None:
            P = detect_period(u)
        else:
            P = as_int("period", period, minimum=8, maximum=u.shape[0] // 2)
        out.append(Experiment(u, y, P))
    dt = None if dt is None else as_dt("dt", dt)
    return out, as_dt("dt", common_dt(dt, dts, "experiments", required=True))


def transient_periods(exp: Experiment, transient) -> int:
    """The periods of ``exp`` dropped as transient: ``transient``, or by default
    one when the experiment has three or more (two are left to average)."""
    n_periods = exp.u.shape[0] // exp.period
    if transient is None:
        return 1 if n_periods >= 3 else 0
    t = as_int("transient", transient, minimum=0)
    if n_periods - t < 1:
        raise ParameterError(
            f"transient: {t} periods dropped of {n_periods}; expected at least one kept"
        )
    return t


def steady_rows(exp: Experiment, transient) -> slice:
    """The samples of ``exp`` in periodic steady state (whole periods after the
    transient); every sample after ``transient`` (default a tenth) otherwise."""
    if exp.period:
        t = transient_periods(exp, transient)
        return slice(t * exp.period, (exp.u.shape[0] // exp.period) * exp.period)
    n = exp.u.shape[0]
    start = (
        n // 10 if transient is None else as_int("transient", transient, minimum=0, maximum=n - 8)
    )
    return slice(start, n)


def _period_spectra(exp: Experiment, transient):
    """``(U, Y, varY)`` of one periodic experiment: the mean spectra over its
    steady periods at bins ``0..P//2`` (``(bins, m)``, ``(bins, p)``) and the
    variance of the mean of ``Y`` (NaN with one period)."""
    P = exp.period
    rows = steady_rows(exp, transient)
    k = (rows.stop - rows.start) // P
    u = exp.u[rows].reshape(k, P, -1)
    y = exp.y[rows].reshape(k, P, -1)
    Uk = np.fft.rfft(u, axis=1)
    Yk = np.fft.rfft(y, axis=1)
    Y = Yk.mean(axis=0)
    if k >= 2:
        var = np.sum(np.abs(Yk - Y) ** 2, axis=0) / (k * (k - 1))
    else:
        var = np.full(Y.shape, np.nan)
    return Uk.mean(axis=0), Y, var


def periodic_frf(exps: list[Experiment], dt: float, transient) -> MimoFRF:
    """The FRF of periodic experiments of one common period at their excited lines."""
    periods = {e.period for e in exps}
    if len(periods) != 1:
        raise ParameterError(
            f"experiments: periods of {sorted(periods)} samples; expected one common period "
            "(or give period=)"
        )
    m = exps[0].u.shape[1]
    if len(exps) < m:
        raise ParameterError(
            f"experiments: {len(exps)} periodic experiment(s) for {m} inputs; expected at "
            f"least {m} (m experiments per realisation, e.g. hystcomp.commissioning."
            "mimo_multisine)"
        )
    spectra = [_period_spectra(e, transient) for e in exps]
    U = np.stack([s[0] for s in spectra], axis=2)  # (bins, m, E)
    Y = np.stack([s[1] for s in spectra], axis=2)  # (bins, p, E)
    V = np.stack([s[2] for s in spectra], axis=2)
    power = np.sum(np.abs(U) ** 2, axis=(1, 2))
    power[0] = 0.0  # DC carries the operating point, not the dynamics
    lines = np.flatnonzero(power > EXCITED * power.max()) if power.max() > 0 else []
    if len(lines) == 0:
        raise ParameterError("experiments: the inputs excite no line above DC")
    U, Y, V = U[lines], Y[lines], V[lines]
    s = np.linalg.svd(U, compute_uv=False)
    weak = s[:, -1] <= SPANNED * s[:, 0].max()
    if weak.any():
        f_bad = lines[np.flatnonzero(weak)[0]] / (exps[0].period * dt)
        raise ParameterError(
            f"experiments: at {f_bad:g} Hz the inputs of the {len(exps)} experiments do not "
            f"span the {m} inputs; expected orthogonal realisations (each line excited in "
            "m experiments with independent phases)"
        )
    f = lines / (exps[0].period * dt)
    R = len(exps) // m
    if R >= 2 and len(exps) == R * m:  # realisations of m experiments each
        parts = [_solve(U[..., r * m : (r + 1) * m], Y[..., r * m : (r + 1) * m],
                        V[..., r * m : (r + 1) * m]) for r in range(R)]  # fmt: skip
        Gr = np.stack([g for g, _ in parts])
        noise = np.mean([v for _, v in parts], axis=0) / R
        total = np.sum(np.abs(Gr - Gr.mean(axis=0)) ** 2, axis=0) / (R * (R - 1))
        return MimoFRF(f, Gr.mean(axis=0), noise, dt, "periodic", total)
    G, var = _solve(U, Y, V)
    return MimoFRF(f, G, var, dt, "periodic")


def _solve(U, Y, V):
    """``(G, var G)`` of ``Y = G U`` at each line in least squares, ``var`` the
    noise variance ``V`` of ``Y`` carried through."""
    Uh = np.conj(np.swapaxes(U, 1, 2))  # (lines, E, m)
    W = Uh @ np.linalg.inv(U @ Uh)  # (lines, E, m)
    return Y @ W, np.einsum("lie,lej->lij", V, np.abs(W) ** 2)


def h1_frf(exps: list[Experiment], dt: float, transient) -> MimoFRF:
    """The H1 estimate ``S_yu S_uu^-1`` of arbitrary experiments, their Welch
    spectra summed, at the lines where the inputs' spectrum is well conditioned."""
    from scipy.signal import csd  # deferred: scipy.signal is slow to import

    rows = [steady_rows(e, transient) for e in exps]
    nper = min(H1_SEGMENT, *(r.stop - r.start for r in rows))
    m = exps[0].u.shape[1]
    Suu = Syu = Syy = 0.0
    n_avg = 0
    for e, r in zip(exps, rows, strict=True):
        u, y = e.u[r], e.y[r]
        n_avg += max(1, (u.shape[0] - nper) // (nper // 2) + 1)
        # csd(a, b) is E[conj(A) B]; broadcast so that [f, i, j] = E[B_i conj(A_j)]
        Suu = Suu + csd(u[:, None, :], u[:, :, None], nperseg=nper, axis=0)[1]
        Syu = Syu + csd(u[:, None, :], y[:, :, None], nperseg=nper, axis=0)[1]
        Syy = Syy + csd(y[:, None, :], y[:, :, None], nperseg=nper, axis=0)[1]
    f = np.arange(Suu.shape[0]) / (nper * dt)
    s = np.linalg.svd(Suu, compute_uv=False)
    ok = (s[:, -1] > SPANNED * s[:, 0].max()) & (f > 0)
    if not ok.any():
        raise ParameterError(
            f"experiments: the {m} input(s) leave every frequency unexcited or correlated; "
            "expected independent, exciting inputs (or periodic orthogonal realisations)"
        )
    inv = np.linalg.inv(Suu[ok])
    G = Syu[ok] @ inv
    Svv = Syy[ok] - G @ Suu[ok] @ np.conj(np.swapaxes(G, 1, 2))
    var = (
        np.real(np.diagonal(Svv, axis1=1, axis2=2))[:, :, None]
        * np.real(np.diagonal(inv, axis1=1, axis2=2))[:, None, :]
    )
    return MimoFRF(f[ok], G, np.maximum(var, 0.0) / n_avg, dt, "H1")
