"""The package layout: public subpackages by topic, each with a docstring and
``__all__``; top-level shortcuts that are the subpackages' own objects; lazy
loading, so ``import hystcomp`` stays cheap and ``hystcomp.identify`` works
without an import of its own; no benchmark or soak script inside the package."""

from __future__ import annotations

import ast
import importlib
import importlib.util
import json
import pickle
import subprocess
import sys
import types
from pathlib import Path

import pytest

import hystcomp

PACKAGE = Path(hystcomp.__file__).parent
SUBPACKAGES = tuple(
    sorted(p.parent.name for p in PACKAGE.glob("*/__init__.py") if p.parent.name[0] != "_")
)
"""The public subpackages, from the package's folders (not from hystcomp's table)."""
HEAVY = ("scipy.optimize", "matplotlib")


def _fresh(code: str, stdin: bytes | None = None) -> str:
    """Run ``code`` in a new interpreter (nothing imported yet); its stdout."""
    proc = subprocess.run(
        [sys.executable, "-c", code], input=stdin, capture_output=True, timeout=120, check=False
    )
    assert proc.returncode == 0, proc.stderr.decode()
    return proc.stdout.decode()


def _loaded(code: str) -> set[str]:
    """The modules loaded after running ``code`` in a new interpreter."""
    out = _fresh(code + "\nimport json, sys\nprint(json.dumps(sorted(sys.modules)))")
    return set(json.loads(out.splitlines()[-1]))


def _heavy(modules: set[str]) -> list[str]:
    return sorted(m for m in modules if any(m == h or m.startswith(h + ".") for h in HEAVY))


# --------------------------------------------------------------- top level
def test_every_top_level_name_resolves():
    assert len(hystcomp.__all__) == len(set(hystcomp.__all__))
    for name in hystcomp.__all__:
        assert getattr(hystcomp, name) is not None, name
    for name in ("load_recording", "Recording", "stages", "studies", "save", "PrandtlIshlinskii"):
        assert name in hystcomp.__all__


def test_dir_and_star_import_give_everything():
    listed = dir(hystcomp)
    assert set(hystcomp.__all__) <= set(listed)
    assert set(SUBPACKAGES) <= set(listed)
    out = _fresh(
        "import json\nfrom hystcomp import *\nimport hystcomp\n"
        "print(json.dumps([n for n in hystcomp.__all__ if n not in globals()]))"
    )
    assert json.loads(out) == []


def test_unknown_attribute_is_an_attribute_error():
    with pytest.raises(AttributeError, match="no_such_name"):
        hystcomp.no_such_name  # noqa: B018
    assert not hasattr(hystcomp, "bench") and not hasattr(hystcomp, "reliability")


@pytest.mark.parametrize("name", sorted(set(hystcomp.__all__) & set(hystcomp._SHORTCUTS)))
def test_shortcut_is_the_subpackage_object(name):
    sub = getattr(hystcomp, hystcomp._SHORTCUTS[name])
    assert name in sub.__all__
    assert getattr(hystcomp, name) is getattr(sub, name)


def test_shortcuts_and_re_exports_are_the_same_objects():
    assert hystcomp.PrandtlIshlinskii is hystcomp.models.PrandtlIshlinskii
    assert hystcomp.save is hystcomp.io.save
    assert hystcomp.simulate_loop is hystcomp.control.simulate_loop
    assert hystcomp.IterativeControl is hystcomp.learning.IterativeControl
    assert hystcomp.identify.load_recording is hystcomp.io.load_recording
    assert hystcomp.identify.Recording is hystcomp.io.Recording is hystcomp.Recording
    assert hystcomp.stages.SHAN_LEANG_PI is hystcomp.models.SHAN_LEANG_PI
    # every top-level name but the errors and the two subpackages has a home
    errors = {
        n
        for n, v in vars(hystcomp._errors).items()
        if isinstance(v, type) and issubclass(v, hystcomp.HystcompError)
    }
    assert set(hystcomp._errors.__all__) == errors and len(errors) == 10
    rest = set(hystcomp.__all__) - set(hystcomp._SHORTCUTS)
    assert rest == errors | {"__version__", "stages", "studies"}


