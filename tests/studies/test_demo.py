"""`hystcomp demo --quick`: the report holds every table and figure, and renders
in a real browser."""

from __future__ import annotations

import re

import pytest

from helpers import CHROMIUM_MISSING, chromium, rendered_figures
from hystcomp.cli import main

FIGURES = [
    "fig6_hysteresis_loops.png",
    "fig7_cascade_validation.png",
    "fig8_inverse_compensation.png",
    "fig10_stability.png",
    "fig11_tracking_error_25hz.png",
    "fig7cd_ilc_errors.png",
    "fig8b_learned_input.png",
]


@pytest.fixture(scope="module")
def report(tmp_path_factory):
    out = tmp_path_factory.mktemp("demo")
    assert main(["demo", "--quick", "--out", str(out)]) == 0
    return out


def test_report_has_every_figure_and_table(report):
    md = (report / "report.md").read_text()
    html = (report / "report.html").read_text()
    for fig in FIGURES:
        assert (report / fig).stat().st_size > 5000, fig
        assert fig in md and fig in html
    # Table I: all four controllers at all three frequencies, with the paper's figures.
    for c in ("PID", "PID+H^-1", "PID+RC", "PID+RC+H^-1"):
        assert re.search(rf"^\| {re.escape(c)} \|", md, flags=re.M), c
    for paper in ("3.54", "14.89", "0.46", "1.72", "0.68"):
        assert paper in md
    # Leang & Devasia's figures beside this run's; cascade validation rows; identification table.
    assert "0.22" in md and "0.08" in md
    for scan in ("1 Hz triangle", "10 Hz triangle", "25 Hz triangle", "100 Hz sine"):
        assert scan in md
    assert "| g0 |" in md and "0.7938" in md
    assert not list(report.glob("*.tmp"))  # atomic writes leave nothing behind


def test_report_numbers_are_this_runs(report):
    """The report's Table I row for PID+RC+H^-1 at 25 Hz is the study's own figure."""
    from hystcomp import studies

    tab = studies.repetitive(duration=1.5)
    md = (report / "report.md").read_text()
    row = next(line for line in md.splitlines() if line.startswith("| PID+RC+H^-1 |"))
    cells = [c.strip() for c in row.strip("|").split("|")]
    assert float(cells[9]) == pytest.approx(tab.row("PID+RC+H^-1", 25)["e_max"], abs=0.006)


@pytest.mark.skipif(chromium() is None, reason=CHROMIUM_MISSING)
def test_report_renders_in_headless_chromium(report):
    ok, total, dom = rendered_figures(report / "report.html")
    assert ok == total == len(FIGURES)
    assert 'data-loaded="false"' not in dom
