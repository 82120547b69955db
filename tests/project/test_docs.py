"""The documentation site builds without a warning, and documents every public name.

``python -m sphinx -n -W --keep-going -b html docs OUT`` (what ``make docs`` runs, with
``nitpicky = True`` set in docs/conf.py) turns every warning into an error: a guide
that myst cannot parse, a broken toctree, a docstring that docutils or napoleon cannot
read, a name autodoc cannot import, a cross-reference that resolves to nothing. The
site tests are skipped only where sphinx is not installed (``pip install '.[test]'``
brings it).

The docstring tests need no sphinx: every public name (each subpackage's ``__all__``
and ``hystcomp.__all__``, and the public methods and properties of every public
class) has a numpydoc docstring whose ``Parameters`` section names each parameter of
its signature, with a type; a ``Returns`` section unless it returns None; and a
``Raises`` section naming each hystcomp error its own body raises.
"""

from __future__ import annotations

import dataclasses
import importlib
import importlib.util
import inspect
import re
import subprocess
import sys
import textwrap
import time
import types

import pytest

import hystcomp
from conftest import REPO

needs_sphinx = pytest.mark.skipif(
    importlib.util.find_spec("sphinx") is None,
    reason="sphinx not installed (pip install '.[docs]' or '.[test]')",
)

DOCS = REPO / "docs"
SUBPACKAGES = (
    "models",
    "control",
    "learning",
    "identify",
    "io",
    "stages",
    "studies",
    "commissioning",
)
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


# ---------------------------------------------------------------- docstrings
def _public_classes() -> dict[str, type]:
    """Public path -> class, once per class: under the first subpackage that exports
    it, else the top level (``hystcomp.models.Play``, ``hystcomp.ParameterError``)."""
    out: dict[str, type] = {}
    seen: set[int] = set()
    for module, name, obj in sorted(_exports(), key=lambda e: e[0] == "hystcomp"):
        if isinstance(obj, type) and id(obj) not in seen:
            seen.add(id(obj))
            out[f"{module}.{name}"] = obj
    return out


def _public_functions() -> dict[str, types.FunctionType]:
    """Public path -> function, once per function (paths as for the classes)."""
    out: dict[str, types.FunctionType] = {}
    seen: set[int] = set()
    for module, name, obj in sorted(_exports(), key=lambda e: e[0] == "hystcomp"):
        if isinstance(obj, types.FunctionType) and id(obj) not in seen:
            seen.add(id(obj))
            out[f"{module}.{name}"] = obj
    return out


def _members() -> dict[str, tuple[type, str, object]]:
    """Public path -> ``(class, name, raw attribute)`` for every public method,
    classmethod, staticmethod and property that hystcomp defines on a public class
    or on a private base of one (each once: under its own class when that is public,
    else under the first public subclass)."""
    classes = _public_classes()
    public = {cls: path for path, cls in classes.items()}
    out: dict[str, tuple[type, str, object]] = {}
    seen: set[tuple[type, str]] = set()
    for path, cls in classes.items():
        for klass in cls.__mro__:
            ours = klass.__module__.startswith("hystcomp")
            if not ours or (klass is not cls and klass in public):
                continue
            for name, raw in vars(klass).items():
                if name.startswith("_") or (klass, name) in seen:
                    continue
                if isinstance(raw, property | classmethod | staticmethod | types.FunctionType):
                    seen.add((klass, name))
                    out[f"{path}.{name}"] = (klass, name, raw)
    return out


CLASSES = _public_classes()
FUNCTIONS = _public_functions()
MEMBERS = _members()


def _own_doc(obj) -> str:
    """The docstring written on ``obj`` itself (a class's is not inherited)."""
    doc = obj.__dict__.get("__doc__") if isinstance(obj, type) else obj.__doc__
    return inspect.cleandoc(doc) if isinstance(doc, str) else ""


