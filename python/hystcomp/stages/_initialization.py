"""The initialisation signal of Leang & Devasia section VI: a sinusoid whose amplitude
slowly decays to zero, applied before every trial."""

from __future__ import annotations

import numpy as np

from .._errors import ParameterError
from .._validate import as_float, as_int


def decaying_sinusoid(
    amplitude: float = 5.0,
    cycles: int = 20,
    samples_per_cycle: int = 64,
    center: float = 0.0,
) -> np.ndarray:
    """The input that initialises a hysteretic stage before each trial.

    ``center + amplitude * a(n) * sin(2 pi n / samples_per_cycle)`` for ``n = 0 ..
    cycles * samples_per_cycle`` (both ends included, so the signal starts and
    ends at ``center``), with the envelope ``a(n) = 1`` over the first cycle and
    then falling linearly to 0 over the remaining ``cycles - 1`` cycles.

    The first cycle reaches ``center +- amplitude`` exactly (``samples_per_cycle``
    is a multiple of 4): with ``amplitude = max(|u_max|, |u_min|)`` (Leang & Devasia:
    5.0 V) it saturates the stage both ways and so wipes out all earlier memory;
    the decaying swings then leave the stage at ``u(t_0) = center`` in the same,
    nearly demagnetised state after every trial, whatever the trial before did.
    The last turn-around is ``amplitude / (cycles - 1) / 4``-ish away from
    ``center`` (the ``eps`` of Leang & Devasia's Assumption 4 is of that order).

    On hardware, play it at a rate the stage follows without vibrating: at a
    sample rate ``fs`` and a frequency ``f`` use ``samples_per_cycle = fs / f``
    (e.g. 10 kHz and 10 Hz: 1000 samples per cycle, 20 cycles = 2 s), then the
    trial's input, recording the sensor only during the trial.

    Parameters
    ----------
    amplitude : float, optional
        The first cycle's amplitude, ``> 0``, command units.
    cycles : int, optional
        Number of cycles, ``>= 2``.
    samples_per_cycle : int, optional
        Samples per cycle, a multiple of 4.
    center : float, optional
        Where the signal starts and ends, command units.

    Returns
    -------
    numpy.ndarray
        ``cycles * samples_per_cycle + 1`` samples, command units.

    Raises
    ------
    ParameterError
        ``amplitude <= 0``, ``cycles < 2``, or ``samples_per_cycle`` not a
        multiple of 4.
    """
    amplitude = as_float("amplitude", amplitude)
    center = as_float("center", center)
    cycles = as_int("cycles", cycles, minimum=2)
    samples_per_cycle = as_int("samples_per_cycle", samples_per_cycle, minimum=4)
    if amplitude <= 0:
        raise ParameterError(f"amplitude: expected an amplitude > 0, got {amplitude}")
    if samples_per_cycle % 4:
        raise ParameterError(
            "samples_per_cycle: expected a multiple of 4 (so that the first cycle reaches "
            f"+-amplitude exactly), got {samples_per_cycle}"
        )
    n = np.arange(cycles * samples_per_cycle + 1)
    decay = (n - samples_per_cycle) / ((cycles - 1) * samples_per_cycle)
    envelope = np.clip(1.0 - decay, 0.0, 1.0)
    phase = 2.0 * np.pi * (n % samples_per_cycle) / samples_per_cycle
    s = np.sin(phase)
    s[n % samples_per_cycle == 0] = 0.0
    return center + amplitude * envelope * s