def test_subpackages_all_come_from_the_shortcut_table():
    """Each subpackage's ``__all__`` is its entry of the top-level table plus only
    the names that are not top-level shortcuts."""
    moved = {"Cascade", "Creep", "DiscreteTF", "Series"}  # models' blocks, kept in control
    extra = {
        "models": {"SHAN_LEANG_PI", "rezero", "rezero_compensator"},
        "commissioning": {
            "LearnedFeedforward",
            "LoopCheck",
            "MimoDesign",
            "MimoExcitation",
            "MimoFeedforward",
            "PeriodicFeedforward",
            "check_controller",
            "design_mimo",
            "learn_feedforward",
            "mimo_feedforward",
            "mimo_multisine",
            "periodic_feedforward",
            "preview_filter",
            "robustness_table",
            "run_mimo_scan",
        },
        "io": {"atomic_write", "check_target", "register"},
        "control": {
            "CONTROLLERS",
            "ControllerStructure",
            "closed_loop_polynomial",
            "controller_structure",
            "small_gain_bounds",
            "rc_gain_limits",
        }
        | moved,
    }
    assert set(hystcomp._SHORTCUT_NAMES) == {"models", "control", "learning", "io", "commissioning"}
    assert hystcomp._SHORTCUT_NAMES is hystcomp._shortcuts.SHORTCUT_NAMES
    for name in moved:
        assert getattr(hystcomp.control, name) is getattr(hystcomp.models, name), name
    for sub, names in hystcomp._SHORTCUT_NAMES.items():
        mod = importlib.import_module(f"hystcomp.{sub}")
        assert set(mod.__all__) == set(names) | extra.get(sub, set()), sub
        assert not (extra.get(sub, set()) - moved) & set(hystcomp.__all__), sub


def test_type_checking_imports_match_the_lazy_table():
    """The ``if TYPE_CHECKING:`` block (what type checkers and IDEs see) names the
    same objects, from the same subpackages, as the table resolved at run time."""
    tree = ast.parse((PACKAGE / "__init__.py").read_text())
    ifs = [n for n in tree.body if isinstance(n, ast.If)]
    (block,) = [n for n in ifs if ast.unparse(n.test) == "TYPE_CHECKING"]
    names, subs = {}, set()
    for node in block.body:
        if isinstance(node, ast.ImportFrom) and node.module is None:
            subs |= {a.name for a in node.names}
        elif isinstance(node, ast.ImportFrom):
            names |= {a.name: node.module for a in node.names}
    assert names == hystcomp._SHORTCUTS
    assert subs == set(SUBPACKAGES) == set(hystcomp._SUBPACKAGES)


# ------------------------------------------------------------- subpackages
@pytest.mark.parametrize("sub", SUBPACKAGES)
def test_subpackage_has_docstring_and_complete_all(sub):
    mod = importlib.import_module(f"hystcomp.{sub}")
    assert mod.__doc__ and len(mod.__doc__.strip().splitlines()) >= 3, sub
    assert mod.__all__ and len(mod.__all__) == len(set(mod.__all__))
    for name in mod.__all__:
        assert getattr(mod, name) is not None, f"hystcomp.{sub}.{name}"
    public = {
        n
        for n, v in vars(mod).items()
        if not n.startswith("_") and not isinstance(v, types.ModuleType) and n != "annotations"
    }
    assert public == set(mod.__all__), f"hystcomp.{sub}: public names not in __all__"


def test_implementation_modules_live_in_their_subpackage():
    where = {
        "PrandtlIshlinskii": "hystcomp.models._operators",
        "Preisach": "hystcomp.models._preisach",
        "DiscreteTF": "hystcomp.models._linear",
        "Creep": "hystcomp.models._creep",
        "Series": "hystcomp.models._series",
        "Operator": "hystcomp.models._operators",
        "PID": "hystcomp.control._controllers",
        "rc_stability": "hystcomp.control._stability",
        "simulate_loop": "hystcomp.control._loop",
        "IterativeControl": "hystcomp.learning._ilc",
        "ilc_bound": "hystcomp.learning._ilc_bound",
        "monotone_partition": "hystcomp._signals",
        "save": "hystcomp.io._io",
        "Model": "hystcomp.io._model",
        "load_recording": "hystcomp.io._recording",
    }
    for name, module in where.items():
        assert getattr(hystcomp, name).__module__ == module, name
    top = {p.name for p in PACKAGE.glob("*.py")}
    assert top == {
        "__init__.py",
        "__main__.py",
        "_copying.py",
        "_demo.py",
        "_errors.py",
        "_parallel.py",
        "_progress.py",
        "_lazy.py",
        "_metrics.py",
        "_modes.py",
        "_plot.py",
        "_report.py",
        "_shortcuts.py",
        "_signals.py",
        "_validate.py",
        "cli.py",
    }


