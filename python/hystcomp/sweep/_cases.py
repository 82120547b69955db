"""Cases of a sweep: grids, Monte Carlo samples, their products, and case ids."""

from __future__ import annotations

import glob as _glob
import hashlib
import itertools
import json
import math
from collections.abc import Iterable, Iterator, Mapping, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from .._errors import ParameterError

RESERVED = ("case", "task", "seed", "status", "error", "elapsed_s", "worker")
"""Column names the table itself uses: no parameter or metric may take them."""

_PARAMETER_STREAM = 0x5EED_CA5E
"""Mixed into a case's seed to draw its sampled parameters, so the stream a task
draws from ``numpy.random.default_rng(seed)`` is not the one its parameters came from."""


def scalar(name: str, value: Any) -> bool | int | float | str | None:
    """``value`` as a plain Python scalar (numbers, bools, strings, None).

    Parameters
    ----------
    name : str
        What the value is, for the error message.
    value : object
        A Python or numpy scalar, or None.

    Returns
    -------
    bool, int, float, str or None
        The same value as a built-in type.

    Raises
    ------
    ParameterError
        ``value`` is not such a scalar (an array, a list, a complex number...).
    """
    if value is None or isinstance(value, bool | str):
        return value
    if isinstance(value, np.generic) and value.dtype.kind in "biuf":
        value = value.item()
    elif isinstance(value, np.str_):
        return str(value)
    if isinstance(value, bool):
        return value
    if isinstance(value, int):
        if not INT64_MIN <= value <= INT64_MAX:
            raise ParameterError(
                f"{name}: expected an integer of 64 bits (the table's integers), got "
                f"{value:.6g}; give it as a float or a string"
            )
        return int(value)
    if isinstance(value, float):
        return float(value)
    raise ParameterError(
        f"{name}: expected a scalar (a number, a bool, a string or None), got "
        f"{type(value).__name__} {value!r:.60}"
    )


INT64_MIN, INT64_MAX = -(1 << 63), (1 << 63) - 1
"""The integers a results table holds (Parquet and pandas' ``Int64``)."""


def _check_name(name: str) -> str:
    if not isinstance(name, str) or not name.isidentifier():
        raise ParameterError(f"parameter name: expected a Python identifier, got {name!r}")
    if name in RESERVED:
        raise ParameterError(
            f"{name}: a column of the results table, not a parameter name "
            f"(reserved: {', '.join(RESERVED)})"
        )
    return name


def derive_seed(seed: int, index: int) -> int:
    """The seed of case ``index`` of a set drawn from ``seed``: 63 bits of the
    state of ``numpy.random.SeedSequence(seed, spawn_key=(index,))``.

    Parameters
    ----------
    seed : int
        The seed of the whole set, ``>= 0``.
    index : int
        The case's position in the set, ``>= 0``.

    Returns
    -------
    int
        A seed in ``[0, 2**63)``, the same whatever else is in the set.

    Raises
    ------
    ParameterError
        ``seed`` is not an integer ``>= 0``.
    """
    seed = check_seed("seed", seed)
    hi, lo = np.random.SeedSequence(seed, spawn_key=(int(index),)).generate_state(2, np.uint32)
    return ((int(hi) << 32) | int(lo)) >> 1


def check_seed(name: str, seed: Any) -> int:
    """``seed`` as an int ``>= 0``, or a ParameterError naming ``name``."""
    if isinstance(seed, np.integer):
        seed = int(seed)
    if isinstance(seed, bool) or not isinstance(seed, int) or seed < 0:
        raise ParameterError(f"{name}: expected an integer seed >= 0, got {seed!r}")
    return seed


def _exact(v):
    """A parameter value in canonical JSON: floats by their exact bits (0.1 and
    0.1 + 1e-17 differ), every value tagged with its type (1 and 1.0 differ)."""
    return ["f", float(v).hex()] if isinstance(v, float) else [type(v).__name__, v]


def _params_text(params: Mapping[str, Any]) -> str:
    """The canonical JSON of a case's parameters: in name order, exact values."""
    return json.dumps(sorted((k, _exact(v)) for k, v in params.items()), separators=(",", ":"))


def _seed_of(seed: int, ptext: str) -> int:
    text = f'["seed",{int(seed)},{ptext}]'
    return int.from_bytes(hashlib.sha256(text.encode()).digest()[:8], "big") >> 1


def _id_of(ptext: str, seed: int, task: str | None) -> str:
    # json.dumps([params, seed(, task)]) without building the list again
    tail = "" if task is None else "," + json.dumps(str(task))
    text = f"[{ptext},{int(seed)}{tail}]"
    return hashlib.sha256(text.encode()).hexdigest()[:20]


