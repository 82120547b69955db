"""The frequency-domain fit of G to a measured FRF and the disagreement report,
against FRFs made in the test from known transfer functions (scipy.signal.freqz)."""

from __future__ import annotations

import numpy as np
import pytest
from scipy.signal import freqz

import hystcomp
from hystcomp.commissioning._frf import Frf, fit_to_frf, frf_disagreement

DT = 5e-5


def two_modes(shift: float = 1.0, damping: float = 1.0) -> tuple[np.ndarray, np.ndarray]:
    """A 4th-order G(z) with modes near 800 Hz and 2.3 kHz (damping 0.02; their
    frequencies times ``shift``, damping times ``damping``) and a 3-sample
    delay, as num/den in powers of z^-1."""
    poles = []
    for f, zeta in ((800.0 * shift, 0.02 * damping), (2300.0 * shift, 0.02 * damping)):
        w = 2 * np.pi * f
        s = -zeta * w + 1j * w * np.sqrt(1 - zeta**2)
        poles += [np.exp(s * DT), np.exp(np.conj(s) * DT)]
    den = np.real(np.poly(poles))
    b = np.array([1.0, 0.6, 0.2, 0.05])
    b *= den.sum() / b.sum()  # DC gain 1
    return np.concatenate([np.zeros(3), b]), den


def measured(num, den, rel_sd=1e-3):
    f = np.arange(10.0, 5000.0, 10.0)
    _, h = freqz(num, den, worN=f, fs=1 / DT)
    return Frf(frequency_hz=f, response=h, std=rel_sd * np.abs(h), periods=8)


def test_the_fit_recovers_a_known_g_from_a_perturbed_start():
    num, den = two_modes()
    frf = measured(num, den)
    start_num, start_den = two_modes(shift=1.01, damping=1.5)  # modes 1 % off, damping x1.5
    got = fit_to_frf(frf, DT, 1.05 * start_num, start_den, 3)
    assert got is not None
    np.testing.assert_allclose(got[1], den, rtol=0, atol=1e-7)
    np.testing.assert_allclose(got[0], num, rtol=0, atol=1e-7)


def test_an_unstable_or_underdetermined_fit_is_refused():
    num, den = two_modes()
    frf = measured(num, den)
    few = Frf(frf.frequency_hz[:3], frf.response[:3], frf.std[:3], 8)
    assert fit_to_frf(few, DT, num, den, 3) is None


def test_disagreement_counts_the_lines_beyond_the_uncertainty_and_the_tolerance():
    num, den = two_modes()
    frf = measured(num, den, rel_sd=0.01)
    G = hystcomp.DiscreteTF(num, den, DT)
    same = frf_disagreement(frf, G)
    assert same["outside"] == 0 and same["bands_hz"] == []
    assert same["median_relative"] < 1e-9
    louder = hystcomp.DiscreteTF(1.2 * num, den, DT)  # 20 % off everywhere
    off = frf_disagreement(frf, louder)
    assert off["outside"] == off["lines"] == frf.frequency_hz.size
    assert off["bands_hz"] == [(10.0, 4990.0)]
    assert off["median_relative"] == pytest.approx(0.2, rel=1e-9)
    assert off["median_sigmas"] == pytest.approx(20.0, rel=1e-6)
    slightly = hystcomp.DiscreteTF(1.05 * num, den, DT)  # beyond 3 sd, within 10 %
    assert frf_disagreement(frf, slightly)["outside"] == 0
