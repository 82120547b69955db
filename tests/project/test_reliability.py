"""The fast version of ``python benchmarks/soak.py``: 10^6
samples per case in chunks of 10^5 through every operator, two round trips and
the closed loop. The full 10^8 run and its numbers are in docs/reliability.md."""

from __future__ import annotations

import math

import pytest

from conftest import load_script

reliability = load_script("benchmarks/soak.py")


@pytest.fixture(scope="module")
def rows():
    reliability._QUIET = True
    return {r.case: r for r in reliability.cases(10**6, 10**5, 10**6)}


def test_every_case_ran_and_passed(rows):
    assert len(rows) == 10
    for r in rows.values():
        assert r.samples == 10**6
        assert r.ok, reliability.table([r])


def test_memory_is_flat(rows):
    """RSS after each 10^5 chunk stays within a few MB of its value after the
    first chunk (one chunk's arrays are 0.8 MB each)."""
    for r in rows.values():
        assert r.growth_mb < 8.0, reliability.table([r])


def test_chunked_steppers_agree_with_simulate_bit_for_bit(rows):
    for r in rows.values():
        if not math.isnan(r.agree_max_diff):
            assert r.agree_max_diff == 0.0 and r.state_equal, r.case


def test_preisach_memory_is_bounded_and_used(rows):
    """Noisy input fills the stack of extrema but never past its capacity."""
    for name in ("Preisach L=50 forward", "Preisach L=50 inverse"):
        stack = rows[name].details["stack_max"]
        assert 10 < stack <= 240, (name, stack)
    # nested reversals reach the capacity, and it holds
    assert rows["Preisach L=50, nested bursts"].details["stack_max"] >= 230


def test_round_trips_and_loop(rows):
    assert rows["P-I -> exact inverse"].details["max_error_of_range"] < 1e-12
    assert rows["Preisach inverse -> forward"].details["max_error_of_range"] < 1e-12
    loop = rows["closed loop PID+RC+H^-1+H+G"].details
    assert loop["e_max_last"] < 0.5 * loop["e_max_first_period"]


def test_command_line_refuses_bad_lengths(capsys):
    with pytest.raises(SystemExit) as info:
        reliability.main(["--chunk", "10"])
    assert info.value.code == 2
