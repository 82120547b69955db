"""Files: model files and recordings.

- :func:`save`, :func:`load` and :func:`loads`: model files, JSON
  ``{"schema": SCHEMA, "kind": ..., "params": {...}}``, read strictly as
  untrusted input and written atomically; :class:`Model` is the base of every
  savable object (parameters in, ``to_dict``/``from_dict``, compared by value);
- :func:`atomic_write`: the write every file hystcomp produces goes through (a
  temporary file and a rename, so an interrupted write leaves the old file),
  and :func:`check_target`, which refuses the same targets before the work;
- :func:`register`: the class decorator that makes a :class:`Model` subclass
  loadable under its ``kind``;
- :func:`load_recording` returning a :class:`Recording`: input, output and time
  from CSV, whitespace text, MATLAB .mat or numpy .npz files.

docs/reliability.md lists what the model-file loader refuses.
"""

from __future__ import annotations

from .._shortcuts import SHORTCUT_NAMES as _SHORTCUT_NAMES  # this subpackage's top-level names
from ._io import atomic_write as atomic_write
from ._io import check_target as check_target
from ._io import load as load
from ._io import loads as loads
from ._io import save as save
from ._model import SCHEMA as SCHEMA
from ._model import Model as Model
from ._model import register as register
from ._recording import Recording as Recording
from ._recording import load_recording as load_recording

__all__ = ["atomic_write", "check_target", "register", *_SHORTCUT_NAMES["io"]]
