"""Simulated stages that stand in for hardware.

- :func:`repetitive_stage`: seed 002's positioner (its P-I model and a chosen
  flexure G at 10 kHz) for the repetitive-control study.
"""

from __future__ import annotations

from ._repetitive_stage import RepetitiveStage, flexure, repetitive_stage, seed002_hysteresis

__all__ = ["RepetitiveStage", "flexure", "repetitive_stage", "seed002_hysteresis"]