def case_seed(seed: int, params: Mapping[str, Any]) -> int:
    """The seed of a case that has none (a grid's): 63 bits of the SHA-256 of
    the run's seed and the case's parameters (names and exact values).

    It depends on nothing else: a case keeps its seed when the grid grows or is
    reordered, and two cases with the same parameters are the same case.

    Parameters
    ----------
    seed : int
        The run's seed, ``>= 0``.
    params : dict
        The case's parameters (plain scalars).

    Returns
    -------
    int
        A seed in ``[0, 2**63)``.

    Raises
    ------
    ParameterError
        ``seed`` is not an integer ``>= 0``.
    """
    return _seed_of(check_seed("seed", seed), _params_text(params))


def case_id(params: Mapping[str, Any], seed: int, task: str | None = None) -> str:
    """The stable id of a case: 20 hex digits of the SHA-256 of its parameters
    (names and exact values, in name order), its seed and, when given, the name
    of its task (:func:`task_name`; :func:`~hystcomp.sweep.run` always gives it,
    so a results file never takes one task's rows for another's).

    Parameters
    ----------
    params : dict
        The case's parameters (plain scalars).
    seed : int
        The case's seed.
    task : str, optional
        The task's name.

    Returns
    -------
    str
        The id; two cases differing in any parameter, in the seed or in the
        task get different ids.
    """
    return _id_of(_params_text(params), seed, task)


class Distribution:
    """A distribution a parameter is drawn from in :func:`sample`."""

    def draw(self, rng: np.random.Generator) -> Any:
        """One value.

        Parameters
        ----------
        rng : numpy.random.Generator
            The case's parameter stream.

        Returns
        -------
        object
            A scalar.
        """
        return self._draw(rng)

    def _draw(self, rng: np.random.Generator) -> Any:  # pragma: no cover - abstract
        raise NotImplementedError


def _finite(name: str, value: Any) -> float:
    if isinstance(value, bool) or not isinstance(value, int | float | np.integer | np.floating):
        raise ParameterError(f"{name}: expected a finite number, got {value!r}")
    if not math.isfinite(float(value)):
        raise ParameterError(f"{name}: expected a finite number, got {value!r}")
    return float(value)


@dataclass(frozen=True)
class Normal(Distribution):
    """``numpy.random.Generator.normal(mean, sd)``; see :func:`normal`."""

    mean: float
    sd: float

    def _draw(self, rng: np.random.Generator) -> float:
        return float(rng.normal(self.mean, self.sd))


@dataclass(frozen=True)
class Uniform(Distribution):
    """``numpy.random.Generator.uniform(lo, hi)``; see :func:`uniform`."""

    lo: float
    hi: float

    def _draw(self, rng: np.random.Generator) -> float:
        return float(rng.uniform(self.lo, self.hi))


@dataclass(frozen=True)
class Choice(Distribution):
    """One of ``options`` with probabilities ``p``; see :func:`choice`."""

    options: tuple
    p: tuple | None = None

    def _draw(self, rng: np.random.Generator) -> Any:
        return self.options[int(rng.choice(len(self.options), p=self.p))]


def normal(mean: float, sd: float) -> Normal:
    """A normal distribution for :func:`sample`.

    Parameters
    ----------
    mean : float
        Its mean.
    sd : float
        Its standard deviation, ``>= 0``.

    Returns
    -------
    Normal
        The distribution.

    Raises
    ------
    ParameterError
        A value that is not finite, or ``sd < 0``.
    """
    mean, sd = _finite("mean", mean), _finite("sd", sd)
    if sd < 0:
        raise ParameterError(f"sd: expected a standard deviation >= 0, got {sd:g}")
    return Normal(mean, sd)


def uniform(lo: float, hi: float) -> Uniform:
    """A uniform distribution on ``[lo, hi)`` for :func:`sample`.

    Parameters
    ----------
    lo, hi : float
        Its bounds, ``lo <= hi``.

    Returns
    -------
    Uniform
        The distribution.

    Raises
    ------
    ParameterError
        A bound that is not finite, or ``lo > hi``.
    """
    lo, hi = _finite("lo", lo), _finite("hi", hi)
    if lo > hi:
        raise ParameterError(f"hi: expected hi >= lo = {lo:g}, got {hi:g}")
    return Uniform(lo, hi)


