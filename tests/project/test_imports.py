"""The Python layers point one way: every import in the package (at the top of a
module, inside a function, under ``if TYPE_CHECKING:``) goes down the order that
docs/development.md ("Layers") writes down, and never into another subpackage's
private module or private name. The order is read from that page, so the page and
this test cannot disagree."""

from __future__ import annotations

import ast
import re
from pathlib import Path

import pytest

import hystcomp
from conftest import REPO

PACKAGE = Path(hystcomp.__file__).parent
ROOT = "hystcomp"
DOC = (
    REPO / "docs" / "development.md"
)  # the checkout's, whether or not the package is installed from it


def layer_order(text: str) -> list[str]:
    """The units of the block after "## Layers", lowest first: one layer a line,
    several units on a line ordered left to right; ``#`` starts a comment."""
    section = text.split("\n## Layers\n", 1)[1]
    block = re.search(r"```text\n(.*?)```", section, re.S)
    assert block, "docs/development.md: no ```text block under ## Layers"
    units = []
    for line in block.group(1).splitlines():
        units += line.split("#", 1)[0].split()
    return units


ORDER = layer_order(DOC.read_text())
LEVEL = {unit: i for i, unit in enumerate(ORDER)}
SUBPACKAGES = {p.name for p in PACKAGE.iterdir() if (p / "__init__.py").is_file()}


def module_name(path: Path) -> str:
    """``hystcomp.models._operators`` for models/_operators.py (a package is its
    ``__init__``)."""
    parts = list(path.relative_to(PACKAGE.parent).with_suffix("").parts)
    if parts[-1] == "__init__":
        parts.pop()
    return ".".join(parts)


def unit(module: str) -> str:
    """The layer unit of a module: a subpackage (``models``), a top-level module
    (``_validate``, ``cli``), the package itself (``hystcomp``), a unit the order
    names by its dotted path (``sweep._tasks``), or ``__main__`` for every program
    (``python -m hystcomp``, ``python -m hystcomp.identify``)."""
    parts = module.split(".")[1:]
    if not parts:
        return ROOT
    if parts[-1] == "__main__":
        return "__main__"
    for n in range(len(parts), 1, -1):
        if ".".join(parts[:n]) in LEVEL:
            return ".".join(parts[:n])
    return parts[0]


def subpackage(module: str) -> str | None:
    parts = module.split(".")
    return parts[1] if len(parts) > 1 and parts[1] in SUBPACKAGES else None


def is_module(module: str) -> bool:
    """Whether ``module`` is a module or package of the tree (or the compiled core)."""
    rel = Path(*module.split(".")[1:]) if "." in module else Path()
    base = PACKAGE / rel
    return (
        module == f"{ROOT}._core"
        or base.with_suffix(".py").is_file()
        or (base / "__init__.py").is_file()
    )


def _type_checking_lines(tree: ast.AST) -> set[int]:
    """The lines of the ``if TYPE_CHECKING:`` blocks of ``tree``."""
    out = set()
    for node in ast.walk(tree):
        if isinstance(node, ast.If) and ast.unparse(node.test) == "TYPE_CHECKING":
            for child in node.body:
                out |= set(range(child.lineno, (child.end_lineno or child.lineno) + 1))
    return out


def imports(module: str, source: str, is_package: bool):
    """``(line, target module, imported name or None, under TYPE_CHECKING)`` for
    every import of the package's own modules in ``source``, wherever it sits (the
    whole tree is walked: functions and ``if TYPE_CHECKING:`` blocks included)."""
    package = module if is_package else module.rpartition(".")[0]
    tree = ast.parse(source)
    typing_only = _type_checking_lines(tree)
    for node in ast.walk(tree):
        hint = getattr(node, "lineno", 0) in typing_only
        if isinstance(node, ast.Import):
            for alias in node.names:
                if alias.name == ROOT or alias.name.startswith(ROOT + "."):
                    yield node.lineno, alias.name, None, hint
        elif isinstance(node, ast.ImportFrom):
            if node.level:
                base = package.split(".")
                base = base[: len(base) - (node.level - 1)]
                target = ".".join(base + ([node.module] if node.module else []))
            else:
                target = node.module or ""
            if target != ROOT and not target.startswith(ROOT + "."):
                continue
            for alias in node.names:
                sub = f"{target}.{alias.name}"
                if is_module(sub):  # `from . import _core`, `from .. import identify`
                    yield node.lineno, sub, None, hint
                else:
                    yield node.lineno, target, alias.name, hint


def violations(module: str, source: str, is_package: bool = False, where: str = "") -> list[str]:
    """What breaks the layers in ``source`` (the code of ``module``), one line each,
    naming the file, the line and the rule."""
    where = where or module
    src_unit, src_sub = unit(module), subpackage(module)
    out = []
    if src_unit not in LEVEL:
        return [f"{where}: {src_unit!r} is not in the layer order (docs/development.md, Layers)"]
    for line, target, name, hint in imports(module, source, is_package):
        tgt_unit, tgt_sub = unit(target), subpackage(target)
        text = f"{target}" + (f" ({name})" if name else "")
        if tgt_unit not in LEVEL:
            out.append(f"{where}:{line}: imports {text}, which is not in the layer order")
            continue
        # a package's own lazy table, spelled out for type checkers (the names
        # its __getattr__ loads by name on first use)
        own_lazy = hint and is_package and src_sub is not None and tgt_sub == src_sub
        if LEVEL[tgt_unit] > LEVEL[src_unit] and not own_lazy:
            out.append(
                f"{where}:{line}: imports upward: {src_unit} imports {text} of "
                f"{tgt_unit}, a higher layer"
            )
        if tgt_sub is not None and tgt_sub != src_sub:
            private = [p for p in target.split(".")[2:] if p.startswith("_")]
            if private:
                out.append(
                    f"{where}:{line}: imports the private module {target} of another "
                    f"subpackage; import from {ROOT}.{tgt_sub} what it exports"
                )
            elif name is not None and name.startswith("_"):
                out.append(
                    f"{where}:{line}: imports the private name {name} of another "
                    f"subpackage ({target})"
                )
    return out


