"""A series of blocks: operators of any kind and linear systems, stepped in turn
in the Rust core (crates/hystcomp/src/series.rs). Equations: docs/models.md,
"Series".
"""

from __future__ import annotations

import json
from typing import Any

import numpy as np

from .. import _core
from .._errors import NoInverseError, ParameterError
from .._validate import as_float, same_dt
from ..io import SCHEMA, Model, register
from ._dead_zone import DeadZone
from ._linear import DiscreteTF
from ._operators import Operator, PrandtlIshlinskii, RateIndependentOperator


def linear_inverse(G: DiscreteTF, name: str = "blocks") -> DiscreteTF:
    """``den / num`` of ``G``, refused unless causal and stable (the core checks
    the same before it inverts a series, for the C ABI)."""
    if G.num[0] == 0.0:
        raise NoInverseError(
            f"{name}: a linear block with num[0] = 0 (a delay, strictly proper) has no "
            "causal inverse"
        )
    zeros = G.zeros()
    if zeros.size and np.abs(zeros).max() >= 1.0:
        worst = zeros[np.argmax(np.abs(zeros))]
        raise NoInverseError(
            f"{name}: a linear block's inverse is unstable: it has a zero at "
            f"z = {worst:.4g} (|z| >= 1)"
        )
    return DiscreteTF(G.den, G.num, G.dt)


@register
class Series(RateIndependentOperator):
    """A series of blocks, ``y = B_n[... B_2[B_1[u]]]``: hysteresis operators,
    :class:`~hystcomp.DeadZone`, :class:`~hystcomp.Creep`, other series and
    linear systems, the first block first.

    Kuhnen's modified Prandtl-Ishlinskii model is ``Series(H, S)``: a P-I
    operator ``H`` followed by a dead-zone operator ``S``; ``Series(H, creep)``
    adds creep after the hysteresis. :meth:`inverse` is the reversed series of
    the blocks' inverses, so ``Series(H, S).inverse()`` is ``S^-1`` then
    ``H^-1``, exact. A series with a linear block (or creep) is not
    rate-independent (``rate_independent`` is then false and it has no
    describing function). :class:`Cascade` is a series of an operator and the
    stage's dynamics.

    Parameters
    ----------
    *blocks : Operator or DiscreteTF or control.TransferFunction
        The blocks, first to last (1 to 64); linear systems discrete, at one
        sample time.

    Raises
    ------
    ParameterError
        No block, a block that is neither an operator nor a discrete linear
        system, or linear blocks at different sample times.

    Attributes
    ----------
    blocks : tuple
        The blocks (linear ones as :class:`DiscreteTF`).
    """

    kind = "Series"

    def __init__(self, *blocks):
        self.blocks = self._convert(blocks)
        self._check_dt()
        self._core = self._build_core()

    @staticmethod
    def _convert(blocks) -> tuple:
        if not blocks:
            raise ParameterError("blocks: expected at least one block")
        out = []
        for i, b in enumerate(blocks):
            if isinstance(b, Operator):
                out.append(b)
            else:
                try:
                    out.append(DiscreteTF.convert(b, f"blocks[{i}]"))
                except ParameterError:
                    raise ParameterError(
                        f"blocks[{i}]: expected a hystcomp operator or a discrete linear "
                        f"system, got {type(b).__name__}"
                    ) from None
        return tuple(out)

    def _check_dt(self) -> None:
        dts = [(i, b.dt) for i, b in enumerate(self.blocks) if getattr(b, "dt", None)]
        for i, dt in dts[1:]:
            same_dt(f"blocks[{i}]", dt, dts[0][1], f"blocks[{dts[0][0]}]")

    @property
    def dt(self) -> float | None:
        """The sample time of the linear blocks, seconds (``None`` without any)."""
        for b in self.blocks:
            if getattr(b, "dt", None):
                return b.dt
        return None

    @property
    def rate_independent(self) -> bool:
        """Whether every block is rate-independent (no linear block, no creep)."""
        return all(getattr(b, "rate_independent", False) for b in self.blocks)

    @property
    def exact_inverse(self) -> bool:
        """Whether every block's inverse is exact."""
        return all(getattr(b, "exact_inverse", True) for b in self.blocks)

    def params(self) -> dict[str, Any]:
        return {"blocks": list(self.blocks)}

    @classmethod
    def _from_params(cls, params: dict[str, Any]):
        return cls(*[Model.from_dict(b) for b in params["blocks"]])

    def _build_core(self):
        """The core series of the blocks (a :class:`Cascade` builds the same)."""
        d = {
            "schema": SCHEMA,
            "kind": "Series",
            "params": {"blocks": [b.to_dict() for b in self.blocks]},
        }
        return _core.Operator.from_model(json.dumps(d, allow_nan=False).encode())

    def _range_error(self, *args):
        return self.blocks[0]._range_error(*args)

    def inverse(self) -> Series:
        """The reversed series of the blocks' inverses.

        Returns
        -------
        Series
            ``B_1^-1 ... B_n^-1`` in that order of application reversed: the
            last block's inverse first. A linear block ``num / den`` becomes
            ``den / num``.

        Raises
        ------
        NoInverseError
            A block without an inverse (the message names it): an operator's own
            reason, or a linear block whose inverse is not causal (``num[0] =
            0``) or not stable (a zero on or outside the unit circle).
        """
        out = []
        n = len(self.blocks)
        for i, b in zip(range(n - 1, -1, -1), reversed(self.blocks), strict=True):
            name = f"blocks[{i}]"
            if isinstance(b, DiscreteTF):
                out.append(linear_inverse(b, name))
                continue
            try:
                out.append(b.inverse())
            except NoInverseError as exc:
                raise NoInverseError(f"{name} ({type(b).__name__}): {exc}") from None
        return Series(*out)

    @classmethod
    def _corpus_examples(cls) -> dict[str, Series]:
        H = PrandtlIshlinskii([0.25, 0.5, 1.0], [0.4, 0.3, 0.2], k=0.6)
        S = DeadZone([-0.5, 0.0, 1.0], [0.2, 1.0, 0.3])
        model = cls(H, S)
        G = DiscreteTF([0.5, -0.3], [1.0, -0.6], 0.001)
        return {"series": model, "series_inverse": model.inverse(), "series_linear": cls(H, G)}


