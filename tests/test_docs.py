"""The documentation site builds without a warning, and documents every public name.

``python -m sphinx -W --keep-going -b html docs OUT`` (what ``make docs`` runs) turns
every warning into an error: a guide that myst cannot parse, a broken toctree, a
docstring that docutils or napoleon cannot read, a name autodoc cannot import.
Skipped only where sphinx is not installed (``pip install '.[test]'`` brings it).
"""

from __future__ import annotations

import importlib
import importlib.util
import re
import subprocess
import sys
import time

import pytest

from conftest import REPO

pytestmark = pytest.mark.skipif(
    importlib.util.find_spec("sphinx") is None,
    reason="sphinx not installed (pip install '.[docs]' or '.[test]')",
)

DOCS = REPO / "docs"


@pytest.fixture(scope="module")
def site(tmp_path_factory):
    out = tmp_path_factory.mktemp("site")
    cmd = [sys.executable, "-m", "sphinx", "-W", "--keep-going", "-j", "auto"]
    cmd += ["-b", "html", str(DOCS), str(out)]
    start = time.perf_counter()
    proc = subprocess.run(cmd, cwd=REPO, capture_output=True, text=True, timeout=600)
    took = time.perf_counter() - start
    assert proc.returncode == 0, (
        f"the documentation build failed or warned ({took:.0f} s): {' '.join(cmd)}\n"
        f"--- warnings and errors ---\n{proc.stderr[-12000:]}\n"
        f"--- output ---\n{proc.stdout[-3000:]}"
    )
    return out


def test_site_builds_without_warnings(site):
    assert (site / "index.html").is_file()


def test_every_guide_is_a_page(site):
    guides = sorted(p.stem for p in DOCS.glob("*.md") if p.stem != "index")
    assert guides, "no guides found in docs/"
    missing = [g for g in guides if not (site / f"{g}.html").is_file()]
    assert not missing, f"guides without a page: {missing}"


def _public(module: str) -> list[str]:
    mod = importlib.import_module(module)
    return [
        n
        for n in mod.__all__
        if not n.startswith("_") and not isinstance(getattr(mod, n), type(sys))
    ]


def test_api_reference_documents_every_public_name(site):
    html = "\n".join(p.read_text() for p in (site / "api").glob("*.html"))
    documented = set(re.findall(r'id="(hystcomp(?:\.\w+)*)"', html))
    short = {d.rsplit(".", 1)[-1] for d in documented}
    missing = []
    for module in ("hystcomp", "hystcomp.identify", "hystcomp.stages", "hystcomp.studies"):
        for name in _public(module):
            # top-level names: under hystcomp.NAME now, under a topic subpackage later
            ok = f"{module}.{name}" in documented or (module == "hystcomp" and name in short)
            # hystcomp.identify re-exports the recording reader documented at the top level
            ok = ok or (module == "hystcomp.identify" and f"hystcomp.{name}" in documented)
            if not ok:
                missing.append(f"{module}.{name}")
    assert not missing, f"public names missing from docs/api/*.rst: {missing}"
