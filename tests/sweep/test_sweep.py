"""hystcomp.sweep: cases, seeds and ids; the local engine; results files that
resume; the built-in tasks against the studies they wrap; the command line.

The tasks are in tests/sweep/test_sweep_tasks.py, a light module that worker
processes import quickly."""

from __future__ import annotations

import _thread
import itertools
import json
import os
import signal
import subprocess
import sys
import threading
import time
from pathlib import Path

import numpy as np
import pandas as pd
import pytest

import hystcomp
from hystcomp import ParameterError, sweep
from hystcomp.sweep import _table
from test_sweep_tasks import die_once, gated, huge, raises, square, thread_environ

VARYING = ["elapsed_s", "worker"]


def expected_row(task, case):
    """The row ``run`` must give for a case, computed in this process."""
    try:
        return {**task(**case), "status": "ok", "error": None}
    except Exception as exc:
        return {"status": "error", "error": f"{type(exc).__name__}: {exc}"}


def interrupt_when(path: Path, gate: Path, rows: int) -> threading.Thread:
    """A thread that, once ``path`` holds ``rows`` rows, interrupts the main
    thread (as Ctrl-C does) and then opens ``gate``."""

    # a test run started in the background inherits SIGINT ignored, and then
    # interrupt_main does nothing: Ctrl-C's handler, as in a terminal
    signal.signal(signal.SIGINT, signal.default_int_handler)

    def watch():
        t0 = time.monotonic()
        while time.monotonic() - t0 < 30:
            try:
                if len(pd.read_parquet(path)) >= rows:
                    _thread.interrupt_main()
                    break
            except (OSError, ValueError):
                pass
            time.sleep(0.02)
        time.sleep(0.3)
        gate.touch()

    th = threading.Thread(target=watch, daemon=True)
    th.start()
    return th


def interrupted_then_resumed(tmp_path, client=None):
    """An interrupted sweep, resumed, and the same sweep uninterrupted."""
    gate = tmp_path / "gate"
    cases = sweep.grid(x=list(range(6)), gate=str(gate))
    first = tmp_path / "first.parquet"
    th = interrupt_when(first, gate, 2)
    with pytest.raises(KeyboardInterrupt):
        sweep.run(gated, cases, client=client, results=first, progress=False, batch_s=0.0)
    th.join()
    kept = pd.read_parquet(first)
    assert 2 <= len(kept) < len(cases)  # the finished cases were saved, not the rest
    resumed = sweep.run(gated, cases, client=client, results=first, progress=False)
    again = resumed.set_index("case").loc[kept["case"]]
    assert list(again["worker"]) == list(kept["worker"])  # kept, not recomputed
    whole = sweep.run(gated, cases, client=client, results=tmp_path / "b.parquet", progress=False)
    pd.testing.assert_frame_equal(resumed.drop(columns=VARYING), whole.drop(columns=VARYING))
    pd.testing.assert_frame_equal(pd.read_parquet(first), resumed)
    return resumed


# ------------------------------------------------------------------ cases
def test_grid_is_the_product_in_order():
    c = sweep.grid(a=[1, 2, 3], b=["x", "y"], c=0.5)
    assert len(c) == 6 and c.names == ["a", "b", "c"]
    want = [{"a": a, "b": b, "c": 0.5, "seed": None} for a, b in itertools.product([1, 2, 3], "xy")]
    assert list(c) == want


def test_sample_seeds_follow_seed_sequence_and_cases_reproduce_alone():
    c = sweep.sample(50, 7, k=sweep.normal(1.5, 0.1), f=sweep.uniform(0.7, 1.3), z=2)
    for i in (0, 17, 49):
        hi, lo = np.random.SeedSequence(7, spawn_key=(i,)).generate_state(2, np.uint32)
        assert c[i]["seed"] == ((int(hi) << 32) | int(lo)) >> 1
    assert sweep.sample(4, 7, k=sweep.normal(1.5, 0.1), f=sweep.uniform(0.7, 1.3), z=2)[3] == c[3]
    k = np.array([x["k"] for x in c])
    f = np.array([x["f"] for x in c])
    assert np.all((f >= 0.7) & (f < 1.3)) and {x["z"] for x in c} == {2}
    assert abs(k.mean() - 1.5) < 4 * 0.1 / np.sqrt(50) and 0.05 < k.std() < 0.15
    assert len({x["seed"] for x in c}) == 50
    # the parameters come from another stream than the one a task draws from the seed
    assert c[0]["k"] != 1.5 + 0.1 * np.random.default_rng(c[0]["seed"]).standard_normal()


