"""hystcomp.design refuses bad arguments before any fit, naming the parameter."""

from __future__ import annotations

import numpy as np
import pytest

import hystcomp

DT = 1e-4


@pytest.fixture(scope="module")
def rec():
    ex = hystcomp.excitation(DT, 0.0, 1.0)
    return ex.u, 2.0 * ex.u


@pytest.mark.parametrize(
    ("kwargs", "name"),
    [
        (dict(frequency=0.0), "frequency"),
        (dict(frequency=5000.0), "frequency"),
        (dict(gain_margin=1.0), "gain_margin"),
        (dict(phase_margin=90.0), "phase_margin"),
        (dict(k_rc_fraction=1.0), "k_rc_fraction"),
        (dict(dt=-1.0), "dt"),
        (dict(segments={"hysteresis": (0, 100)}), "segments"),
        (dict(segments={"hysteresis": (0, 10**7), "dynamics": (0, 10)}), "segments"),
        (dict(u_min=1.0, u_max=0.5), "u_max"),
        (dict(units="V"), "units"),
        (dict(units={"input": "V"}), "units"),
        (dict(fit_options={"nn": 3}), "fit_options"),
        (dict(fit_options={"validation": 0.5}), "fit_options"),
        (dict(fit_options=[("n", 3)]), "fit_options"),
    ],
)
def test_bad_arguments_name_the_parameter(rec, kwargs, name, monkeypatch):
    def refuse(*args, **kwargs):
        raise AssertionError("a fit ran before the arguments were checked")

    monkeypatch.setattr(hystcomp.identify, "fit_best", refuse)
    u, y = rec
    args = dict(u=u, y=y, dt=DT, frequency=25.0)
    args.update(kwargs)
    with pytest.raises(hystcomp.ParameterError, match=f"^{name}:"):
        hystcomp.design(**args)


def test_length_mismatch(rec):
    u, y = rec
    with pytest.raises(hystcomp.ParameterError, match="^y:"):
        hystcomp.design(u, y[:-1], DT, 25.0)
    with pytest.raises(hystcomp.ParameterError, match="^u:"):
        hystcomp.design(np.array([np.nan, 1.0]), np.array([0.0, 1.0]), DT, 25.0)


def test_preview_is_deprecated(rec, monkeypatch):
    """Passing preview warns, before any fit (stopped here)."""

    class Stop(Exception):
        pass

    def stop(*args, **kwargs):
        raise Stop

    monkeypatch.setattr(hystcomp.commissioning._design, "_identify", stop)
    u, y = rec
    with pytest.warns(DeprecationWarning, match="preview: deprecated"), pytest.raises(Stop):
        hystcomp.design(u, y, DT, 25.0, preview=False)