# ---------------------------------------------------------------- laziness
def test_plain_import_then_identify_works():
    out = _fresh(
        "import hystcomp\n"
        "f = hystcomp.identify.fit_pi\n"
        "print(f.__module__, callable(f), hystcomp.identify.fit_dynamics.__name__)"
    )
    assert out.split() == ["hystcomp.identify._pi", "True", "fit_dynamics"]


def test_import_hystcomp_is_light():
    """``import hystcomp`` loads no subpackage, scipy.optimize nor matplotlib."""
    mods = _loaded("import hystcomp")
    assert _heavy(mods) == []
    assert sorted(m for m in mods if m.startswith("hystcomp.")) == [
        "hystcomp._errors",
        "hystcomp._shortcuts",
    ]


def test_subpackages_other_than_identify_stay_light():
    """Everything but identify works without scipy.optimize and matplotlib."""
    mods = _loaded(
        "import hystcomp\n"
        "for n in ('models', 'control', 'learning', 'io', 'stages', 'studies'):\n"
        "    getattr(hystcomp, n)\n"
        "H = hystcomp.PrandtlIshlinskii.exponential(**hystcomp.models.SHAN_LEANG_PI)\n"
        "H.simulate([0.0, 1.0])\n"
        "hystcomp.excitation(1e-3, 0.0, 1.0)"
    )
    assert _heavy(mods) == []
    assert "hystcomp.identify" not in mods
    # every top-level name, design (which builds on identify) included
    assert _heavy(_loaded("from hystcomp import *")) == []


def test_first_use_loads_only_what_it_needs():
    mods = _loaded("import hystcomp\nhystcomp.PrandtlIshlinskii")
    assert "hystcomp.models" in mods
    assert not {"hystcomp.learning", "hystcomp.stages", "hystcomp.studies"} & mods


def test_model_files_load_every_kind_without_other_imports():
    """Kinds register when their subpackage is imported; the reader imports those
    subpackages itself, so a file of any kind loads after ``hystcomp.io`` alone,
    and so does a pickled model in a new process."""
    stage = hystcomp.stages.repetitive_stage()
    text = json.dumps(stage.to_dict())
    out = _fresh(
        "import sys\nfrom hystcomp.io import loads\n"
        "m = loads(sys.stdin.read())\nprint(type(m).__name__, m.H.n)",
        stdin=text.encode(),
    )
    assert out.split() == ["RepetitiveStage", str(stage.H.n)]
    out = _fresh(
        "import pickle, sys\nm = pickle.loads(sys.stdin.buffer.read())\n"
        "print(type(m).__module__, m.inverse().n)",
        stdin=pickle.dumps(hystcomp.stages.shan_leang_hysteresis()),
    )
    assert out.split() == ["hystcomp.models._operators", "8"]
    kinds = hystcomp.io._model.registry()
    assert {"Play", "PID", "IterativeControl", "HystereticStage", "Cascade"} <= set(kinds)


# --------------------------------------------------- outside the package
def test_no_benchmark_or_soak_module_in_the_package():
    for name in ("bench", "reliability", "suite", "soak"):
        assert importlib.util.find_spec(f"hystcomp.{name}") is None, name
    files = {p.name for p in PACKAGE.rglob("*.py")}
    assert not files & {"bench.py", "reliability.py", "suite.py", "soak.py"}


def test_imports_inside_functions_say_why():
    """An import inside a function is there to save import time or to break a
    cycle, and says so on its line (``# deferred: ...``)."""
    bad = []
    for src in sorted(PACKAGE.rglob("*.py")):
        lines = src.read_text().splitlines()
        for fn in ast.walk(ast.parse("\n".join(lines))):
            if not isinstance(fn, ast.FunctionDef | ast.AsyncFunctionDef):
                continue
            for node in ast.walk(fn):
                if isinstance(node, ast.Import | ast.ImportFrom):
                    if "# deferred:" not in lines[node.lineno - 1]:
                        bad.append(f"{src.relative_to(PACKAGE)}:{node.lineno}")
    assert bad == []


def test_test_files_have_unique_names():
    """pytest imports test files by their basename (the rootdir import mode), so
    two files of one name in different folders stop the whole collection."""
    tests = Path(__file__).resolve().parents[1]
    names: dict[str, list[str]] = {}
    for path in tests.rglob("test_*.py"):
        names.setdefault(path.name, []).append(str(path.relative_to(tests)))
    assert {n: p for n, p in names.items() if len(p) > 1} == {}
