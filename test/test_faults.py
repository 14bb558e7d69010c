"""The fault-injection suite (delta_experiments.faults): every fault must be handled as expected."""
import pytest

from delta_experiments.faults import all_faults

pytestmark = pytest.mark.ros

FAULTS = list(all_faults())


@pytest.mark.parametrize('index', range(len(FAULTS)))
def test_fault_is_handled(index):
    row = FAULTS[index]()
    assert row.ok, f'{row.fault}: expected {row.expected}; observed {row.observed}'
