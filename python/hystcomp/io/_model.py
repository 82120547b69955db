"""Models as plain values: parameters in, ``to_dict``/``from_dict``, JSON files.

Every savable class derives from :class:`Model` and is registered under its
``kind`` so that :func:`hystcomp.load` can rebuild it. The schema of the kinds the
core runs (their keys, types and defaults) lives in the core, which reads every
model file and every dict given to :meth:`Model.from_dict`; a composite that only
Python builds (a stage, iterative-control settings, a cascade) lists its own
parameters in ``_PARAMS`` (name -> required?), and its nested models are read by
the core like any other. Models are immutable, compare by value and pickle through
their dict, so they travel to worker processes unchanged.
"""

from __future__ import annotations

import importlib
import json
from typing import Any, ClassVar

import numpy as np

from .. import _core
from .._errors import HystcompError, ModelFileError

SCHEMA: int = _core.MODEL_SCHEMA
"""Version of the model-file schema this hystcomp writes and reads (the core's)."""

CORE_KINDS: dict[str, int] = dict(_core.MODEL_KINDS)
"""The kinds the core runs, by name, with their numbers (the core's registry, which
the C ABI's ``hystcomp_model_kind`` also comes from)."""

_REGISTRY: dict[str, type[Model]] = {}


class Checked(dict):
    """An envelope ``{"schema", "kind", "params"[, "meta"]}`` read by the core: keys
    and types checked, params of core kinds typed (arrays as numpy arrays), nested
    models read likewise. :meth:`Model.from_dict` builds it without reading it
    again."""

    __slots__ = ()


def read_dict(d: Any) -> Checked:
    """Read a plain dict (``to_dict`` output, or a user's) through the core's
    model-file reader, exactly as if it had come from a file."""
    if isinstance(d, Checked):
        return d
    if not isinstance(d, dict):
        raise ModelFileError(
            f"expected a dict (JSON object) with schema, kind and params, got {type(d).__name__}"
        )
    try:
        text = json.dumps(_jsonable(d), allow_nan=False)
    except ValueError as exc:  # NaN or infinity
        raise ModelFileError(
            f"non-finite number (NaN or infinity) is not allowed in a model file: {exc}"
        ) from None
    except TypeError as exc:
        raise ModelFileError(f"not a JSON value: {exc}") from None
    except RecursionError:
        raise ModelFileError(f"nesting deeper than {_core.MODEL_MAX_DEPTH} levels") from None
    return _core.read_model(text.encode())


def register(cls: type[Model]) -> type[Model]:
    """Class decorator: make ``cls`` loadable under ``cls.kind`` (by
    :func:`~hystcomp.io.load` and :meth:`Model.from_dict`).

    Parameters
    ----------
    cls : type
        A :class:`Model` subclass with its own ``kind``.

    Returns
    -------
    type
        ``cls`` itself.
    """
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
    """Base of every savable hystcomp object.

    A subclass takes its parameters in the constructor, keeps them as attributes
    and lists them in :meth:`params` (or only names them in ``_FIELDS``);
    :meth:`to_dict`, :meth:`from_dict` and the model files of
    :func:`~hystcomp.io.save` and :func:`~hystcomp.io.load` carry them, ``==``
    compares them, and pickling goes through the dict.

    Attributes
    ----------
    kind : str
        The name the class is registered under: the ``"kind"`` of its model file.
    """

    kind: ClassVar[str] = "Model"
    _PARAMS: ClassVar[dict[str, bool]] = {}
    """A composite's parameters (name -> required?); empty for core kinds, whose
    schema is the core's."""
    _FIELDS: ClassVar[tuple[str, ...]] = ()
    """The constructor arguments kept as attributes of the same names, in file
    order: what the default :meth:`params` returns."""
    _meta: dict[str, Any] | None = None

    def params(self) -> dict[str, Any]:
        """The constructor arguments that rebuild this object.

        Returns
        -------
        dict
            Parameter name -> value (arrays and nested models as they are;
            :meth:`~hystcomp.Model.to_dict` makes them JSON-ready).
        """
        if not self._FIELDS:
            raise NotImplementedError
        return {name: getattr(self, name) for name in self._FIELDS}

    @property
    def meta(self) -> dict[str, Any] | None:
        """The model file's ``meta`` block (units, delay, sample time, provenance),
        or None. See :meth:`with_meta`."""
        return None if self._meta is None else json.loads(json.dumps(self._meta))

    def with_meta(self, **fields: Any):
        """A copy carrying a ``meta`` block: ``input_units``, ``output_units``
        (strings), ``delay`` (samples), ``dt`` (seconds) and ``provenance`` (a dict
        of ``source``, ``created``, ``method``, ``software`` (strings), ``samples``
        and the errors ``e_max``, ``e_rms``, ``val_e_max``, ``val_e_rms`` in percent
        of output range, ``noise_floor``, ``validation``, ``candidates``) and
        ``scan`` (``{"frequency_hz", "lo", "hi"}``: the triangle scan a controller
        was designed for). Fields given as None are dropped; the block is checked
        by the core as when it is loaded.

        Parameters
        ----------
        **fields
            The fields above, merged into the current block (``None`` removes a
            field).

        Returns
        -------
        Model
            A new object of the same class and parameters.

        Raises
        ------
        ModelFileError
            An unknown field, or a value of the wrong type.
        """
        meta = {**(self._meta or {}), **fields}
        meta = {k: v for k, v in meta.items() if v is not None}
        d = self.to_dict()
        d.pop("meta", None)
        if meta:
            d["meta"] = meta
        return type(self).from_dict(d)

    def to_dict(self) -> dict[str, Any]:
        """A JSON-ready dict: ``{"schema", "kind", "params"}`` (and ``"meta"`` when
        the model carries one).

        Returns
        -------
        dict
            Plain lists, numbers, strings and dicts (nested models as dicts).
        """
        d: dict[str, Any] = {
            "schema": SCHEMA,
            "kind": self.kind,
            "params": {k: _jsonable(v) for k, v in self.params().items()},
        }
        if self._meta is not None:
            d["meta"] = json.loads(json.dumps(self._meta))
        return d

    @classmethod
    def from_dict(cls, d: Any):
        """Rebuild from :meth:`to_dict` output. The dict is read by the core's
        model-file reader, as strictly as a file (schema, kind, keys, types).

        Parameters
        ----------
        d : dict
            ``{"schema", "kind", "params"[, "meta"]}``, as :meth:`to_dict` makes it.

        Returns
        -------
        Model
            An object of the class registered under ``d["kind"]`` (which must be
            this class or a subclass of it, unless this is :class:`Model`).

        Raises
        ------
        ModelFileError
            A malformed dict, an unknown or unexpected kind, unknown or missing
            parameters, or parameters the constructor refuses (the message names
            the parameter).
        """
        d = read_dict(d)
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
        if kind not in CORE_KINDS:  # a composite: its schema is Python's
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
            obj = target._from_params(params)
        except ModelFileError:
            raise
        except HystcompError as exc:  # ParameterError, StateError, ... from the constructor
            err = ModelFileError(f"{kind}: {exc}")
            err.parameter = getattr(exc, "parameter", None)
            raise err from None
        if "meta" in d:
            obj._meta = d["meta"]
        return obj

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