def _sections(doc: str) -> dict[str, list[str]]:
    """numpydoc sections (a heading line underlined with dashes) -> their lines;
    the text before the first heading is under ``""``."""
    lines = doc.splitlines()
    out: dict[str, list[str]] = {"": []}
    current, skip = "", False
    for i, line in enumerate(lines):
        if skip:
            skip = False
            continue
        nxt = lines[i + 1] if i + 1 < len(lines) else ""
        if line.strip() and not line.startswith(" ") and re.fullmatch(r"-{3,}", nxt.strip()):
            current, skip = line.strip(), True
            assert current not in out, f"section {current!r} twice"
            out[current] = []
        else:
            out[current].append(line)
    return out


def _entries(lines: list[str]) -> list[tuple[list[str], str]]:
    """The entries of a Parameters-like section: ``(names, type)`` per unindented
    ``name[, name] : type`` line; ``**options`` (numpydoc writes it without a type)
    gets the type ``"**"``."""
    out = []
    for line in lines:
        if not line.strip() or line.startswith(" "):
            continue
        names, colon, typ = line.partition(" : ")
        if not colon and line.rstrip().endswith(" :"):
            names = line.rstrip()[:-2]
        if names.lstrip("\\").startswith("*"):
            typ = typ or "**"
        out.append(([n.strip().lstrip("\\*") for n in names.split(",")], typ.strip()))
    return out


def _documented_params(doc: str, *sections: str) -> tuple[set[str], list[str]]:
    """Names under the given sections and the names listed without a type."""
    secs = _sections(doc)
    names: set[str] = set()
    untyped: list[str] = []
    for sec in sections:
        for ns, typ in _entries(secs.get(sec, [])):
            names.update(ns)
            if not re.sub(r"\boptional\b|\bdefault\b.*|[,\s]", "", typ):
                untyped.extend(ns)  # no type, or only "optional"
    return names, untyped


def _signature_params(func, *, drop_first: bool) -> list[str]:
    params = list(inspect.signature(func).parameters.values())
    if drop_first:
        params = params[1:]
    # a leading underscore marks a private parameter (Fit's _sim, set by the fits)
    return [p.name for p in params if not p.name.startswith("_")]


def _check_callable(path: str, func, doc: str, *, drop_first: bool, extra=()) -> list[str]:
    """What is wrong with the docstring of a function or method."""
    problems = []
    if not doc.strip():
        return [f"{path}: no docstring"]
    wanted = set(_signature_params(func, drop_first=drop_first))
    got, untyped = _documented_params(doc, "Parameters", *extra)
    if wanted - got:
        problems.append(f"{path}: Parameters lacks {sorted(wanted - got)}")
    if got - wanted:
        problems.append(f"{path}: Parameters names {sorted(got - wanted)}, not in the signature")
    if untyped:
        problems.append(f"{path}: no type for {sorted(untyped)} (write 'name : type')")
    return problems


def _returns_none(func) -> bool:
    ann = inspect.signature(func).return_annotation
    return ann is None or ann == "None"


def _check_returns(path: str, func, doc: str) -> list[str]:
    secs = _sections(doc)
    if _returns_none(func):
        return [f"{path}: returns None but has a Returns section"] if "Returns" in secs else []
    body = [line for line in secs.get("Returns", []) if line.strip()]
    return [] if body else [f"{path}: no Returns section"]


ERRORS = {
    name
    for name in hystcomp.__all__
    if isinstance(getattr(hystcomp, name), type)
    and issubclass(getattr(hystcomp, name), hystcomp.HystcompError)
}


def _raised_here(func) -> set[str]:
    """The hystcomp errors raised by a ``raise NAME(...)`` in ``func``'s own body."""
    try:
        src = textwrap.dedent(inspect.getsource(func))
    except (OSError, TypeError):  # pragma: no cover - no source
        return set()
    return set(re.findall(r"\braise (\w+Error)\b", src)) & ERRORS


def _check_raises(path: str, func, doc: str) -> list[str]:
    raised = _raised_here(func)
    if not raised:
        return []
    text = "\n".join(_sections(doc).get("Raises", []))
    named = set(re.findall(r"\b(\w+Error)\b", text))
    missing = raised - named
    return [f"{path}: raises {sorted(missing)}, not under Raises"] if missing else []


