"""Shared test settings: hypothesis without deadlines (shared, noisy machines).

The default profile ("ci") is derandomized, so a run's examples are the same
every time and CI cannot fail on an example no earlier run saw; the "explore"
profile (HYPOTHESIS_PROFILE=explore) draws new examples on every run, for
hunting bugs (what it finds goes into the tests as explicit cases).
"""

from __future__ import annotations

import importlib.util
import os
import sys
from pathlib import Path

import pytest
from hypothesis import HealthCheck, settings

_common = dict(deadline=None, suppress_health_check=[HealthCheck.too_slow])
settings.register_profile("ci", max_examples=60, derandomize=True, **_common)
settings.register_profile("explore", max_examples=300, **_common)
settings.load_profile(os.environ.get("HYPOTHESIS_PROFILE", "ci"))

REPO = Path(__file__).resolve().parents[1]


def _shared() -> Path:
    """``shared/`` beside the checkout: in its parent folder, or the nearest
    ancestor that has one (a worktree sits a level deeper than the main checkout)."""
    for up in REPO.parents:
        if (up / "shared").is_dir():
            return up / "shared"
    return REPO.parent / "shared"


SHARED = _shared()
AYE = Path(os.environ.get("HYSTCOMP_AYE_DATA") or SHARED / "data" / "aye2018")
"""Aye & Ang's recordings of a piezo micromanipulator (``Model_Vi_Do.dat``, the
identification run; ``Test_Vi_Do_Di.dat``, the validation runs), read where
they are kept, never copied into the project; ``$HYSTCOMP_AYE_DATA`` names
another folder. Tests that need them skip without them (:data:`needs_aye`)."""
needs_aye = pytest.mark.skipif(
    not (AYE / "Model_Vi_Do.dat").is_file(), reason=f"the recordings are not in {AYE}"
)


def load_script(relpath: str):
    """Import a script of the repository that is not in the package (e.g.
    ``benchmarks/suite.py``) as a module, once; later calls return the same module.
    Its folder goes on the import path, as when it runs as a script (the
    benchmarks import their shared helpers, ``_timing`` and ``perf_docs``)."""
    path = REPO / relpath
    if str(path.parent) not in sys.path:
        sys.path.append(str(path.parent))
    name = "_script_" + "_".join(Path(relpath).with_suffix("").parts)
    if name not in sys.modules:
        spec = importlib.util.spec_from_file_location(name, path)
        module = importlib.util.module_from_spec(spec)
        sys.modules[name] = module  # before running it: dataclasses look their module up
        try:
            spec.loader.exec_module(module)
        except BaseException:
            del sys.modules[name]
            raise
    return sys.modules[name]
