"""The benchmark suite: ``python benchmarks/suite.py`` (``make bench``).

Prints two tables, all measured in the same run on the same input:

1. Throughput (samples per second) of every operator through the Python API
   (the Rust core) and through the C block function, as a fraction of a
   memory-streaming baseline (``np.multiply(a, 2.0, out=b)`` over an array of
   the same length: one read and one write of a double per sample, the least a
   block operator must move), and the same work done by the alternatives a user
   would otherwise write — a numpy loop over samples vectorised over the plays,
   a pure-Python loop, numba (when installed) and python-control's
   ``friction_backlash_nonlinearity`` (the play; a P-I operator is a weighted
   sum of them) — given as ratios (hystcomp / alternative, so 100x means
   hystcomp is 100 times faster). The Preisach rows (L = 50, 100, 400, 1000)
   compare with the naive relay grid (numpy vectorised over the relays, and
   numba), the closed-loop rows (PID + G; PID + RC + H^-1 + (H, G) on Shan & Leang's
   built-in stage) with the same loop in pure Python and, for the linear loop,
   python-control's ``forced_response``. Slow alternatives run on a shorter
   input; every alternative's output is checked against hystcomp's (a
   disagreement stops the run).
2. Per-step latency (median and 99.9th percentile) of the C step functions,
   measured by ``examples/c/bench_step.c`` with ``clock_gettime`` over batches;
   the program is built with cargo and the system C compiler (source checkouts
   only; otherwise the table is skipped with a note).

Every time is the best of several repeats (the least-disturbed run, as
``timeit`` advises), in CPU time of the calling thread (``time.thread_time``:
on a shared machine, time other processes take the core away does not count;
the C latencies are wall time). Options: ``--quick`` (short inputs, for tests),
``--no-c`` (skip the C build), ``--json PATH`` (also write the numbers, with
the machine, the date and the versions). For one-core numbers run
``OPENBLAS_NUM_THREADS=1 python benchmarks/suite.py``. ``make perf-docs`` runs
it into ``benchmarks/results/latest.json`` and renders docs/performance.md's
tables from that file (``benchmarks/perf_docs.py``, which also formats what
this prints).
"""

from __future__ import annotations

import argparse
import json
import os
import shutil
import subprocess
import sys
import time
from collections.abc import Callable
from dataclasses import dataclass, field
from pathlib import Path

import _timing
import numpy as np
import perf_docs

import hystcomp
from hystcomp.control._loop import _operator_core
from hystcomp.io import atomic_write
from hystcomp.stages import SHAN_LEANG_PI, repetitive_stage

SEED_PI = SHAN_LEANG_PI
"""Shan & Leang's forward P-I model (n = 8), the model of every P-I row."""


def _input(n: int) -> np.ndarray:
    """A decaying sine of a few periods in volts: every play switches often."""
    t = np.arange(n) / n
    return 2.0 * (1.0 - 0.5 * t) * np.sin(2 * np.pi * 37.0 * t)


def _clock() -> Callable[[], float]:
    """CPU time of this thread where the platform has it (every computation
    here runs on the calling thread, the Rust core included), so that other
    processes sharing the machine do not count; wall time otherwise."""
    try:
        time.thread_time()
        return time.thread_time
    except (AttributeError, OSError):  # pragma: no cover - platforms without it
        return time.perf_counter


_CLOCK = _clock()


def _best_time(fn: Callable[[], object], repeats: int) -> float:
    """Best of ``repeats`` after a warm-up (which compiles, for numba)."""
    return _timing.best_of(fn, repeats, _CLOCK, warmup=True)


def _rate(fn: Callable[[], object], samples: int, repeats: int) -> float:
    return samples / _best_time(fn, repeats)


# --- the alternatives -------------------------------------------------------


def _pi_numpy(thr, w, k, g0, g1, offset, u):
    """Loop over samples in Python, each step vectorised over the plays."""
    p = np.zeros_like(thr)
    out = np.empty_like(u)
    for i, x in enumerate(u):
        f = g0 * x + g1
        np.maximum(f - thr, np.minimum(f + thr, p), out=p)
        out[i] = offset + k * f + w @ p
    return out


def _pi_python(thr, w, k, g0, g1, offset, u):
    """Pure Python: floats and lists."""
    thr, w = list(map(float, thr)), list(map(float, w))
    p = [0.0] * len(thr)
    n = len(thr)
    out = []
    for x in u.tolist():
        f = g0 * x + g1
        v = offset + k * f
        for j in range(n):
            r = thr[j]
            q = p[j]
            if q > f + r:
                q = f + r
            if q < f - r:
                q = f - r
            p[j] = q
            v += w[j] * q
        out.append(v)
    return np.array(out)


