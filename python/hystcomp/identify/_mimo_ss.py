"""A discrete MIMO state space fitted to a frequency response: McKelvey's
frequency-domain subspace algorithm, then a weighted nonlinear least-squares
refinement in a real modal form.

Subspace step (McKelvey, Akcay & Ljung, *Subspace-based multivariable system
identification from frequency response data*, IEEE TAC 1996, the discrete-time
algorithm for arbitrary lines): with ``z_k = exp(j w_k dt)`` and ``q > n`` block
rows, stack ``G_q = [z_k^r G_k]`` (``qp x Mm``, block row ``r``, block column ``k``)
and ``W_q = [z_k^r I_m]`` (``qm x Mm``), take their real and imaginary parts side by
side, and the LQ factorisation ``[W; G] = [[R11, 0], [R21, R22]] Q``; the ``n``
leading left singular vectors ``U_n`` of ``R22`` span the extended observability
range, so ``C`` is its first block row and ``A`` solves the shift equation
``U_n[:-p] A = U_n[p:]`` in least squares. ``B`` and ``D`` then solve the linear
least-squares problem ``min sum_k |G_k - D - C (z_k I - A)^-1 B|^2`` (weighted).

Refinement: ``A`` in real block-diagonal (modal) form, a ``[[s, w], [-w, s]]``
block per complex pole pair ``s +- j w`` and a scalar per real pole, with ``B``,
``C`` and ``D`` full; the residual ``(G(z_k) - G_k) / sigma_k`` (real and imaginary
parts, ``sigma_k^2`` the FRF's variance) is minimised by
``scipy.optimize.least_squares`` with the analytic Jacobian
``dG/dtheta = C X (dA/dtheta) X B``, ``X = (z I - A)^-1``.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from scipy.optimize import least_squares

from .._errors import ParameterError
from .._validate import as_columns, as_dt
from ..models import StateSpace


@dataclass(frozen=True, eq=False)
class MimoStateSpace:
    """A discrete MIMO state space ``x[k+1] = a x[k] + b u[k]``, ``y[k] = c x[k] +
    d u[k]``, from rest.

    Parameters
    ----------
    a : numpy.ndarray
        ``(n, n)``.
    b : numpy.ndarray
        ``(n, m)``.
    c : numpy.ndarray
        ``(p, n)``.
    d : numpy.ndarray
        ``(p, m)``.
    dt : float
        Sample time, seconds.

    Raises
    ------
    ParameterError
        Shapes that do not agree, values that are not finite, or a bad ``dt``.
    """

    a: np.ndarray
    b: np.ndarray
    c: np.ndarray
    d: np.ndarray
    dt: float

    def __post_init__(self) -> None:
        arrays = {k: np.atleast_2d(np.asarray(getattr(self, k), float)) for k in "abcd"}
        n, m, p = arrays["a"].shape[0], arrays["b"].shape[1], arrays["c"].shape[0]
        want = {"a": (n, n), "b": (n, m), "c": (p, n), "d": (p, m)}
        for k, a in arrays.items():
            if a.shape != want[k]:
                raise ParameterError(f"{k}: expected shape {want[k]}, got {a.shape}")
            if not np.isfinite(a).all():
                raise ParameterError(f"{k}: expected finite values")
            object.__setattr__(self, k, a)
        object.__setattr__(self, "dt", as_dt("dt", self.dt))

    @property
    def inputs(self) -> int:
        """``m``, the number of inputs."""
        return int(self.b.shape[1])

    @property
    def outputs(self) -> int:
        """``p``, the number of outputs."""
        return int(self.c.shape[0])

    @property
    def order(self) -> int:
        """``n``, the number of states."""
        return int(self.a.shape[0])

    @property
    def poles(self) -> np.ndarray:
        """The eigenvalues of ``a``."""
        return np.linalg.eigvals(self.a)

    def freqresp(self, f) -> np.ndarray:
        """``G(z) = c (z I - a)^-1 b + d`` at ``z = exp(j 2 pi f dt)``.

        Parameters
        ----------
        f : array_like
            Frequencies, Hz.

        Returns
        -------
        numpy.ndarray
            ``(len(f), p, m)``, complex.
        """
        z = np.exp(2j * np.pi * np.atleast_1d(np.asarray(f, float)) * self.dt)
        return frequency_response(self.a, self.b, self.c, self.d, z)

    def simulate(self, u) -> np.ndarray:
        """The output for the input ``u`` from rest (``x[0] = 0``), stepped in
        the core (:meth:`to_model`).

        Parameters
        ----------
        u : array_like
            ``(n, m)`` (or ``(n,)`` with one input).

        Returns
        -------
        numpy.ndarray
            ``(n, p)``.

        Raises
        ------
        ParameterError
            ``u`` not finite or of the wrong number of inputs.
        """
        m = self.inputs
        u = as_columns("u", np.asarray(u, float), m, f"an array (n, {m}) of inputs")
        if not np.isfinite(u).all():
            raise ParameterError("u: expected finite inputs")
        return self.to_model().simulate(u)

    def to_model(self):
        """The core's :class:`~hystcomp.models.StateSpace` of these matrices (it
        steps, saves and loads as a model file, and runs in C).

        Returns
        -------
        hystcomp.models.StateSpace
            The same system.
        """
        return StateSpace(self.a, self.b, self.c, self.d, self.dt)

    def __repr__(self) -> str:
        return (
            f"MimoStateSpace(order={self.order}, inputs={self.inputs}, "
            f"outputs={self.outputs}, dt={self.dt:g})"
        )


def frequency_response(a, b, c, d, z) -> np.ndarray:
    """``c (z_k I - a)^-1 b + d`` at each ``z_k``, ``(len(z), p, m)``."""
    n = a.shape[0]
    X = np.linalg.solve(z[:, None, None] * np.eye(n) - a, np.broadcast_to(b, (z.size, *b.shape)))
    return c @ X + d


def frf_weights(G: np.ndarray, variance: np.ndarray) -> np.ndarray:
    """``1 / sigma`` of each FRF element; without a usable variance, one over each
    output's rms response (a relative fit). Variances below a thousandth of the
    median are raised to it, so that no line dominates."""
    v = np.asarray(variance, float)
    if not np.isfinite(v).all() or not (v > 0).any():
        scale = np.sqrt(np.mean(np.abs(G) ** 2, axis=(0, 2), keepdims=True))
        return np.broadcast_to(1.0 / np.maximum(scale, 1e-300), G.shape).copy()
    floor = 1e-3 * float(np.median(v[v > 0]))
    return 1.0 / np.sqrt(np.maximum(v, floor))


def mckelvey(z, G, n: int, weights=None, q: int | None = None):
    """McKelvey's subspace estimate ``(a, b, c, d)`` of order ``n`` from the FRF
    ``G`` ``(M, p, m)`` at ``z`` (module docstring)."""
    M, p, m = G.shape
    q = n + 1 if q is None else q
    if 2 * M * m < q * (m + p) or q * p <= n:
        raise ParameterError(
            f"order: {n} states need more lines than the {M} excited ones "
            f"(at least {q * (m + p) // (2 * m) + 1})"
        )
    sy = 1.0 / np.sqrt(np.mean(np.abs(G) ** 2, axis=(0, 2)))  # per output
    su = 1.0 / np.sqrt(np.mean(np.abs(G * sy[:, None]) ** 2, axis=(0, 1)))  # per input
    Gs = G * sy[:, None] * su[None, :]
    powers = z[None, :] ** np.arange(q)[:, None]  # (q, M)
    Gq = np.einsum("rk,kij->rikj", powers, Gs).reshape(q * p, M * m)
    Wq = np.einsum("rk,ij->rikj", powers, np.eye(m)).reshape(q * m, M * m)
    H = np.vstack([np.hstack([Wq.real, Wq.imag]), np.hstack([Gq.real, Gq.imag])])
    L = np.linalg.qr(H.T, mode="r").T  # the LQ factor
    U = np.linalg.svd(L[q * m :, q * m :])[0][:, :n]
    c_s = U[:p]
    a = np.linalg.lstsq(U[:-p], U[p:], rcond=None)[0]
    a = stabilised(a)
    b_s, d_s = fit_bd(a, c_s, z, Gs, None if weights is None else weights / sy[:, None] / su)
    return a, b_s / su, c_s / sy[:, None], d_s / sy[:, None] / su


def stabilised(a: np.ndarray) -> np.ndarray:
    """``a`` with every pole outside the unit circle reflected inside (``1 /
    conj(pole)``, which keeps the response's magnitude shape), real."""
    lam, T = np.linalg.eig(a)
    out = np.abs(lam) >= 1.0
    if not out.any():
        return a
    lam = np.where(out, 1.0 / np.conj(lam), lam)
    return np.real(T @ np.diag(lam) @ np.linalg.inv(T))


def fit_bd(a, c, z, G, weights=None, feedthrough: bool = True):
    """``(b, d)`` minimising ``sum |w (G_k - d - c (z_k I - a)^-1 b)|^2``, one input
    column at a time (linear least squares, real and imaginary parts stacked)."""
    M, p, m = G.shape
    n = a.shape[0]
    P = c @ np.linalg.inv(z[:, None, None] * np.eye(n) - a)  # (M, p, n)
    reg = np.concatenate([P, np.broadcast_to(np.eye(p), (M, p, p))], axis=2)
    if not feedthrough:
        reg = reg[:, :, :n]
    b, d = np.zeros((n, m)), np.zeros((p, m))
    for j in range(m):
        w = np.ones((M, p)) if weights is None else weights[:, :, j]
        R = (reg * w[:, :, None]).reshape(M * p, -1)
        y = (G[:, :, j] * w).reshape(M * p)
        x = np.linalg.lstsq(np.vstack([R.real, R.imag]), np.concatenate([y.real, y.imag]))[0]
        b[:, j] = x[:n]
        if feedthrough:
            d[:, j] = x[n:]
    return b, d


def modal_form(a, b, c):
    """``(theta_a, blocks, b, c)``: ``a`` in real block-diagonal form (a pair ``(s,
    w)`` per complex pole pair, a value per real pole; ``blocks`` the size of
    each), and ``b``, ``c`` transformed alike, each block scaled so that its rows
    of ``b`` and its columns of ``c`` have equal norms."""
    lam, V = np.linalg.eig(a)
    order = np.argsort(np.abs(np.angle(lam)))
    cols, theta, blocks = [], [], []
    for i in order:
        li = lam[i]
        if abs(li.imag) <= 1e-12 * max(abs(li), 1e-300):
            cols.append(np.real(V[:, i])[:, None])
            theta.append(li.real)
            blocks.append(1)
        elif li.imag > 0:
            cols.append(np.column_stack([V[:, i].real, V[:, i].imag]))
            theta += [li.real, li.imag]
            blocks.append(2)
    T = np.hstack(cols)
    bm, cm = np.linalg.solve(T, b), c @ T
    at = 0
    for size in blocks:
        s = slice(at, at + size)
        nb, nc = np.linalg.norm(bm[s]), np.linalg.norm(cm[:, s])
        if nb > 0 and nc > 0:
            k = np.sqrt(nc / nb)
            bm[s] *= k
            cm[:, s] /= k
        at += size
    return np.array(theta), blocks, bm, cm


def modal_a(theta: np.ndarray, blocks) -> np.ndarray:
    """The block-diagonal ``a`` of :func:`modal_form`'s ``theta``."""
    n = int(sum(blocks))
    a = np.zeros((n, n))
    at = 0
    for size in blocks:
        if size == 1:
            a[at, at] = theta[at]
        else:
            s, w = theta[at], theta[at + 1]
            a[at : at + 2, at : at + 2] = [[s, w], [-w, s]]
        at += size
    return a


def _a_directions(blocks) -> list[tuple]:
    """Per entry of ``theta``, the ``(row, col, sign)`` entries of ``da/dtheta``."""
    out, at = [], 0
    for size in blocks:
        if size == 1:
            out.append(((at, at, 1.0),))
        else:
            out.append(((at, at, 1.0), (at + 1, at + 1, 1.0)))
            out.append(((at, at + 1, 1.0), (at + 1, at, -1.0)))
        at += size
    return out


def refine(a, b, c, d, z, G, weights, feedthrough: bool = True, **options):
    """The weighted nonlinear least-squares refinement (module docstring), started
    from ``(a, b, c, d)``; returns ``(a, b, c, d, result)``."""
    M, p, m = G.shape
    theta_a, blocks, b, c = modal_form(a, b, c)
    n = theta_a.size
    dirs = _a_directions(blocks)
    sizes = (n, n * m, p * n, p * m if feedthrough else 0)
    cuts = np.cumsum(sizes)[:-1]

    def unpack(x):
        ta, bb, cc, dd = np.split(x, cuts)
        dd = dd.reshape(p, m) if feedthrough else np.zeros((p, m))
        return modal_a(ta, blocks), bb.reshape(n, m), cc.reshape(p, n), dd

    def parts(x):
        A, B, C, D = unpack(x)
        X = np.linalg.inv(z[:, None, None] * np.eye(n) - A)
        return X, B, C, D

    def stack(e):  # (M, p, m, k) complex -> (2 M p m, k) real, weighted
        e = (e * weights[..., None]).reshape(M * p * m, -1)
        return np.concatenate([e.real, e.imag])

    def fun(x):
        X, B, C, D = parts(x)
        return stack((C @ X @ B + D - G)[..., None])[:, 0]

    def jac(x):
        X, B, C, D = parts(x)
        P, Q = C @ X, X @ B  # (M, p, n), (M, n, m)
        J = [sum(s * P[:, :, r, None] * Q[:, None, k, :] for r, k, s in e) for e in dirs]
        J = np.stack(J, axis=-1)  # (M, p, m, n)
        Jb = np.einsum("kia,jl->kijal", P, np.eye(m)).reshape(M, p, m, n * m)
        Jc = np.einsum("il,kaj->kijla", np.eye(p), Q).reshape(M, p, m, p * n)
        cols = [J, Jb, Jc]
        if feedthrough:
            cols.append(np.einsum("il,jk->ijlk", np.eye(p), np.eye(m)).reshape(1, p, m, -1))
            cols[-1] = np.broadcast_to(cols[-1], (M, p, m, p * m))
        return stack(np.concatenate(cols, axis=-1).astype(complex))

    x0 = np.concatenate([theta_a, b.ravel(), c.ravel(), d.ravel() if feedthrough else []])
    # Levenberg-Marquardt (MINPACK): its QR of the Jacobian is the cheapest exact
    # step for these tall problems (tens of thousands of residuals, ~150 unknowns)
    opts = {"method": "lm", "x_scale": "jac", "max_nfev": 200}
    opts.update(options)
    result = least_squares(fun, x0, jac=jac, **opts)
    A, B, C, D = unpack(result.x)
    return A, B, C, D, result


def fit_state_space(frf, n: int, *, feedthrough: bool = True, refine_fit: bool = True, **options):
    """``(MimoStateSpace, info)`` of order ``n`` fitted to ``frf`` (a
    :class:`~hystcomp.identify._mimo_frf.MimoFRF`): McKelvey's estimate, then the
    weighted refinement; an unstable result has its poles reflected inside and
    ``b``, ``d`` refitted."""
    z, G = frf.z, frf.G
    w = frf_weights(G, frf.weight_variance)
    a, b, c, d = mckelvey(z, G, n, weights=w)
    if not feedthrough:
        b, d = fit_bd(a, c, z, G, w, feedthrough=False)
    info = {"subspace_cost": _cost(a, b, c, d, z, G, w), "nfev": 0}
    if refine_fit:
        a, b, c, d, result = refine(a, b, c, d, z, G, w, feedthrough, **options)
        info["nfev"] = int(result.nfev)
        if (np.abs(np.linalg.eigvals(a)) >= 1.0).any():
            a = stabilised(a)
            b, d = fit_bd(a, c, z, G, w, feedthrough)
            info["reflected"] = True
    info["cost"] = _cost(a, b, c, d, z, G, w)
    return MimoStateSpace(a, b, c, d, frf.dt), info


def _cost(a, b, c, d, z, G, w) -> float:
    """The rms of the weighted FRF error (1 when the fit is at the noise)."""
    e = (frequency_response(a, b, c, d, z) - G) * w
    return float(np.sqrt(np.mean(np.abs(e) ** 2)))
