"""The default stage of Leang & Devasia's iterative-control study: a Preisach stage.

Every number is in ITERATIVE_STAGE below with where it comes from; docs/iterative.md
repeats them in a table.
"""

from __future__ import annotations

from typing import Any

from .._errors import ParameterError
from ..models import Preisach
from ._hysteretic import HystereticStage
from ._initialization import decaying_sinusoid

ITERATIVE_STAGE: dict[str, Any] = {
    # Leang & Devasia section VI: inputs within max{|u_max|, |u_min|} = 5.0 V
    "input_range": (-5.0, 5.0),
    # the benchmark size: L = 100 grid levels (d = 0.1 V)
    "levels": 100,
    # "cell" density: continuous output, as Leang & Devasia's analysis assumes
    "density": "cell",
    # output swing between the saturations at -5 V and +5 V, um. "About 50 um":
    # the paper's 0.5 Hz sinusoid spans 50 um (+-25 um about v(t_0) = 0), which
    # must lie inside what +-5 V reaches from the initial state (+-27.5 um here,
    # 10 % margin; the learned input then peaks at +-4.57 V)
    "output_range": 55.0,
    # width of the major loop, percent of output_range, chosen (by root finding,
    # see docs/iterative.md) so that the curve of the 50 um sinusoid against its
    # exact input, Leang & Devasia Fig. 8(b), is 12.26 % of 50 um wide, as the paper
    # measured
    "hysteresis_percent": 11.15,
    # sensor noise, um rms: 0.08 % of 25 um, the e_rms the paper reaches "at
    # the noise level of the sensor"
    "noise_rms": 0.02,
    # sample time, s: 10,000 samples per 2 s (one period of the 0.5 Hz sinusoid);
    # the paper does not give its rate and the stage is rate-independent, so dt
    # only labels the time axis
    "dt": 2e-4,
    # the initialisation of section VI: a sinusoid decaying from 5.0 V to 0
    # (full amplitude for one cycle, then linearly to zero over 19 more)
    "init_cycles": 20,
    "init_samples_per_cycle": 64,
}


def iterative_stage(seed: int = 0, noise_rms: float | None = None, **overrides) -> HystereticStage:
    """The Preisach stage of Leang & Devasia's experiment (section VI).

    A Gaussian-density Preisach model (:meth:`hystcomp.Preisach.gaussian`) on
    ``L = 100`` levels over ``[-5, 5]`` V with a 55 um output swing and an 11.15 %
    major loop (the 50 um sinusoid's loop is then 12.26 % wide, as the paper
    measured), no linear dynamics (the paper works at 0.5 Hz and below), white
    sensor noise of 0.02 um rms (0.08 % of 25 um) drawn from ``seed``, and the
    decaying sinusoid from 5 V before every trial, after which ``u(t_0) = 0``
    and ``v(t_0) = 0``. :data:`ITERATIVE_STAGE` lists the numbers and their
    sources; ``overrides`` replace any of them (e.g. ``levels=50``), and
    ``noise_rms=0`` gives the noise-free stage.

    Parameters
    ----------
    seed : int, optional
        Seed of the sensor noise.
    noise_rms : float, optional
        Sensor noise, um rms (``None``: 0.02).
    **overrides
        Keys of :data:`ITERATIVE_STAGE` and their new values.

    Returns
    -------
    HystereticStage
        The stage, with a :class:`~hystcomp.Preisach` hysteresis.

    Raises
    ------
    ParameterError
        An unknown setting, or a value the model or the stage refuses.
    """
    cfg = dict(ITERATIVE_STAGE)
    unknown = set(overrides) - set(cfg)
    if unknown:
        raise ParameterError(
            f"overrides: unknown setting(s) {sorted(unknown)}; known: {sorted(cfg)}"
        )
    cfg.update(overrides)
    if noise_rms is not None:
        cfg["noise_rms"] = noise_rms
    lo, hi = cfg["input_range"]
    H = Preisach.gaussian(
        cfg["levels"],
        lo,
        hi,
        cfg["output_range"],
        cfg["hysteresis_percent"],
        density=cfg["density"],
    )
    init = decaying_sinusoid(
        max(abs(lo), abs(hi)),
        cycles=cfg["init_cycles"],
        samples_per_cycle=cfg["init_samples_per_cycle"],
        center=0.0 if lo < 0 < hi else (lo + hi) / 2,
    )
    return HystereticStage(
        H,
        dt=cfg["dt"],
        noise_rms=cfg["noise_rms"],
        seed=seed,
        input_range=(lo, hi),
        initialization=init,
    )
