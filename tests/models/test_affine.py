"""The affine map ``y = gain x + offset``: its values against numpy, its exact
inverse, its checks, files, and its place in a Series (where a fit's output
gain and offset are saved)."""

from __future__ import annotations

import numpy as np
import pytest

import hystcomp
from hystcomp import Affine, NoInverseError, ParameterError


def test_simulate_is_gain_times_input_plus_offset():
    u = np.linspace(-3.0, 5.0, 97)
    a = Affine(-2.5, 1e6)
    np.testing.assert_array_equal(a.simulate(u), -2.5 * u + 1e6)
    s = a.stepper()
    assert [s.step(x) for x in u[:3]] == list(-2.5 * u[:3] + 1e6)


def test_inverse_is_exact_and_an_affine_map():
    a = Affine(0.37, -12.5)
    inv = a.inverse()
    assert isinstance(inv, Affine)
    assert inv.gain == 1 / 0.37 and inv.offset == 12.5 / 0.37
    y = np.linspace(-100.0, 100.0, 201)
    np.testing.assert_allclose(a.simulate(inv.simulate(y)), y, rtol=0, atol=1e-13 * 100)


@pytest.mark.parametrize(
    ("args", "name"),
    [((0.0, 1.0), "gain"), ((np.nan, 0.0), "gain"), ((1.0, np.inf), "offset"), (("a", 0), "gain")],
)
def test_bad_parameters_are_refused_naming_them(args, name):
    with pytest.raises(ParameterError, match=f"^{name}"):
        Affine(*args)


def test_an_inverse_that_overflows_is_refused():
    with pytest.raises(NoInverseError, match="gain"):
        Affine(1e-310, 1.0).inverse()


def test_file_round_trip_and_series_with_a_model(tmp_path):
    H = hystcomp.PrandtlIshlinskii.exponential(**hystcomp.models.SHAN_LEANG_PI)
    S = hystcomp.Series(H, Affine(-3.0, 0.5))
    path = tmp_path / "s.json"
    hystcomp.save(S, path)
    back = hystcomp.load(path)
    u = 2 * np.sin(np.linspace(0, 6 * np.pi, 600))
    np.testing.assert_array_equal(back.simulate(u), -3.0 * H.simulate(u) + 0.5)
    # the inverse of the series is the inverse map, then the inverse of H
    np.testing.assert_allclose(back.inverse().simulate(back.simulate(u)), u, atol=1e-12)
