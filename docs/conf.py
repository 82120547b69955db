"""Sphinx configuration of the hystcomp site: the Markdown guides and the API reference.

Build with ``python -m sphinx -n -W -b html docs docs/_build/html`` (or ``make docs``;
``nitpicky`` is on here, so ``-n`` only repeats it): every warning is an error, and
every cross-reference must resolve.

Autodoc imports the installed ``hystcomp`` (``pip install -e ".[docs]"``): the compiled
core ``hystcomp._core`` must be built, so the source tree is not put on ``sys.path``.
"""

from __future__ import annotations

import importlib
from importlib.metadata import PackageNotFoundError
from importlib.metadata import version as _version

import hystcomp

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

# numpydoc-style docstrings. The types of Parameters and Returns become links
# (``float``, ``numpy.ndarray``, ``PrandtlIshlinskii``); "optional" and "default"
# stay words; the type of a lone return value goes to "Return type", where autodoc
# would otherwise add the annotation a second time.
napoleon_google_docstring = False
napoleon_numpy_docstring = True
napoleon_preprocess_types = True
napoleon_use_rtype = True
napoleon_type_aliases = {
    "array_like": ":term:`array_like`",  # the glossary of api/index.rst
    "callable": ":py:class:`callable <typing.Callable>`",
}

autodoc_default_options = {"members": True, "member-order": "bysource"}
autodoc_typehints = "description"
# The annotations give the types of documented parameters and returns that the
# docstring leaves untyped, and nothing else: with "all" a class docstring's Raises
# list (after its Attributes) would get a second copy of the parameters.
autodoc_typehints_description_target = "documented"
autodoc_class_signature = "mixed"

# MyST: heading anchors (h1-h3) so that `[text](page.md#a-heading)` links resolve as
# they do on GitHub.
myst_heading_anchors = 3

# No intersphinx: the site builds without network access, so the types of other
# packages cannot resolve; they are named in the docstrings and annotations and
# left unlinked.
nitpicky = True
nitpick_ignore = [
    ("py:class", name)
    for name in (
        "numpy.ndarray",
        "pathlib.Path",
        "control.TransferFunction",
        "control.StateSpace",
        "scipy.signal.lti",
        "scipy.signal.StateSpace",
        "scipy.optimize.OptimizeResult",
        "matplotlib.figure.Figure",
        "matplotlib.axes.Axes",
        "numpy.random.Generator",
        "pandas.DataFrame",
        "dask.distributed.Client",
        "os.PathLike",
        "os.stat_result",
        "argparse.Namespace",
    )
]

html_theme = "alabaster"
html_title = f"hystcomp {release}"
html_static_path: list[str] = []


def _public_paths() -> dict[str, list[str]]:
    """Public name -> the paths it is exported under, ``hystcomp.<subpackage>.NAME``."""
    out: dict[str, list[str]] = {}
    for sub in hystcomp._SUBPACKAGES:
        for name in importlib.import_module(f"hystcomp.{sub}").__all__:
            out.setdefault(name, []).append(f"hystcomp.{sub}.{name}")
    return out


_PUBLIC = _public_paths()


def _resolve_public(app, env, node, contnode):
    """Resolve a reference to a public name the Python domain did not find.

    Docstrings name objects as users import them: a top-level shortcut
    ``hystcomp.NAME[.member]`` (:class:`~hystcomp.PrandtlIshlinskii`), or the bare
    name of a class of another subpackage as a type (``pid : PID`` on the stages
    page). Both are looked up under ``hystcomp.<subpackage>.NAME``, where the API
    pages document them (for a name two subpackages export, the one documented).
    """
    if node.get("refdomain") != "py":
        return None
    head, _, rest = node.get("reftarget", "").lstrip(".~").partition(".")
    name, member = rest.partition(".")[::2] if head == "hystcomp" else (head, rest)
    py = env.domains["py"]
    for path in _PUBLIC.get(name, []):
        target = f"{path}.{member}" if member else path
        found = py.resolve_xref(
            env, node["refdoc"], app.builder, node["reftype"], target, node, contnode
        )
        if found is not None:
            return found
    return None


def setup(app):
    app.connect("missing-reference", _resolve_public)
