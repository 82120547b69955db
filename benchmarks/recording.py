"""Recording reader benchmark: time and peak memory of ``load_recording`` on CSV
files of growing size (up to 1 GB), beside ``pandas.read_csv`` (its default C
engine, no options: the target is within 1.5 times its time) and
``numpy.loadtxt`` of the same file, all measured in the same run, each read in a
fresh process. Targets: time at most 1.5 x ``pandas.read_csv``'s, peak memory
at most 2 x the file's size.

Run: ``python benchmarks/recording.py [--mb 16 128 1024] [--repeats 1]``. The
files (``t,u,y`` columns of 9 significant digits, as a data logger writes them)
are written to a temporary folder and removed afterwards. Time is wall time of
the read alone (pandas, pyarrow and ``hystcomp.io`` imported before it); memory is the
process's peak resident size (``ru_maxrss``) above its size before the read,
in MB and as a multiple of the file's size. Every reader's numbers are checked
against ``load_recording``'s in the run: a disagreement stops it.
"""

from __future__ import annotations

import argparse
import json
import math
import os
import subprocess
import sys
import tempfile

READERS = ("load_recording", "pandas.read_csv", "numpy.loadtxt")
TARGET_TIME = 1.5
"""``load_recording``'s time, at most this many times ``pandas.read_csv``'s."""
TARGET_MEMORY = 2.0
"""``load_recording``'s peak memory above the start, at most this many times the file's size."""


def write_csv(path: str, megabytes: float) -> None:
    """A ``t,u,y`` recording of about ``megabytes`` MB, written in blocks."""
    import io

    import numpy as np

    from hystcomp.io import atomic_write

    rows = max(int(megabytes * 1e6 / 33), 10)  # about 33 bytes a row
    text = io.StringIO()
    text.write("t,u,y\n")
    for start in range(0, rows, 1 << 20):
        t = np.arange(start, min(start + (1 << 20), rows)) * 1e-4
        u = 2.0 * np.sin(2 * np.pi * t)
        y = 0.8 * u + 0.01 * np.cos(7 * t)
        np.savetxt(text, np.column_stack([t, u, y]), delimiter=",", fmt="%.9g")
    atomic_write(path, text.getvalue())


def child(reader: str, path: str) -> None:
    """Read ``path`` with ``reader`` and print time, memory and a checksum (JSON)."""
    import resource
    import time

    import numpy as np
    import pandas as pd

    try:
        import pyarrow  # noqa: F401  # imported before the read, as pandas is
    except ImportError:
        pass
    import hystcomp

    load_recording = hystcomp.load_recording  # imports hystcomp.io, as pandas' readers are
    before = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss
    t0 = time.perf_counter()
    if reader == "load_recording":
        rec = load_recording(path, max_bytes=os.path.getsize(path))
        u, y = rec.u, rec.y
    elif reader == "pandas.read_csv":
        df = pd.read_csv(path)
        u, y = df["u"].to_numpy(), df["y"].to_numpy()
    else:
        data = np.loadtxt(path, delimiter=",", skiprows=1)
        u, y = data[:, 1], data[:, 2]
    seconds = time.perf_counter() - t0
    peak = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss
    out = {"s": seconds, "extra_mb": (peak - before) / 1024, "rows": int(u.size)}
    out["sum"] = [float(np.sum(u)), float(np.sum(y))]
    print(json.dumps(out))


def _measure(reader: str, path: str, repeats: int) -> dict:
    best = None
    for _ in range(repeats):
        proc = subprocess.run(
            [sys.executable, __file__, "--child", reader, path],
            capture_output=True,
            text=True,
            check=True,
        )
        r = json.loads(proc.stdout.strip().splitlines()[-1])
        best = r if best is None or r["s"] < best["s"] else best
    return best


def run(sizes_mb: list[float], repeats: int = 1, readers=READERS) -> list[dict]:
    """One row per file size and reader: ``mb`` (file size), ``reader``, ``s``
    (best of ``repeats``), ``extra_mb``, ``x_file`` (memory over file size),
    ``x_pandas`` (time over ``pandas.read_csv``'s, when it ran) and ``rows``."""
    rows = []
    with tempfile.TemporaryDirectory() as tmp:
        for mb in sizes_mb:
            path = os.path.join(tmp, f"rec{mb:g}MB.csv")
            # written by a child: Linux keeps a process's peak RSS across exec, so
            # the readers measured below must not inherit this one's
            subprocess.run([sys.executable, __file__, "--write", path, str(mb)], check=True)
            size = os.path.getsize(path) / 1e6
            # the readers take turns, repeat by repeat, so that a shared machine's
            # load falls on each of them alike
            got: dict[str, dict] = {}
            for _ in range(repeats):
                for reader in readers:
                    r = _measure(reader, path, 1)
                    if reader not in got or r["s"] < got[reader]["s"]:
                        got[reader] = r
            ref = got[readers[0]]
            for reader, r in got.items():
                same = all(
                    math.isclose(a, b, rel_tol=1e-12)
                    for a, b in zip(r["sum"], ref["sum"], strict=True)
                )
                if r["rows"] != ref["rows"] or not same:
                    raise RuntimeError(
                        f"{reader} read {r['rows']} rows summing to {r['sum']}; "
                        f"{readers[0]} read {ref['rows']} summing to {ref['sum']}"
                    )
            base = got.get("pandas.read_csv")
            for reader, r in got.items():
                row = dict(mb=size, reader=reader, s=r["s"], extra_mb=r["extra_mb"])
                row.update(x_file=r["extra_mb"] * 1.048576 / size, rows=r["rows"])
                row["x_pandas"] = None if base is None else r["s"] / base["s"]
                rows.append(row)
    return rows


def report(rows: list[dict]) -> str:
    """The table of :func:`run`'s rows, with the targets' verdicts."""
    out = [
        f"{'file MB':>8} {'rows':>10} {'reader':<16} {'time s':>7} {'x pandas':>8} "
        f"{'peak MB':>8} {'x file':>6}  target"
    ]
    for r in rows:
        xp = "" if r["x_pandas"] is None else f"{r['x_pandas']:.2f}"
        verdict = ""
        if r["reader"] == "load_recording":
            ok_t = r["x_pandas"] is None or r["x_pandas"] <= TARGET_TIME
            ok_m = r["x_file"] <= TARGET_MEMORY
            verdict = "ok" if ok_t and ok_m else "MISSED " + ("time" if not ok_t else "memory")
        out.append(
            f"{r['mb']:8.1f} {r['rows']:>10} {r['reader']:<16} {r['s']:7.2f} {xp:>8} "
            f"{r['extra_mb']:8.0f} {r['x_file']:6.2f}  {verdict}"
        )
    return "\n".join(out)


def main(argv: list[str] | None = None) -> int:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--mb", type=float, nargs="+", default=[16, 128, 1024], help="file sizes, MB")
    p.add_argument("--repeats", type=int, default=1, help="reads per reader and size (best)")
    p.add_argument(
        "--readers", nargs="+", choices=READERS, default=list(READERS), help="readers to time"
    )
    args = p.parse_args(argv)
    readers = ["load_recording", *(r for r in args.readers if r != "load_recording")]
    print(report(run(args.mb, args.repeats, tuple(readers))))
    return 0


if __name__ == "__main__":
    if len(sys.argv) > 1 and sys.argv[1] == "--child":
        child(sys.argv[2], sys.argv[3])
    elif len(sys.argv) > 1 and sys.argv[1] == "--write":
        write_csv(sys.argv[2], float(sys.argv[3]))
    else:
        sys.exit(main())
