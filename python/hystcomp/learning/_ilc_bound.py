"""Convergence bound and iteration count of the iterative control algorithm
(Leang & Devasia eqs. (6), (18), (31), (39)-(42))."""

from __future__ import annotations

import math
from dataclasses import dataclass

from .._errors import ParameterError
from .._validate import as_float, as_int


@dataclass(frozen=True)
class IlcBound:
    """What Leang & Devasia's analysis guarantees for one set of constants.

    The constants it was computed from are kept under the names of
    :func:`ilc_bound`'s arguments.

    Attributes
    ----------
    mu_min : float
        Smallest Preisach density, output units per input unit squared.
    mu_max : float
        Largest Preisach density, output units per input unit squared.
    eps : float
        Assumption 4's distance, input units.
    u_min : float
        Lower end of the input range, input units.
    u_max : float
        Upper end of the input range, input units.
    rho : float
        The learning gain, input units per output unit.
    delta : float
        The precision wanted on the input, input units.
    eta_1 : float
        Constant of the incrementally strictly increasing property, eq. (31):
        ``eta_1 = 2 mu_min eps`` (output units per input unit).
    eta_2 : float
        Its upper constant, eq. (31): ``eta_2 = 2 mu_max (u_max - u_min)``
        (output units per input unit).
    gamma : float
        Contraction factor of Theorem 2, eq. (18): ``1 - rho eta_1``.
    rho_max : float
        Largest admissible gain of eq. (6), ``1 / eta_2``; the range is
        ``(0, rho_max]``.
    rho_admissible : bool
        ``0 < rho <= rho_max``. Outside it the theorem gives no guarantee and
        ``K``, ``iterations``, ``K_star``, ``iterations_total`` are ``nan``.
    K : float
        ``ln(K1 delta) / ln(K2)`` of eq. (39) with ``K1 = 1 / (u_max - u_min)``
        and ``K2 = 1 - 2 rho mu_min eps`` (eq. (40), ``= gamma``): every trial
        ``k > K`` has ``||u_d - u_k||_inf < delta``. ``0`` when ``delta >=
        u_max - u_min`` (the bound holds from the start).
    iterations : float
        The smallest integer ``k > K``: trials (updates) needed per monotone
        section.
    sections : int
        ``N*``, the number of monotone sections (Proposition 2).
    K_star : float
        ``N* K``, eq. (42).
    iterations_total : float
        ``N* iterations``: each section needs ``iterations`` updates.
    """

    mu_min: float
    mu_max: float
    eps: float
    u_min: float
    u_max: float
    rho: float
    delta: float
    sections: int
    eta_1: float
    eta_2: float
    gamma: float
    rho_max: float
    rho_admissible: bool
    K: float
    iterations: float
    K_star: float
    iterations_total: float


def ilc_bound(
    mu_min: float | None = None,
    mu_max: float | None = None,
    eps: float | None = None,
    u_min: float | None = None,
    u_max: float | None = None,
    rho: float | None = None,
    delta: float | None = None,
    *,
    sections: int = 1,
    model=None,
) -> IlcBound:
    """Leang & Devasia's convergence constants and iteration count for the ICA, eq. (3).

    Units: input ``u`` in volts (command units), output ``v`` in, say, um
    (output units). ``ilc_bound.from_model(model, eps, rho, delta, sections=1)``
    is the same with the four constants of a Preisach ``model``.

    Parameters
    ----------
    mu_min, mu_max : float, optional
        Bounds of the Preisach density ``mu(alpha, beta)`` over the Preisach
        plane (Assumption 2), output units per input unit squared (required
        unless ``model`` supplies them).
    eps : float
        Assumption 4 — how far (in input units) the last link of the initial
        memory curve ``L_0`` lies from the last turn-around point, i.e.
        ``|u(t_0) - u_turn|`` for the input ``u_turn`` of the last reversal
        before ``t_0``. It bounds from below the area ``eps^2 / 2`` the first
        move sweeps and so the slope of the branch, eq. (32).
    u_min, u_max : float, optional
        The input range ``[u_min, u_max]`` of Assumption 2, input units (required
        unless ``model`` supplies them).
    rho : float
        The learning gain of eq. (3), input per output unit.
    delta : float
        The precision wanted on the *input*, eq. (38):
        ``||u_d - u_k||_inf < delta`` (input units), with the worst-case start
        ``||u_d - u_0||_inf <= u_max - u_min``.
    sections : int, optional
        ``N*``, the number of monotone sections of ``v_d``
        (``len(monotone_partition(v_d)) - 1``), for ``K*`` of eq. (42).
    model : Preisach, optional
        Supplies ``mu_min``, ``mu_max``, ``u_min`` and ``u_max`` (its
        ``mu_min``/``mu_max``/``u_min``/``u_max`` attributes) where those
        arguments are ``None``.

    Returns
    -------
    IlcBound
        The constants, the gain range and the iteration counts.

    Raises
    ------
    ParameterError
        Naming a missing or invalid constant.
    """
    if model is not None:
        mu_min = _attr(model, "mu_min") if mu_min is None else mu_min
        mu_max = _attr(model, "mu_max") if mu_max is None else mu_max
        u_min = _attr(model, "u_min") if u_min is None else u_min
        u_max = _attr(model, "u_max") if u_max is None else u_max
    vals = {}
    for name, x in (
        ("mu_min", mu_min),
        ("mu_max", mu_max),
        ("eps", eps),
        ("u_min", u_min),
        ("u_max", u_max),
        ("rho", rho),
        ("delta", delta),
    ):
        if x is None:
            raise ParameterError(f"{name}: required (give it, or a model that supplies it)")
        vals[name] = as_float(name, x)
    mu_min, mu_max = vals["mu_min"], vals["mu_max"]
    eps, u_min, u_max = vals["eps"], vals["u_min"], vals["u_max"]
    rho, delta = vals["rho"], vals["delta"]
    sections = as_int("sections", sections, minimum=1)
    _check_bound(mu_min, mu_max, eps, u_min, u_max, rho, delta)

    span = u_max - u_min
    eta_1 = 2.0 * mu_min * eps  # eq. (31)
    eta_2 = 2.0 * mu_max * span  # eq. (31)
    rho_max = 1.0 / eta_2  # eq. (6)
    gamma = 1.0 - rho * eta_1  # eq. (18)
    admissible = rho <= rho_max
    nan = math.nan
    if not admissible:
        K = it = K_star = total = nan
    else:
        K = _updates_bound(span, rho, mu_min, eps, delta)
        it = float(math.floor(K) + 1) if math.isfinite(K) else math.inf  # smallest k > K
        K_star = sections * K  # eq. (42)
        total = sections * it
    return IlcBound(
        mu_min=mu_min,
        mu_max=mu_max,
        eps=eps,
        u_min=u_min,
        u_max=u_max,
        rho=rho,
        delta=delta,
        sections=sections,
        eta_1=eta_1,
        eta_2=eta_2,
        gamma=gamma,
        rho_max=rho_max,
        rho_admissible=admissible,
        K=K,
        iterations=it,
        K_star=K_star,
        iterations_total=total,
    )


