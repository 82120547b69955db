"""docs/performance.md's measured tables, written from the benchmark suite's JSON.

``make perf-docs`` runs the suite (``benchmarks/suite.py --json
benchmarks/results/latest.json``) and then this script; ``make perf-docs RUN=0``
(or ``python benchmarks/perf_docs.py``) renders the committed JSON only.

The page is hand-written prose except between marker pairs

    <!-- perf-docs:NAME -->
    ...
    <!-- /perf-docs:NAME -->

whose contents this script replaces, one function of the results per ``NAME``
(:data:`BLOCKS`): the machine and the date, the suite's throughput and C
latency tables, the deployable controller's rows and the targets the suite
measures. The suite prints the same tables (:func:`report`), so the console
and the page cannot disagree. ``--check`` writes nothing and exits 1 when the
page is not what the JSON gives (``tests/project/test_perf_docs.py`` checks
the committed page that way).

Standard library only: rendering needs no build of hystcomp.
"""

from __future__ import annotations

import argparse
import json
import re
import sys
from collections.abc import Callable
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
RESULTS = ROOT / "benchmarks" / "results" / "latest.json"
PAGE = ROOT / "docs" / "performance.md"

PEERS = ("numpy", "python", "numba", "python-control")
"""The alternatives' columns, in the order of the throughput table."""

CONTROLLER_ROW = "controller_pid_rc_ip8"
"""The bench_step row of the deployable controller (hystcomp_controller_step)."""
CONTROLLER_TARGET_NS = 40.0
"""Its target: a controller step under 40 ns (median)."""
CONTROLLER_PARTS = ("pid", "repetitive_n1000", "inverse_play_n8")
"""The components' rows shown beside the controller's."""


def fmt_rate(x: float) -> str:
    """A rate in samples per second: ``"370.7 M"``, ``"587.0 k"``."""
    return f"{x / 1e6:,.1f} M" if x >= 1e6 else f"{x / 1e3:,.1f} k"


def _ratio(x: float) -> str:
    return f"{x:,.0f}x" if x >= 10 else f"{x:.2f}x"


def _c_block(res: dict, row: dict) -> float | None:
    c = res["c"].get(row["c_name"] or "")
    return c[2] if c else None


def _versions(m: dict) -> str:
    v = m["versions"]
    names = [("hystcomp", "hystcomp"), ("Python", "python"), ("numpy", "numpy")]
    names += [("numba", "numba"), ("python-control", "python-control")]
    return ", ".join(f"{label} {v[k]}" for label, k in names if v.get(k))


def machine_line(res: dict) -> str:
    """Where and when: the date, the CPU, its logical CPUs, the versions."""
    m = res["machine"]
    return (
        f"Measured on {m['date']} on {m['cpu']} ({m['cores']} logical CPUs, {m['system']}): "
        f"{_versions(m)}."
    )


def throughput_table(res: dict) -> list[str]:
    """The operators' throughput, of stream, and the ratios against the alternatives."""
    stream = res["streaming"]
    head = ["operator", "hystcomp (Python)", "of stream", "C block", "of stream"]
    head += [f"vs {p}" for p in PEERS]
    lines = ["| " + " | ".join(head) + " |", "|" + "|".join("---" for _ in head) + "|"]
    for row in res["rows"]:
        h, cblk = row["hystcomp"], _c_block(res, row)
        cells = [row["name"], f"{fmt_rate(h)}/s", f"{h / stream:.2f}"]
        cells += [f"{fmt_rate(cblk)}/s", f"{cblk / stream:.2f}"] if cblk else ["—", "—"]
        for p in PEERS:
            star = "" if p == "numba" else "*"  # numba runs on the full input
            cells.append(_ratio(h / row["peers"][p]) + star if p in row["peers"] else "—")
        lines.append("| " + " | ".join(cells) + " |")
    return lines


