"""The fault-injection suite (delta_experiments.faults): every fault must be handled as expected."""
import pytest

from delta_experiments.faults import all_faults, fault_bad_bags

pytestmark = pytest.mark.ros

# the broken bags run in make faults; here the readers take test_fuzz.py's damaged bags instead (more kinds,
# all five readers), so the suite does not record and read a bag twice for the same property
FAULTS = [f for f in all_faults() if f is not fault_bad_bags]


@pytest.mark.parametrize('index', range(len(FAULTS)))
def test_fault_is_handled(index):
    row = FAULTS[index]()
    assert row.ok, f'{row.fault}: expected {row.expected}; observed {row.observed}'
