"""CPU placement of the stack's processes (delta_bringup.processes.cpu_plan, ProcessGroup cpus=)."""
import os
import sys

import pytest

from delta_bringup.processes import ProcessGroup, cpu_plan


def test_the_loop_gets_the_last_cpu_and_the_rest_the_others():
    plan = cpu_plan('loop', allowed={0, 1, 2, 3})
    assert plan.loop == {3} and plan.others == {0, 1, 2}
    assert cpu_plan('loop', allowed={5, 2}).loop == {5}
    assert cpu_plan('loop', allowed={0}).loop is None          # one CPU: nothing to separate
    assert cpu_plan('none', allowed={0, 1}).loop is None
    with pytest.raises(ValueError, match="'loop' or 'none'"):
        cpu_plan('fast')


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