def _check_bound(mu_min, mu_max, eps, u_min, u_max, rho, delta) -> None:
    """The assumptions of Leang & Devasia's bound on the checked floats, each
    failure naming its parameter."""
    if mu_min <= 0:
        raise ParameterError(f"mu_min: expected a density bound > 0 (Assumption 2), got {mu_min}")
    if mu_max < mu_min:
        raise ParameterError(f"mu_max: expected mu_max >= mu_min = {mu_min}, got {mu_max}")
    if eps <= 0:
        raise ParameterError(f"eps: expected eps > 0 (Assumption 4), got {eps}")
    if u_max <= u_min:
        raise ParameterError(f"u_max: expected u_max > u_min = {u_min}, got {u_max}")
    if eps > u_max - u_min:
        raise ParameterError(f"eps: expected eps <= u_max - u_min = {u_max - u_min}, got {eps}")
    if rho <= 0:
        raise ParameterError(f"rho: expected a learning gain > 0, got {rho}")
    if delta <= 0:
        raise ParameterError(f"delta: expected an input precision > 0, got {delta}")


def _updates_bound(span, rho, mu_min, eps, delta) -> float:
    """``K`` of eq. (39), the updates after which the input is within ``delta`` of
    ``u_d`` (an admissible ``rho``; 0 when one update reaches it, inf when
    ``rho eta_1`` underflows)."""
    k1 = 1.0 / span  # eq. (40)
    step = 2.0 * rho * mu_min * eps  # K2 = 1 - step, eq. (40), equal to gamma
    if k1 * delta >= 1.0:
        return 0.0
    elif step >= 1.0:
        return 0.0  # gamma = 0: one update reaches u_d
    elif step == 0.0:
        return math.inf  # rho eta_1 underflows: no finite guarantee
    else:
        # eq. (39); log1p keeps ln(K2) accurate when rho eta_1 is tiny (a
        # Gaussian Preisach density has mu_min ~ 1e-12 in its corners)
        # ln(K1 delta) taken as ln(delta) - ln(span): K1 delta underflows
        # to 0 for a tiny delta, whose logarithm is still finite
        return (math.log(delta) - math.log(span)) / math.log1p(-step)


def _attr(model, name):
    try:
        return getattr(model, name)
    except AttributeError:
        raise ParameterError(
            f"model: expected a Preisach model with a {name!r} attribute, "
            f"got {type(model).__name__}"
        ) from None


def _from_model(model, eps, rho, delta, *, sections: int = 1) -> IlcBound:
    """``ilc_bound`` with ``mu_min``, ``mu_max``, ``u_min``, ``u_max`` from a
    Preisach ``model``."""
    return ilc_bound(eps=eps, rho=rho, delta=delta, sections=sections, model=model)


ilc_bound.from_model = _from_model  # type: ignore[attr-defined]
