"""The controller structures of Shan & Leang's Table I, by their labels."""

from __future__ import annotations

CONTROLLERS: tuple[str, ...] = ("PID", "PID+H^-1", "PID+RC", "PID+RC+H^-1")
"""The labels of Table I's controllers: a PID alone, with the hysteresis
compensator ``H^-1`` as feedforward, with the repetitive controller, and with
both (what ``Design.row``, ``controller_for``, the repetitive study and the
sweep specs take)."""