def test_choice_draws_only_its_options_with_their_weights():
    c = sweep.sample(400, 1, ctl=sweep.choice("PID", "PID+RC", p=[0.25, 0.75]))
    n = sum(x["ctl"] == "PID+RC" for x in c)
    assert {x["ctl"] for x in c} == {"PID", "PID+RC"}
    assert abs(n - 300) < 4 * np.sqrt(400 * 0.25 * 0.75)
    assert sweep.choice(["a", "b"]) == sweep.choice("a", "b")


def test_product_takes_the_sample_seeds_and_grid_seeds_come_from_run_seed():
    g, s = sweep.grid(a=[1, 2]), sweep.sample(3, 5, b=sweep.uniform(0, 1))
    p = g * s
    assert len(p) == 6
    assert [x["seed"] for x in p] == [x["seed"] for x in s] * 2
    assert [(x["a"], x["b"]) for x in p] == [(a, y["b"]) for a in (1, 2) for y in s]
    r0, r1 = g.resolved(0), g.resolved(1)
    assert [s for _, _, s in r0] == [sweep.case_seed(0, {"a": a}) for a in (1, 2)]
    assert [s for _, _, s in r0] != [s for _, _, s in r1]
    assert len(g + s) == 5


def _case_seed_reference(seed, params):
    """The documented seed of a case without one, written out: 63 bits of the
    SHA-256 of ["seed", run seed, [[name, [type, value]], ...] in name order]."""
    import hashlib

    def exact(v):
        return ["f", float(v).hex()] if isinstance(v, float) else [type(v).__name__, v]

    key = json.dumps(
        ["seed", seed, sorted((k, exact(v)) for k, v in params.items())], separators=(",", ":")
    )
    return int.from_bytes(hashlib.sha256(key.encode()).digest()[:8], "big") >> 1


def test_grid_seeds_depend_on_the_parameters_not_the_position():
    small, grown = sweep.grid(a=[1, 2]), sweep.grid(a=[0, 2, 1, 3])
    by_a = {p["a"]: s for _, p, s in grown.resolved(7)}
    for _, p, s in small.resolved(7):
        assert s == by_a[p["a"]] == _case_seed_reference(7, p)
    assert sweep.case_seed(7, {"a": 1}) != sweep.case_seed(7, {"a": 1.0})


def test_identical_cases_run_once_and_replicates_are_explicit():
    g = sweep.grid(a=[1, 2])
    assert len(g + g) == 4 and len((g + g).resolved(0)) == 2
    assert [c[0] for c in (g + g).resolved(0)] == [c[0] for c in g.resolved(0)]
    r = g * sweep.replicates(3)
    rows = r.resolved(0)
    assert len(rows) == 6 and len({s for _, _, s in rows}) == 6
    assert [p["replicate"] for _, p, _ in rows] == [0, 1, 2, 0, 1, 2]
    df = sweep.run(square, sweep.grid(x=[2]) * sweep.replicates(2), progress=False, workers=1)
    assert list(df["replicate"]) != [None, None] and set(df["y"]) == {4}  # not passed to the task


def test_case_ids_name_the_task():
    g = sweep.grid(x=[1])
    (a,), (b,) = g.resolved(0, "repetitive"), g.resolved(0, square)
    assert a[0] != b[0] and a[2] == b[2]
    assert sweep.task_name(square) == "test_sweep_tasks:square"
    assert a[0] == sweep.case_id({"x": 1}, a[2], "repetitive")


def test_a_huge_grid_is_made_on_demand():
    import tracemalloc

    tracemalloc.start()
    g = sweep.grid(a=range(1000), b=range(1000), c=["u", "v"])
    _, peak = tracemalloc.get_traced_memory()
    tracemalloc.stop()
    assert len(g) == 2_000_000 and peak < 2_000_000  # bytes: the lists, not the cases
    assert g[1_234_567] == {"a": 617, "b": 283, "c": "v", "seed": None}
    assert g[-1] == {"a": 999, "b": 999, "c": "v", "seed": None}
    p = g * sweep.sample(3, 1, k=sweep.uniform(0, 1))
    assert len(p) == 6_000_000 and p[5]["a"] == 0 and p[5]["c"] == "v"
    assert p[5]["seed"] == sweep.sample(3, 1, k=sweep.uniform(0, 1))[2]["seed"]
    with pytest.raises(IndexError):
        g[2_000_000]