def choice(*options, p=None) -> Choice:
    """A choice among ``options`` (scalars) for :func:`sample`.

    ``choice("a", "b")`` and ``choice(["a", "b"])`` are the same.

    Parameters
    ----------
    *options : bool, int, float or str
        The values, at least one (or one list of them).
    p : list of float, optional
        Their probabilities (``None``: equal).

    Returns
    -------
    Choice
        The distribution.

    Raises
    ------
    ParameterError
        No options, an option that is not a scalar, or ``p`` not a probability
        vector of the same length.
    """
    if len(options) == 1 and isinstance(options[0], list | tuple | np.ndarray):
        options = tuple(options[0])
    if not options:
        raise ParameterError("options: expected at least one value to choose from")
    options = tuple(scalar("options", o) for o in options)
    if p is not None:
        p = tuple(_finite("p", x) for x in p)
        if len(p) != len(options) or min(p) < 0 or not math.isclose(sum(p), 1.0):
            raise ParameterError(
                f"p: expected {len(options)} probabilities >= 0 summing to 1, got {p}"
            )
    return Choice(options, p)


class _Rows:
    """Cases given one by one: parameters and optional seeds."""

    __slots__ = ("params", "seeds", "names")

    def __init__(self, params: list[dict[str, Any]], seeds: list[int | None]):
        self.params, self.seeds = params, seeds
        self.names = list(dict.fromkeys(k for p in params for k in p))

    def __len__(self) -> int:
        return len(self.params)

    def item(self, i: int) -> tuple[dict[str, Any], int | None]:
        return self.params[i], self.seeds[i]

    def __iter__(self):
        return zip(self.params, self.seeds, strict=True)


class _Grid:
    """Every combination of value lists (the last name varies fastest), made on
    demand: a million-case grid costs its lists, not a million dicts."""

    __slots__ = ("names", "values", "size")

    def __init__(self, names: list[str], values: list[list[Any]]):
        self.names, self.values = names, values
        self.size = math.prod(len(v) for v in values)

    def __len__(self) -> int:
        return self.size

    def item(self, i: int) -> tuple[dict[str, Any], int | None]:
        combo = []
        for v in reversed(self.values):
            i, j = divmod(i, len(v))
            combo.append(v[j])
        return dict(zip(self.names, reversed(combo), strict=True)), None

    def __iter__(self):
        for combo in itertools.product(*self.values):
            yield dict(zip(self.names, combo, strict=True)), None


class _Sum:
    """The cases of the parts, one part after the other."""

    __slots__ = ("parts", "size", "names")

    def __init__(self, parts: list):
        self.parts = parts
        self.size = sum(len(p) for p in parts)
        self.names = list(dict.fromkeys(n for p in parts for n in p.names))

    def __len__(self) -> int:
        return self.size

    def item(self, i: int) -> tuple[dict[str, Any], int | None]:
        for p in self.parts:
            if i < len(p):
                return p.item(i)
            i -= len(p)
        raise IndexError(i)

    def __iter__(self):
        for p in self.parts:
            yield from p


class _Product:
    """Every pair of cases of ``a`` (outer) and ``b`` (inner): parameters merged,
    the seed of ``b``'s case, or of ``a``'s when ``b``'s has none."""

    __slots__ = ("a", "b", "size", "names")

    def __init__(self, a, b):
        self.a, self.b = a, b
        self.size = len(a) * len(b)
        self.names = [*a.names, *b.names]

    def __len__(self) -> int:
        return self.size

    @staticmethod
    def _pair(ca, cb) -> tuple[dict[str, Any], int | None]:
        (pa, sa), (pb, sb) = ca, cb
        return {**pa, **pb}, (sa if sb is None else sb)

    def item(self, i: int) -> tuple[dict[str, Any], int | None]:
        i, j = divmod(i, len(self.b))
        return self._pair(self.a.item(i), self.b.item(j))

    def __iter__(self):
        for ca in self.a:
            for cb in self.b:
                yield self._pair(ca, cb)


def task_name(task) -> str:
    """The name of a task in case ids and the ``task`` column: a built-in
    task's name, or ``module:qualified.name`` of a function (another object:
    its type's, which only its own pickled bytes tell apart).

    Parameters
    ----------
    task : callable or str
        The task.

    Returns
    -------
    str
        Its name.
    """
    if isinstance(task, str):
        return task
    module = getattr(task, "__module__", None)
    qualname = getattr(task, "__qualname__", None)
    if module and qualname:
        return f"{module}:{qualname}"
    import pickle  # deferred: only for tasks that are not plain functions

    digest = hashlib.sha256(pickle.dumps(task)).hexdigest()[:12]
    return f"{type(task).__module__}:{type(task).__qualname__}#{digest}"