@register
class Cascade(Series):
    """The cascade model of Shan & Leang Fig. 2(a): a rate-independent hysteresis
    operator ``H`` followed by linear dynamics ``G``: ``y = G[H[u]]``, the
    :class:`Series` ``(H, G)``. Its model files keep the kind ``"Cascade"``
    with params ``H`` and ``G``.

    Parameters
    ----------
    H : RateIndependentOperator
        The hysteresis, from command units to the input units of ``G``.
    G : DiscreteTF or control.TransferFunction or control.StateSpace
        The linear dynamics (discrete), to output units.

    Raises
    ------
    ParameterError
        ``H`` is not a rate-independent hystcomp operator, or ``G`` not a
        discrete linear system.

    Attributes
    ----------
    H : RateIndependentOperator
        The hysteresis operator.
    G : DiscreteTF
        The linear dynamics.
    """

    kind = "Cascade"
    _PARAMS = {"H": True, "G": True}

    def __init__(self, H, G):
        if not isinstance(H, Operator) or not H.rate_independent:
            raise ParameterError(
                f"H: expected a rate-independent hystcomp hysteresis operator, got "
                f"{type(H).__name__} (hysteresis then creep then G is Series(H, creep, G))"
            )
        self.H = H
        self.G = DiscreteTF.convert(G, "G")
        self.blocks = (self.H, self.G)

    @property
    def _core(self):
        """The core series ``(H, G)``, built on first use (a cascade is often only
        simulated block by block, or split by the loop)."""
        core = self.__dict__.get("_core_cache")
        if core is None:
            core = self.__dict__["_core_cache"] = self._build_core()
        return core

    @property
    def dt(self) -> float:
        """The sample time of ``G``, in seconds."""
        return self.G.dt

    def params(self) -> dict[str, Any]:
        return {"H": self.H, "G": self.G}

    @classmethod
    def _from_params(cls, params: dict[str, Any]):
        return cls(Model.from_dict(params["H"]), Model.from_dict(params["G"]))

    def simulate(self, u) -> np.ndarray:
        """``G[H[u]]`` from rest and the operator's initial state.

        Parameters
        ----------
        u : array_like
            The command (1-D), command units.

        Returns
        -------
        numpy.ndarray
            One output per command sample, output units.
        """
        return self.G.simulate(self.H.simulate(u))


