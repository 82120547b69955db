"""docs/performance.md's measured tables are what benchmarks/perf_docs.py renders
from the committed benchmarks/results/latest.json (``make perf-docs RUN=0``),
so a figure on the page can only change with the suite's JSON. Nothing here
times anything."""

from __future__ import annotations

import copy
import json
import re

import pytest

from conftest import REPO, load_script

perf_docs = load_script("benchmarks/perf_docs.py")

PAGE = REPO / "docs" / "performance.md"
RESULTS = REPO / "benchmarks" / "results" / "latest.json"


@pytest.fixture(scope="module")
def page() -> str:
    return PAGE.read_text(encoding="utf-8")


@pytest.fixture()
def results() -> dict:
    return json.loads(RESULTS.read_text(encoding="utf-8"))


def _block(text: str, name: str) -> str:
    m = re.search(rf"<!-- perf-docs:{name} -->\n(.*?)<!-- /perf-docs:{name} -->", text, re.S)
    assert m, name
    return m.group(1)


def test_committed_page_is_what_the_committed_json_renders(page, results):
    assert perf_docs.render(page, results) == page, "run `make perf-docs RUN=0` and commit"
    assert perf_docs.main(["--check"]) == 0


def test_page_states_the_machine_and_the_date(page, results):
    m = results["machine"]
    line = _block(page, "machine")
    assert re.fullmatch(r"\d{4}-\d{2}-\d{2}", m["date"])
    for fact in (m["date"], m["cpu"], f"{m['cores']} logical CPUs", m["versions"]["hystcomp"]):
        assert fact in line


def test_blocks_come_from_the_json_not_from_the_old_page(page, results):
    """Whatever stands between the markers is replaced: emptied blocks give the
    same page back."""
    emptied = re.sub(
        r"(<!-- perf-docs:(\w+) -->\n).*?(<!-- /perf-docs:\2 -->)", r"\1stale\n\3", page, flags=re.S
    )
    assert emptied != page
    assert perf_docs.render(emptied, results) == page


def test_a_changed_figure_changes_the_tables_and_the_verdicts(page, results):
    slow = copy.deepcopy(results)
    slow["c"]["controller_pid_rc_ip8"][0] = 57.3
    row = next(r for r in slow["rows"] if r["name"] == "P-I n=8")
    row["hystcomp"] = 150.0e6  # below the 200 M target
    row["peers"]["python"] = 1.5e6  # 100x
    out = perf_docs.render(page, slow)
    ctl = _block(out, "controller")
    assert "| controller_pid_rc_ip8 | 57.3 ns |" in ctl and "target < 40 ns: NOT met" in ctl
    targets = _block(out, "targets").splitlines()
    pi = next(t for t in targets if t.startswith("| P-I n = 8 forward"))
    assert "150 M (Python)" in pi and pi.endswith("| **no** |")
    step = next(t for t in targets if t.startswith("| a step of the deployable controller"))
    assert "57.3 ns" in step and step.endswith("| **no** |")
    table = _block(out, "results")
    pi_row = next(t for t in table.splitlines() if t.startswith("| P-I n=8 |"))
    stream = results["streaming"]
    assert pi_row.split(" | ")[1:3] == ["150.0 M/s", f"{150e6 / stream:.2f}"]
    assert "| 100x* |" in pi_row


def test_a_page_without_a_block_or_with_an_unknown_one_is_refused(page, results):
    with pytest.raises(ValueError, match="no block for \\['targets'\\]"):
        perf_docs.render(page.replace("<!-- perf-docs:targets -->", "<!-- targets -->"), results)
    extra = page + "\n<!-- perf-docs:nonsense -->\n<!-- /perf-docs:nonsense -->\n"
    with pytest.raises(ValueError, match="unknown block perf-docs:nonsense"):
        perf_docs.render(extra, results)


def test_a_stale_page_fails_the_check(tmp_path, results):
    stale = tmp_path / "performance.md"
    page = PAGE.read_text(encoding="utf-8")
    start = page.index("<!-- perf-docs:results -->")
    figure = re.search(r"\d+\.\d M/s", page[start:])  # a measured figure of a generated table
    at = start + figure.start()
    stale.write_text(page[:at] + "0.5 M/s" + page[at + len(figure.group()) :])
    assert perf_docs.main(["--check", "--page", str(stale)]) == 1
    assert perf_docs.main(["--page", str(stale)]) == 0  # rewrites it
    assert stale.read_text(encoding="utf-8") == PAGE.read_text(encoding="utf-8")