REPLICATE = "replicate"
"""The parameter :func:`replicates` adds: it sets the case apart (its id and its
seed) and is not passed to the task."""


class Cases(Sequence):
    """The cases of a sweep: a sequence of dicts, each a case's parameters and
    its ``seed`` (``None`` for a grid's cases until :func:`~hystcomp.sweep.run`
    derives it from the run's seed and the case's parameters).

    ``a * b`` is every pair (``a``'s cases outer, ``b``'s inner; parameters
    merged, the seed of ``b``'s case, or of ``a``'s when ``b`` has none);
    ``a + b`` is ``a``'s cases then ``b``'s. Grids, sums and products are made
    on demand (indexing and iterating build one case at a time), so their size
    costs nothing until they run.

    Parameters
    ----------
    cases : list of dict
        Each a case's parameters (scalars), optionally with a ``seed``.

    Raises
    ------
    ParameterError
        A parameter name that is not an identifier or is reserved, a value that
        is not a scalar, or a seed that is not an integer ``>= 0``.
    """

    def __init__(self, cases: Iterable[Mapping[str, Any]] = ()):
        params, seeds = [], []
        for c in cases:
            if isinstance(c, Cases):
                raise ParameterError("cases: expected dicts, got a Cases (use + to join)")
            if not isinstance(c, Mapping):
                raise ParameterError(f"cases: expected a dict per case, got {type(c).__name__}")
            c = dict(c)
            seed = c.pop("seed", None)
            params.append({_check_name(k): scalar(k, v) for k, v in c.items()})
            seeds.append(None if seed is None else check_seed("seed", seed))
        self._src = _Rows(params, seeds)

    @classmethod
    def _of(cls, src) -> Cases:
        out = cls.__new__(cls)
        out._src = src
        return out

    def __len__(self) -> int:
        return len(self._src)

    def __getitem__(self, i):
        n = len(self)
        if isinstance(i, slice):
            rows = [self._src.item(k) for k in range(*i.indices(n))]
            return Cases._of(_Rows([p for p, _ in rows], [s for _, s in rows]))
        if isinstance(i, bool) or not isinstance(i, int | np.integer):
            raise TypeError(f"case indices must be integers or slices, not {type(i).__name__}")
        k = int(i) + n if i < 0 else int(i)
        if not 0 <= k < n:
            raise IndexError(f"case index {int(i)} out of range for {n} cases")
        p, s = self._src.item(k)
        return {**p, "seed": s}

    def __iter__(self):
        for p, s in self._src:
            yield {**p, "seed": s}

    def __repr__(self) -> str:
        names = self.names
        return f"Cases({len(self)} cases; parameters: {', '.join(names) or 'none'})"

    @property
    def names(self) -> list[str]:
        """The parameter names, in order of first appearance."""
        return list(self._src.names)

    def __add__(self, other: Cases) -> Cases:
        if not isinstance(other, Cases):
            return NotImplemented
        return Cases._of(_Sum([self._src, other._src]))

    def __mul__(self, other: Cases) -> Cases:
        if not isinstance(other, Cases):
            return NotImplemented
        both = set(self.names) & set(other.names)
        if both:
            raise ParameterError(
                f"cases: both factors of the product set {', '.join(sorted(both))}; "
                "expected disjoint parameters"
            )
        return Cases._of(_Product(self._src, other._src))

    def iter_resolved(self, seed: int = 0, task=None) -> Iterator[tuple[str, dict[str, Any], int]]:
        """Every distinct case with its seed and id, one at a time: a case
        without a seed gets :func:`case_seed(seed, params) <case_seed>`; a case
        equal to an earlier one (same parameters and seed) is the same case and
        comes once.

        Parameters
        ----------
        seed : int, optional
            The run's seed.
        task : callable or str, optional
            The task the cases are for: part of every id (see :func:`case_id`).

        Yields
        ------
        tuple
            ``(case_id, params, seed)`` in the cases' order.

        Raises
        ------
        ParameterError
            ``seed`` is not an integer ``>= 0``.
        """
        seed = check_seed("seed", seed)
        name = None if task is None else task_name(task)
        seen = set()
        for p, s in self._src:
            ptext = _params_text(p)
            s = _seed_of(seed, ptext) if s is None else s
            cid = _id_of(ptext, s, name)
            if cid not in seen:
                seen.add(cid)
                yield cid, p, s

    def resolved(self, seed: int = 0, task=None) -> list[tuple[str, dict[str, Any], int]]:
        """:meth:`iter_resolved` as a list.

        Parameters
        ----------
        seed : int, optional
            The run's seed.
        task : callable or str, optional
            The task the cases are for (part of every id).

        Returns
        -------
        list of tuple
            ``(case_id, params, seed)`` of every distinct case, in order.

        Raises
        ------
        ParameterError
            ``seed`` is not an integer ``>= 0``.
        """
        return list(self.iter_resolved(seed, task))


