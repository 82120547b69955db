"""Model parameters published in the papers, defined once in the Rust core
(``hystcomp::papers``) and read through the binding."""

from __future__ import annotations

from .. import _core

SHAN_LEANG_PI: dict = dict(_core.SHAN_LEANG_PI)
"""Shan & Leang section IV-B's fitted P-I parameters, the keyword arguments of
:meth:`PrandtlIshlinskii.exponential` (defined once, in the core)."""
