"""`hystcomp design` on the built-in repetitive-control stage, excited and recorded
through its simulator: its controller reaches the hand-tuned Table I row
PID+RC+H^-1 at 25 Hz within a factor 1.5, the controller file loads, and the
report holds its tables and figures and renders in a real browser."""

from __future__ import annotations

import contextlib
import io
import json
import re

import numpy as np
import pytest

import hystcomp
from helpers import CHROMIUM_MISSING, chromium, rendered_figures
from hystcomp import studies
from hystcomp.cli import main
from hystcomp.commissioning._design_report import FIGURES
from hystcomp.commissioning._loop import last_period_errors


@pytest.fixture(scope="module")
def built_in(tmp_path_factory):
    out = tmp_path_factory.mktemp("design")
    stage = hystcomp.stages.repetitive_stage()
    ex = hystcomp.excitation(stage.dt, -2.0, 2.0)
    y = stage.record(ex.u)
    rec = out / "recording.csv"
    rows = zip(ex.t.tolist(), ex.u.tolist(), y.tolist(), strict=True)
    rec.write_text("t,u,y\n" + "\n".join(f"{t!r},{u!r},{v!r}" for t, u, v in rows) + "\n")
    args = ["design", str(rec), "--columns", "u", "y", "--frequency", "25", "--json"]
    args += ["--units", "V", "um"]
    args += ["-o", str(out / "controller.json"), "--report", str(out / "report")]
    buf = io.StringIO()
    with contextlib.redirect_stdout(buf):
        assert main(args) == 0
    return stage, y, out, json.loads(buf.getvalue())


def test_reaches_the_hand_tuned_table_i_row(built_in, capsys):
    stage, y, out, _ = built_in
    controller = hystcomp.load(out / "controller.json")
    assert isinstance(controller, hystcomp.Controller)
    assert controller.rc is not None and controller.compensator is not None
    lo, hi = np.percentile(y, [5, 95])
    t = np.arange(int(2.0 / stage.dt)) * stage.dt
    r = 0.5 * (lo + hi) + 0.5 * (hi - lo) * (2 / np.pi) * np.arcsin(np.sin(2 * np.pi * 25 * t))
    e = controller.simulate(hystcomp.Cascade(stage.H, stage.G), r, preview=False).e
    e_max, _ = last_period_errors(e, r, 400)
    hand = studies.repetitive(frequencies=(25,), duration=2.0).row("PID+RC+H^-1", 25)["e_max"]
    print(f"\nbuilt-in stage, 25 Hz: designed {e_max:.3f} %, hand-tuned {hand:.3f} %")
    assert e_max <= 1.5 * hand


def test_report_holds_the_design(built_in, capsys):
    _, _, out, data = built_in
    rep = out / "report"
    md = (rep / "report.md").read_text()
    html = (rep / "report.html").read_text()
    for name in FIGURES:
        assert (rep / f"{name}.png").stat().st_size > 5000, name
        assert f"{name}.png" in md and f"{name}.png" in html
    for c in ("PID", "PID+H^-1", "PID+RC", "PID+RC+H^-1"):
        assert re.search(rf"^\| {re.escape(c)} \|", md, flags=re.M), c
    for text in ("gain margin", "phase margin", "k_rc", "Hysteresis H", "Dynamics G"):
        assert text in md
    assert not list(rep.glob("*.tmp"))


def test_cli_json_matches_the_report(built_in):
    """The --json table is the report's (same run), and the saved file is the
    controller it describes."""
    _, _, out, data = built_in
    md = (out / "report" / "report.md").read_text()
    for want in data["table"]:
        row = next(x for x in md.splitlines() if x.startswith(f"| {want['controller']} |"))
        cells = [float(c) for c in row.strip("|").split("|")[1:]]
        assert cells == pytest.approx([want["e_max"], want["e_rms"]], abs=0.006)
    assert data["controller"] == "PID+RC+H^-1"
    saved = hystcomp.load(out / "controller.json")
    assert saved.delay == data["delay"] and saved.pid.params() == data["pid"]
    assert saved.rc.params() == data["rc"]
    assert saved.units == {"input_units": "V", "output_units": "um"}


@pytest.mark.skipif(chromium() is None, reason=CHROMIUM_MISSING)
def test_report_renders_in_headless_chromium(built_in):
    _, _, out, data = built_in
    ok, total, dom = rendered_figures(out / "report" / "report.html")
    assert ok == total == len(FIGURES)
    assert 'data-loaded="false"' not in dom
