"""The former home of :class:`~hystcomp.DiscreteTF`, now in :mod:`hystcomp.models`
(and of the sample-time checks, now shared by every layer): these names keep code
and pickles that name ``hystcomp.control._linear`` working."""

from __future__ import annotations

from .._validate import DT_MAX as DT_MAX
from .._validate import DT_MIN as DT_MIN
from .._validate import as_dt as as_dt
from .._validate import same_dt as same_dt
from ..models import DiscreteTF as DiscreteTF
