"""Copies of the wrappers around a core stepper (an operator's stepper, the
loop's stepper): the immutable pieces shared, the core state copied under the
wrapper's lock; and the wrappers' ``state`` property, read and written under
that lock."""

from __future__ import annotations

import threading


def locked_state(core: str, doc: str, check) -> property:
    """The ``state`` property of a wrapper whose core object (attribute ``core``)
    is guarded by ``_lock``: reading returns a copy of the core's state vector,
    assigning hands the core ``check(value)`` (a 1-D vector of numbers, which the
    core checks belongs to it), each under the lock."""

    def get(self):
        with self._lock:
            return getattr(self, core).state

    def put(self, value) -> None:
        value = check(value)
        with self._lock:
            getattr(self, core).state = value

    return property(get, put, doc=doc)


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


def copy_core_model(self):
    """``__copy__`` of a model holding a core object ``_c`` with a state, guarded
    by ``_lock`` (a deployed controller): the parameters shared (immutable), the
    core object and its state copied under the lock, a lock of its own."""
    out = object.__new__(type(self))
    out.__dict__.update(self.__dict__)
    with self._lock:
        out._c = self._c.copy()
    out._lock = threading.Lock()
    return out


def restore_with_state(cls, d, state):
    """A model of class ``cls`` from its dict ``d`` at ``state`` (what pickle calls
    for :class:`CoreModelCopies`)."""
    obj = cls.from_dict(d)
    obj.state = state
    return obj


class CoreModelCopies:
    """Copies, pickles and the state's length of a model holding a core object
    ``_c`` with a state (a deployed controller): copies share the parameters
    and copy the state (:func:`copy_core_model`); a pickle is the model's dict
    and its state."""

    __copy__ = copy_core_model

    @property
    def state_len(self) -> int:
        """The number of values in :attr:`state`."""
        return self._c.state_len

    def __deepcopy__(self, memo):
        return copy_core_model(self)

    def __reduce__(self):
        return restore_with_state, (type(self), self.to_dict(), self.state)
