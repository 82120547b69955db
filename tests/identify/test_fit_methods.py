"""The fit methods come from one table (hystcomp.identify.METHODS): the command
line offers exactly those, and hystcomp.identify.fit runs the same fit as calling
the function directly."""

from __future__ import annotations

import subprocess
import sys

import numpy as np
import pytest

import hystcomp
from hystcomp import identify
from hystcomp.cli import build_parser


def _fit_choices() -> list[str]:
    parser = build_parser()
    sub = next(a for a in parser._actions if a.dest == "command")
    fit = sub.choices["fit"]
    return list(next(a for a in fit._actions if a.dest == "model").choices)


def test_cli_offers_exactly_the_table():
    # auto: fit_best over them; the MIMO forms: fit_mimo with --inputs/--outputs
    assert _fit_choices() == [*identify.METHODS, "auto", *identify.MIMO_MODELS]


def test_the_package_exports_each_fit_function_from_the_table():
    """The table names each fit function's module; the package's lazy table and
    ``__all__`` come from it, so each function resolves to the one defined there."""
    functions = {m.function: m.module for m in identify.METHODS.values()}
    others = {"fit_best", "fit_mimo"}  # over the table's families; the multi-axis fit
    assert set(functions) == {n for n in identify.__all__ if n.startswith("fit_")} - others
    for name, module in functions.items():
        fn = getattr(identify, name)
        assert callable(fn) and fn.__name__ == name
        assert fn.__module__ == f"hystcomp.identify.{module}", name
    assert len({m.function for m in identify.METHODS.values()}) == 10


def test_fit_runs_the_same_fit_as_the_function():
    H = hystcomp.stages.shan_leang_hysteresis()
    t = np.linspace(0, 4, 2000)
    u = 2 * np.sin(2 * np.pi * t) * np.linspace(1, 0.3, t.size)
    y = H.simulate(u)
    direct = identify.fit_pi(u, y, n=6, form="free", validation=0.3)
    table = identify.fit("pi-free", u, y, validation=0.3, n=6, levels=99, order=7)
    assert table.model == direct.model
    assert table.val_e_rms == direct.val_e_rms
    for name, m in identify.METHODS.items():
        assert callable(getattr(identify, m.function)), name


def test_bad_method_and_missing_dt_name_the_parameter():
    with pytest.raises(hystcomp.ParameterError, match="^method: expected one of pi, pi-free"):
        identify.fit("bouc", [0.0, 1.0], [0.0, 1.0])
    with pytest.raises(hystcomp.ParameterError, match="^dt:"):
        identify.fit("dynamics", np.zeros(100), np.zeros(100))


def test_listing_methods_does_not_import_scipy_optimize():
    code = "import hystcomp.cli, sys; print('scipy.optimize' in sys.modules)"
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True)
    assert out.stdout.strip() == "False"


def test_fit_out_saves_the_delay_and_provenance(tmp_path):
    """A model written by ``hystcomp fit --out`` carries its meta block: the delay
    it was fitted with, the sample time and its errors, which load back."""
    H = hystcomp.stages.shan_leang_hysteresis()
    dt = 1e-3
    t = np.arange(0, 6, dt)
    u = 2 * np.sin(2 * np.pi * t) * np.linspace(1, 0.2, t.size)
    y = np.concatenate([np.zeros(3), H.simulate(u)[:-3]])  # a 3-sample delay
    rec = tmp_path / "rec.csv"
    np.savetxt(rec, np.column_stack([t, u, y]), delimiter=",", header="t,u,y", comments="")
    out = tmp_path / "m.json"
    subprocess.run(
        [
            sys.executable,
            "-m",
            "hystcomp",
            "fit",
            str(rec),
            "--model",
            "pi-free",
            "--validation",
            "0.3",
            "--out",
            str(out),
        ],
        check=True,
        capture_output=True,
        text=True,
    )
    m = hystcomp.load(out)
    meta = m.meta
    direct = identify.fit_pi(u, y, n=8, form="free", validation=0.3)
    assert meta["delay"] == direct.delay == 3
    assert meta["dt"] == pytest.approx(dt)
    prov = meta["provenance"]
    assert prov["source"] == "rec.csv" and prov["samples"] == t.size
    assert prov["val_e_rms"] == pytest.approx(direct.val_e_rms)
    assert hystcomp.loads(out.read_text()) == m  # the meta block survives save/load
