"""Sweep specs (TOML files) and the ``hystcomp sweep`` command.

A spec names the task and its cases::

    task = "repetitive"      # a built-in task, or "package.module:function"
    seed = 0                 # seed of the cases that have none (the grid's)

    [grid]                   # every combination (a scalar is a one-value list)
    resonance_scale = [0.7, 1.0, 1.3]
    frequency_hz = 25

    [files]                  # more grid parameters: the files matching a pattern
    recording = "recordings/*.csv"   # relative to the spec's folder

    [sample]                 # Monte Carlo cases, times the grid
    n = 100
    seed = 1
    pi_error = { uniform = [0.0, 0.2] }
    k_rc = { normal = [1.5, 0.1] }
    controller = { choice = ["PID+RC", "PID+RC+H^-1"] }
"""

from __future__ import annotations

import importlib
import json
import math
import sys
import tomllib
from pathlib import Path
from typing import Any

from .._errors import ParameterError
from ._cases import Cases, choice, files, grid, normal, sample, uniform

DISTRIBUTIONS = {"normal": normal, "uniform": uniform, "choice": choice}
"""The distributions a spec's ``[sample]`` table may name."""

KEYS = ("task", "seed", "grid", "files", "sample")
"""The top-level keys of a spec."""


def _distribution(name: str, value: Any):
    if not isinstance(value, dict):
        return value  # a fixed value
    if len(value) != 1 or next(iter(value)) not in DISTRIBUTIONS:
        raise ParameterError(
            f"sample.{name}: expected a value or one of "
            f"{', '.join('{' + d + ' = [...]}' for d in DISTRIBUTIONS)}, got {value!r}"
        )
    ((kind, args),) = value.items()
    if not isinstance(args, list):
        raise ParameterError(f"sample.{name}.{kind}: expected a list of arguments, got {args!r}")
    return DISTRIBUTIONS[kind](*args)


def _task(name: Any):
    if not isinstance(name, str) or not name:
        raise ParameterError(f"task: expected a task name, got {name!r}")
    if ":" not in name:
        return name  # a built-in: run() checks the name
    module, _, attr = name.partition(":")
    try:
        return getattr(importlib.import_module(module), attr)
    except (ImportError, AttributeError) as exc:
        raise ParameterError(f"task: cannot import {name!r} ({exc})") from None


def load_spec(path) -> tuple[Any, Cases, int]:
    """Read a sweep spec (see the module's docstring for its form).

    Parameters
    ----------
    path : str or pathlib.Path
        The TOML file.

    Returns
    -------
    tuple
        ``(task, cases, seed)`` for :func:`~hystcomp.sweep.run`.

    Raises
    ------
    ParameterError
        A spec that is not valid TOML, an unknown key, no task, no cases, or a
        value the case builders refuse.
    """
    path = Path(path)
    try:
        spec = tomllib.loads(path.read_text())
    except tomllib.TOMLDecodeError as exc:
        raise ParameterError(f"spec: {path} is not valid TOML ({exc})") from None
    unknown = sorted(set(spec) - set(KEYS))
    if unknown:
        raise ParameterError(
            f"spec: unknown key {', '.join(unknown)} in {path}; expected {', '.join(KEYS)}"
        )
    if "task" not in spec:
        raise ParameterError(f'spec: {path} names no task (task = "repetitive", ...)')
    parts = []
    lists = dict(spec.get("grid", {}))
    for name, pattern in spec.get("files", {}).items():
        pattern = Path(pattern)
        lists[name] = files(pattern if pattern.is_absolute() else path.parent / pattern)
    if lists:
        parts.append(grid(**lists))
    if "sample" in spec:
        s = dict(spec["sample"])
        n, seed = s.pop("n", None), s.pop("seed", 0)
        if n is None:
            raise ParameterError("sample.n: expected the number of cases")
        parts.append(sample(n, seed, **{k: _distribution(k, v) for k, v in s.items()}))
    if not parts:
        raise ParameterError(f"spec: {path} has no [grid], [files] or [sample] table")
    cases = parts[0]
    for p in parts[1:]:
        cases = cases * p
    return _task(spec["task"]), cases, spec.get("seed", 0)


def summary(df) -> dict[str, Any]:
    """Counts and, per numeric metric, the mean, minimum and maximum over the
    cases that ran ("ok").

    Parameters
    ----------
    df : pandas.DataFrame
        A table from :func:`~hystcomp.sweep.run`.

    Returns
    -------
    dict
        ``cases``, ``ok``, ``failed``, ``metrics`` (name -> mean, min, max;
        the parameters are left out), ``errors`` (the first few messages).
    """
    ok = df[df["status"] == "ok"]
    metrics = {}
    cols = list(df.columns)
    skip = {*cols[: cols.index("seed") + 1], "elapsed_s"}  # the case id, parameters and seed
    for c in cols:
        if c in skip or df[c].dtype.kind not in "fi":
            continue
        v = ok[c].astype("float64")
        v = v[v.notna()]
        if len(v):
            metrics[c] = {"mean": float(v.mean()), "min": float(v.min()), "max": float(v.max())}
    errors = df.loc[df["status"] != "ok", "error"].astype(str).head(5).tolist()
    return {
        "cases": len(df),
        "ok": len(ok),
        "failed": len(df) - len(ok),
        "metrics": metrics,
        "errors": errors,
    }


def _fmt(v: float) -> str:
    return f"{v:10.4g}" if math.isfinite(v) else f"{v!s:>10}"


def command(args) -> int:
    """``hystcomp sweep SPEC -o RESULTS [--scheduler ADDRESS] [--workers N]``.

    Parameters
    ----------
    args : argparse.Namespace
        ``spec``, ``output``, ``scheduler``, ``workers``, ``seed``,
        ``no_progress``, ``json``.

    Returns
    -------
    int
        0 (failed cases are rows of the table, listed in the summary), or 130
        when interrupted (Ctrl-C), the finished cases kept in the results file.

    Raises
    ------
    ParameterError
        A bad spec file, or ``--workers`` given with ``--scheduler``.
    """
    from ._engine import run  # deferred: the command line loads lazily

    task, cases, seed = load_spec(args.spec)
    if args.scheduler is not None and args.workers is not None:
        raise ParameterError("--workers: the local engine's processes; not with --scheduler")
    try:
        df = run(
            task,
            cases,
            client=args.scheduler,
            results=args.output,
            progress=not args.no_progress,
            seed=seed,
            workers=args.workers,
        )
    except KeyboardInterrupt:
        print(
            f"hystcomp sweep: interrupted; the finished cases are kept in {args.output} "
            "(run the same command again to resume)",
            file=sys.stderr,
        )
        return 130
    s = summary(df)
    if args.json:
        print(json.dumps({**s, "results": str(args.output)}, indent=1))
        return 0
    lines = [
        f"{s['cases']} cases: {s['ok']} ok, {s['failed']} failed; table in {args.output}",
        f"{'metric':<24}{'mean':>10}{'min':>10}{'max':>10}",
    ]
    for name, m in s["metrics"].items():
        lines.append(f"{name:<24}{_fmt(m['mean'])}{_fmt(m['min'])}{_fmt(m['max'])}")
    for e in s["errors"]:
        lines.append(f"error: {e}")
    print("\n".join(lines))
    return 0
