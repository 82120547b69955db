"""Stability of the plug-in repetitive controller, Shan & Leang Theorem 1 and the
small-gain condition of its proof (eq. (5)), on a dense frequency grid.

With ``T = Gc G / (1 + Gc G)`` (the loop without RC) and ``c(w) = e^{j m2 w Ts}
T(e^{j w Ts})``, eq. (5) reads ``|Q| |1 - k c| < 1``; it is quadratic in ``k``:

``k^2 |c|^2 - 2 k Re c + 1 - 1/|Q|^2 < 0``,

so at each frequency the admissible gains are an interval around 0 whose upper
end is ``k_hi(w) = (Re c + sqrt(Re(c)^2 + |c|^2 (1/|Q|^2 - 1))) / |c|^2``, and
``k_rc_max = min_w k_hi(w)``. Theorem 1 sets ``|Q| = 1``: ``k_hi = 2 Re c/|c|^2
= 2 cos(theta_T + theta_2) / A`` (eq. (2)), negative wherever the phase
condition (3) fails.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np

from .._errors import ParameterError
from .._validate import as_int, same_dt
from ..models import Cascade, DiscreteTF
from ._controllers import PID, RepetitiveControl


@dataclass(frozen=True)
class RcStability:
    """The verdict of :func:`rc_stability` (fields as docs/feedback.md names them).

    Attributes
    ----------
    k_rc_max : float
        The largest gain for which eq. (5) holds with ``|Q|`` kept (``inf`` when
        no frequency binds).
    k_rc_max_theorem1 : float
        Eq. (2), ``|Q|`` taken as 1 (negative where the phase condition fails).
    phase_ok : bool
        Condition (3) on the whole grid.
    binding_frequency : float
        Where ``k_rc_max`` binds, in Hz.
    stable_without_rc : bool
        Assumption 2, every root of ``1 + Gc G`` strictly inside the unit circle.
    ok : bool
        ``0 < k_rc < k_rc_max`` and ``stable_without_rc``.
    k_rc : float
        The configured gain.
    small_gain : float
        ``max_w |Q| |1 - k_rc c|``, < 1 iff eq. (5) holds at ``k_rc``.
    spectral_radius : float
        Largest ``|root|`` of ``1 + Gc G``.
    frequency_hz : numpy.ndarray
        The frequency grid, in Hz.
    k_max_per_frequency : numpy.ndarray
        ``k_hi(w)`` on that grid (``k_rc_max`` is its minimum).
    """

    k_rc_max: float
    k_rc_max_theorem1: float
    phase_ok: bool
    binding_frequency: float
    stable_without_rc: bool
    ok: bool
    k_rc: float
    small_gain: float
    spectral_radius: float
    frequency_hz: np.ndarray = field(repr=False, compare=False)
    k_max_per_frequency: np.ndarray = field(repr=False, compare=False)

    def __str__(self) -> str:
        verdict = "ok" if self.ok else "NOT ok"
        return (
            f"RC stability {verdict}: k_rc = {self.k_rc:g}, k_rc_max = {self.k_rc_max:.4g} "
            f"(eq. 5, binds at {self.binding_frequency:.4g} Hz), Theorem 1 bound "
            f"{self.k_rc_max_theorem1:.4g}, phase condition (3) "
            f"{'holds' if self.phase_ok else 'fails'}, loop without RC "
            f"{'stable' if self.stable_without_rc else 'UNSTABLE'} "
            f"(spectral radius {self.spectral_radius:.6f})"
        )


def _linear_part(plant) -> DiscreteTF:
    if isinstance(plant, Cascade):
        return plant.G
    return DiscreteTF.convert(plant, "plant")


def closed_loop_polynomial(G: DiscreteTF, pid) -> np.ndarray:
    """The characteristic polynomial of the PID loop: ``Ac Ag + Bc Bg``, the
    numerator of ``1 + Gc G`` with ``Gc = Bc/Ac`` and ``G = Bg/Ag``.

    Parameters
    ----------
    G : DiscreteTF
        The plant's linear dynamics.
    pid : PID
        The feedback controller ``Gc``.

    Returns
    -------
    numpy.ndarray
        Its coefficients, in powers of ``z^-1`` (the loop is stable when every
        root in ``z`` lies inside the unit circle).
    """
    gc = pid.tf()
    bc, ac = gc.num, gc.den
    p1 = np.convolve(ac, G.den)
    p2 = np.convolve(bc, G.num)
    out = np.zeros(max(p1.size, p2.size))
    out[: p1.size] += p1
    out[: p2.size] += p2
    return out


def small_gain_bounds(c: np.ndarray, qmag: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """At each frequency, the largest ``k_rc`` of Shan & Leang's small-gain
    condition, eq. (5) (``|Q|`` kept, module docstring), and of their Theorem 1,
    eq. (2) (``|Q| = 1``): the bounds :func:`rc_stability` takes the smallest
    of, and that a design computes on a measured frequency response too.

    Parameters
    ----------
    c : numpy.ndarray
        ``e^{j m2 w} T(e^{j w})`` at each frequency (complex), ``T`` the loop's
        complementary sensitivity without RC.
    qmag : numpy.ndarray
        ``|Q(e^{j w})|`` at the same frequencies, in (0, 1].

    Returns
    -------
    k_hi : numpy.ndarray
        The largest gain eq. (5) allows at each frequency (inf where ``c = 0``).
    k_theorem1 : numpy.ndarray
        The largest gain eq. (2) allows (negative where its phase condition fails).
    """
    re, c2 = c.real, np.abs(c) ** 2
    with np.errstate(divide="ignore", invalid="ignore"):
        rho2m1 = 1.0 / qmag**2 - 1.0  # >= 0 since |Q| <= 1
        s = np.sqrt(re**2 + c2 * np.maximum(rho2m1, 0.0))
        k_hi = np.where(re >= 0, (re + s) / c2, rho2m1 / (s - re))
        k_hi = np.where(c2 == 0, np.inf, k_hi)
        k_t1 = np.where(c2 == 0, np.inf, 2.0 * re / c2)
    return k_hi, k_t1


def _checked(plant, pid, rcs, name: str, expected: str, n) -> tuple[DiscreteTF, int]:
    """The linear part of ``plant`` and the grid size ``n``, the PID and each RC of
    ``rcs`` (the parameter ``name``) checked: their kinds and sample times."""
    G = _linear_part(plant)
    if not isinstance(pid, PID):
        raise ParameterError(f"pid: expected a hystcomp.PID, got {type(pid).__name__}")
    for rc in rcs:
        if not isinstance(rc, RepetitiveControl):
            raise ParameterError(f"{name}: expected {expected}, got {type(rc).__name__}")
    same_dt("pid", pid.dt, G.dt)
    for rc in rcs:
        if rc.dt is not None:
            same_dt(name, rc.dt, G.dt)
    return G, as_int("n", n, minimum=16, maximum=1 << 24)


def _on_grid(G: DiscreteTF, pid: PID, n: int):
    """The grid ``w`` (rad/sample, ``n`` points inside ``(0, pi)``), ``z`` and the
    loop without RC ``T = Gc G / (1 + Gc G)`` on it."""
    w = np.linspace(0.0, math.pi, n + 2)[1:-1]  # rad/sample, open interval
    z = np.exp(1j * w)
    gz = G(z)
    _, gcz = pid.freqresp(w / G.dt)
    gc_g = gcz * gz
    with np.errstate(divide="ignore", invalid="ignore"):
        T = gc_g / (1.0 + gc_g)
    return w, z, T


def _c_and_q(w, z, T, rc: RepetitiveControl):
    """``c = e^{j m2 w} T`` and ``|Q|`` on the grid of :func:`_on_grid`."""
    return np.exp(1j * rc.m2 * w) * T, np.abs(rc.Q(z))


def rc_gain_limits(plant, pid, rcs, n: int = 16384) -> list[float]:
    """The largest stable gain ``k_rc_max`` of each RC of ``rcs`` on one loop
    (:func:`rc_stability`'s, eq. (5) with ``|Q|`` kept), the loop's response
    computed once: for comparing the filters ``Q`` and leads of a search.

    Parameters
    ----------
    plant : DiscreteTF or Cascade or control.TransferFunction
        The linear model ``G``, as in :func:`rc_stability`.
    pid : PID
        The feedback controller, at the plant's sample time.
    rcs : list of RepetitiveControl
        The designs (their gains do not matter).
    n : int, optional
        Points of the frequency grid, 16 to 2^24.

    Returns
    -------
    list of float
        ``k_rc_max`` of each, in order.

    Raises
    ------
    ParameterError
        Parts of the wrong kind, or sample times that differ.
    """
    if not isinstance(rcs, (list, tuple)):
        raise ParameterError(
            f"rcs: expected a list of hystcomp.RepetitiveControl, got {type(rcs).__name__}"
        )
    G, n = _checked(plant, pid, rcs, "rcs", "a list of hystcomp.RepetitiveControl", n)
    w, z, T = _on_grid(G, pid, n)
    out = []
    for rc in rcs:
        k_hi, _ = small_gain_bounds(*_c_and_q(w, z, T, rc))
        out.append(float(k_hi.min()))
    return out


def rc_stability(plant, pid, rc, n: int = 16384) -> RcStability:
    """Check a plug-in RC design against Shan & Leang's stability conditions.

    ``plant`` is the linear model G (a :class:`DiscreteTF`, a discrete
    python-control system, or a :class:`Cascade`, whose ``G`` is used: the
    theorem is for the linear loop), ``pid`` a :class:`PID` and ``rc`` a
    :class:`RepetitiveControl`. The frequency grid has ``n`` points evenly
    spaced inside ``(0, pi/Ts)``.

    Parameters
    ----------
    plant : DiscreteTF or Cascade or control.TransferFunction
        The linear model ``G`` (or the cascade whose ``G`` is used).
    pid : PID
        The feedback controller, at the plant's sample time.
    rc : RepetitiveControl
        The design to check.
    n : int, optional
        Points of the frequency grid, 16 to 2^24.

    Returns
    -------
    RcStability
        The verdict and the margins.

    Raises
    ------
    ParameterError
        Parts of the wrong kind, or sample times that differ.
    """
    G, n = _checked(plant, pid, [rc], "rc", "a hystcomp.RepetitiveControl", n)
    dt = G.dt
    w, z, T = _on_grid(G, pid, n)
    c, qmag = _c_and_q(w, z, T, rc)
    re = c.real
    k_hi, k_t1 = small_gain_bounds(c, qmag)
    i = int(np.argmin(k_hi))
    k_max = float(k_hi[i])
    roots = np.roots(closed_loop_polynomial(G, pid))
    radius = float(np.abs(roots).max()) if roots.size else 0.0
    stable = bool(radius < 1.0)
    small_gain = float(np.max(qmag * np.abs(1.0 - rc.k_rc * c)))
    return RcStability(
        k_rc_max=k_max,
        k_rc_max_theorem1=float(np.min(k_t1)),
        phase_ok=bool(np.all(re > 0)),
        binding_frequency=float(w[i] / (2 * math.pi * dt)),
        stable_without_rc=stable,
        ok=bool(stable and 0 < rc.k_rc < k_max),
        k_rc=rc.k_rc,
        small_gain=small_gain,
        spectral_radius=radius,
        frequency_hz=w / (2 * math.pi * dt),
        k_max_per_frequency=k_hi,
    )