def test_case_ids_hash_parameters_and_seed():
    x = 0.1
    ids = {
        sweep.case_id({"a": x}, 0),
        sweep.case_id({"a": np.nextafter(x, 1.0)}, 0),
        sweep.case_id({"a": x}, 1),
        sweep.case_id({"a": 1}, 0),
        sweep.case_id({"a": 1.0}, 0),
        sweep.case_id({"a": "1"}, 0),
        sweep.case_id({"b": x}, 0),
    }
    assert len(ids) == 7
    assert sweep.case_id({"a": 1, "b": 2}, 3) == sweep.case_id({"b": 2, "a": 1}, 3)
    big = sweep.sample(2000, 0, u=sweep.choice(1, 2))
    assert len({cid for cid, _, _ in big.resolved()}) == 2000


@pytest.mark.parametrize(
    ("make", "name"),
    [
        (lambda: sweep.grid(seed=[1]), "seed"),
        (lambda: sweep.grid(status=[1]), "status"),
        (lambda: sweep.grid(a=[]), "a"),
        (lambda: sweep.grid(a=[[1, 2]]), "a"),
        (lambda: sweep.sample(0, 1), "n"),
        (lambda: sweep.sample(3, -1), "seed"),
        (lambda: sweep.sample(3, 1, a=object()), "a"),
        (lambda: sweep.normal(0, -1), "sd"),
        (lambda: sweep.normal(float("nan"), 1), "mean"),
        (lambda: sweep.uniform(2, 1), "hi"),
        (lambda: sweep.choice(), "options"),
        (lambda: sweep.choice(1, 2, p=[1.0]), "p"),
        (lambda: sweep.grid(a=[1]) * sweep.grid(a=[2]), "cases"),
        (lambda: sweep.grid(a=[2**63]), "a"),
        (lambda: sweep.replicates(0), "n"),
        (lambda: sweep.files("/nonexistent/*.csv"), "pattern"),
        (lambda: sweep.run("nope", sweep.grid(a=1)), "task"),
        (lambda: sweep.run(lambda a, seed: {}, sweep.grid(a=1)), "task"),
        (lambda: sweep.run(square, sweep.grid(x=1), workers=0), "workers"),
        (lambda: sweep.run(square, sweep.grid(x=1), seed=-2), "seed"),
        (lambda: sweep.run(square, {"x": 1}), "cases"),
        (lambda: sweep.run(square, sweep.grid(x=1), client=42), "client"),
        (lambda: sweep.run(square, sweep.grid(x=1), results="/nonexistent/r.csv"), "results"),
        (lambda: sweep.run(square, sweep.grid(x=1), results=3), "results"),
    ],
)
def test_bad_input_names_the_parameter(make, name):
    with pytest.raises(ParameterError, match=f"^{name}:"):
        make()


def test_dask_engine_without_dask_names_the_extra(monkeypatch):
    monkeypatch.setitem(sys.modules, "dask", None)
    for client in ("tcp://127.0.0.1:1", object()):
        with pytest.raises(ParameterError, match=r"client: .*pip install 'hystcomp\[dask\]'"):
            sweep.run(square, sweep.grid(x=1), client=client, progress=False)


def test_import_loads_neither_pandas_nor_dask():
    code = (
        "import json, sys, hystcomp\nhystcomp.sweep.grid(a=[1])\n"
        "print(json.dumps(sorted(m for m in sys.modules if m.split('.')[0] in "
        "('pandas', 'dask', 'distributed', 'pyarrow', 'scipy'))))"
    )
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, check=True, timeout=60)
    assert json.loads(out.stdout) == []


# ----------------------------------------------------------- local engine
@pytest.fixture(scope="module")
def local_table():
    cases = sweep.grid(x=[1, 2, 13, 4], label=["p", "q"]) + sweep.sample(3, 9, x=sweep.choice(5, 6))
    return cases, sweep.run(square, cases, progress=False, workers=2)


