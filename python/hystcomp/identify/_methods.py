"""The fit methods, in one table: what ``hystcomp fit --model`` offers, what
:func:`fit` runs and where each fit function lives (``hystcomp.identify`` builds
its lazy table and ``__all__`` from it, so a new family is one entry here). A
method is a fit function with fixed options, not a model kind (``pi`` and
``pi-free`` both give a ``PrandtlIshlinskii``).

This module imports nothing heavy, so the command line can list the methods
without loading scipy; :func:`fit` loads the fit function when it runs.
"""

from __future__ import annotations

import importlib
import inspect
from collections.abc import Mapping
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from .._errors import ParameterError
from .._validate import as_1d
from ._checks import check_explained, check_not_clipped


@dataclass(frozen=True)
class FitMethod:
    """One fit method.

    Parameters
    ----------
    name : str
        The method's name (``hystcomp fit --model NAME``).
    help : str
        One line saying what it fits.
    function : str
        The fit function's name in :mod:`hystcomp.identify`.
    module : str
        The private module of :mod:`hystcomp.identify` that defines it
        (``"_pi"``), loaded when the function is first used.
    fixed : dict
        Keyword arguments the method always passes (``form="free"``).
    options : tuple of str
        The options of :func:`fit` it takes (``n``, ``levels``, ``order``).
    needs_dt : bool
        True when the fit needs the sample time (linear dynamics).
    candidate : bool or None
        Whether :func:`~hystcomp.identify.fit_best` tries it as a hysteresis
        family (``None``: yes unless it needs the sample time).
    warm_starts : bool
        Whether the fit takes ``starts=[vector]`` (its optimiser's unknowns) to
        start from an earlier fit's solution (:func:`fit`'s ``warm``).
    suits : str or None
        The name of a function in :mod:`hystcomp.identify`, ``suits(u, y, dt)
        -> str or None``, that says why a recording does not suit the method
        (``None`` when it does), for methods that need something of the
        recording (the sample time, steps held long enough); ``None``: every
        recording suits it.
    """

    name: str
    help: str
    function: str
    module: str
    fixed: Mapping[str, Any] = field(default_factory=dict)
    options: tuple[str, ...] = ()
    needs_dt: bool = False
    candidate: bool | None = None
    suits: str | None = None
    warm_starts: bool = False

    @property
    def is_candidate(self) -> bool:
        """Whether :func:`~hystcomp.identify.fit_best` tries this method."""
        return (not self.needs_dt) if self.candidate is None else bool(self.candidate)


METHODS: dict[str, FitMethod] = {
    m.name: m
    for m in (
        FitMethod(
            "pi",
            "Shan & Leang's exponential P-I (fit_pi, form='exponential')",
            "fit_pi",
            "_pi",
            {"form": "exponential"},
            ("n",),
            warm_starts=True,
        ),
        FitMethod(
            "pi-free",
            "P-I with free weights (fit_pi, form='free')",
            "fit_pi",
            "_pi",
            {"form": "free"},
            ("n",),
        ),
        # a compensator (output -> input), not a forward model: fit_best does not try it
        FitMethod(
            "inverse-play",
            "Shan & Leang's inverse-play model (fit_inverse_play)",
            "fit_inverse_play",
            "_pi",
            {},
            ("n",),
            candidate=False,
        ),
        FitMethod(
            "preisach",
            "Preisach weight grid (fit_preisach)",
            "fit_preisach",
            "_preisach",
            {},
            ("levels",),
        ),
        FitMethod(
            "bouc-wen",
            "piezo Bouc-Wen model, invertible (fit_bouc_wen)",
            "fit_bouc_wen",
            "_differential",
            warm_starts=True,
        ),
        FitMethod(
            "duhem",
            "classical Duhem (Coleman-Hodgdon) model (fit_duhem)",
            "fit_duhem",
            "_differential",
            warm_starts=True,
        ),
        FitMethod(
            "modified-pi",
            "Kuhnen's modified P-I: P-I then dead zone (fit_modified_pi)",
            "fit_modified_pi",
            "_modified_pi",
            {},
            ("n",),
        ),
        FitMethod(
            "modified-pi-creep",
            "Kuhnen's modified P-I with linear creep from rest (fit_modified_pi_creep)",
            "fit_modified_pi_creep",
            "_modified_pi",
            {},
            ("n",),
            needs_dt=True,
            candidate=True,
        ),
        FitMethod(
            "creep",
            "P-I then linear creep, from a recording with holds (fit_creep)",
            "fit_creep",
            "_creep",
            {},
            ("n",),
            needs_dt=True,
        ),
        FitMethod(
            "rate-pi",
            "rate-dependent P-I: thresholds that grow with the input rate (fit_rate_pi)",
            "fit_rate_pi",
            "_rate_pi",
            {},
            ("n",),
            needs_dt=True,
            candidate=True,
        ),
        FitMethod(
            "dynamics",
            "linear dynamics G(z), ARX (fit_dynamics)",
            "fit_dynamics",
            "_dynamics",
            {},
            ("order",),
            needs_dt=True,
        ),
    )
}
"""Every fit method by name, in the order the command line lists them: one entry
a method."""


