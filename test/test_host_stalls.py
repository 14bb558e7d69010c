"""The host stall probe (delta_node_common.host_stalls) finds a stall it is made to suffer, where
and for how long, and its command line reports per CPU."""
from __future__ import annotations

import os
import signal
import subprocess
import sys
import time

from delta_description import exit_codes
from delta_node_common.host_stalls import HISTOGRAM_EDGES_US, HostStallProbes, _bin

from conftest import REPO


def test_a_probe_stopped_for_300_ms_reports_one_stall_of_that_length_at_that_time():
    cpu = sorted(os.sched_getaffinity(0))[0]
    with HostStallProbes(cpus=[cpu], stall_s=0.05) as probes:
        proc = probes.procs[0]
        stopped = time.monotonic_ns()
        proc.send_signal(signal.SIGSTOP)          # what a hypervisor does to a virtual CPU
        time.sleep(0.3)                           # the stall's length (the stimulus, not a wait for anything)
        proc.send_signal(signal.SIGCONT)
        resumed = time.monotonic_ns()
    (result,) = probes.results
    assert result.cpu == cpu and sum(result.histogram) == result.wakeups > 0
    ours = [s for s in result.stalls if stopped <= s.start_ns <= resumed]
    assert len(ours) == 1, result.stalls
    assert 0.25e9 <= ours[0].duration_ns <= (resumed - stopped) + 0.05e9, ours
    assert result.max_late_ns >= ours[0].duration_ns
    assert result.histogram[_bin(ours[0].duration_ns / 1e3)] >= 1


def test_the_histogram_bins_are_upper_edges():
    assert _bin(0.0) == 0 and _bin(HISTOGRAM_EDGES_US[0]) == 0 and _bin(HISTOGRAM_EDGES_US[0] + 0.1) == 1
    assert _bin(10 * HISTOGRAM_EDGES_US[-1]) == len(HISTOGRAM_EDGES_US)


def test_the_command_line_reports_each_cpu_and_refuses_a_bad_duration():
    script = str(REPO / 'scripts' / 'host_stalls.py')
    res = subprocess.run([sys.executable, script, '--duration', '0.5'], capture_output=True, text=True, timeout=120)
    assert res.returncode == exit_codes.OK, res.stderr
    for cpu in os.sched_getaffinity(0):
        assert f'CPU {cpu} (SCHED_' in res.stdout, res.stdout
    assert 'steal time counted by the kernel' in res.stdout
    res = subprocess.run([sys.executable, script, '--duration', '0'], capture_output=True, text=True, timeout=60)
    assert res.returncode == exit_codes.BAD_INPUT and 'must be > 0' in res.stderr and 'Traceback' not in res.stderr
