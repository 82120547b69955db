"""Models as plain values: parameters in, ``to_dict``/``from_dict``, JSON files.

Every savable class derives from :class:`Model`, lists its parameters in
``_PARAMS`` (name -> required?) and is registered under its ``kind`` so that
:func:`hystcomp.load` can rebuild it. Models are immutable, compare by value and
pickle through their dict, so they travel to worker processes unchanged.
"""

from __future__ import annotations

import importlib
from typing import Any, ClassVar

import numpy as np

from .._errors import HystcompError, ModelFileError

SCHEMA = 1
"""Version of the model-file schema this hystcomp writes and reads."""

_REGISTRY: dict[str, type[Model]] = {}


def register(cls: type[Model]) -> type[Model]:
    """Class decorator: make ``cls`` loadable under ``cls.kind``."""
    _REGISTRY[cls.kind] = cls
    return cls


_KIND_PACKAGES = ("models", "control", "learning", "stages")
"""The subpackages whose classes register their kinds; ``import hystcomp`` loads
them on first use, so a model file may name a kind not registered yet."""


def _import_kinds() -> None:
    """Import every subpackage that defines kinds (a no-op once they are loaded)."""
    for name in _KIND_PACKAGES:
        importlib.import_module(f"..{name}", __package__)


def registry() -> dict[str, type[Model]]:
    """Kinds hystcomp can load, mapped to their classes."""
    _import_kinds()
    return dict(_REGISTRY)


def _jsonable(v: Any) -> Any:
    if isinstance(v, np.ndarray):
        return v.tolist()
    if isinstance(v, np.generic):
        return v.item()
    if isinstance(v, Model):
        return v.to_dict()
    if isinstance(v, tuple | list):
        return [_jsonable(x) for x in v]
    return v


class Model:
    """Base of every savable hystcomp object."""

    kind: ClassVar[str] = "Model"
    _PARAMS: ClassVar[dict[str, bool]] = {}

    def params(self) -> dict[str, Any]:
        """The constructor arguments that rebuild this object."""
        raise NotImplementedError

    def to_dict(self) -> dict[str, Any]:
        """A JSON-ready dict: ``{"schema", "kind", "params"}``."""
        return {
            "schema": SCHEMA,
            "kind": self.kind,
            "params": {k: _jsonable(v) for k, v in self.params().items()},
        }

    @classmethod
    def from_dict(cls, d: Any):
        """Rebuild from :meth:`to_dict` output; strict about schema, kind and keys."""
        if not isinstance(d, dict):
            raise ModelFileError(f"expected a dict with schema/kind/params, got {type(d).__name__}")
        extra = set(d) - {"schema", "kind", "params"}
        if extra:
            raise ModelFileError(
                f"unknown top-level key(s) {sorted(extra)}; expected schema, kind, params"
            )
        for key in ("schema", "kind", "params"):
            if key not in d:
                raise ModelFileError(f"missing field {key!r}")
        if type(d["schema"]) is not int or d["schema"] != SCHEMA:
            raise ModelFileError(f"schema: expected {SCHEMA}, got {d['schema']!r}")
        kind = d["kind"]
        target = cls
        if cls is Model or cls.kind != kind:
            if not isinstance(kind, str) or kind not in _REGISTRY:
                _import_kinds()
            if not isinstance(kind, str) or kind not in _REGISTRY:
                raise ModelFileError(
                    f"kind: unknown model kind {kind!r}; known: {sorted(_REGISTRY)}"
                )
            target = _REGISTRY[kind]
            if cls is not Model and not issubclass(target, cls):
                raise ModelFileError(f"kind: expected {cls.kind!r}, got {kind!r}")
        params = d["params"]
        if not isinstance(params, dict):
            raise ModelFileError(f"params: expected a dict, got {type(params).__name__}")
        unknown = set(params) - set(target._PARAMS)
        if unknown:
            raise ModelFileError(
                f"params: unknown key(s) {sorted(unknown)} for {kind}; "
                f"expected {sorted(target._PARAMS)}"
            )
        missing = [k for k, req in target._PARAMS.items() if req and k not in params]
        if missing:
            raise ModelFileError(f"params: missing field(s) {missing} for {kind}")
        try:
            return target._from_params(params)
        except ModelFileError:
            raise
        except HystcompError as exc:  # ParameterError, StateError, ... from the constructor
            raise ModelFileError(f"{kind}: {exc}") from None

    @classmethod
    def _from_params(cls, params: dict[str, Any]):
        return cls(**params)

    def __eq__(self, other: object) -> bool:
        if type(other) is not type(self):
            return NotImplemented
        return self.to_dict() == other.to_dict()

    def __hash__(self) -> int:
        return hash(repr(self.to_dict()))

    def __reduce__(self):
        return (_rebuild, (self.to_dict(),))

    def __repr__(self) -> str:
        parts = []
        for k, v in self.params().items():
            if isinstance(v, np.ndarray):
                v = np.array2string(v, precision=4, threshold=8)
            parts.append(f"{k}={v}")
        return f"{type(self).__name__}({', '.join(parts)})"


def _rebuild(d: dict[str, Any]) -> Model:
    return Model.from_dict(d)