def _pi_control(thr, w, k, g0, g1, offset, u):
    """python-control: one friction_backlash_nonlinearity (a play) per threshold."""
    import control  # deferred: python-control is optional

    plays = [control.friction_backlash_nonlinearity(2.0 * r) for r in thr]
    wl = list(map(float, w))
    out = []
    for x in u.tolist():
        f = g0 * x + g1
        out.append(offset + k * f + sum(wj * pl(f) for wj, pl in zip(wl, plays, strict=True)))
    return np.array(out)


def _numba_pi():
    try:
        import numba  # deferred: numba is optional
    except ImportError:
        return None

    @numba.njit(cache=False, fastmath=False)
    def pi(thr, w, k, g0, g1, offset, u):
        n = thr.shape[0]
        p = np.zeros(n)
        out = np.empty_like(u)
        for i in range(u.shape[0]):
            f = g0 * u[i] + g1
            v = offset + k * f
            for j in range(n):
                q = min(f + thr[j], p[j])
                q = max(f - thr[j], q)
                p[j] = q
                v += w[j] * q
            out[i] = v
        return out

    return pi


def _preisach_numpy(alpha, beta, w, u):
    """The relay sum ``v = sum w_ij R_ij`` over the grid's relays, vectorised
    over the relays, one Python iteration per sample (all relays start at -1)."""
    R = -np.ones_like(w)
    out = np.empty_like(u)
    for i, x in enumerate(u):
        R[x > alpha] = 1.0
        R[x < beta] = -1.0
        out[i] = w @ R
    return out


def _numba_preisach():
    try:
        import numba  # deferred: numba is optional
    except ImportError:
        return None

    @numba.njit(cache=False)
    def relays(alpha, beta, w, u):
        R = -np.ones_like(w)
        out = np.empty_like(u)
        for i in range(u.shape[0]):
            x = u[i]
            v = 0.0
            for k in range(w.shape[0]):
                if x > alpha[k]:
                    R[k] = 1.0
                elif x < beta[k]:
                    R[k] = -1.0
                v += w[k] * R[k]
            out[i] = v
        return out

    return relays


def _loop_python(G, pid, r):
    """The linear loop e = r - y, u = PID(e), y = G(u) (G strictly proper,
    direct form II transposed), in pure Python."""
    b, a = list(map(float, G.num)), list(map(float, G.den))
    n = len(b) - 1
    s = [0.0] * n
    kp, ki, kd = pid.kp, pid.ki, pid.kd
    integral = prev = 0.0
    out = []
    for x in r.tolist():
        y = s[0]  # b[0] = 0: no feedthrough
        e = x - y
        integral += e
        u = kp * e + ki * integral + kd * (e - prev)
        prev = e
        for i in range(1, n):
            s[i - 1] = s[i] + b[i] * u - a[i] * y
        s[n - 1] = b[n] * u - a[n] * y
        out.append(y)
    return np.array(out)


def _loop_control(G, pid, r):
    """python-control: the closed loop Gc G / (1 + Gc G) by forced_response."""
    import control  # deferred: python-control is optional

    Gc = pid.tf()
    C = control.tf(np.asarray(Gc.num), np.asarray(Gc.den), G.dt)
    P = control.tf(np.asarray(G.num), np.asarray(G.den), G.dt)
    T = control.feedback(C * P, 1)
    return control.forced_response(T, U=r).outputs


# --- the cases --------------------------------------------------------------


@dataclass
class Case:
    """One row: a hystcomp operator and the same work done other ways."""

    name: str
    c_name: str | None
    run: Callable[[np.ndarray], np.ndarray]
    input: np.ndarray
    # name -> (function of an input array, how many samples it gets)
    peers: dict[str, tuple[Callable[[np.ndarray], np.ndarray], int]] = field(default_factory=dict)
    notes: dict[str, str] = field(default_factory=dict)
    # What the alternatives must reproduce (default: ``run``).
    reference: Callable[[np.ndarray], np.ndarray] | None = None


def _pi_like(name, c_name, op, u, short, numba_pi, control_ok):
    thr, w = np.asarray(op.thresholds), np.asarray(op.weights)
    args = (thr, w, op.k, op.g0, op.g1, getattr(op, "offset", 0.0))
    case = Case(name, c_name, op.simulate, u)
    case.peers["numpy"] = (lambda x: _pi_numpy(*args, x), short)
    case.peers["python"] = (lambda x: _pi_python(*args, x), short)
    if numba_pi is not None:
        case.peers["numba"] = (lambda x: numba_pi(*args, x), u.size)
    if control_ok:
        case.peers["python-control"] = (lambda x: _pi_control(*args, x), short)
    return case


