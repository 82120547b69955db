"""The documentation site builds without a warning, and documents every public name.

``python -m sphinx -n -W --keep-going -b html docs OUT`` (what ``make docs`` runs, with
``nitpicky = True`` set in docs/conf.py) turns every warning into an error: a guide
that myst cannot parse, a broken toctree, a docstring that docutils or napoleon cannot
read, a name autodoc cannot import, a cross-reference that resolves to nothing.
Skipped only where sphinx is not installed (``pip install '.[test]'`` brings it).
"""

from __future__ import annotations

import importlib
import importlib.util
import re
import subprocess
import sys
import time
import types

import pytest

from conftest import REPO

needs_sphinx = pytest.mark.skipif(
    importlib.util.find_spec("sphinx") is None,
    reason="sphinx not installed (pip install '.[docs]' or '.[test]')",
)

DOCS = REPO / "docs"
SUBPACKAGES = ("models", "control", "learning", "identify", "io", "stages", "studies")
MODULES = ("hystcomp", *(f"hystcomp.{s}" for s in SUBPACKAGES))


# ------------------------------------------------------------------- the site
@pytest.fixture(scope="module")
def site(tmp_path_factory):
    out = tmp_path_factory.mktemp("site")
    cmd = [sys.executable, "-m", "sphinx", "-n", "-W", "--keep-going", "-j", "auto"]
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


@needs_sphinx
def test_site_builds_without_warnings(site):
    assert (site / "index.html").is_file()


@needs_sphinx
def test_every_guide_is_a_page(site):
    guides = sorted(p.stem for p in DOCS.glob("*.md") if p.stem != "index")
    assert guides, "no guides found in docs/"
    missing = [g for g in guides if not (site / f"{g}.html").is_file()]
    assert not missing, f"guides without a page: {missing}"


def _exports() -> list[tuple[str, str, object]]:
    """``(module, name, object)`` for every public name of ``MODULES`` but the
    subpackages themselves and ``__version__``."""
    out = []
    for module in MODULES:
        mod = importlib.import_module(module)
        for name in mod.__all__:
            obj = getattr(mod, name)
            if not name.startswith("_") and not isinstance(obj, types.ModuleType):
                out.append((module, name, obj))
    return out


@needs_sphinx
def test_api_reference_documents_every_public_name(site):
    html = "\n".join(p.read_text() for p in (site / "api").glob("*.html"))
    documented = set(re.findall(r'id="(hystcomp(?:\.\w+)*)"', html))
    # an object exported under several paths (hystcomp.Play is hystcomp.models.Play,
    # hystcomp.identify.Recording is hystcomp.io.Recording) is documented under one
    paths: dict[int, set[str]] = {}
    for module, name, obj in _exports():
        paths.setdefault(id(obj), set()).add(f"{module}.{name}")
    missing = sorted(
        f"{module}.{name}" for module, name, obj in _exports() if not paths[id(obj)] & documented
    )
    assert not missing, f"public names missing from docs/api/*.rst: {missing}"


@needs_sphinx
def test_api_reference_documents_each_object_once(site):
    """A class or function exported under several paths is documented under one of
    them (documenting it twice makes two entries, or a duplicate-object warning)."""
    html = "\n".join(p.read_text() for p in (site / "api").glob("*.html"))
    documented = set(re.findall(r'id="(hystcomp(?:\.\w+)*)"', html))
    paths: dict[int, set[str]] = {}
    for module, name, obj in _exports():
        if isinstance(obj, type | types.FunctionType):  # a constant (1, a dict) is a value
            paths.setdefault(id(obj), set()).add(f"{module}.{name}")
    twice = sorted(str(sorted(p & documented)) for p in paths.values() if len(p & documented) > 1)
    assert not twice, f"objects documented under more than one path: {twice}"