def test_every_public_class_documents_its_constructor():
    """The class docstring has the constructor's parameters under ``Parameters``
    (a dataclass's fields may be under ``Attributes`` instead: they are both)."""
    problems = []
    for path, cls in CLASSES.items():
        doc = _own_doc(cls)
        if not doc.strip():
            problems.append(f"{path}: no docstring")
            continue
        init = cls.__init__
        own = getattr(init, "__module__", None) or ""
        if not (own.startswith("hystcomp") or dataclasses.is_dataclass(cls)):
            continue  # a built-in constructor (most errors): *args, **kwargs
        for names, _ in _entries(_sections(doc).get("Attributes", [])):
            if len(names) > 1:  # napoleon makes one attribute named "a, b" of them
                problems.append(f"{path}: Attributes lists {names} on one line")
        extra = ("Attributes",) if dataclasses.is_dataclass(cls) else ()
        problems += _check_callable(path, cls, doc, drop_first=False, extra=extra)
        problems += _check_raises(path, init, doc)
    assert not problems, "\n".join(problems)


def _check_documented(path: str, func, doc: str, drop_first: bool) -> list[str]:
    """Every check of a function's or method's docstring: parameters, returns, raises."""
    problems = _check_callable(path, func, doc, drop_first=drop_first)
    if doc.strip():
        problems += _check_returns(path, func, doc)
        problems += _check_raises(path, func, doc)
    return problems


def test_every_public_function_is_documented():
    problems = []
    for path, func in FUNCTIONS.items():
        problems += _check_documented(path, func, _own_doc(func), drop_first=False)
    assert not problems, "\n".join(problems)


def test_every_public_method_and_property_is_documented():
    """Methods as functions (``self``/``cls`` not documented); an override without a
    docstring of its own shows the docstring it overrides (as autodoc does), which
    must fit its signature too. A property's first line has no colon: napoleon would
    read the text before it as the type."""
    problems = []
    for path, (klass, name, raw) in MEMBERS.items():
        if isinstance(raw, property):
            doc = inspect.getdoc(raw) or ""
            first = doc.splitlines()[0] if doc else ""
            bare = re.sub(
                r"(:(?:[a-zA-Z0-9]+[\-_+:.])*[a-zA-Z0-9]+:`.+?`)|(``.+?``)|(`.+?`)", "", first
            )
            if not doc.strip():
                problems.append(f"{path}: no docstring")
            elif re.search(r"(?<!:):(?!:)", bare):
                problems.append(f"{path}: a colon in the first line {first!r}")
            continue
        func = raw.__func__ if isinstance(raw, classmethod | staticmethod) else raw
        doc = inspect.getdoc(getattr(klass, name)) or ""
        problems += _check_documented(path, func, doc, drop_first=not isinstance(raw, staticmethod))
    assert not problems, "\n".join(problems)


def test_the_walk_finds_the_public_names():
    """The checks above see what they should (a walk that found nothing would pass)."""
    assert {"hystcomp.models.Preisach", "hystcomp.ParameterError"} <= set(CLASSES)
    assert "hystcomp.identify.fit_pi" in FUNCTIONS and "hystcomp.io.load" in FUNCTIONS
    for member in (
        "hystcomp.models.Preisach.gaussian",  # classmethod
        "hystcomp.models.Preisach.mu_min",  # property
        "hystcomp.io.Model.with_meta",  # on a base class
        "hystcomp.stages.RepetitiveStage.paper_pid",
    ):
        assert member in MEMBERS, member
    assert len(CLASSES) >= 35 and len(FUNCTIONS) >= 25 and len(MEMBERS) >= 100


def test_the_section_parser():
    doc = inspect.cleandoc(
        """Summary.

        Parameters
        ----------
        u, y : array_like
            Input and output.
        n
            No type.
        m : optional
            No type either.
        **options
            Passed on.

        Returns
        -------
        float
            A number.
        """
    )
    assert set(_sections(doc)) == {"", "Parameters", "Returns"}
    names, untyped = _documented_params(doc, "Parameters")
    assert names == {"u", "y", "n", "m", "options"} and untyped == ["n", "m"]
