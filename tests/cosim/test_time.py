import pytest

from cosim.errors import UsageError
from cosim.time import TimeGrid, common_base_step, decimation


def test_grid_time_does_not_accumulate_rounding():
    g = TimeGrid(0.0, 0.1)
    assert g.time(36_000_000) == pytest.approx(3_600_000.0, rel=0, abs=1e-6)
    t = 0.0
    for _ in range(1000):
        t += 0.1
    assert g.time(1000) == 100.0 and t != 100.0  # the reason for integer ticks


def test_ticks_round_to_grid():
    g = TimeGrid(0.0, 0.1)
    assert g.ticks(0.3) == 3
    assert g.ticks(600.0) == 6000


def test_decimation_requires_integer_multiple():
    assert decimation(0.3, 0.1) == 3
    with pytest.raises(UsageError, match="integer multiple"):
        decimation(0.25, 0.1)


def test_common_base_step_is_gcd():
    assert common_base_step([0.1, 0.25]) == pytest.approx(0.05)
    assert common_base_step([0.004166666]) == pytest.approx(0.004166666)


def test_bad_step_rejected():
    with pytest.raises(UsageError):
        TimeGrid(0.0, 0.0)
