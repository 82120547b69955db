"""Long runs: push many samples through every operator and through the
closed loop in chunks, and check that memory stays flat and that the chunked
steppers agree with one direct ``simulate``.

``python benchmarks/soak.py`` (``make soak``) runs 10^8 samples per case in
chunks of 10^6 (about three minutes on one core) and prints a table; it exits
with 1 if any case fails its checks. ``--samples``, ``--chunk`` and ``--check``
change the lengths, ``--no-file`` skips the hostile-file case, ``--json PATH``
also writes the rows (atomically). docs/reliability.md records what it printed.

The cases: play, Shan & Leang's P-I model, its exact inverse, an inverse-play
model, a 50-level Preisach model forward and inverse, the same Preisach model
under nested bursts (the input that fills its memory; 10^7 samples), the round
trips P-I -> inverse and Preisach inverse -> forward, the loop PID + RC + H^-1 +
H + G on Shan & Leang's stage (through :class:`hystcomp.LoopStepper`), and the
memory needed to refuse a hostile 64 MiB model file. For each:

- the input is generated chunk by chunk from ``(seed, chunk index)``: a slow
  sine over 90 % of the operator's range plus Gaussian noise, so nearly every
  sample reverses;
- the process's resident memory (``VmRSS``) is read after every chunk; *grow*
  is its largest value after the warm-up minus its value then (see
  ``_Meter``), and must stay under two chunk-sized arrays; *peak* is
  ``VmHWM`` over the case (reset before each case where the kernel allows);
- *agree*: the first ``--check`` samples are rerun as chunks through a fresh
  stepper and as one ``simulate`` over their concatenation; the largest
  difference between the two outputs is shown (it must be 0: bit for bit), and
  the stepper's final state is compared with that of a stepper fed everything
  in one call;
- *extra*: for the Preisach cases the largest stack of extrema seen at the end
  of a chunk against the capacity; for the round trips the largest error over
  the whole run in units of the range (at most 1e-9); for the loop the
  steady-state ``e_max`` (% of range) after the first chunk and at the end.
"""

from __future__ import annotations

import argparse
import json
import math
import os
import resource
import sys
import time
from collections.abc import Callable
from dataclasses import asdict, dataclass, field

import numpy as np

from hystcomp import ModelFileError
from hystcomp.control import LoopStepper, RepetitiveControl, simulate_loop
from hystcomp.io import _io, atomic_write
from hystcomp.models import InversePlay, Play, Preisach
from hystcomp.stages import repetitive_stage, shan_leang_hysteresis

SEED = 20240509

BURST_SAMPLES = 10**7
"""Length of the nested-burst Preisach case: at its capacity every sample pays
an O(capacity) merge scan, the model's slowest sample, so 10^7 samples keep
the case to minutes."""


# ------------------------------------------------------------------- memory
def _status_kb(key: str) -> int | None:
    try:
        with open("/proc/self/status") as f:
            for line in f:
                if line.startswith(key + ":"):
                    return int(line.split()[1])
    except OSError:  # pragma: no cover - not Linux
        return None
    return None


def rss_mb() -> float:
    """Resident set size now, in MB (``ru_maxrss`` where /proc is missing)."""
    kb = _status_kb("VmRSS")
    if kb is None:  # pragma: no cover
        kb = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss
    return kb / 1024.0


def peak_mb() -> float:
    """Peak resident set size (``VmHWM``), in MB."""
    kb = _status_kb("VmHWM")
    if kb is None:  # pragma: no cover
        kb = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss
    return kb / 1024.0


def reset_peak() -> bool:
    """Reset ``VmHWM`` to the current RSS (Linux ``clear_refs``); False if refused."""
    try:
        with open("/proc/self/clear_refs", "w") as f:
            f.write("5")
        return True
    except OSError:
        return False


