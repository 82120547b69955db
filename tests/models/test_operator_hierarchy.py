"""The operator hierarchy (Operator above the rate-independent and the
rate-dependent operators), and the blocks that moved from ``hystcomp.control``
to ``hystcomp.models`` (Creep, Series, Cascade, DiscreteTF): their old module
paths still import, and pickles made under those paths still load."""

from __future__ import annotations

import base64
import math
import pickle

import numpy as np
import pytest

import hystcomp
from hystcomp import Operator, ParameterError, RateDependentOperator, RateIndependentOperator

# Pickled before the move, under the old module paths (protocol 4): the classes
# Creep, Series, Cascade and DiscreteTF themselves (pickled by module path), then
# Creep([0.5], [0.1], 1.0, 0.01), DiscreteTF([0, 0.5], [1, -0.5], 0.01),
# Series(Play(0.1), that G), Cascade(Play(0.1), that G), and the creep's
# stepper after step(1.0).
OLD_PATHS = (
    "gASVlQMAAAAAAAAojBdoeXN0Y29tcC5jb250cm9sLl9jcmVlcJSMBUNyZWVwlJOUjBhoeXN0Y29tcC5jb250"
    "cm9sLl9zZXJpZXOUjAZTZXJpZXOUk5RoA4wHQ2FzY2FkZZSTlIwYaHlzdGNvbXAuY29udHJvbC5fbGluZWFy"
    "lIwKRGlzY3JldGVURpSTlIwSaHlzdGNvbXAuaW8uX21vZGVslIwIX3JlYnVpbGSUk5R9lCiMBnNjaGVtYZRL"
    "AYwEa2luZJRoAYwGcGFyYW1zlH2UKIwEdGF1c5RdlEc/4AAAAAAAAGGMB3dlaWdodHOUXZRHP7mZmZmZmZph"
    "jAJjMJRHP/AAAAAAAACMAmR0lEc/hHrhR64Ue4wEbW9kZZSMB2ZvcndhcmSUdXWFlFKUaA19lChoD0sBaBBo"
    "CWgRfZQojANudW2UXZQoRwAAAAAAAAAARz/gAAAAAAAAZYwDZGVulF2UKEc/8AAAAAAAAEe/4AAAAAAAAGVo"
    "GEc/hHrhR64Ue3V1hZRSlGgNfZQoaA9LAWgQaARoEX2UjAZibG9ja3OUXZQofZQoaA9LAWgQjARQbGF5lGgR"
    "fZQojAFylEc/uZmZmZmZmowHaW5pdGlhbJRHAAAAAAAAAAB1dX2UKGgPSwFoEGgJaBF9lChoH12UKEcAAAAA"
    "AAAAAEc/4AAAAAAAAGVoIV2UKEc/8AAAAAAAAEe/4AAAAAAAAGVoGEc/hHrhR64Ue3V1ZXN1hZRSlGgNfZQo"
    "aA9LAWgQaAZoEX2UKIwBSJR9lChoD0sBaBBoKmgRfZQoaCxHP7mZmZmZmZpoLUcAAAAAAAAAAHV1jAFHlH2U"
    "KGgPSwFoEGgJaBF9lChoH12UKEcAAAAAAAAAAEc/4AAAAAAAAGVoIV2UKEc/8AAAAAAAAEe/4AAAAAAAAGVo"
    "GEc/hHrhR64Ue3V1dXWFlFKUjBpoeXN0Y29tcC5tb2RlbHMuX29wZXJhdG9yc5SMEF9yZXN0b3JlX3N0ZXBw"
    "ZXKUk5RoQIwHU3RlcHBlcpSTlGgcjBZudW1weS5fY29yZS5tdWx0aWFycmF5lIwMX3JlY29uc3RydWN0lJOU"
    "jAVudW1weZSMB25kYXJyYXmUk5RLAIWUQwFilIeUUpQoSwFLAYWUaEiMBWR0eXBllJOUjAJmOJSJiIeUUpQo"
    "SwOMATyUTk5OSv////9K/////0sAdJRiiUMIoHRCisxGlD+UdJRih5RSlHSULg=="
)

HYSTERESIS = (
    hystcomp.Play(0.1),
    hystcomp.PrandtlIshlinskii([0.0, 0.5], [1.0, 0.3]),
    hystcomp.InversePlay([0.0, 0.5], [1.0, 0.3]),
    hystcomp.BoucWen(1.0, 0.5, 0.3, 0.2),
    hystcomp.DeadZone([0.0, 0.4], [1.0, 0.2]),
)


