"""The command line, called through main(argv) and as a module."""

from __future__ import annotations

import argparse
import subprocess
import sys

import pytest

import hystcomp
from hystcomp.cli import main


def test_version(capsys):
    with pytest.raises(SystemExit) as info:
        main(["--version"])
    assert info.value.code == 0
    assert hystcomp.__version__ in capsys.readouterr().out


def test_module_help():
    proc = subprocess.run(
        [sys.executable, "-m", "hystcomp", "--help"], capture_output=True, text=True, check=False
    )
    assert proc.returncode == 0
    assert "usage: hystcomp" in proc.stdout


def test_example_reports_exact_inverse(capsys):
    assert main(["example"]) == 0
    out = capsys.readouterr().out
    err = float(out.rsplit("=", 1)[1].split()[0])
    assert err < 1e-12
    width = float(out.split("loop width at equal input:")[1].split("%")[0])
    assert 12 < width < 16


def test_bad_arguments_exit_2(capsys):
    with pytest.raises(SystemExit) as info:
        main(["example", "--amplitude", "lots"])
    assert info.value.code == 2
    err = capsys.readouterr().err
    assert len(err.strip().splitlines()) == 1 and "amplitude" in err
    with pytest.raises(SystemExit) as info:
        main(["no-such-command"])
    assert info.value.code == 2


# --- every command: its normal path and one bad input, through main(argv) ---------

import json  # noqa: E402

import numpy as np  # noqa: E402


@pytest.fixture
def files(tmp_path):
    H = hystcomp.PrandtlIshlinskii.exponential(8, 0.0919, 0.0211, -6.2904, g0=0.7938, g1=0.0295)
    model = hystcomp.save(H, tmp_path / "pi.json")
    u = 1.5 * np.sin(np.linspace(0, 4 * np.pi, 400))
    sig = tmp_path / "u.csv"
    sig.write_text("u\n" + "\n".join(repr(float(x)) for x in u) + "\n")
    return H, model, u, sig, tmp_path