# -------------------------------------------------------------------- input
def sine_noise(k: int, n: int, lo: float, hi: float, period: float, noise: float) -> np.ndarray:
    """Chunk ``k`` (samples ``k n .. (k + 1) n - 1``) of a sine over 90 % of
    ``[lo, hi]`` with ``period`` samples, plus Gaussian noise of ``noise`` times
    the range, clipped to ``[lo, hi]``. Deterministic in ``(SEED, k)``."""
    t = np.arange(k * n, (k + 1) * n, dtype=np.float64)
    c, a = 0.5 * (lo + hi), 0.45 * (hi - lo)
    u = c + a * np.sin((2 * np.pi / period) * t)
    u += np.random.default_rng([SEED, k]).normal(0.0, noise * (hi - lo), n)
    return np.clip(u, lo, hi, out=u)


def nested_bursts(k: int, n: int, lo: float, hi: float, burst: int) -> np.ndarray:
    """Chunk ``k`` of the worst input for the Preisach memory: bursts of
    ``burst`` samples alternating about a random centre with an amplitude
    decaying to zero, so every reversal is nested in the one before and the
    stack of extrema would grow by one per sample without its capacity; plus
    small noise. Deterministic in ``(SEED, k)``."""
    rng = np.random.default_rng([SEED, 3, k])
    j = np.arange(n) % burst
    centre = np.repeat(rng.uniform(0.3, 0.7, -(-n // burst)), burst)[:n]
    amp = 0.3 * (1.0 - j / burst)
    u = lo + (hi - lo) * (centre + amp * np.where(j % 2 == 0, 1.0, -1.0))
    u += rng.normal(0.0, 1e-4 * (hi - lo), n)
    return np.clip(u, lo, hi, out=u)


# -------------------------------------------------------------------- cases
@dataclass
class Row:
    case: str
    samples: int
    seconds: float
    msps: float
    rss_start_mb: float
    rss_end_mb: float
    growth_mb: float
    peak_mb: float
    agree_max_diff: float
    state_equal: bool
    extra: str
    ok: bool
    details: dict = field(default_factory=dict)


class _Meter:
    """RSS after each chunk and the peak over a case.

    ``growth()``: the largest RSS after the warm-up (the first tenth of the
    chunks, at least two when there are four or more) minus the RSS at the end
    of the warm-up. The first chunks step RSS up once (numpy's buffers, and
    glibc raising its mmap threshold after the first chunk-sized array is freed,
    so that later ones come from the heap); a leak of even one byte per sample
    would add 90 MB over the rest of a 10^8 run.
    """

    def __init__(self):
        reset_peak()
        self.start = rss_mb()
        self.trace: list[float] = []

    def chunk_done(self):
        self.trace.append(rss_mb())

    def row(self, case, samples, secs, diff, same, extra, ok, details, rss_end, peak) -> Row:
        """The case's :class:`Row`: throughput from ``samples`` and ``secs``, memory
        from this meter and ``rss_end``/``peak`` (MB, taken when the run ended)."""
        run = (case, samples, secs, samples / secs / 1e6, self.start, rss_end, self.growth())
        return Row(*run, peak, diff, same, extra, ok, details)

    def growth(self) -> float:
        if not self.trace:
            return 0.0
        n = len(self.trace)
        w = max(2 if n >= 4 else 1, n // 10)
        return max(self.trace[w - 1 :]) - self.trace[w - 1]


def _flat(meter: _Meter, chunk: int) -> bool:
    """Memory counts as flat when RSS after the warm-up grows by less than two
    chunk-sized arrays (4 MB at least): allocator noise, not a leak."""
    return meter.growth() <= max(4.0, 2 * chunk * 8 / 2**20)


def _agree(op, gen: Callable[[int, int], np.ndarray], chunk: int, check: int):
    """Chunked stepper vs one simulate over the first ``check`` samples."""
    k_max = max(1, check // chunk)
    u = np.concatenate([gen(k, chunk) for k in range(k_max)])
    whole = op.simulate(u)
    s = op.stepper()
    diff = 0.0
    for k in range(k_max):
        y = s.simulate(u[k * chunk : (k + 1) * chunk])
        diff = max(diff, float(np.max(np.abs(y - whole[k * chunk : (k + 1) * chunk]))))
    one = op.stepper()
    one.simulate(u)
    return diff, bool(np.array_equal(one.state, s.state))


def soak_operator(name, op, gen, samples, chunk, check, preisach=None) -> Row:
    meter = _Meter()
    s = op.stepper()
    n_chunks = samples // chunk
    stack_max = 0
    t0 = time.perf_counter()
    for k in range(n_chunks):
        y = s.simulate(gen(k, chunk))
        if not np.isfinite(y[-1]):
            raise AssertionError(f"{name}: non-finite output in chunk {k}")
        if preisach is not None:
            stack_max = max(stack_max, int(s.state[0]))
        meter.chunk_done()
    secs = time.perf_counter() - t0
    rss_end, peak = rss_mb(), peak_mb()
    diff, same = _agree(op, gen, chunk, min(check, samples))
    extra, ok_extra = "", True
    if preisach is not None:
        extra = f"stack <= {stack_max} of {preisach.capacity}"
        ok_extra = stack_max <= preisach.capacity and len(s.state) == len(op.stepper().state)
    ok = ok_extra and diff == 0.0 and same and _flat(meter, chunk)
    details = {"stack_max": stack_max} if preisach is not None else {}
    return meter.row(name, n_chunks * chunk, secs, diff, same, extra, ok, details, rss_end, peak)


def soak_round_trip(name, first, second, gen, samples, chunk, span, tol) -> Row:
    """``second(first(x))`` against ``x`` over the whole run, chunk by chunk."""
    meter = _Meter()
    a, b = first.stepper(), second.stepper()
    n_chunks = samples // chunk
    worst = 0.0
    t0 = time.perf_counter()
    for k in range(n_chunks):
        x = gen(k, chunk)
        back = b.simulate(a.simulate(x))
        worst = max(worst, float(np.max(np.abs(back - x))))
        meter.chunk_done()
    secs = time.perf_counter() - t0
    rel = worst / span
    extra, ok = f"max error {rel:.1e} of range", rel <= tol and _flat(meter, chunk)
    details = {"max_error_of_range": rel}
    samples = n_chunks * chunk
    return meter.row(name, samples, secs, math.nan, True, extra, ok, details, rss_mb(), peak_mb())


def soak_loop(samples, chunk, check) -> Row:
    """PID + RC + H^-1 + H + G on Shan & Leang's stage: a 25 Hz triangle of +-4 um
    with 1 nm rms sensor noise, run through a LoopStepper chunk by chunk."""
    stage = repetitive_stage()
    dt, period = stage.dt, 400
    pid = stage.paper_pid()
    rc = RepetitiveControl.with_cutoff(period, 1.5, 250.0, dt, m1=6)
    hinv = stage.H.inverse()
    ph = np.arange(period) / period
    tri = 4.0 * np.where(ph < 0.5, 4 * ph - 1, 3 - 4 * ph)
    if chunk % period:
        raise ValueError(f"chunk: expected a multiple of the {period}-sample period")

    def noise(k, n):
        return np.random.default_rng([SEED, 7, k]).normal(0.0, 1e-3, n)

    def ref(n):
        return np.tile(tri, n // period)

    def emax(e):
        return float(np.max(np.abs(e[-period:])) / 8.0 * 100.0)

    meter = _Meter()
    loop = LoopStepper(stage.plant, pid, rc=rc, feedforward=hinv, divergence_bound=1e3)
    n_chunks = samples // chunk
    r = ref(chunk)
    first_e = None
    t0 = time.perf_counter()
    for k in range(n_chunks):
        _, _, e = loop.run(r, noise(k, chunk))
        if first_e is None:
            first_e = e[:period].copy()  # the first period, before the RC has learnt
        meter.chunk_done()
    secs = time.perf_counter() - t0
    last = emax(e)
    early = emax(first_e)
    rss_end, peak = rss_mb(), peak_mb()
    # Agreement: chunks through a fresh stepper vs one simulate_loop.
    k_max = max(1, min(check, samples) // chunk)
    rr = np.tile(r, k_max)
    w = np.concatenate([noise(k, chunk) for k in range(k_max)])
    whole = simulate_loop(stage.plant, rr, pid, rc=rc, feedforward=hinv, noise=w)
    fresh = LoopStepper(stage.plant, pid, rc=rc, feedforward=hinv)
    diff = 0.0
    for k in range(k_max):
        y, _, _ = fresh.run(r, w[k * chunk : (k + 1) * chunk])
        diff = max(diff, float(np.max(np.abs(y - whole.y[k * chunk : (k + 1) * chunk]))))
    # Steady state holds: the last period's error is no worse than after the
    # first chunk (+ noise), and far below the first period's.
    after_first = emax(whole.e[:chunk]) if k_max else last
    ok = (
        diff == 0.0
        and not loop.diverged
        and last <= 1.5 * after_first + 0.05
        and _flat(meter, chunk)
    )
    extra = f"e_max {after_first:.3f} % after 1 chunk -> {last:.3f} % at the end"
    details = {"e_max_first_period": early, "e_max_after_first_chunk": after_first}
    details["e_max_last"] = last
    case, samples = "closed loop PID+RC+H^-1+H+G", n_chunks * chunk
    return meter.row(case, samples, secs, diff, True, extra, ok, details, rss_end, peak)


def soak_file_limits() -> Row:
    """Peak memory and time to refuse a hostile model file at the size limit:
    64 MiB of numbers (16.7 M floats) in a P-I file, refused for the play
    count after parsing; the price of the size limit."""
    head = '{"schema": 1, "kind": "PrandtlIshlinskii", "params": {"weights": [0.5], "thresholds": ['
    tail = "]}}"
    n = (_io.MAX_FILE_BYTES - len(head) - len(tail)) // 4
    text = head + ",".join(["0.5"] * n) + tail
    base = rss_mb()
    meter = _Meter()
    t0 = time.perf_counter()
    try:
        _io.loads(text)
        refused = False
    except ModelFileError:
        refused = True
    secs = time.perf_counter() - t0
    meter.chunk_done()
    peak = peak_mb()
    del text
    return Row(
        "hostile 64 MiB model file",
        n,
        secs,
        n / secs / 1e6,
        base,
        rss_mb(),
        0.0,
        peak,
        math.nan,
        True,
        f"refused: {refused}; peak {peak - base:.0f} MB over the text",
        refused,
        {"numbers": n, "peak_over_text_mb": peak - base},
    )


def cases(samples: int, chunk: int, check: int) -> list[Row]:
    H = shan_leang_hysteresis()
    Hinv = H.inverse()
    ip = InversePlay.exponential(8, 0.25, 0.05, 0.8, k=0.9, g0=1.1)
    P = Preisach.gaussian(
        50, 0.0, 10.0, output_range=50.0, hysteresis_percent=12.0, initial="demagnetized"
    )
    Pinv = P.inverse()
    W = 0.5 * P.output_range
    per = 200_000.0  # a 0.05 Hz sine at 10 kHz: slow compared with the noise

    def volts(k, n):
        return sine_noise(k, n, -2.0, 2.0, per, 0.003)

    def pi_out(k, n):
        return sine_noise(k, n, -2.2, 2.2, per, 0.003)

    def pre_in(k, n):
        return sine_noise(k, n, 0.0, 10.0, per, 0.005)

    def pre_out(k, n):
        return sine_noise(k, n, -W, W, per, 0.005)

    def bursts(k, n):
        return nested_bursts(k, n, 0.0, 10.0, 1000)

    rows = []
    for name, op, gen, pre, n in [
        ("play r=0.1", Play(0.1), volts, None, samples),
        ("P-I (Shan & Leang, n=8)", H, volts, None, samples),
        ("P-I exact inverse", Hinv, pi_out, None, samples),
        ("inverse-play (n=8)", ip, volts, None, samples),
        ("Preisach L=50 forward", P, pre_in, P, samples),
        ("Preisach L=50 inverse", Pinv, pre_out, P, samples),
        ("Preisach L=50, nested bursts", P, bursts, P, min(samples, BURST_SAMPLES)),
    ]:
        rows.append(soak_operator(name, op, gen, n, chunk, check, pre))
        _progress(rows[-1])
    rows.append(soak_round_trip("P-I -> exact inverse", H, Hinv, volts, samples, chunk, 4.0, 1e-9))
    _progress(rows[-1])
    rows.append(
        soak_round_trip(
            "Preisach inverse -> forward", Pinv, P, pre_out, samples, chunk, 2 * W, 1e-9
        )
    )
    _progress(rows[-1])
    rows.append(soak_loop(samples, chunk, check))
    _progress(rows[-1])
    return rows


_QUIET = False


def _progress(row: Row) -> None:
    if not _QUIET:
        print(f"  done: {row.case} ({row.seconds:.1f} s)", file=sys.stderr, flush=True)


def table(rows: list[Row]) -> str:
    head = (
        f"{'case':<30} {'samples':>9} {'s':>7} {'M/s':>6} {'RSS0':>6} {'RSS1':>6} "
        f"{'grow':>5} {'peak':>6} {'agree':>7} {'state':>5}  extra"
    )
    lines = [head, "-" * len(head)]
    for r in rows:
        agree = (
            "-"
            if math.isnan(r.agree_max_diff)
            else f"{r.agree_max_diff:.0e}"
            if r.agree_max_diff
            else "exact"
        )
        lines.append(
            f"{r.case:<30} {r.samples:>9.1e} {r.seconds:>7.1f} {r.msps:>6.1f} "
            f"{r.rss_start_mb:>6.0f} {r.rss_end_mb:>6.0f} {r.growth_mb:>5.1f} {r.peak_mb:>6.0f} "
            f"{agree:>7} {'same' if r.state_equal else 'DIFF':>5}  {r.extra}"
            + ("" if r.ok else "   <-- FAILED")
        )
    return "\n".join(lines)


def main(argv: list[str] | None = None) -> int:
    global _QUIET
    p = argparse.ArgumentParser(
        prog="python benchmarks/soak.py", description=__doc__.splitlines()[0]
    )
    p.add_argument("--samples", type=float, default=1e8, help="samples per case (default 1e8)")
    p.add_argument("--chunk", type=float, default=1e6, help="samples per chunk (default 1e6)")
    p.add_argument(
        "--check", type=float, default=1e7, help="samples compared with one simulate (default 1e7)"
    )
    p.add_argument("--no-file", action="store_true", help="skip the 64 MiB hostile-file case")
    p.add_argument("--json", metavar="PATH", help="also write the rows as JSON (atomically)")
    p.add_argument("--quiet", action="store_true", help="no progress lines on stderr")
    a = p.parse_args(argv)
    _QUIET = a.quiet
    samples, chunk, check = int(a.samples), int(a.chunk), int(a.check)
    if not (chunk >= 400 and samples >= chunk and check >= chunk):
        p.error("expected --chunk >= 400 and --samples, --check >= --chunk")
    print(
        f"hystcomp reliability: {samples:.0e} samples per case in chunks of {chunk:.0e}, "
        f"agreement over {min(check, samples):.0e}; pid {os.getpid()}, "
        f"peak reset {'on' if reset_peak() else 'off'}"
    )
    t0 = time.perf_counter()
    rows = cases(samples, chunk, check)
    if not a.no_file:
        rows.append(soak_file_limits())
    print(table(rows))
    print(
        f"total {time.perf_counter() - t0:.0f} s. RSS0/RSS1: resident MB before/after the case; "
        "peak: VmHWM over it; grow: max RSS after the warm-up (a tenth of the chunks, >= 2) "
        "minus RSS then; agree: max |chunked - simulate|; M/s includes making the input"
    )
    if a.json:
        atomic_write(a.json, json.dumps([asdict(r) for r in rows], indent=1) + "\n")
    return 0 if all(r.ok for r in rows) else 1


if __name__ == "__main__":
    raise SystemExit(main())