def latency_table(res: dict, names=None, mark=()) -> list[str]:
    """Median and p99.9 of the C step functions (``names``: those rows only;
    rows in ``mark`` in parentheses)."""
    lines = ["| step function | median | p99.9 |", "|---|---|---|"]
    for name in names or res["c"]:
        med, p999, _ = res["c"][name]
        shown = f"({name})" if name in mark else name
        lines.append(f"| {shown} | {med:.1f} ns | {p999:.1f} ns |")
    return lines


def controller_verdict(res: dict) -> str | None:
    """The controller step against its target, or None without the C run."""
    ctl = res["c"].get(CONTROLLER_ROW)
    if ctl is None:
        return None
    verdict = "met" if ctl[0] < CONTROLLER_TARGET_NS else "NOT met"
    return (
        f"controller step ({CONTROLLER_ROW}: PID + RC N = 400 + inverse-play n = 8, "
        f"limits): {ctl[0]:.1f} ns median, target < {CONTROLLER_TARGET_NS:.0f} ns: {verdict}"
    )


def report(res: dict) -> str:
    """The suite's tables as Markdown: what ``suite.py`` prints and the page's
    "results" block."""
    n, stream = res["samples"], res["streaming"]
    m = res["machine"]
    lines = [
        f"- hystcomp {m['versions']['hystcomp']} benchmark, {m['date']} — {m['cpu']}, "
        f"{m['cores']} logical CPUs, Python {m['versions']['python']}",
        f"- input: {n:,} samples (alternatives marked * on {res['short_samples']:,}); "
        f"best of {res['repeats']} runs, CPU time of the thread",
        f"- streaming baseline np.multiply(a, 2.0, out=b): {fmt_rate(stream)}samples/s "
        f"({stream * 16 / 1e9:.1f} GB/s read+write)",
        "",
        *throughput_table(res),
        "",
    ]
    own = [
        f"{row['name']}: " + ", ".join(f"{p} {fmt_rate(r)}" for p, r in row["peers"].items())
        for row in res["rows"]
        if row["peers"]
    ]
    lines.append("- Alternatives' own throughput (samples/s): " + "; ".join(own))
    for row in res["rows"]:
        lines += [f"- {row['name']}, {p}: {note}" for p, note in row["notes"].items()]
    lines += [f"- {res[k]}" for k in ("numba_note", "blas_note") if res.get(k)]
    lines.append("")
    if res["c"]:
        lines.append(
            "C step latency (examples/c/bench_step.c; batches of 64 steps timed with "
            "clock_gettime):"
        )
        lines += ["", *latency_table(res), ""]
        verdict = controller_verdict(res)
        if verdict:
            lines.append(f"- {verdict}")
    lines.append(f"- {res['c_note']}")
    return "\n".join(lines)


def controller_block(res: dict) -> str:
    """The deployable controller's row beside its components' rows."""
    if CONTROLLER_ROW not in res["c"]:
        return "(the C part of the suite did not run: " + res["c_note"] + ")"
    names = [CONTROLLER_ROW, *(p for p in CONTROLLER_PARTS if p in res["c"])]
    return "\n".join(
        [*latency_table(res, names, mark=CONTROLLER_PARTS), "", controller_verdict(res)]
    )


def _row(res: dict, name: str) -> dict | None:
    return next((r for r in res["rows"] if r["name"] == name), None)


def _rate_target(row_name: str, floor: float) -> Callable[[dict], tuple[str, bool] | None]:
    """A throughput target: the Python API's and the C block's rate of a row."""

    def measure(res):
        row = _row(res, row_name)
        if row is None:
            return None
        got = [(row["hystcomp"], "Python")]
        cblk = _c_block(res, row)
        if cblk:
            got.append((cblk, "C block"))
        text = ", ".join(f"{x / 1e6:.0f} M ({where})" for x, where in got)
        return text, min(x for x, _ in got) >= floor

    return measure


def _step_target(c_name: str, ceiling_ns: float) -> Callable[[dict], tuple[str, bool] | None]:
    """A C step latency target on the median."""

    def measure(res):
        c = res["c"].get(c_name)
        return None if c is None else (f"{c[0]:.1f} ns (`{c_name}`)", c[0] < ceiling_ns)

    return measure


