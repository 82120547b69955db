"""Files: model files and recordings.

- :func:`save`, :func:`load` and :func:`loads`: model files, JSON
  ``{"schema": SCHEMA, "kind": ..., "params": {...}}``, read strictly as
  untrusted input and written atomically; :class:`Model` is the base of every
  savable object (parameters in, ``to_dict``/``from_dict``, compared by value);
- :func:`atomic_write`: the write every file hystcomp produces goes through (a
  temporary file and a rename, so an interrupted write leaves the old file);
- :func:`load_recording` returning a :class:`Recording`: input, output and time
  from CSV, whitespace text, MATLAB .mat or numpy .npz files.

docs/reliability.md lists what the model-file loader refuses.
"""

from __future__ import annotations

from ._io import atomic_write, load, loads, save
from ._model import SCHEMA, Model
from ._recording import Recording, load_recording

__all__ = [
    "SCHEMA",
    "Model",
    "Recording",
    "atomic_write",
    "load",
    "load_recording",
    "loads",
    "save",
]
