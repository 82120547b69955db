"""Running a sweep: one case in a worker (:func:`call`), the local process pool,
the Dask engine, and :func:`run` that ties them to the results table."""

from __future__ import annotations

import contextlib
import ctypes
import hashlib
import os
import pickle
import signal
import socket
import threading
import time
from collections.abc import Callable, Iterator, Mapping
from concurrent.futures import FIRST_COMPLETED, ProcessPoolExecutor, wait
from concurrent.futures.process import BrokenProcessPool
from typing import Any

from .._errors import ParameterError
from .._progress import NO_PROGRESS_ENV
from . import _table
from ._cases import REPLICATE, RESERVED, Cases, scalar, task_name

ONE_THREAD = {
    "OPENBLAS_NUM_THREADS": "1",
    "OMP_NUM_THREADS": "1",
    "MKL_NUM_THREADS": "1",
    "HYSTCOMP_THREADS": "1",
    NO_PROGRESS_ENV: "1",
}
"""The environment of every worker, for each variable the user has not set:
cases run side by side, one thread each, instead of threads competing, and no
progress bar of their own."""

POOL_RESTARTS = 3
"""How many times the local engine restarts its pool after a worker process
died; the cases still unfinished then become error rows."""

DASK_EXTRA = "pip install 'hystcomp[dask]'"


def _metrics(out: Any, params: Mapping[str, Any]) -> dict[str, Any]:
    """A task's return value checked: a dict of scalars whose names are not
    parameters or table columns."""
    if not isinstance(out, Mapping):
        raise TypeError(f"the task returned {type(out).__name__}; expected a dict of scalars")
    metrics = {}
    for k, v in out.items():
        if not isinstance(k, str) or not k:
            raise TypeError(f"the task returned a metric named {k!r}; expected a string")
        if k in RESERVED or k in params:
            raise TypeError(
                f"the task returned a metric named {k!r}, which is a parameter or a column "
                f"of the table ({', '.join(RESERVED)})"
            )
        try:
            metrics[k] = scalar(k, v)
        except ParameterError as exc:
            raise TypeError(f"the task returned a non-scalar metric: {exc}") from None
    return metrics


def call(task: Callable | str, cid: str, params: dict[str, Any], seed: int) -> dict[str, Any]:
    """Run one case, in a worker: ``task(**params, seed=seed)``, timed.

    Whatever the task raises (an ``Exception``) becomes an error row; the
    result row has the case id, the metrics, ``status``, ``error``,
    ``elapsed_s`` and ``worker`` (``host/pid``).

    Parameters
    ----------
    task : callable or str
        The task, or the name of a built-in one.
    cid : str
        The case id.
    params : dict
        The case's parameters.
    seed : int
        The case's seed.

    Returns
    -------
    dict
        The row's computed columns (the parameters and seed are added by the
        caller).
    """
    for k, v in ONE_THREAD.items():  # a worker that the pool did not start (Dask)
        os.environ.setdefault(k, v)
    t0 = time.perf_counter()
    try:
        if isinstance(task, str):
            from . import TASKS  # deferred: the package loads its tasks (they import the studies)

            task = TASKS[task]
        args = {k: v for k, v in params.items() if k != REPLICATE}
        row = _metrics(task(**args, seed=seed), params)
        row.update(status="ok", error=None)
    except Interrupted:
        raise
    except BaseException as exc:  # a failing case is a row, not a crashed sweep,
        # also when the task raises SystemExit or KeyboardInterrupt itself
        row = {"status": "error", "error": f"{type(exc).__name__}: {exc}"}
    row.update(
        case=cid,
        elapsed_s=time.perf_counter() - t0,
        worker=f"{socket.gethostname()}/{os.getpid()}",
    )
    return row


class Interrupted(BaseException):
    """Raised in a local worker by a real interrupt (SIGINT), so that it stops
    the sweep, whereas a task that raises ``KeyboardInterrupt`` or
    ``SystemExit`` by itself gets an error row."""


def _on_sigint(signum, frame):
    raise Interrupted("interrupted")


def _worker_init(parent: int) -> None:
    """Set up a local worker process: it dies with its parent (Linux's
    ``PR_SET_PDEATHSIG``, and a thread that watches the parent elsewhere and as
    a backstop), and a real interrupt raises :class:`Interrupted`."""
    signal.signal(signal.SIGINT, _on_sigint)
    try:
        libc = ctypes.CDLL(None, use_errno=True)
        libc.prctl(1, signal.SIGKILL, 0, 0, 0)  # PR_SET_PDEATHSIG = 1
    except (OSError, AttributeError):  # not Linux: the watcher thread alone
        pass
    if os.getppid() != parent:  # the parent died before prctl took effect
        os._exit(1)

    def watch() -> None:
        while True:
            time.sleep(1.0)
            if os.getppid() != parent:
                os._exit(1)

    threading.Thread(target=watch, name="hystcomp-sweep-parent-watch", daemon=True).start()