def cases(n: int, short: int) -> list[Case]:
    """Every benchmarked operator present in this hystcomp."""
    u = _input(n)
    numba_pi = _numba_pi()
    try:
        import control  # noqa: F401 (deferred: python-control is optional)

        control_ok = True
    except ImportError:
        control_ok = False
    out: list[Case] = []

    play = hystcomp.Play(0.5)
    as_pi = (np.array([0.5]), np.array([1.0]), 0.0, 1.0, 0.0, 0.0)
    c = Case("play r=0.5", "play", play.simulate, u)
    c.peers["python"] = (lambda x: _pi_python(*as_pi, x), short)
    if numba_pi is not None:
        c.peers["numba"] = (lambda x: numba_pi(*as_pi, x), n)
    if control_ok:
        c.peers["python-control"] = (lambda x: _pi_control(*as_pi, x), short)
    c.notes["numpy"] = "one play: nothing to vectorise"
    out.append(c)

    pi = hystcomp.PrandtlIshlinskii.exponential(**SEED_PI)
    v = pi.simulate(u)
    out.append(_pi_like("P-I n=8", "pi_n8", pi, u, short, numba_pi, control_ok))
    out.append(
        _pi_like(
            "P-I exact inverse n=8", "pi_inverse_n8", pi.inverse(), v, short, numba_pi, control_ok
        )
    )
    ip = hystcomp.InversePlay.exponential(
        n=8, rho=SEED_PI["rho"], lam=SEED_PI["lam"], delta=SEED_PI["delta"], k=1.26
    )
    out.append(
        _pi_like(
            "inverse-play n=8",
            "inverse_play_n8",
            ip.as_prandtl_ishlinskii(),
            v,
            short,
            numba_pi,
            control_ok,
        )
    )
    out[-1].run = ip.simulate

    if hasattr(hystcomp, "Preisach"):
        out.extend(_preisach_cases(u, short))
    if hasattr(hystcomp, "simulate_loop"):
        out.extend(_loop_cases(n, short, control_ok))
    return out


PREISACH = dict(u_min=-2.5, u_max=2.5, output_range=50.0, hysteresis_percent=12.0)
"""The Preisach rows' models: Gaussian grids of 12 % hysteresis (Leang & Devasia's stage)."""

PREISACH_LEVELS = (50, 100, 400, 1000)


def preisach_model(levels: int = 100, density: str = "cell"):
    """A Preisach model of the benchmark (L = 100 is also timed from C by bench_step)."""
    return hystcomp.Preisach.gaussian(levels=levels, **PREISACH, density=density)


def _preisach_cases(u, short) -> list[Case]:
    rows = []
    nb = _numba_preisach()
    for L in PREISACH_LEVELS:
        cell = preisach_model(L, "cell")
        relay = preisach_model(L, "relay")
        d = (relay.u_max - relay.u_min) / L
        i, j = np.tril_indices(L)
        alpha = relay.u_min + (i + 0.5) * d
        beta = relay.u_min + (j + 0.5) * d
        w = np.ascontiguousarray(relay.weights[i, j])
        c = Case(f"Preisach L={L} cell", "preisach" if L == 100 else None, cell.simulate, u)
        # The relay grid computes the "relay" density; it is checked against that.
        c.reference = relay.simulate
        m = max(50, min(short, int(2e7 / (L * L))))
        c.peers["numpy"] = (lambda x, a=alpha, b=beta, w=w: _preisach_numpy(a, b, w, x), m)
        if nb is not None:
            c.peers["numba"] = (lambda x, a=alpha, b=beta, w=w: nb(a, b, w, x), 4 * m)
        rows.append(c)
        if L == 100:
            v = 0.9 * cell.simulate(u)
            inv = Case(
                f"Preisach inverse L={L} cell", "preisach_inverse", cell.inverse().simulate, v
            )
            inv.notes["alternatives"] = "no plain numpy/numba inverse to compare with"
            rows.append(inv)
    return rows


