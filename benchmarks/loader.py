"""Model-file loader benchmark: hostile and large files of up to 64 MiB, loaded from
Python (``hystcomp.loads``) and from C (``hystcomp_model_kind_buffer`` and
``hystcomp_preisach_load_buffer`` through the shared library). Target: linear
time, under 2 s and under 1 GiB peak memory for any 64 MiB input.

Run: ``python benchmarks/loader.py`` (builds the C library with cargo if needed).
Each case runs in a fresh process, so its peak resident memory (``ru_maxrss``)
is its own; the table prints that peak beside the same process's peak before
loading (the interpreter, numpy and hystcomp imported, the input built), and the
wall time of the load alone. The baseline row reads the same bytes with
``json.loads`` (the standard library's C parser, which checks nothing).
"""

from __future__ import annotations

import ctypes
import json
import subprocess
import sys
from pathlib import Path

REPO = Path(__file__).resolve().parents[1]
MIB = 1024 * 1024
LIMIT = 64 * MIB


def _pad(head: str, body: str, tail: str) -> bytes:
    """``head + body * k + tail`` as large as fits in 64 MiB."""
    k = (LIMIT - len(head) - len(tail)) // len(body)
    return (head + body * k + tail).encode()


LEVELS = 4096


def _preisach() -> bytes:
    """A valid Preisach model of the most levels allowed (about 58 MiB)."""
    rows = (
        "[" + ",".join(["1e-3"] * (i + 1) + ["0"] * (LEVELS - i - 1)) + "]" for i in range(LEVELS)
    )
    grid = "[" + ",".join(rows) + "]"
    return (
        '{"schema": 1, "kind": "Preisach", "params": {"weights": '
        + grid
        + ', "u_min": 0, "u_max": 1}}'
    ).encode()


ENV = '{"schema": 1, "kind": "Play", "params": {"r": 1, "initial": 0}, "x": "'
CASES = {
    "one 64 MiB string": lambda: _pad(ENV, "a", '"}'),
    'escaped quotes \\" x 32 M': lambda: _pad(ENV, '\\"', '"}'),
    "64 MiB of spaces": lambda: _pad("", " ", "{}"),
    "numbers in a composite": lambda: _pad(
        '{"schema": 1, "kind": "Cascade", "params": {"G": {}, "H": [', "1.5,", "0]}}"
    ),
    "short strings in a composite": lambda: _pad(
        '{"schema": 1, "kind": "Cascade", "params": {"G": {}, "H": [', '"ab",', '""]}}'
    ),
    "numbers in a P-I": lambda: _pad(
        '{"schema": 1, "kind": "PrandtlIshlinskii", "params": {"weights": [], "thresholds": [',
        "1.5,",
        "0]}}",
    ),
    "unclosed lists": lambda: _pad("", "[", ""),
    f"valid Preisach, {LEVELS} levels": _preisach,
}
"""The inputs by name, each built on demand (close to 64 MiB)."""


def _capi() -> ctypes.CDLL:
    target = REPO / "target"
    subprocess.run(
        ["cargo", "build", "--release", "-q", "-p", "hystcomp-capi"], cwd=REPO, check=True
    )
    lib = ctypes.CDLL(str(target / "release" / "libhystcomp_capi.so"))
    lib.hystcomp_model_kind_buffer.argtypes = [ctypes.c_char_p, ctypes.c_size_t, ctypes.c_void_p]
    lib.hystcomp_preisach_load_buffer.argtypes = [
        ctypes.c_char_p,
        ctypes.c_size_t,
        ctypes.c_void_p,
    ]
    lib.hystcomp_preisach_free.argtypes = [ctypes.c_void_p]
    lib.hystcomp_last_error_message.restype = ctypes.c_char_p
    return lib


def child(loader: str, name: str) -> None:
    """Load one case in this process; print a JSON line of the measurements."""
    import resource
    import time

    import hystcomp

    data = CASES[name]()
    lib = _capi() if loader == "C" else None
    before = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss
    t0 = time.perf_counter()
    outcome = "loaded"
    if loader == "python":
        try:
            hystcomp.loads(data)
        except hystcomp.ModelFileError as exc:
            outcome = "refused: " + str(exc)[:60]
    elif loader == "json.loads":
        try:
            json.loads(data)
        except (ValueError, RecursionError) as exc:
            outcome = "refused: " + str(exc)[:60]
    else:
        kind = ctypes.c_int(0)
        r = lib.hystcomp_model_kind_buffer(data, len(data), ctypes.byref(kind))
        if r == 0 and kind.value == 4:  # a Preisach model: load it too
            h = ctypes.c_void_p()
            r = lib.hystcomp_preisach_load_buffer(data, len(data), ctypes.byref(h))
            if r == 0:
                lib.hystcomp_preisach_free(h)
        if r != 0:
            outcome = "refused: " + lib.hystcomp_last_error_message().decode()[:60]
    dt = time.perf_counter() - t0
    after = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss
    print(
        json.dumps({"s": dt, "before_mb": before / 1024, "peak_mb": after / 1024, "out": outcome})
    )


def main() -> int:
    rows = []
    worst_s, worst_mb = 0.0, 0.0
    for name in CASES:
        for loader in ("json.loads", "python", "C"):
            proc = subprocess.run(
                [sys.executable, __file__, "--child", loader, name],
                capture_output=True,
                text=True,
                check=False,
            )
            if proc.returncode != 0:
                print(proc.stderr[-2000:], file=sys.stderr)
                rows.append((name, loader, float("nan"), float("nan"), float("nan"), "crashed"))
                continue
            r = json.loads(proc.stdout.strip().splitlines()[-1])
            rows.append((name, loader, r["s"], r["before_mb"], r["peak_mb"], r["out"]))
            if loader != "json.loads":
                worst_s = max(worst_s, r["s"])
                worst_mb = max(worst_mb, r["peak_mb"])
    print(
        f"{'input (64 MiB)':<32} {'loader':<10} {'time s':>7} {'RSS before':>10} "
        f"{'peak MB':>8}  outcome"
    )
    for name, loader, s, before, peak, out in rows:
        print(f"{name:<32} {loader:<10} {s:7.3f} {before:10.0f} {peak:8.0f}  {out}")
    ok = worst_s < 2.0 and worst_mb < 1024
    print(
        f"\nhystcomp worst case: {worst_s:.2f} s, {worst_mb:.0f} MB peak "
        f"(target: < 2 s, < 1024 MB): {'met' if ok else 'NOT met'}"
    )
    return 0 if ok else 1


if __name__ == "__main__":
    if len(sys.argv) > 1 and sys.argv[1] == "--child":
        child(sys.argv[2], sys.argv[3])
    else:
        sys.exit(main())
