"""Copies of the wrappers around a core stepper (an operator's stepper, the
loop's stepper): the immutable pieces shared, the core state copied under the
wrapper's lock."""

from __future__ import annotations

import threading


def copy_core_stepper(self):
    """``__copy__`` of a wrapper of a core stepper ``_s`` guarded by ``_lock``:
    the other slots shared (immutable pieces), the core state copied under the
    lock, a lock of its own."""
    out = object.__new__(type(self))
    for cls in type(self).__mro__:
        for name in getattr(cls, "__slots__", ()):
            if name not in ("_lock", "_s"):
                setattr(out, name, getattr(self, name))
    with self._lock:
        out._s = self._s.copy()
    out._lock = threading.Lock()
    return out


def deepcopy_core_stepper(self, memo):
    """``__deepcopy__``: the same as :func:`copy_core_stepper` (the pieces are
    immutable)."""
    return copy_core_stepper(self)
