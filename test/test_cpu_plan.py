"""CPU placement of the stack's processes (delta_bringup.processes.cpu_plan, ProcessGroup cpus=)."""
import os
import sys

import pytest

from delta_bringup.processes import ProcessGroup, cpu_plan


def test_each_placement_puts_the_loop_where_it_says():
    plan = cpu_plan('loop', allowed={0, 1, 2, 3})
    assert plan.plant == plan.controller == plan.loop == {3} and plan.others == {0, 1, 2}
    assert cpu_plan('loop', allowed={5, 2}).loop == {5}
    split = cpu_plan('split', allowed={0, 1, 2, 3})
    assert split.plant == {3} and split.controller == {0} and split.others == {0, 1, 2} and split.loop == {0, 3}
    assert cpu_plan('split', allowed={4}) == cpu_plan('loop', allowed={4})       # one CPU: nothing to separate
    assert cpu_plan('loop', allowed={0}).loop is None
    assert cpu_plan('none', allowed={0, 1}).loop is None and cpu_plan('none', allowed={0, 1}).plant is None
    with pytest.raises(ValueError, match="'loop', 'split', 'none'"):
        cpu_plan('fast')


def test_bringup_defaults_to_the_measured_placement_of_each_mode():
    from delta_bringup.bringup import default_cpus, parse_args
    assert default_cpus(parse_args([])) == 'loop'
    assert default_cpus(parse_args(['--realtime'])) == 'split'
    assert default_cpus(parse_args(['--realtime', '--cpus', 'none'])) == 'none'


@pytest.mark.skipif(len(os.sched_getaffinity(0)) < 2, reason='needs two CPUs')
def test_a_child_runs_on_the_cpus_it_was_given(tmp_path):
    cpu = max(os.sched_getaffinity(0))
    group = ProcessGroup(99, tmp_path)
    child = group.start('probe', [sys.executable, '-c', 'import os; print(sorted(os.sched_getaffinity(0)))'],
                        cpus={cpu})
    assert child.popen.wait(timeout=30) == 0
    assert child.log_path.read_text().strip() == f'[{cpu}]'
    group.stop_all()


def test_cpu_latency_qos_writes_zero_and_says_when_it_cannot(tmp_path):
    from delta_bringup.processes import cpu_latency_qos
    target = tmp_path / 'cpu_dma_latency'
    target.write_bytes(b'')
    with cpu_latency_qos(str(target)) as what:
        assert 'held at 0 us' in what
    assert target.read_bytes() == (0).to_bytes(4, sys.byteorder, signed=True)
    with cpu_latency_qos(str(tmp_path / 'missing')) as what:
        assert 'unchanged' in what and 'No such file' in what
