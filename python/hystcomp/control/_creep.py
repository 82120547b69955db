"""The former home of :class:`~hystcomp.Creep`, now in :mod:`hystcomp.models`:
this name keeps code and pickles that name ``hystcomp.control._creep`` working."""

from __future__ import annotations

from ..models import Creep as Creep