def test_old_module_paths_still_import_the_moved_classes():
    from hystcomp.control import _creep, _linear, _series

    assert _creep.Creep is hystcomp.models.Creep is hystcomp.Creep
    assert _series.Series is hystcomp.models.Series is hystcomp.control.Series
    assert _series.Cascade is hystcomp.models.Cascade is hystcomp.Cascade
    assert _linear.DiscreteTF is hystcomp.models.DiscreteTF is hystcomp.DiscreteTF
    with pytest.raises(ParameterError, match="dt: expected a sample time"):
        _linear.as_dt("dt", 0.0)


def test_pickles_made_under_the_old_paths_load():
    classes_and_objects = pickle.loads(base64.b64decode("".join(OLD_PATHS)))
    creep_cls, series_cls, cascade_cls, tf_cls, c, G, s, cas, st = classes_and_objects
    assert creep_cls is hystcomp.Creep and series_cls is hystcomp.Series
    assert cascade_cls is hystcomp.Cascade and tf_cls is hystcomp.DiscreteTF
    P = hystcomp.Play(0.1)
    G_new = hystcomp.DiscreteTF([0.0, 0.5], [1.0, -0.5], 0.01)
    assert c == hystcomp.Creep([0.5], [0.1], 1.0, 0.01)
    assert G == G_new
    assert s == hystcomp.Series(P, G_new) and type(s) is hystcomp.Series
    assert cas == hystcomp.Cascade(P, G_new) and type(cas) is hystcomp.Cascade
    # the stepper continues from its state: after step(1) the lag holds
    # x = (1 - a) with a = exp(-dt / tau), so the next step gives c0 + w (1 - a)
    a = math.exp(-0.01 / 0.5)
    assert st.step(1.0) == pytest.approx(1.0 + 0.1 * (1.0 - a), rel=1e-12)
    # the linear block of the series: y[k] = 0.5 y[k-1] + 0.5 x[k-1] after the play
    u = np.array([0.0, 1.0, 1.0, 0.0])
    x = np.array([0.0, 0.9, 0.9, 0.1])  # play of radius 0.1 from 0
    y = np.zeros(4)
    for k in range(1, 4):
        y[k] = 0.5 * y[k - 1] + 0.5 * x[k - 1]
    np.testing.assert_allclose(s.simulate(u), y, atol=1e-15)
    np.testing.assert_allclose(cas.simulate(u), y, atol=1e-15)


def test_creep_is_rate_dependent_not_rate_independent():
    c = hystcomp.Creep([0.5], [0.1], 1.0, 0.01)
    assert isinstance(c, Operator) and isinstance(c, RateDependentOperator)
    assert not isinstance(c, RateIndependentOperator)
    assert not c.rate_independent and c.dt == 0.01
    assert isinstance(c.inverse(), RateDependentOperator)
    with pytest.raises(ParameterError, match="Creep: not rate-independent"):
        c.describing_function(1.0)
    assert issubclass(RateIndependentOperator, Operator)
    assert issubclass(RateDependentOperator, Operator)
    assert not issubclass(RateDependentOperator, RateIndependentOperator)
    assert not issubclass(RateIndependentOperator, RateDependentOperator)


@pytest.mark.parametrize("H", HYSTERESIS, ids=lambda H: type(H).__name__)
def test_hysteresis_operators_are_rate_independent_operators(H):
    assert isinstance(H, RateIndependentOperator) and isinstance(H, Operator)
    assert not isinstance(H, RateDependentOperator) and H.rate_independent
    # the describing function of a rate-independent operator does not depend on
    # the frequency: a gain of a real number for the memoryless dead zone
    N = H.describing_function(0.8)
    assert np.isfinite(N)


def test_every_place_that_takes_an_operator_takes_a_rate_dependent_one():
    dt = 0.01
    c = hystcomp.Creep([0.5], [0.1], 1.0, dt)
    H = hystcomp.PrandtlIshlinskii([0.0, 0.5], [1.0, 0.3])
    # a series block, and the series of hysteresis then creep
    M = hystcomp.Series(H, c)
    assert M.blocks == (H, c) and not M.rate_independent
    # the loop's feedforward: a compensator of creep alone makes the plant creep
    # then G behave as G (the creep inverse cancels the creep exactly)
    G = hystcomp.DiscreteTF([0.0, 0.2], [1.0, -0.8], dt)
    plant = hystcomp.Series(c, G)
    pid = hystcomp.PID(0.2, 0.05, 0.0, dt)
    r = np.sin(np.linspace(0.0, 6.0, 400))
    compensated = hystcomp.simulate_loop(plant, r, pid, feedforward=c.inverse())
    plain = hystcomp.simulate_loop(G, r, pid)
    np.testing.assert_allclose(compensated.y, plain.y, atol=1e-9)
    # the deployed controller's compensator
    ctl = hystcomp.Controller(pid, compensator=c.inverse(), dt=dt)
    assert ctl.compensator == c.inverse()
    with pytest.raises(ParameterError, match="compensator"):
        hystcomp.Controller(pid, compensator=G, dt=dt)