# ------------------------------------------------------------------ the rule
def test_every_unit_of_the_package_is_in_the_order_once():
    assert len(ORDER) == len(set(ORDER)), "a unit named twice in docs/development.md"
    units = {unit(module_name(p)) for p in PACKAGE.rglob("*.py")} | {"_core"}  # compiled
    assert units <= set(ORDER), f"not in the layer order: {sorted(units - set(ORDER))}"
    assert set(ORDER) <= units, f"named in the order but not in the package: {set(ORDER) - units}"


def test_imports_point_down_the_layers():
    bad = []
    for path in sorted(PACKAGE.rglob("*.py")):
        where = str(path.relative_to(PACKAGE.parent))
        bad += violations(
            module_name(path), path.read_text(), path.name == "__init__.py", where=where
        )
    assert not bad, "imports against the layers:\n" + "\n".join(bad)


# ------------------------------------------------------- the checker itself
@pytest.mark.parametrize(
    ("module", "source", "rule"),
    [
        # upward, at the top of a module
        ("hystcomp.models._x", "from ..control import PID\n", "imports upward"),
        # upward, inside a function (where a cycle hides)
        (
            "hystcomp.io._x",
            "def f():\n    from ..models import Play  # deferred: x\n",
            "imports upward",
        ),
        # upward, under TYPE_CHECKING: a type of a higher layer is still a dependency
        (
            "hystcomp.control._x",
            "TYPE_CHECKING = False\nif TYPE_CHECKING:\n    from ..studies import TABLE_I\n",
            "imports upward",
        ),
        # absolute spellings are the same imports
        ("hystcomp.models._x", "import hystcomp.stages\n", "imports upward"),
        ("hystcomp.models._x", "from hystcomp import sweep\n", "imports upward"),
        # a name of the package itself (the facade is above every subpackage)
        ("hystcomp.io._x", "from .. import _SHORTCUT_NAMES\n", "imports upward"),
        # into another subpackage's private module, even downward
        ("hystcomp.control._x", "from ..models._operators import Play\n", "private module"),
        ("hystcomp.cli", "from .sweep._spec import command\n", "private module"),
        # a private name of another subpackage
        ("hystcomp.control._x", "from ..models import _restore_stepper\n", "private name"),
    ],
)
def test_the_checker_finds_each_kind_of_violation(module, source, rule):
    found = violations(module, source, is_package=False)
    assert len(found) == 1 and rule in found[0], found
    assert f"{module}:" in found[0]  # the file and the line


@pytest.mark.parametrize(
    ("module", "source"),
    [
        ("hystcomp.control._x", "from ..models import Play, Operator\n"),
        ("hystcomp.control._x", "from ._controllers import PID\n"),  # own private module
        ("hystcomp.control._x", "from .._validate import as_dt\n"),  # the shared base
        ("hystcomp.control._x", "from .. import _core\n"),
        ("hystcomp.studies._x", "from ..sweep import grid, run\n"),  # the engine is below
        ("hystcomp.sweep._tasks", "from ..studies import repetitive\n"),  # tasks above
        ("hystcomp.identify.__main__", "from ..stages import repetitive_stage\n"),
        ("hystcomp.cli", "from . import __version__\n"),
    ],
)
def test_the_checker_passes_what_the_layers_allow(module, source):
    assert violations(module, source) == []


def test_type_checking_allows_only_a_package_its_own_lazy_table():
    lazy = "TYPE_CHECKING = False\nif TYPE_CHECKING:\n    from ._tasks import TASKS\n"
    assert violations("hystcomp.sweep", lazy, is_package=True) == []
    # the same import at run time, or from a module that is not the package, is upward
    assert "imports upward" in violations("hystcomp.sweep", "from ._tasks import TASKS\n", True)[0]
    assert "imports upward" in violations("hystcomp.sweep._engine", lazy)[0]


def test_the_order_puts_what_is_shared_below_its_users():
    """The order the issues of the package turned on: models below control (the
    linear blocks live in models), stages below identify and learning (a stage is
    a plant made of models), commissioning below studies, the sweep engine below
    the studies and the built-in tasks above them."""
    for low, high in [
        ("_validate", "io"),
        ("_signals", "stages"),
        ("io", "models"),
        ("models", "control"),
        ("control", "stages"),
        ("stages", "identify"),
        ("stages", "learning"),
        ("learning", "commissioning"),
        ("commissioning", "studies"),
        ("sweep", "studies"),
        ("studies", "sweep._tasks"),
        ("sweep._tasks", "hystcomp"),
        ("hystcomp", "cli"),
    ]:
        assert LEVEL[low] < LEVEL[high], (low, high)
