"""The former home of :class:`~hystcomp.Series` and :class:`~hystcomp.Cascade`,
now in :mod:`hystcomp.models`: these names keep code and pickles that name
``hystcomp.control._series`` working."""

from __future__ import annotations

from ..models import Cascade as Cascade
from ..models import Series as Series