FIT_FUNCTIONS: dict[str, str] = {m.function: m.module for m in METHODS.values()}
"""Each fit function's name -> the private module that defines it."""


def _warm_options(m: FitMethod, function, warm) -> dict[str, Any]:
    """The options that start method ``m`` (its fit ``function``) from the
    earlier fit ``warm``: its delay, and its solution as the only start."""
    from ._common import Fit  # deferred: _common loads the models, which the CLI listing need not

    if not isinstance(warm, Fit):
        raise ParameterError(f"warm: expected an earlier Fit, got {type(warm).__name__}")
    out: dict[str, Any] = {}
    if "delay" in inspect.signature(function).parameters:
        out["delay"] = warm.delay
    solution = warm.info.get("solution")
    if m.warm_starts and solution is not None:
        out["starts"] = [np.asarray(solution, float)]
    return out


def fit(
    method: str,
    u,
    y,
    dt: float | None = None,
    *,
    validation=None,
    train=None,
    check=True,
    warm=None,
    **options,
):
    """Run the fit method named ``method`` on a recording.

    Parameters
    ----------
    method : str
        A name in :data:`METHODS` (``"pi"``, ``"pi-free"``, ``"inverse-play"``,
        ``"preisach"``, ``"modified-pi"``, ``"modified-pi-creep"``, ``"creep"``,
        ``"dynamics"``).
    u, y : array_like
        The recorded input (command units) and output (output units), 1-D.
    dt : float, optional
        The sample time in seconds (needed by ``"dynamics"`` and ``"creep"``).
    validation : float or tuple, optional
        A held-out fraction of the record, or a separate validation record
        ``(u, y)``.
    train : array_like of bool, slice or list of slice, optional
        The samples the fit's cost uses (a mask, one flag per sample, or
        slices); the model is still simulated over the whole record, so its
        memory is warmed up by the held-out samples, which are the validation.
    warm : Fit, optional
        An earlier fit of the same method on (nearly) the same data, such as the
        whole record's before a cross-validation fold: its delay is kept, and a
        nonlinear fit starts from its solution alone instead of searching.
    check : bool, optional
        Refuse a recording that cannot identify the stage (a clipped sensor, a
        fit that explains less than half of the output's variance on its
        training samples) with a :class:`~hystcomp.RecordingError`; ``False``
        fits it anyway.
    **options
        ``n`` (plays), ``levels`` (Preisach grid) or ``order`` (dynamics), as
        the method takes them; the others are ignored.

    Returns
    -------
    Fit
        The fit, with ``.model`` and its errors in percent of output range.

    Raises
    ------
    ParameterError
        An unknown method, or ``dt`` missing where it is needed.
    RecordingError
        With ``check``: the recording cannot identify the stage (the message
        says why).
    """
    m = METHODS.get(method) if isinstance(method, str) else None
    if m is None:
        raise ParameterError(f"method: expected one of {', '.join(METHODS)}, got {method!r}")
    identify = importlib.import_module("hystcomp.identify")
    function = getattr(identify, m.function)
    kwargs = {**m.fixed, **{k: v for k, v in options.items() if k in m.options}}
    if not isinstance(check, bool):
        raise ParameterError(f"check: expected True or False, got {check!r}")
    if m.needs_dt and dt is None:
        raise ParameterError(f"dt: the {method} fit needs the sample time (seconds)")
    if warm is not None:
        kwargs.update(_warm_options(m, function, warm))
    if check:
        check_not_clipped(as_1d("y", y))
    args = (u, y, dt) if m.needs_dt else (u, y)
    result = function(*args, validation=validation, train=train, **kwargs)
    if check:
        check_explained(result)
    return result


MIMO_MODELS = ("linear", "hammerstein", "lfr")
"""The model forms :func:`~hystcomp.identify.fit_mimo` fits (its ``model``): the
linear part alone, a Prandtl-Ishlinskii operator at each input before it, or
those plus a stiffness inside its loop."""
