"""The controller structures of Shan & Leang's Table I, by their labels."""

from __future__ import annotations

from typing import NamedTuple

from .._errors import ParameterError

CONTROLLERS: tuple[str, ...] = ("PID", "PID+H^-1", "PID+RC", "PID+RC+H^-1")
"""The labels of Table I's controllers: a PID alone, with the hysteresis
compensator ``H^-1`` as feedforward, with the repetitive controller, and with
both (what ``Design.row``, ``controller_for``, the repetitive study and the
sweep specs take)."""


class ControllerStructure(NamedTuple):
    """Which parts a controller has: the repetitive controller and the
    hysteresis compensator (a PID always). :func:`controller_structure`
    reads it from a label."""

    rc: bool
    compensator: bool

    @property
    def label(self) -> str:
        """The label (``"PID+RC+H^-1"``, ...)."""
        return "PID" + ("+RC" if self.rc else "") + ("+H^-1" if self.compensator else "")


def controller_structure(label: str, name: str = "controller") -> ControllerStructure:
    """The structure a controller label names: the one place labels are read.

    Parameters
    ----------
    label : str
        One of :data:`CONTROLLERS`: ``"PID"``, ``"PID+H^-1"``, ``"PID+RC"`` or
        ``"PID+RC+H^-1"``.
    name : str, optional
        The parameter's name in the error.

    Returns
    -------
    ControllerStructure
        ``rc`` and ``compensator`` flags.

    Raises
    ------
    ParameterError
        Not one of the labels.
    """
    for rc in (False, True):
        for comp in (False, True):
            s = ControllerStructure(rc, comp)
            if label == s.label:
                return s
    raise ParameterError(f"{name}: expected one of {', '.join(CONTROLLERS)}, got {label!r}")
