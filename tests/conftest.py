"""Shared test settings: hypothesis without deadlines (shared, noisy machines).

The default profile ("ci") is derandomized, so a run's examples are the same
every time and CI cannot fail on an example no earlier run saw; the "explore"
profile (HYPOTHESIS_PROFILE=explore) draws new examples on every run, for
hunting bugs (what it finds goes into the tests as explicit cases).
"""

from __future__ import annotations

import os
from pathlib import Path

from hypothesis import HealthCheck, settings

_common = dict(deadline=None, suppress_health_check=[HealthCheck.too_slow])
settings.register_profile("ci", max_examples=60, derandomize=True, **_common)
settings.register_profile("explore", max_examples=300, **_common)
settings.load_profile(os.environ.get("HYPOTHESIS_PROFILE", "ci"))

REPO = Path(__file__).resolve().parents[1]
SHARED = REPO.parent / "shared"