def test_simulate(files, capsys):
    H, model, u, sig, tmp = files
    out = tmp / "y.csv"
    assert main(["simulate", str(model), str(sig), "-o", str(out)]) == 0
    data = np.loadtxt(out, delimiter=",", skiprows=1)
    np.testing.assert_array_equal(data[:, 1], H.simulate(u))
    assert main(["simulate", str(model), str(tmp / "missing.csv")]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "missing.csv" in err[0]


def test_compensate(files, capsys):
    H, model, u, sig, tmp = files
    assert main(["compensate", str(model), str(sig), "--json", "-o", str(tmp / "c.csv")]) == 0
    data = json.loads(capsys.readouterr().out)
    assert data["e_max"] < 1e-9  # the exact inverse: the predicted error vanishes
    got = np.loadtxt(tmp / "c.csv", delimiter=",", skiprows=1)
    np.testing.assert_allclose(got[:, 1], H.inverse().simulate(u), rtol=0, atol=0)
    bad = tmp / "bad.json"
    bad.write_text('{"schema": 9, "kind": "Play", "params": {"r": 1}}')
    assert main(["compensate", str(bad), str(sig)]) == 2
    assert "schema" in capsys.readouterr().err


def test_ilc(capsys):
    assert main(["ilc", "--iterations", "5", "--samples", "500", "--json"]) == 0
    data = json.loads(capsys.readouterr().out)
    assert (
        data["iterations"] == 5
        and len(data["e_max"]) == data["trials"] == 6
        and data["e_max"][-1] < data["e_max"][0]
    )
    assert main(["ilc", "--rho", "-1", "--iterations", "2"]) == 2
    assert "rho" in capsys.readouterr().err


def test_rc(capsys):
    assert main(["rc", "--periods", "10", "--json"]) == 0
    data = json.loads(capsys.readouterr().out)
    assert data["ok"] and data["k_rc_max"] > 1.5 and data["e_max"] < 5
    assert main(["rc", "--m1", "-3"]) == 2
    assert "m1" in capsys.readouterr().err


def test_fit(files, capsys):
    H, model, u, sig, tmp = files
    rec = tmp / "rec.csv"
    t = np.linspace(0, 1, 3000)
    uu = 2 * np.sin(2 * np.pi * 3 * t) * (1 - 0.5 * t)
    rows = zip(uu.tolist(), H.simulate(uu).tolist(), strict=True)
    rec.write_text("u,y\n" + "\n".join(f"{a!r},{b!r}" for a, b in rows))
    out = tmp / "fit.json"
    png = tmp / "fit.png"
    args = ["fit", str(rec), "--model", "pi-free", "-o", str(out), "--plot", str(png)]
    assert main([*args, "--json"]) == 0
    data = json.loads(capsys.readouterr().out)
    assert data["e_max"] < 1.0 and data["val_e_max"] < 1.0
    assert hystcomp.load(out).kind == "PrandtlIshlinskii"
    assert png.read_bytes()[:4] == b"\x89PNG"
    assert main(["fit", str(rec), "--columns", "u", "y"]) == 0
    table = capsys.readouterr().out
    assert "validation" in table and "e_max %" in table
    assert main(["fit", str(rec), "--n", "0"]) == 2
    assert "n" in capsys.readouterr().err


def test_demo_bad_output_folder(tmp_path, capsys):
    blocker = tmp_path / "file"
    blocker.write_text("x")
    for flag in ("--out", "-o"):  # like every other command's output flag
        assert main(["demo", "--quick", flag, str(blocker / "sub")]) == 2
        err = capsys.readouterr().err.strip().splitlines()
        assert len(err) == 1 and err[0].startswith("hystcomp demo: error:"), err


def _exit_code(argv) -> int:
    """main's return value, or the code argparse exits with for a bad argument."""
    try:
        return main(argv)
    except SystemExit as exc:
        return int(exc.code)


def test_bad_numbers_name_their_flag(capsys):
    for argv, flag in (
        (["rc", "--frequency", "0"], "--frequency"),
        (["rc", "--frequency", "nan"], "--frequency"),
        (["rc", "--num", "0", "1"], "--num/--den"),
        (["rc", "--periods", "100000000"], "--periods"),
        (["ilc", "--samples", "100000000000"], "--samples"),
    ):
        assert _exit_code(argv) == 2, argv
        err = capsys.readouterr().err.strip().splitlines()
        assert len(err) == 1 and flag in err[0], (argv, err)


def test_output_into_a_missing_folder_names_the_folder(files, capsys):
    H, model, u, sig, tmp = files
    assert main(["simulate", str(model), str(sig), "-o", str(tmp / "nope" / "y.csv")]) == 2
    err = capsys.readouterr().err
    assert "nope" in err and ".tmp" not in err


def test_output_dash_is_stdout(files, capsys):
    H, model, u, sig, tmp = files
    assert main(["simulate", str(model), str(sig), "-o", "-"]) == 0
    lines = capsys.readouterr().out.splitlines()
    assert lines[0] == "u,y" and len(lines) == u.size + 1
    assert not (tmp / "-").exists()


def test_demo_refuses_a_protected_report_before_the_work(tmp_path, capsys, monkeypatch):
    """A write-protected report.md is refused at once (not after the studies ran),
    naming the file; --force gets past the check."""
    import hystcomp._demo

    ran = []
    monkeypatch.setattr(hystcomp._demo, "run_demo", lambda *a, **k: ran.append(k) or 1 / 0)
    out = tmp_path / "rep"
    out.mkdir()
    (out / "report.md").write_text("old")
    (out / "report.md").chmod(0o444)
    assert main(["demo", "--quick", "--out", str(out)]) == 2
    err = capsys.readouterr().err
    assert "report.md: the file is write-protected" in err and not ran
    assert (out / "report.md").read_text() == "old"
    with pytest.raises(ZeroDivisionError):  # past the check, into the (stubbed) demo
        main(["demo", "--quick", "--out", str(out), "--force"])
    assert ran == [{"quick": True, "quiet": False, "force": True}]


def test_number_options_take_negative_exponents_and_refuse_non_finite(tmp_path, capsys):
    """Every float option of every command: ``-1e-3`` is a value (not an option),
    and ``nan`` and ``inf`` are refused naming the option (argparse's own
    pattern and ``float`` take neither rule)."""
    from hystcomp import cli

    out = tmp_path / "ex.csv"
    argv = ["excite", "--dt", "1e-3", "--u-min", "-1e-3", "--u-max", "1e-3", "-o", str(out)]
    assert main(argv) == 0
    u = np.loadtxt(out, delimiter=",", skiprows=1)[:, 1]
    assert -1e-3 <= u.min() < -0.9e-3 and 0.9e-3 < u.max() <= 1e-3
    commands = cli.build_parser()._subparsers._group_actions[0].choices
    options = [
        (name, a.option_strings[0])
        for name, sub in commands.items()
        for a in sub._actions
        if a.type is float and a.option_strings
    ]
    assert len(options) > 10
    for name, sub in commands.items():
        assert sub._registry_get("type", float, float) is cli._finite_float, name
    for bad in ("nan", "inf", "-inf", "1e999"):
        with pytest.raises(argparse.ArgumentTypeError, match="finite"):
            cli._finite_float(bad)
    assert cli._finite_float("-2.5e-3") == -2.5e-3
    assert _exit_code(["excite", "--dt", "nan", "-o", str(tmp_path / "x.csv")]) == 2
    assert "error: --dt: expected a finite number" in capsys.readouterr().err


def test_fit_validation_outside_a_fraction_is_refused(tmp_path, capsys):
    rec = tmp_path / "r.csv"
    u = np.sin(np.linspace(0, 20, 400))
    np.savetxt(rec, np.column_stack([u, u]), delimiter=",", header="u,y", comments="")
    for bad in ("-1", "1", "nan", "1.5", "-1e-3"):
        assert _exit_code(["fit", str(rec), "--validation", bad]) == 2, bad
        err = capsys.readouterr().err
        assert "--validation" in err and "Traceback" not in err, err