def _loop_python_full(G, pid, rc, H, Hinv, r):
    """The loop PID + RC + H^-1 + (H, G) in pure Python, in the core's order."""
    b, a = list(map(float, G.num)), list(map(float, G.den))
    n = len(b) - 1
    s = [0.0] * n
    kp, ki, kd = pid.kp, pid.ki, pid.kd
    integral = prev = 0.0
    N, k_rc, (qa, qb), m1, m2 = rc.period, rc.k_rc, rc.q, rc.m1, rc.m2
    ring = [0.0] * (N - m1 + 1)
    head, a_lag, a_lead = 0, 0.0, 0.0

    def pi_maker(op):
        thr, w = list(map(float, op.thresholds)), list(map(float, op.weights))
        k, g0, g1, off = op.k, op.g0, op.g1, op.offset
        p = [0.0] * len(thr)

        def step(x):
            f = g0 * x + g1
            acc = 0.0
            for j, rj in enumerate(thr):
                q = p[j]
                q = f + rj if q > f + rj else q
                q = f - rj if q < f - rj else q
                p[j] = q
                acc += w[j] * q
            return off + k * f + acc

        return step

    ff, hy = pi_maker(Hinv), pi_maker(H)
    out = []
    L = len(ring)
    for x in r.tolist():
        y = s[0]
        e = x - y
        jj = head + m2
        if jj >= L:
            jj -= L
        a_lag = qa * ring[head] - qb * a_lag
        a_lead = qa * ring[jj] - qb * a_lead
        ring[head] = e + a_lag
        head = 0 if head + 1 == L else head + 1
        c = k_rc * a_lead
        ec = e + c
        integral += ec
        uc = kp * ec + ki * integral + kd * (ec - prev)
        prev = ec
        h = hy(ff(uc))
        for i in range(1, n):
            s[i - 1] = s[i] + b[i] * h - a[i] * y
        s[n - 1] = b[n] * h - a[n] * y
        out.append(y)
    return np.array(out)


def _loop_cases(n, short, control_ok) -> list[Case]:
    stage = repetitive_stage()
    pid = stage.paper_pid()
    G, H = stage.G, stage.H
    Hinv = H.inverse()
    dt = G.dt
    # A 10 Hz triangle of +-5 um at 10 kHz, and Shan & Leang's RC for it.
    t = np.arange(n) * dt
    r = 5.0 * (2.0 * np.abs(2.0 * ((t * 10.0) % 1.0) - 1.0) - 1.0)
    rc = hystcomp.RepetitiveControl.with_cutoff(1000, 1.5, 250.0, dt, m1=6, m2=0)
    rows = []
    lin = Case("loop PID + G (linear)", None, lambda x: hystcomp.simulate_loop(G, x, pid).y, r)
    lin.peers["python"] = (lambda x: _loop_python_full_linear(G, pid, x), short)
    if control_ok:
        lin.peers["python-control"] = (lambda x: _loop_control(G, pid, x), short)
    rows.append(lin)
    cores = (G._core, pid._core, rc._core, _operator_core("ff", Hinv), _operator_core("H", H))

    def full(x):
        # The core loop itself; hystcomp.simulate_loop adds rc_stability's
        # frequency-grid analysis (a fixed cost per call) on top.
        y, *_ = hystcomp._core.simulate_loop(
            cores[0],
            cores[1],
            x,
            rc=cores[2],
            feedforward=cores[3],
            hysteresis=cores[4],
            noise=None,
            bound=1e9,
        )
        return y

    f = Case(f"loop PID + RC + H^-1 + (H, G order {G.order})", None, full, r)
    f.peers["python"] = (lambda x: _loop_python_full(G, pid, rc, H, Hinv, x), short)
    f.notes["python-control"] = (
        "not run: input_output_response would carry the RC delay line (1000 values) and "
        "16 plays as its state vector"
    )
    rows.append(f)
    return rows


def _loop_python_full_linear(G, pid, r):
    return _loop_python(G, pid, r)


# --- the C latency program --------------------------------------------------


def _repo_root() -> Path | None:
    root = Path(__file__).resolve().parents[1]  # benchmarks/ is in the repository's root
    if (root / "examples" / "c" / "bench_step.c").is_file() and (root / "Cargo.toml").is_file():
        return root
    return None