def replicates(n: int) -> Cases:
    """``n`` replicates, for a product: ``grid(k=[1, 2]) * replicates(5)`` runs
    each case five times, each with a seed of its own.

    The replicate index is the parameter ``REPLICATE`` (``"replicate"``, 0 to
    ``n - 1``): it is in the table and in the case's id and seed, and it is not
    passed to the task.

    Parameters
    ----------
    n : int
        Number of replicates, ``>= 1``.

    Returns
    -------
    Cases
        ``n`` cases without seeds.

    Raises
    ------
    ParameterError
        ``n`` is not an integer ``>= 1``.
    """
    if isinstance(n, bool) or not isinstance(n, int | np.integer) or n < 1:
        raise ParameterError(f"n: expected a number of replicates >= 1, got {n!r}")
    return Cases._of(_Grid([REPLICATE], [list(range(int(n)))]))


def grid(**lists) -> Cases:
    """Every combination of the given parameter values (the last name varies
    fastest), as :class:`Cases` without seeds.

    Parameters
    ----------
    **lists : list
        Each parameter's values (bools, numbers, strings); a single value is a
        one-value list.

    Returns
    -------
    Cases
        ``prod(len(values))`` cases.

    Raises
    ------
    ParameterError
        An empty list, a value that is not a scalar, or a bad parameter name.
    """
    names, values = [], []
    for name, v in lists.items():
        _check_name(name)
        if isinstance(v, str) or not isinstance(v, Iterable):
            v = [v]
        v = [scalar(name, x) for x in v]
        if not v:
            raise ParameterError(f"{name}: expected at least one value, got an empty list")
        names.append(name)
        values.append(v)
    return Cases._of(_Grid(names, values))


def sample(n: int, seed: int = 0, **distributions) -> Cases:
    """``n`` Monte Carlo cases. Case ``i`` has the seed
    ``derive_seed(seed, i)`` and its parameters are drawn, in the order given,
    from ``numpy.random.default_rng([case_seed, stream])`` with a fixed
    ``stream``: a case reproduces alone (``sample(10, 1)[3] == sample(4, 1)[3]``),
    and a task drawing from ``default_rng(case_seed)`` gets an independent stream.

    Parameters
    ----------
    n : int
        Number of cases, ``>= 1``.
    seed : int, optional
        Seed of the set, ``>= 0``.
    **distributions : Distribution, bool, int, float or str
        :func:`normal`, :func:`uniform`, :func:`choice`, or a fixed value.

    Returns
    -------
    Cases
        The cases, each with its seed.

    Raises
    ------
    ParameterError
        ``n < 1``, a bad seed, a bad parameter name, or a value that is
        neither a distribution nor a scalar.
    """
    if isinstance(n, bool) or not isinstance(n, int | np.integer) or n < 1:
        raise ParameterError(f"n: expected a number of cases >= 1, got {n!r}")
    seed = check_seed("seed", seed)
    for name, d in distributions.items():
        _check_name(name)
        if not isinstance(d, Distribution):
            scalar(name, d)
    params: list[dict[str, Any]] = []
    seeds: list[int | None] = []
    for i in range(int(n)):
        s = derive_seed(seed, i)
        rng = np.random.default_rng([s, _PARAMETER_STREAM])
        params.append(
            {
                name: scalar(name, d.draw(rng)) if isinstance(d, Distribution) else scalar(name, d)
                for name, d in distributions.items()
            }
        )
        seeds.append(s)
    return Cases._of(_Rows(params, seeds))


def files(pattern: str) -> list[str]:
    """The paths matching a glob pattern, sorted: a parameter list for
    :func:`grid` (``grid(recording=files("stages/*.csv"))``).

    Parameters
    ----------
    pattern : str
        A glob pattern (``**`` matches folders recursively).

    Returns
    -------
    list of str
        The matching paths, sorted.

    Raises
    ------
    ParameterError
        Nothing matches.
    """
    found = sorted(_glob.glob(str(pattern), recursive=True))
    found = [p for p in found if Path(p).is_file()]
    if not found:
        raise ParameterError(f"pattern: no file matches {pattern!r}")
    return found