def _preisach_scaling(res: dict) -> tuple[str, bool] | None:
    small, large = _row(res, "Preisach L=50 cell"), _row(res, "Preisach L=1000 cell")
    if small is None or large is None:
        return None
    a, b = large["hystcomp"], small["hystcomp"]
    return f"{a / 1e6:.0f} M vs {b / 1e6:.0f} M", 2 * a >= b


SUITE_TARGETS: list[tuple[str, Callable[[dict], tuple[str, bool] | None]]] = [
    ("P-I n = 8 forward >= 200 M samples/s on one core", _rate_target("P-I n=8", 200e6)),
    ("P-I n = 8 exact inverse >= 200 M samples/s", _rate_target("P-I exact inverse n=8", 200e6)),
    ("C step of the P-I inverse n = 8 < 20 ns median", _step_target("pi_inverse_n8", 20.0)),
    ("Preisach >= 30 M samples/s at L = 100", _rate_target("Preisach L=100 cell", 30e6)),
    ("Preisach L = 1000 no more than twice as slow as L = 50", _preisach_scaling),
    (
        "a step of the deployable controller (PID + RC + compensator + limits) < 40 ns median",
        _step_target(CONTROLLER_ROW, CONTROLLER_TARGET_NS),
    ),
]
"""The targets the suite's own numbers decide: (target, its measurement)."""


def targets_block(res: dict) -> str:
    """The suite's targets, each with its figure and whether it is met."""
    lines = ["| target | measured | met |", "| --- | --- | --- |"]
    for target, measure in SUITE_TARGETS:
        got = measure(res)
        text, ok = got if got else ("not measured in this run", None)
        met = "—" if ok is None else ("yes" if ok else "**no**")
        lines.append(f"| {target} | {text} | {met} |")
    return "\n".join(lines)


BLOCKS: dict[str, Callable[[dict], str]] = {
    "machine": machine_line,
    "results": report,
    "controller": controller_block,
    "targets": targets_block,
}
"""What each marked block of the page holds."""

_BLOCK = re.compile(r"(<!-- perf-docs:(\w+) -->\n)(.*?)(<!-- /perf-docs:\2 -->)", re.S)


def render(page: str, res: dict) -> str:
    """``page`` with every marked block rewritten from ``res``; an unknown
    block name, or a block of :data:`BLOCKS` missing from the page, is an error."""
    seen = set()

    def block(m: re.Match) -> str:
        name = m.group(2)
        if name not in BLOCKS:
            raise ValueError(
                f"page: unknown block perf-docs:{name}; expected one of {list(BLOCKS)}"
            )
        seen.add(name)
        return f"{m.group(1)}{BLOCKS[name](res)}\n{m.group(4)}"

    out = _BLOCK.sub(block, page)
    missing = set(BLOCKS) - seen
    if missing:
        raise ValueError(f"page: no block for {sorted(missing)} (<!-- perf-docs:NAME --> ... )")
    return out


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(
        prog="python benchmarks/perf_docs.py", description=__doc__.split("\n\n")[0]
    )
    ap.add_argument("--results", type=Path, default=RESULTS, help="the suite's JSON")
    ap.add_argument("--page", type=Path, default=PAGE, help="the page to rewrite")
    ap.add_argument("--check", action="store_true", help="write nothing; exit 1 if stale")
    args = ap.parse_args(argv)
    page = args.page.read_text(encoding="utf-8")
    new = render(page, json.loads(args.results.read_text(encoding="utf-8")))
    if args.check:
        if new != page:
            print(f"{args.page} is stale: run `make perf-docs RUN=0`", file=sys.stderr)
            return 1
        return 0
    if new != page:
        from hystcomp.io import atomic_write  # deferred: --check needs no package

        atomic_write(args.page, new, force=True)
    print(f"{args.page}: rendered from {args.results}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
