"""The README's example runs and prints what it promises; its commands exist."""

from __future__ import annotations

import contextlib
import io
import re

from conftest import REPO


def _blocks(lang: str) -> list[str]:
    text = (REPO / "README.md").read_text()
    return re.findall(rf"```{lang}\n(.*?)```", text, flags=re.S)


def test_readme_example_runs_and_inverts():
    (code,) = _blocks("python")
    assert len(code.strip().splitlines()) <= 5
    out = io.StringIO()
    with contextlib.redirect_stdout(out):
        exec(compile(code, "README.md", "exec"), {})
    assert float(out.getvalue().split()[-1]) < 1e-12


def test_readme_quick_start_has_install_and_test_commands():
    (sh,) = _blocks("sh")
    cmds = [line.split("#")[0].strip() for line in sh.splitlines() if line.strip()]
    assert cmds[0].startswith("pip install")
    assert "pytest" in cmds
    ci = (REPO / ".ci" / "run").read_text()
    for c in cmds[:2]:
        assert c in ci, f".ci/run must run the README command {c!r}"