def test_local_table_matches_the_task_called_here(local_table):
    cases, df = local_table
    resolved = cases.resolved(0, square)
    assert list(df["case"]) == sorted(cid for cid, _, _ in resolved)
    assert set(df["task"]) == {"test_sweep_tasks:square"}
    assert list(df.columns) == [
        "case",
        "task",
        "x",
        "label",
        "seed",
        "y",
        "r",
        "big",
        "tag",
        "none",
        "status",
        "error",
        "elapsed_s",
        "worker",
    ]
    by_id = df.set_index("case")
    for cid, params, seed in resolved:
        row, want = by_id.loc[cid], expected_row(square, {**params, "seed": seed})
        assert row["seed"] == seed and row["x"] == params["x"]
        assert row["status"] == want["status"]
        if want["status"] == "ok":
            assert row["y"] == want["y"] and row["r"] == want["r"]  # bit for bit
            assert row["big"] == want["big"] and row["tag"] == want["tag"]
            assert pd.isna(row["none"]) and pd.isna(row["error"])
        else:
            assert row["error"] == "ValueError: thirteen is refused" and pd.isna(row["y"])
    assert (df["status"] == "error").sum() == 2  # x = 13 with either label
    assert str(df["y"].dtype) == "Int64" and str(df["big"].dtype) == "boolean"
    assert str(df["r"].dtype) == "float64" and str(df["label"].dtype) == "string"
    assert df["worker"].nunique() <= 2 and (df["elapsed_s"] >= 0).all()


def test_local_workers_run_with_one_thread(monkeypatch):
    monkeypatch.setenv("OMP_NUM_THREADS", "3")  # the user's setting is kept
    for name in ("OPENBLAS_NUM_THREADS", "HYSTCOMP_THREADS"):
        monkeypatch.delenv(name, raising=False)
    df = sweep.run(thread_environ, sweep.grid(k=[1]), progress=False, workers=1)
    assert df.loc[0, "openblas"] == "1" and df.loc[0, "hystcomp"] == "1"
    assert df.loc[0, "omp"] == "3"
    # this process's environment is as it was
    assert "OPENBLAS_NUM_THREADS" not in os.environ and "HYSTCOMP_THREADS" not in os.environ


def test_local_interrupted_sweep_resumes_to_the_uninterrupted_table(tmp_path):
    interrupted_then_resumed(tmp_path)


def test_local_worker_death_is_recomputed_without_duplicates(tmp_path):
    mark = tmp_path / "mark"
    cases = sweep.grid(x=list(range(6)), mark=str(mark))
    df = sweep.run(die_once, cases, progress=False, workers=2)
    assert mark.exists()  # the worker did die
    assert len(df) == 6 and df["case"].is_unique and (df["status"] == "ok").all()
    assert sorted(df["y"]) == [x + 0.5 for x in range(6)]


def test_results_file_keeps_other_rows_and_refuses_foreign_files(tmp_path):
    path = tmp_path / "r.parquet"
    a = sweep.run(square, sweep.grid(x=[1, 2]), results=path, progress=False, workers=1)
    b = sweep.run(square, sweep.grid(x=[1, 2, 3]), results=path, progress=False, workers=1)
    assert set(a["case"]) < set(b["case"])  # x = 1, 2 kept; only x = 3 ran
    kept = b.set_index("case").loc[a["case"], "worker"]
    assert list(kept) == list(a["worker"])
    other = sweep.run(square, sweep.grid(x=[7], label="z"), results=path, progress=False)
    assert len(other) == 1 and len(pd.read_parquet(path)) == 4
    foreign = tmp_path / "data.csv"
    foreign.write_text("u,y\n1,2\n")
    with pytest.raises(ParameterError, match="^results: .*not a sweep's results table"):
        sweep.run(square, sweep.grid(x=[1]), results=foreign, progress=False)
    assert foreign.read_text() == "u,y\n1,2\n"


def test_without_pyarrow_the_table_is_csv_and_resumes(tmp_path, monkeypatch):
    monkeypatch.setattr(_table, "has_pyarrow", lambda: False)
    cases = sweep.grid(x=[1, 2, 4])
    path = tmp_path / "r.parquet"
    with pytest.warns(RuntimeWarning, match="pyarrow is not installed"):
        first = sweep.run(square, cases[:2], results=path, progress=False, workers=1)
    assert not path.exists() and (tmp_path / "r.csv").exists()
    with pytest.warns(RuntimeWarning):
        whole = sweep.run(square, cases, results=path, progress=False, workers=1)
    again = whole.set_index("case").loc[first["case"]].reset_index()
    pd.testing.assert_frame_equal(again, first)
    assert list(pd.read_csv(tmp_path / "r.csv")["case"]) == list(whole["case"])