def _error_row(cid: str, message: str) -> dict[str, Any]:
    return {"case": cid, "status": "error", "error": message}


@contextlib.contextmanager
def _one_thread_environ() -> Iterator[None]:
    """``ONE_THREAD`` in ``os.environ`` (for the variables not already set)
    while the pool starts its processes, which inherit it."""
    added = {k: v for k, v in ONE_THREAD.items() if k not in os.environ}
    os.environ.update(added)
    try:
        yield
    finally:
        for k in added:
            os.environ.pop(k, None)


def _local(task, todo, workers: int | None) -> Iterator[dict[str, Any]]:
    """The local engine: a pool of ``workers`` processes (spawned, so that
    each starts with the one-thread environment), rows as cases finish. A pool
    broken by a dying worker is restarted (up to :data:`POOL_RESTARTS` times)
    for the cases it had not finished."""
    import multiprocessing  # deferred: only the local engine needs it

    workers = workers or os.cpu_count() or 1
    pending = list(todo)
    for _ in range(POOL_RESTARTS + 1):
        if not pending:
            return
        broken = []
        with _one_thread_environ():
            pool = ProcessPoolExecutor(
                max_workers=min(workers, len(pending)),
                mp_context=multiprocessing.get_context("spawn"),
                initializer=_worker_init,
                initargs=(os.getpid(),),
            )
            try:
                futures = {pool.submit(call, task, *case): case for case in pending}
                while futures:
                    done, _ = wait(futures, return_when=FIRST_COMPLETED)
                    for f in done:
                        case = futures.pop(f)
                        try:
                            row = f.result()
                        except BrokenProcessPool:
                            broken.append(case)
                            continue
                        except Interrupted:  # Ctrl-C reached the worker too
                            raise KeyboardInterrupt from None
                        except Exception as exc:  # e.g. the task cannot be unpickled there
                            row = _error_row(case[0], f"{type(exc).__name__}: {exc}")
                        yield row
            finally:
                pool.shutdown(wait=True, cancel_futures=True)
        pending = broken
    for cid, _, _ in pending:
        yield _error_row(
            cid,
            f"BrokenProcessPool: a worker process died running this case or beside it, "
            f"{POOL_RESTARTS + 1} times",
        )


def _dask_client(client):
    """``client`` as a ``dask.distributed.Client`` (an address string opens
    one) and whether this call owns it."""
    try:
        from dask import distributed  # deferred: optional
    except ImportError:
        raise ParameterError(
            "client: the Dask engine needs dask.distributed, which is not installed; "
            f"install the extra: {DASK_EXTRA} (or pass client=None for the local engine)"
        ) from None
    if isinstance(client, str):
        try:
            return distributed.Client(client, timeout="10s"), True
        except OSError as exc:
            raise ParameterError(
                f"client: cannot reach a Dask scheduler at {client!r} ({exc})"
            ) from None
    if isinstance(client, distributed.Client):
        return client, False
    raise ParameterError(
        f"client: expected None, a dask.distributed.Client or a scheduler address, got "
        f"{type(client).__name__}"
    )


def _dask(task, todo, client) -> Iterator[dict[str, Any]]:
    """The Dask engine: one task per case, keyed by the task and case id, so
    a case is never computed twice at once. Cases lost with a worker are
    recomputed by the scheduler (its ``distributed.scheduler.allowed-failures``);
    one that kills every worker it runs on ends as a ``KilledWorker`` error row."""
    from dask import distributed  # deferred: optional

    token = hashlib.sha256(pickle.dumps(task)).hexdigest()[:12]
    futures = {
        client.submit(call, task, cid, params, seed, key=f"sweep-{token}-{cid}", pure=False): cid
        for cid, params, seed in todo
    }
    seen = set()
    try:
        for f in distributed.as_completed(list(futures)):
            cid = futures[f]
            if cid in seen:
                continue
            seen.add(cid)
            try:
                row = f.result()
            except Exception as exc:  # KilledWorker, or a worker-side failure outside call
                row = _error_row(cid, f"{type(exc).__name__}: {exc}")
            f.release()
            yield row
    finally:
        client.cancel([f for f, cid in futures.items() if cid not in seen])


def _check_task(task) -> Callable | str:
    if isinstance(task, str):
        from . import TASKS  # deferred: the package loads its tasks (they import the studies)

        if task not in TASKS:
            raise ParameterError(
                f"task: expected a function or a built-in task ({', '.join(TASKS)}), got {task!r}"
            )
        return task
    if not callable(task):
        raise ParameterError(f"task: expected a function or a built-in task name, got {task!r}")
    try:
        pickle.dumps(task)
    except Exception as exc:
        raise ParameterError(
            f"task: expected a picklable function (defined at the top level of a module, "
            f"so that worker processes can import it), got {task!r} ({exc})"
        ) from None
    return task