def _rest(name: str, value, default: float = 0.0) -> float:
    return default if value is None else as_float(name, value)


def _shifted(model: Operator, d: float, output: bool) -> Operator:
    """``model`` with its output (``output``) or input shifted by ``d``: the
    offset of the :class:`Affine` at that end moved, else an ``Affine(1, +-d)``
    added there (the core's ``series::shift_output`` and ``shift_input``, which
    the C ABI runs, do the same)."""
    from ._affine import Affine  # deferred: _affine imports the operator base too

    blocks = list(model.blocks) if isinstance(model, Series) else [model]
    at = -1 if output else 0
    end = blocks[at]
    if isinstance(end, Affine):
        offset = end.offset + d if output else end.offset - end.gain * d
        blocks[at] = Affine(end.gain, offset)
        if isinstance(model, Affine):
            return blocks[0]
    elif output:
        blocks.append(Affine(1.0, d))
    else:
        blocks.insert(0, Affine(1.0, -d))
    return Series(*blocks)


def rezero(model: Operator, y_rest, u_rest=None) -> Operator:
    """A model re-zeroed at start-up: its output shifted so that it predicts the
    measured rest position.

    The shift is ``y_rest`` minus the output the model settles at when held at
    the rest command ``u_rest`` from its initial state (the first sample of a
    rate-independent model, the steady state of one with linear blocks). It
    goes into the offset of the model's last block when that is an
    :class:`~hystcomp.Affine` (where a fit's output gain and offset live:
    :attr:`Fit.deployable <hystcomp.identify.Fit.deployable>` is
    ``Series(model, Affine(gain, offset))``); a model without one gets an
    ``Affine(1, shift)`` appended, so the result is always a plain model file
    that C runs too. The computation is the core's (C: the same functions).

    Parameters
    ----------
    model : Operator
        The forward model (command to position).
    y_rest : float
        The position measured at rest, output units.
    u_rest : float, optional
        The command at rest (0 when None: the stage just powered).

    Returns
    -------
    Operator
        The re-zeroed model (a :class:`Series`, or an :class:`~hystcomp.Affine`
        when the model is one).

    Raises
    ------
    ParameterError
        ``y_rest`` or ``u_rest`` not a finite number (named), a rest command
        outside the model's input range, or a model that does not settle.
    """
    if not isinstance(model, Operator):
        raise ParameterError(f"model: expected a hystcomp operator, got {type(model).__name__}")
    d = model._core.rest_offset(as_float("y_rest", y_rest), _rest("u_rest", u_rest), False)
    return _shifted(model, d, output=True)


def rezero_compensator(compensator: Operator, y_rest, u_rest=None) -> Operator:
    """A compensator (the inverse of a model) re-zeroed at start-up: its input
    shifted so that it maps a wanted position measured from the sensor's new
    zero to the command that reaches it.

    The shift is the one :func:`rezero` gives the model the compensator inverts
    (its inverse): ``y_rest`` minus that model's rest output under ``u_rest``.
    It moves the offset of the compensator's first block when that is an
    :class:`~hystcomp.Affine` (the inverse of ``Series(model, Affine(gain,
    offset))`` starts with ``Affine(1 / gain, -offset / gain)``), else an
    ``Affine(1, -shift)`` is put first. So ``rezero_compensator(M.inverse(),
    ...)`` inverts ``rezero(M, ...)``.

    Parameters
    ----------
    compensator : Operator
        The compensator (position to command), with an inverse.
    y_rest : float
        The position measured at rest, output units.
    u_rest : float, optional
        The command at rest (0 when None).

    Returns
    -------
    Operator
        The re-zeroed compensator.

    Raises
    ------
    ParameterError
        As :func:`rezero`.
    NoInverseError
        The compensator has no inverse (no model to predict the rest position).
    """
    if not isinstance(compensator, Operator):
        raise ParameterError(
            f"compensator: expected a hystcomp operator, got {type(compensator).__name__}"
        )
    y, u = as_float("y_rest", y_rest), _rest("u_rest", u_rest)
    d = compensator._core.rest_offset(y, u, True)
    return _shifted(compensator, d, output=False)
