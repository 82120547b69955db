"""Recording reader benchmark: time and peak memory of ``load_recording`` on CSV
files of growing size, beside ``numpy.loadtxt`` of the same file (the baseline,
measured in the same run), each in a fresh process.

Run: ``python benchmarks/recording.py [--rows N ...]``. The files are written to a
temporary folder and removed afterwards.
"""

from __future__ import annotations

import argparse
import io
import json
import os
import subprocess
import sys
import tempfile

import numpy as np

from hystcomp.io import atomic_write


def write_csv(path: str, rows: int) -> None:
    """A ``t,u,y`` recording of ``rows`` samples."""
    t = np.arange(rows) * 1e-4
    u = 2.0 * np.sin(2 * np.pi * t)
    y = 0.8 * u + 0.01 * np.cos(7 * t)
    text = io.StringIO()
    np.savetxt(text, np.column_stack([t, u, y]), delimiter=",", header="t,u,y", comments="")
    atomic_write(path, text.getvalue())


def child(reader: str, path: str) -> None:
    import resource
    import time

    import hystcomp

    before = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss
    t0 = time.perf_counter()
    if reader == "load_recording":
        rec = hystcomp.load_recording(path)
        n = len(rec)
    else:
        n = np.loadtxt(path, delimiter=",", skiprows=1).shape[0]
    dt = time.perf_counter() - t0
    peak = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss
    print(json.dumps({"s": dt, "before_mb": before / 1024, "peak_mb": peak / 1024, "rows": n}))


def main(argv: list[str] | None = None) -> int:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--rows", type=int, nargs="+", default=[100_000, 400_000, 1_600_000])
    args = p.parse_args(argv)
    print(
        f"{'rows':>10} {'file MB':>8} {'reader':<15} {'time s':>7} {'peak MB':>8} "
        f"{'over before':>11} {'x file':>7}"
    )
    with tempfile.TemporaryDirectory() as tmp:
        for rows in args.rows:
            path = os.path.join(tmp, f"rec{rows}.csv")
            # written by a child: Linux keeps a process's peak RSS across exec, so
            # the children measured below must not inherit this one's
            subprocess.run([sys.executable, __file__, "--write", path, str(rows)], check=True)
            size = os.path.getsize(path) / 1e6
            for reader in ("numpy.loadtxt", "load_recording"):
                out = subprocess.run(
                    [sys.executable, __file__, "--child", reader, path],
                    capture_output=True,
                    text=True,
                    check=True,
                )
                r = json.loads(out.stdout.strip().splitlines()[-1])
                extra = r["peak_mb"] - r["before_mb"]
                print(
                    f"{rows:>10} {size:8.1f} {reader:<15} {r['s']:7.2f} {r['peak_mb']:8.0f} "
                    f"{extra:11.0f} {extra / size:7.1f}"
                )
    return 0


if __name__ == "__main__":
    if len(sys.argv) > 1 and sys.argv[1] == "--child":
        child(sys.argv[2], sys.argv[3])
    elif len(sys.argv) > 1 and sys.argv[1] == "--write":
        write_csv(sys.argv[2], int(sys.argv[3]))
    else:
        sys.exit(main())