# ------------------------------------------------------- built-in tasks
def test_repetitive_task_is_the_study_row_and_the_exact_bound():
    got = sweep.repetitive(frequency_hz=25, resonance_scale=0.8, damping_scale=1.2, seed=3)
    stage = hystcomp.stages.repetitive_stage(dynamics=hystcomp.stages.flexure(f_n=640.0, zeta=0.12))
    study = hystcomp.studies.repetitive(stage, frequencies=(25,))
    assert got["e_max_25hz"] == study.row("PID+RC+H^-1", 25)["e_max"]
    assert got["e_rms_25hz"] == study.row("PID+RC+H^-1", 25)["e_rms"]
    # the bound, from the control layer directly (paper settings written out here)
    rc = hystcomp.RepetitiveControl.with_cutoff(400, 1.5, 250.0, 1e-4, m1=6, m2=0)
    st = hystcomp.rc_stability(stage.plant, stage.paper_pid(1.0, 1.0, 4.0), rc)
    assert got["k_rc_max_25hz"] == st.k_rc_max == got["k_rc_max"]
    assert got["ok"] == (bool(st.ok) and bool(np.isfinite(got["e_max_25hz"])))


def test_repetitive_task_perturbs_the_compensator_weights_with_the_seed():
    H = hystcomp.stages.shan_leang_hysteresis()
    inv = sweep.perturbed_compensator(H, 0.2, seed=11)
    x = np.random.default_rng(11).uniform(-1, 1, H.n)
    wanted = hystcomp.PrandtlIshlinskii(H.thresholds, H.weights * (1 + 0.2 * x), g0=H.g0, g1=H.g1)
    u = np.sin(np.linspace(0, 12, 400)) * 1.5
    assert np.array_equal(inv.simulate(u), wanted.inverse().simulate(u))
    a = sweep.repetitive(frequency_hz=25, pi_error=0.2, seed=11)
    b = sweep.repetitive(frequency_hz=25, pi_error=0.2, seed=12)
    exact = sweep.repetitive(frequency_hz=25)
    assert a == sweep.repetitive(frequency_hz=25, pi_error=0.2, seed=11)
    assert len({a["e_max_25hz"], b["e_max_25hz"], exact["e_max_25hz"]}) == 3
    assert a["k_rc_max"] == exact["k_rc_max"]  # the plant is not perturbed


def test_iterative_task_is_the_study_run():
    got = sweep.iterative(trajectory="ramp", iterations=3, seed=4)
    study = hystcomp.studies.iterative(
        iterations=3,
        trajectories=("ramp",),
        starts=("zero",),
        paper_gain=False,
        decay_from=None,
        seed=4,
    )
    run = study.run("ramp", "zero", "eq6")
    assert got["e_max"] == run["e_max"][-1] and got["true_e_rms"] == run["true_e_rms"][-1]
    assert got["e_max_0"] == run["e_max"][0] and got["rho"] == run["rho"]
    with pytest.raises(ParameterError, match="^u0:"):
        sweep.iterative(gain="paper", u0="model")


def _recording(path: Path, scale: float) -> None:
    H = hystcomp.PrandtlIshlinskii.exponential(**{**hystcomp.models.SHAN_LEANG_PI, "g0": scale})
    u = 2.0 * np.sin(np.linspace(0, 6 * np.pi, 1500)) * np.linspace(1, 0.3, 1500)
    y = H.simulate(u)
    np.savetxt(path, np.column_stack([u, y]), delimiter=",", header="u,y", comments="")


