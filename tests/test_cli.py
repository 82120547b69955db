"""The command line, called through main(argv) and as a module."""

from __future__ import annotations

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
