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

from hypothesis import HealthCheck, settings

_common = dict(deadline=None, suppress_health_check=[HealthCheck.too_slow])
settings.register_profile("ci", max_examples=60, derandomize=True, **_common)
settings.register_profile("explore", max_examples=300, **_common)
settings.load_profile(os.environ.get("HYPOTHESIS_PROFILE", "ci"))

REPO = Path(__file__).resolve().parents[1]
SHARED = REPO.parent / "shared"


def load_script(relpath: str):
    """Import a script of the repository that is not in the package (e.g.
    ``benchmarks/suite.py``) as a module, once; later calls return the same module."""
    path = REPO / relpath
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