def test_fit_task_writes_the_model_idempotently(tmp_path):
    rec = tmp_path / "stage1.csv"
    _recording(rec, 0.79)
    (tmp_path / "models").mkdir()
    got = sweep.fit(str(rec), out_dir=str(tmp_path / "models"))
    model = Path(got["model_file"])
    assert model.parent == tmp_path / "models" and model.name.startswith("stage1.pi.")
    first = model.read_bytes()
    ref = hystcomp.identify.fit("pi", *_columns(rec), validation=0.25, n=8)
    assert got["e_max"] == ref.e_max and got["val_e_rms"] == ref.val_e_rms
    assert got["e_max"] < 1.0 and got["kind"] == "PrandtlIshlinskii"
    assert hystcomp.load(model).to_dict() == ref.model.to_dict()
    assert sweep.fit(str(rec), out_dir=str(tmp_path / "models")) == got
    assert model.read_bytes() == first


def test_fit_task_never_gives_two_cases_one_model_file(tmp_path):
    """Recordings of one name in two folders, a.csv beside a.npz, and one
    recording fitted with two settings: five cases, five model files, each the
    model of its own case."""
    out = tmp_path / "models"
    out.mkdir()
    recs = []
    for folder, scale in (("x", 0.75), ("y", 0.8)):
        (tmp_path / folder).mkdir()
        recs.append(tmp_path / folder / "stage.csv")
        _recording(recs[-1], scale)
    r = hystcomp.load_recording(recs[0])
    np.savez(tmp_path / "x" / "stage.npz", u=r.u, y=r.y)
    cases = [
        (str(recs[0]), 8),
        (str(recs[1]), 8),
        (str(tmp_path / "x" / "stage.npz"), 8),
        (str(recs[0]), 4),
        (str(recs[0]), 8),
    ]
    got = [sweep.fit(rec, n=n, out_dir=str(out)) for rec, n in cases]
    assert got[4] == got[0]  # the same case: its own file, rewritten alike
    files = [g["model_file"] for g in got[:4]]
    assert len(set(files)) == 4
    for (rec, n), g in zip(cases, got, strict=True):
        ref = hystcomp.identify.fit("pi", *_columns(Path(rec)), validation=0.25, n=n)
        assert hystcomp.load(g["model_file"]).to_dict() == ref.model.to_dict()


def _columns(rec: Path):
    r = hystcomp.load_recording(rec)
    return r.u, r.y


# ------------------------------------------------------------ command line
def test_cli_sweep_runs_a_spec_and_resumes(tmp_path, capsys):
    from hystcomp.cli import main

    recs = tmp_path / "recs"
    recs.mkdir()
    for i, s in enumerate((0.75, 0.8)):
        _recording(recs / f"s{i}.csv", s)
    spec = tmp_path / "fleet.toml"
    spec.write_text('task = "fit"\n[grid]\nn = [4]\n[files]\nrecording = "recs/*.csv"\n')
    out = tmp_path / "fleet.parquet"
    assert main(["sweep", str(spec), "-o", str(out), "--workers", "2", "--no-progress"]) == 0
    text = capsys.readouterr().out
    assert "2 cases: 2 ok, 0 failed" in text and "e_max" in text
    df = pd.read_parquet(out)
    assert sorted(Path(p).name.split(".")[0] for p in df["model_file"]) == ["s0", "s1"]
    assert all(Path(p).exists() for p in df["model_file"])
    assert main(["sweep", str(spec), "-o", str(out), "--json", "--no-progress"]) == 0
    summary = json.loads(capsys.readouterr().out)
    assert summary["cases"] == 2 and summary["ok"] == 2
    pd.testing.assert_frame_equal(pd.read_parquet(out), df)  # nothing ran again


def test_a_recording_the_fit_refuses_is_an_error_row_naming_why(tmp_path):
    """The fit task checks the recording as `hystcomp fit` does: a clipped
    sensor and an output unrelated to the input are error rows that say so,
    no model file is written for them, and the good recording is fitted."""
    recs = tmp_path / "recs"
    recs.mkdir()
    _recording(recs / "good.csv", 0.8)
    u, y = _columns(recs / "good.csv")
    clipped = np.minimum(y, np.quantile(y, 0.7))
    noise = np.random.default_rng(4).normal(0.0, 1.0, u.size)
    for name, out in (("clipped", clipped), ("unrelated", noise)):
        np.savetxt(
            recs / f"{name}.csv",
            np.column_stack([u, out]),
            delimiter=",",
            header="u,y",
            comments="",
        )
    cases = sweep.grid(recording=sorted(str(p) for p in recs.glob("*.csv")))
    df = sweep.run("fit", cases, progress=False, workers=1)
    by = {Path(r).stem: row for r, row in zip(df["recording"], df.itertuples(), strict=True)}
    assert by["good"].status == "ok" and Path(by["good"].model_file).exists()
    assert by["clipped"].status == "error" and "RecordingError: y:" in by["clipped"].error
    assert "clipped sensor" in by["clipped"].error
    assert by["unrelated"].status == "error" and "variance" in by["unrelated"].error
    assert sorted(p.name.split(".")[0] for p in recs.glob("*.json")) == ["good"]