def run(
    task: Callable | str,
    cases,
    client=None,
    results=None,
    progress: bool = True,
    seed: int = 0,
    workers: int | None = None,
    batch_s: float = 5.0,
):
    """Run ``task`` on every case and return the table, one row per case.

    ``task(**params, seed=seed)`` returns a dict of scalar metrics; it runs in
    worker processes: locally (``client=None``, a process pool of ``workers``
    processes, default one per core) or on a Dask cluster. Workers run with
    one BLAS thread and ``HYSTCOMP_THREADS=1`` unless these variables are
    already set. Both engines give the same table, bit for bit, but for
    ``elapsed_s`` and ``worker``.

    With ``results``, the table is also a file: cases already in it are not
    run again, and it is rewritten (atomically) as cases finish, at most every
    ``batch_s`` seconds, and at the end; an interrupted sweep (Ctrl-C, a lost
    client) keeps every finished case there. Rows of other cases already in
    the file stay in it; the returned table has only ``cases``.

    Parameters
    ----------
    task : callable or str
        A picklable function, or ``"repetitive"``, ``"iterative"`` or ``"fit"``
        (see :mod:`hystcomp.sweep`).
    cases : Cases or list of dict
        The cases (:func:`grid`, :func:`sample`, their products, or dicts).
    client : dask.distributed.Client or str, optional
        A Dask client, or a scheduler address (``"tcp://host:8786"``) to
        connect to (``None``: the local engine).
    results : str or pathlib.Path, optional
        The results file: ``.csv`` for CSV, else Parquet (CSV beside it,
        with a warning, when pyarrow is missing).
    progress : bool, optional
        Show a progress bar (done, failed, rate, remaining) on stderr.
    seed : int, optional
        Seed of the cases that have none (a grid's): a case gets
        :func:`case_seed(seed, params) <hystcomp.sweep.case_seed>`, which
        depends on its parameters only, not on its position.
    workers : int, optional
        Processes of the local engine (``None``: ``os.cpu_count()``).
    batch_s : float, optional
        Longest time between two writes of ``results``, seconds.

    Returns
    -------
    pandas.DataFrame
        Columns ``case``, ``task`` (:func:`~hystcomp.sweep.task_name`), the
        parameters, ``seed``, the metrics, ``status``
        ("ok" or "error"), ``error`` (the message), ``elapsed_s`` and
        ``worker``; rows in case-id order.

    Raises
    ------
    ParameterError
        An unknown or unpicklable task, bad cases (repeated, reserved names),
        a bad ``seed``, ``workers`` or ``client``, the Dask engine without
        dask installed, or a ``results`` file that is not a sweep's table.
    ReadOnlyFileError
        ``results`` is write-protected.
    """
    from tqdm.auto import tqdm  # deferred: slow to import

    task = _check_task(task)
    name = task_name(task)
    if not isinstance(cases, Cases):
        if isinstance(cases, Mapping):
            raise ParameterError("cases: expected a sequence of cases, got one dict")
        cases = Cases(cases)
    resolved = cases.resolved(seed, name)
    if workers is not None and (
        isinstance(workers, bool) or not isinstance(workers, int) or workers < 1
    ):
        raise ParameterError(f"workers: expected a number of processes >= 1, got {workers!r}")
    if workers is not None and client is not None:
        raise ParameterError(
            "workers: the number of local processes; with a Dask client the cluster's "
            "workers run the cases (leave workers=None)"
        )
    params_of = {cid: (p, s) for cid, p, s in resolved}
    names = cases.names

    path = fmt = None
    done: dict[str, dict[str, Any]] = {}
    if results is not None:
        from ..io import check_target  # deferred: keeps import hystcomp.sweep light

        path, fmt = _table.results_path(results)
        if not path.parent.is_dir():
            raise ParameterError(f"results: the folder {path.parent} does not exist")
        check_target(path, False)
        done = {r["case"]: r for r in _table.read(path, fmt)}
    todo = [c for c in resolved if c[0] not in done]
    rows = dict(done)
    failed = sum(1 for cid in params_of if cid in done and done[cid].get("status") != "ok")

    def table(ids):
        return _table.frame([rows[c] for c in ids if c in rows], names)

    def save():
        if path is not None:
            _table.write(table(rows), path, fmt)

    owned = False
    if client is not None:
        client, owned = _dask_client(client)
    engine = _local(task, todo, workers) if client is None else _dask(task, todo, client)
    bar = tqdm(
        total=len(resolved),
        initial=len(resolved) - len(todo),
        disable=not progress,
        unit="case",
        desc="sweep",
    )
    last = time.monotonic()
    unsaved = False
    try:
        for row in engine:
            cid = row["case"]
            p, s = params_of[cid]
            rows[cid] = {"case": cid, "task": name, **p, "seed": s, **row}
            failed += row["status"] != "ok"
            bar.update(1)
            bar.set_postfix(failed=failed, refresh=False)
            unsaved = True
            if path is not None and time.monotonic() - last >= batch_s:
                save()
                last, unsaved = time.monotonic(), False
    finally:
        bar.close()
        engine.close()
        if owned:
            client.close()
        if unsaved or (path is not None and not path.exists()):
            save()
    return table(params_of)