def c_bench(quick: bool) -> tuple[dict[str, tuple[float, float, float]], str]:
    """Build and run examples/c/bench_step.c: name -> (median ns, p99.9 ns,
    block samples/s), or ({}, reason) when it cannot be built here."""
    root = _repo_root()
    if root is None:
        return {}, "C latency skipped: not a source checkout (examples/c/bench_step.c missing)"
    cc = next(
        (
            shutil.which(c)
            for c in (os.environ.get("CC"), "cc", "gcc", "clang")
            if c and shutil.which(c)
        ),
        None,
    )
    if cc is None:
        return {}, "C latency skipped: no C compiler ($CC, cc, gcc, clang)"
    if shutil.which("cargo") is None:
        return {}, "C latency skipped: cargo not found"
    target = Path(os.environ.get("CARGO_TARGET_DIR", root / "target"))
    subprocess.run(
        ["cargo", "build", "--release", "-q", "-p", "hystcomp-capi"], cwd=root, check=True
    )
    exe = target / "c" / "bench_step"
    exe.parent.mkdir(parents=True, exist_ok=True)
    subprocess.run(
        [
            cc,
            "-std=c99",
            "-O2",
            f"-I{root / 'crates' / 'hystcomp-capi' / 'include'}",
            str(root / "examples" / "c" / "bench_step.c"),
            str(target / "release" / "libhystcomp_capi.a"),
            "-lpthread",
            "-ldl",
            "-lm",
            "-o",
            str(exe),
        ],
        check=True,
    )
    model = target / "c" / "bench_preisach.json"
    hystcomp.save(preisach_model(100, "cell"), model)
    args = [str(exe), "2000" if quick else "20000", "64", str(model)]
    proc = subprocess.run(args, capture_output=True, text=True, check=True)
    res = {}
    for line in proc.stdout.splitlines()[1:]:
        name, med, p999, blk = line.split("\t")
        res[name] = (float(med), float(p999), float(blk))
    return res, f"C: {cc}, -O2, linked against the release static library"


# --- the report -------------------------------------------------------------


def run(quick: bool = False, with_c: bool = True, repeats: int | None = None) -> dict:
    """Run the suite; returns the numbers (and prints nothing)."""
    n = 1 << 14 if quick else 1 << 20
    short = 1000 if quick else 20000
    repeats = repeats or (3 if quick else 9)
    a = _input(n)
    b = np.empty_like(a)
    stream = _rate(lambda: np.multiply(a, 2.0, out=b), n, repeats * 3)
    rows = []
    for case in cases(n, short):
        want = (case.reference or case.run)(case.input)
        row = {
            "name": case.name,
            "c_name": case.c_name,
            "hystcomp": _rate(lambda c=case: c.run(c.input), n, repeats),
            "peers": {},
            "notes": dict(case.notes),
        }
        for peer, (fn, m) in case.peers.items():
            x = case.input[:m]
            got = fn(x)
            if not np.allclose(got, want[:m], rtol=0, atol=1e-9):
                raise AssertionError(f"{case.name}: {peer} disagrees with hystcomp")
            r = repeats if m == n else max(1, repeats // 3)
            row["peers"][peer] = _rate(lambda f=fn, x=x: f(x), m, r)
        rows.append(row)
    c_res, c_note = c_bench(quick) if with_c else ({}, "C latency skipped (--no-c)")
    try:
        import numba  # noqa: F401 (deferred: numba is optional)

        numba_note = None
    except ImportError:
        numba_note = "numba not installed: its column is empty (pip install numba)"
    blas = os.environ.get("OPENBLAS_NUM_THREADS") or os.environ.get("OMP_NUM_THREADS")
    blas_note = (
        None
        if blas == "1"
        else "numpy's BLAS may use several threads here: run with OPENBLAS_NUM_THREADS=1 "
        "for one-core numbers"
    )
    return {
        "machine": _timing.machine(),
        "samples": n,
        "short_samples": short,
        "repeats": repeats,
        "streaming": stream,
        "rows": rows,
        "c": c_res,
        "c_note": c_note,
        "numba_note": numba_note,
        "blas_note": blas_note,
    }


report = perf_docs.report
"""The tables as Markdown (the same text as docs/performance.md's "results" block)."""


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(
        prog="python benchmarks/suite.py",
        description=__doc__.split("\n\n")[0],
        formatter_class=argparse.RawDescriptionHelpFormatter,
    )
    ap.add_argument("--quick", action="store_true", help="short inputs (a smoke run)")
    ap.add_argument("--no-c", action="store_true", help="skip building and timing the C ABI")
    ap.add_argument("--repeats", type=int, default=None, help="runs per measurement (best kept)")
    ap.add_argument("--json", metavar="PATH", help="also write the numbers as JSON")
    args = ap.parse_args(argv)
    # Times are CPU time of the calling thread: keep long simulations on it
    # (benchmarks/parallel.py measures the threaded runs, in wall time). The
    # variable reaches the C library, which has its own copy of the setting.
    os.environ["HYSTCOMP_THREADS"] = "1"
    hystcomp.set_threads(1)
    res = run(quick=args.quick, with_c=not args.no_c, repeats=args.repeats)
    print(report(res))
    if args.json:
        atomic_write(args.json, json.dumps(res, indent=1) + "\n")
    return 0


if __name__ == "__main__":
    sys.exit(main())