def test_cli_sweep_spec_with_sample_and_bad_specs(tmp_path, capsys):
    from hystcomp.cli import main
    from hystcomp.sweep._spec import load_spec

    spec = tmp_path / "mc.toml"
    spec.write_text(
        'task = "test_sweep_tasks:square"\nseed = 3\n[grid]\nlabel = ["u", "v"]\n'
        "[sample]\nn = 4\nseed = 2\nx = { choice = [1, 2, 3] }\n"
    )
    task, cases, seed = load_spec(spec)
    assert task is square and seed == 3
    want = sweep.grid(label=["u", "v"]) * sweep.sample(4, 2, x=sweep.choice(1, 2, 3))
    assert list(cases) == list(want)
    for text, msg in [
        ("[grid]\na = [1]\n", "names no task"),
        ('task = "fit"\nbogus = 1\n', "unknown key bogus"),
        ('task = "fit"\n', "has no"),
        ('task = "fit"\n[sample]\nn = 2\na = { poisson = [1] }\n', "sample.a"),
        ("task = \n", "not valid TOML"),
    ]:
        spec.write_text(text)
        assert main(["sweep", str(spec), "-o", str(tmp_path / "x.csv"), "--no-progress"]) == 2
        err = capsys.readouterr().err
        assert err.count("\n") == 1 and msg in err, err


# ---------------------------------------------------------------- studies
def test_robust_rc_bound_is_the_smallest_of_the_family():
    import matplotlib

    matplotlib.use("Agg")
    r = hystcomp.studies.robust_rc(resonance_scale=[0.7, 1.0], damping_scale=[0.7], workers=2)
    bounds = []
    for f_n in (560.0, 800.0):
        stage = hystcomp.stages.repetitive_stage(
            dynamics=hystcomp.stages.flexure(f_n=f_n, zeta=0.1 * 0.7)
        )
        rc = hystcomp.RepetitiveControl.with_cutoff(400, 1.5, 250.0, 1e-4, m1=6, m2=0)
        bounds.append(hystcomp.rc_stability(stage.plant, stage.paper_pid(), rc))
    assert np.isclose(r.k_rc_max_min, min(b.k_rc_max for b in bounds), rtol=1e-12, atol=0)
    assert r.safe == all(b.ok for b in bounds)
    assert r.safe is False and r.k_rc_max_min < 1.5  # the 560 Hz, zeta 0.07 corner
    rs, ds, kmax, emax = r.maps()
    assert list(rs) == [0.7, 1.0] and list(ds) == [0.7] and kmax.shape == emax.shape == (1, 2)
    assert len(r.plot().axes) == 4  # two maps and their colour bars


def test_mismatch_is_the_distribution_of_the_perturbed_row():
    m = hystcomp.studies.mismatch(n=3, seed=5, workers=2)
    want = [
        sweep.repetitive(frequency_hz=25.0, pi_error=0.2, seed=int(s))["e_max_25hz"]
        for s in m.table["seed"]
    ]
    assert list(m.e_max) == want
    exact = hystcomp.studies.repetitive(frequencies=(25,)).row("PID+RC+H^-1", 25)["e_max"]
    assert m.exact_e_max == exact and m.paper_e_max == 1.72
    assert m.quantiles[50] == np.percentile(want, 50)


# ------------------------------------------------- what a sweep never loses
def test_a_task_raising_system_exit_or_keyboard_interrupt_is_an_error_row():
    cases = sweep.grid(x=[0, 1, 2], kind=["exit", "interrupt"])
    df = sweep.run(raises, cases, progress=False, workers=2).set_index(["x", "kind"])
    assert (df.loc[[0, 2], "status"] == "ok").all()
    assert df.loc[(1, "exit"), "error"] == "SystemExit: 3"
    assert df.loc[(1, "interrupt"), "error"] == "KeyboardInterrupt: from the task"


