"""The describing functions of the play, the P-I and the inverse-play model are in
closed form: they agree with python-control's backlash to 1e-10, with a fine
numerical projection of the simulated response, and stay right at tiny and large
amplitudes (where a numerical projection loses its precision)."""

from __future__ import annotations

import control
import numpy as np
import pytest

import hystcomp


def _projected(H, A: float, n: int = 1 << 16) -> complex:
    """First harmonic of the steady response to A sin(theta), divided by A: an
    independent numerical reference (one warm-up period, then one projected)."""
    th = np.linspace(0.0, 2 * np.pi, n, endpoint=False)
    s, c = np.sin(th), np.cos(th)
    y = H.simulate(A * np.concatenate([s, s]))[n:]
    return complex((y @ s + 1j * (y @ c)) * (2.0 / n) / A)


@pytest.mark.parametrize("r", [0.0, 0.05, 0.3, 1.0])
def test_play_matches_python_controls_backlash(r):
    bl = control.friction_backlash_nonlinearity(2 * r)
    P = hystcomp.Play(r)
    for A in [1e-20, 0.5 * r + 1e-9, 0.31, 0.5, 1.0, 7.0, 1e6]:
        assert abs(P.describing_function(A) - bl.describing_function(A)) < 1e-10
    # python-control's own entry point uses the method
    A = np.array([0.4, 2.0])
    expected = [bl.describing_function(a) for a in A]
    np.testing.assert_allclose(control.describing_function(P, A), expected, atol=1e-10)


@pytest.mark.parametrize(
    "H",
    [
        hystcomp.stages.shan_leang_hysteresis(),
        hystcomp.PrandtlIshlinskii([0.0, 0.5, 1.0], [0.3, 0.2, 0.1], k=0.8, g0=-1.5, g1=0.2),
        hystcomp.InversePlay.exponential(5, 0.2, 0.05, 0.5, k=1.1, g0=-0.9),
    ],
    ids=["shan_leang", "negative_g0", "inverse_play"],
)
def test_pi_family_matches_the_projection(H):
    for A in [0.05, 0.5, 1.3, 2.0]:
        assert abs(H.describing_function(A) - _projected(H, A)) < 1e-8


def test_tiny_amplitude_is_the_linear_gain():
    H = hystcomp.stages.shan_leang_hysteresis()
    # every play is stuck inside its dead band: only k g0 passes (about 0.79)
    assert H.describing_function(1e-20) == pytest.approx(H.k * H.g0, abs=1e-15)


def test_arrays_keep_their_shape():
    P = hystcomp.Play(0.1)
    out = P.describing_function(np.full((2, 3), 0.7))
    assert out.shape == (2, 3) and np.iscomplexobj(out)


def test_an_output_beyond_double_range_is_an_error_not_inf():
    H = hystcomp.PrandtlIshlinskii([0.1, 0.2], [1e308, 1e308])
    with pytest.raises(hystcomp.ParameterError, match="^u: the output overflows"):
        H.simulate([10.0])
    assert np.isfinite(H.simulate([1e-300, 0.0])).all()  # small inputs are fine
