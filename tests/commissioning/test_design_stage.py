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


def _closed_loop_recording(path, controller, stage, G, r, seed):
    """A closed-loop recording (t, r, u, y) of the controller on the true stage
    (its H, the given G, its output offset and sensor noise), simulated apart
    from the design's plant model."""
    noise = np.random.default_rng(seed).normal(0.0, stage.noise_rms, r.size)
    res = controller.simulate(
        hystcomp.Cascade(stage.H, G), r, noise, output_offset=stage.output_offset, preview=True
    )
    y = res.y + res.noise  # res.y holds the output offset
    t = np.arange(r.size) * stage.dt
    rows = zip(t.tolist(), r.tolist(), res.u.tolist(), y.tolist(), strict=True)
    path.write_text("t,r,u,y\n" + "\n".join(",".join(repr(v) for v in row) for row in rows))


def test_check_the_controller_on_the_stage_and_on_a_changed_one(built_in, tmp_path, capsys):
    """`design -o` writes the plant beside the controller; `hystcomp check` of a
    closed-loop recording on the true stage agrees with the plant's prediction,
    and flags the same loop once the stage's gain has dropped by 40 %."""
    stage, y, out, _ = built_in
    assert isinstance(hystcomp.load(out / "controller.plant.json"), hystcomp.Series)
    controller = hystcomp.load(out / "controller.json")
    lo, hi = np.percentile(y, [5, 95])
    assert controller.meta["scan"] == pytest.approx({"frequency_hz": 25.0, "lo": lo, "hi": hi})
    t = np.arange(int(0.4 / stage.dt)) * stage.dt
    r = 0.5 * (lo + hi) + 0.5 * (hi - lo) * (2 / np.pi) * np.arcsin(np.sin(2 * np.pi * 25 * t))
    G = stage.G
    weak = hystcomp.DiscreteTF(0.6 * np.asarray(G.num), G.den, G.dt)
    verdicts = {}
    for name, g in (("same", G), ("weaker", weak)):
        rec = tmp_path / f"{name}.csv"
        _closed_loop_recording(rec, controller, stage, g, r, seed=7)
        assert main(["check", str(out / "controller.json"), str(rec), "--json"]) == 0
        verdicts[name] = json.loads(capsys.readouterr().out)["recordings"][0]
    same, weaker = verdicts["same"], verdicts["weaker"]
    print(
        f"\nclosed-loop check: same stage {same['e_rms']:.3f} % measured, "
        f"{same['predicted_e_rms']:.3f} % predicted; weaker {weaker['e_rms']:.3f} %"
    )
    assert not same["parted"] and weaker["parted"]
    assert same["e_rms"] == pytest.approx(same["predicted_e_rms"], rel=0.3)
    assert main(["check", str(out / "controller.json"), str(rec)]) == 0
    assert "PARTED" in capsys.readouterr().out


def test_one_identification_several_frequencies(built_in, tmp_path, capsys):
    """`--frequency 25 50` writes a controller (and its plant) for each from one
    identification; the 50 Hz one is what a fresh design at 50 Hz deploys, and
    a frequency that is not a whole number of samples a period is reported and
    warned about."""
    stage, y, out, _ = built_in
    rec = out / "recording.csv"
    c = tmp_path / "c.json"
    args = ["design", str(rec), "--columns", "u", "y", "--frequency", "25", "50"]
    assert main([*args, "-o", str(c), "--json"]) == 0
    designs = json.loads(capsys.readouterr().out)["designs"]
    assert [d["frequency"] for d in designs] == [25.0, 50.0]
    for tag in ("25Hz", "50Hz"):
        assert isinstance(hystcomp.load(tmp_path / f"c-{tag}.json"), hystcomp.Controller)
        assert isinstance(hystcomp.load(tmp_path / f"c-{tag}.plant.json"), hystcomp.Series)
    at50 = hystcomp.load(tmp_path / "c-50Hz.json")
    r = hystcomp.load_recording(rec, u="u", y="y")
    fresh = hystcomp.design(r.u, r.y, r.dt, 50.0)  # the recording's dt, as the CLI's
    assert at50.rc.period == fresh.rc.period == 200
    assert at50.pid.params() == fresh.pid.params()
    assert designs[1]["table"] == fresh.table
    with pytest.warns(RuntimeWarning, match="not a whole number; the repetitive"):
        odd = fresh.retarget(30.0)
    assert odd.rc.period == 333
    assert odd.settings["rc_frequency"] == pytest.approx(1 / (333 * r.dt), rel=1e-12)
    assert "tracks 30.03" in odd.summary()
    with pytest.raises(hystcomp.ParameterError, match="frequency: expected a scan frequency"):
        fresh.retarget(3000.0)
    assert main([*args[:-2], "25", "25"]) == 2
    assert "--frequency: expected different frequencies" in capsys.readouterr().err
