"""mimo_multisine: every line of a realisation has an orthogonal input matrix (the
FRF solvable line by line), the signals repeat, keep within their ranges, rms and
slew limits, and bad arguments are refused by name."""

from __future__ import annotations

import numpy as np
import pytest

from hystcomp import ParameterError
from hystcomp.commissioning import mimo_multisine

DT = 1 / 6400


def test_every_line_of_a_realisation_is_orthogonal():
    ex = mimo_multisine(DT, -1, 1, 3, realisations=2, periods=2, period=512, seed=4)
    assert len(ex.experiments) == 6 and ex.experiments[0].shape == (1024, 3)
    for r in range(2):
        U = np.stack([np.fft.rfft(u[:512], axis=0) for u in ex.experiments[3 * r : 3 * r + 3]])
        U = U[:, ex.lines, :]  # (experiment, line, input)
        for k in range(U.shape[1]):
            M = U[:, k, :].T  # inputs x experiments
            P = M @ M.conj().T  # orthogonal rows: diagonal, whatever each input's scale
            assert np.abs(P - np.diag(np.diag(P))).max() < 1e-9 * np.abs(P).max()
        power = np.abs(np.fft.rfft(ex.experiments[3 * r][:512], axis=0)) ** 2
        off = np.delete(np.arange(power.shape[0]), ex.lines)
        assert power[off].max() < 1e-18 * power.max()  # nothing between the lines
    assert ex.f[-1] <= 0.94 * 3200


def test_periods_repeat_and_limits_hold():
    lo, hi = np.array([-1.0, 0.0, 10.0]), np.array([1.0, 2.0, 30.0])
    ex = mimo_multisine(DT, lo, hi, 3, periods=3, period=256, amplitude=0.8, seed=1)
    for u in ex.experiments:
        assert np.array_equal(u[:256], u[256:512]) and np.array_equal(u[:256], u[512:])
        assert (u >= lo).all() and (u <= hi).all()
    peak = np.abs(np.concatenate(ex.experiments) - 0.5 * (lo + hi)).max(axis=0)
    assert np.allclose(peak / (0.5 * (hi - lo)), 0.8)
    ex = mimo_multisine(DT, -100, 100, 2, period=256, rms=[5.0, 10.0], seed=2)
    rms = np.sqrt(np.mean(np.concatenate(ex.experiments) ** 2, axis=0))
    assert np.allclose(rms, [5.0, 10.0])
    ex = mimo_multisine(DT, -1, 1, 2, period=256, slew=[50.0, 100.0])
    steps = np.max([np.abs(np.diff(u, axis=0)).max(axis=0) for u in ex.experiments], axis=0) / DT
    assert (steps <= np.array([50.0, 100.0]) * (1 + 1e-9)).all()


def test_refusals_name_the_parameter():
    for kwargs, says in (
        ({"inputs": 0}, "inputs"),
        ({"periods": 1}, "periods"),
        ({"bandwidth": 1.5}, "bandwidth"),
        ({"amplitude": 0.0}, "amplitude"),
        ({"rms": 0.9}, "rms: .* puts the peak"),
        ({"slew": -1.0}, "slew"),
        ({"u_min": [0.0, 0.0, 2.0]}, "u_max: expected u_min < u_max"),
    ):
        args = {"u_min": 0.0, **kwargs}
        u_min = args.pop("u_min")
        with pytest.raises(ParameterError, match=says):
            mimo_multisine(DT, u_min, 1.0, **{"inputs": 3, "period": 256, **args})
