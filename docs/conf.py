"""Sphinx configuration of the hystcomp site: the Markdown guides and the API reference.

Build with ``python -m sphinx -W -b html docs docs/_build/html`` (or ``make docs``).
Autodoc imports the installed ``hystcomp`` (``pip install -e ".[docs]"``): the compiled
core ``hystcomp._core`` must be built, so the source tree is not put on ``sys.path``.
"""

from __future__ import annotations

from importlib.metadata import PackageNotFoundError
from importlib.metadata import version as _version

project = "hystcomp"
author = "the hystcomp developers"
copyright = "the hystcomp developers"
try:
    release = _version("hystcomp")
except PackageNotFoundError:  # pragma: no cover - docs built without the package
    release = ""
version = ".".join(release.split(".")[:2])

extensions = [
    "sphinx.ext.autodoc",
    "sphinx.ext.napoleon",
    "myst_parser",
]

# The guides are Markdown (read on GitHub too); the API pages are reStructuredText.
source_suffix = {".rst": "restructuredtext", ".md": "markdown"}
root_doc = "index"
exclude_patterns = ["_build", "Thumbs.db", ".DS_Store"]

# numpydoc-style docstrings
napoleon_google_docstring = False
napoleon_numpy_docstring = True
napoleon_use_rtype = False

autodoc_default_options = {"members": True, "member-order": "bysource"}
autodoc_typehints = "description"
autodoc_class_signature = "mixed"

# MyST: heading anchors (h1-h3) so that `[text](page.md#a-heading)` links resolve as
# they do on GitHub.
myst_heading_anchors = 3

# No intersphinx: the site builds without network access.
html_theme = "alabaster"
html_title = f"hystcomp {release}"
html_static_path: list[str] = []