def test_an_integer_metric_beyond_64_bits_is_an_error_row_and_the_file_is_kept(tmp_path):
    out = tmp_path / "r.parquet"
    df = sweep.run(huge, sweep.grid(x=[0, 1, 2]), results=out, progress=False, workers=1)
    by_x = df.set_index("x")
    assert list(by_x.loc[[0, 2], "n"]) == [0, 2] and by_x.loc[1, "status"] == "error"
    assert "64 bits" in by_x.loc[1, "error"]
    again = sweep.run(huge, sweep.grid(x=[0, 1, 2]), results=out, progress=False, workers=1)
    pd.testing.assert_frame_equal(again, df)  # resumed from the file, nothing rerun


def test_a_results_file_of_an_earlier_version_is_refused_for_resume(tmp_path):
    out = tmp_path / "old.csv"
    out.write_text("case,x,seed,y,status,error,elapsed_s,worker\nab12,1,5,1,ok,,0.1,h/1\n")
    with pytest.raises(ParameterError, match="^results: .*earlier hystcomp.*another results"):
        sweep.run(square, sweep.grid(x=[1]), results=out, progress=False)
    assert out.read_text().startswith("case,x,seed")  # left as it was


def test_a_results_file_keeps_another_tasks_rows_apart(tmp_path):
    out = tmp_path / "r.csv"
    a = sweep.run(square, sweep.grid(x=[2]), results=out, progress=False, workers=1)
    b = sweep.run(huge, sweep.grid(x=[2]), results=out, progress=False, workers=1)
    assert a.loc[0, "case"] != b.loc[0, "case"] and "n" in b.columns and "y" not in b.columns
    assert set(pd.read_csv(out)["task"]) == {"test_sweep_tasks:square", "test_sweep_tasks:huge"}


def _alive(pid: int) -> bool:
    try:
        state = Path(f"/proc/{pid}/status").read_text()
    except FileNotFoundError:
        return False
    return "\nState:\tZ" not in state  # a zombie has died; no one may reap it here


@pytest.mark.skipif(not Path("/proc/self/status").exists(), reason="reads /proc (Linux)")
def test_workers_die_with_a_killed_sweep(tmp_path):
    here = Path(__file__).parent
    code = (
        f"import sys; sys.path.insert(0, {str(here)!r})\n"
        "from hystcomp import sweep\nfrom test_sweep_tasks import sleeper\n"
        f"sweep.run(sleeper, sweep.grid(k=[0, 1], folder={str(tmp_path)!r}), "
        "progress=False, workers=2)\n"
    )
    proc = subprocess.Popen([sys.executable, "-c", code])
    pids = []
    t0 = time.monotonic()
    while len(pids) < 2 and time.monotonic() - t0 < 60:
        time.sleep(0.1)
        pids = [int(p.read_text()) for p in tmp_path.glob("*.pid") if p.read_text()]
    assert len(pids) == 2, "the workers did not start"
    proc.kill()
    proc.wait(10)
    t0 = time.monotonic()
    while any(_alive(p) for p in pids) and time.monotonic() - t0 < 10:
        time.sleep(0.1)
    assert not any(_alive(p) for p in pids), "a worker outlived its killed sweep"


def test_cli_sweep_interrupted_exits_130_saying_what_was_kept(tmp_path, capsys):
    from hystcomp.cli import main

    gate, out = tmp_path / "gate", tmp_path / "r.parquet"
    spec = tmp_path / "s.toml"
    spec.write_text(f'task = "test_sweep_tasks:gated"\n[grid]\nx = [2, 3]\ngate = ["{gate}"]\n')

    def interrupt():  # as Ctrl-C does, while the worker waits at the gate
        time.sleep(1.0)
        _thread.interrupt_main()
        time.sleep(0.3)
        gate.touch()

    signal.signal(signal.SIGINT, signal.default_int_handler)  # as in interrupt_when
    th = threading.Thread(target=interrupt, daemon=True)
    th.start()
    code = main(["sweep", str(spec), "-o", str(out), "--workers", "1", "--no-progress"])
    th.join()
    err = capsys.readouterr().err
    assert code == 130
    assert f"interrupted; the finished cases are kept in {out}" in err
    assert "Traceback" not in err
    assert len(pd.read_parquet(out)) < 2
