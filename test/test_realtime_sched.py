"""Real-time scheduling of a node's process (delta_node_common.realtime): every thread under FIFO
where permitted (the loop's and those that existed before, as the middleware's), one line and
the ordinary policy where not."""
import os
import shutil
import subprocess
import sys

import pytest

from delta_node_common.realtime import enable_realtime, rt_throttle

# a thread started first stands for the middleware's; the probe reports both threads' policies
PROBE = ('import os, threading; from delta_node_common.realtime import enable_realtime; '
         'ids = []; go = threading.Event(); '
         'helper = threading.Thread(target=lambda: (ids.append(threading.get_native_id()), go.wait()), daemon=True); '
         'helper.start()\nwhile not ids: pass\n'
         'applied, line = enable_realtime(20); '
         'fifo = [os.sched_getscheduler(t) == os.SCHED_FIFO for t in (0, ids[0])]; '
         'print(applied, all(fifo), os.sched_getparam(0).sched_priority, any(fifo)); print(line); go.set()')


def _permitted() -> bool:
    try:
        return os.sched_get_priority_max(os.SCHED_FIFO) >= 20 and (os.geteuid() == 0 or
                                                                   os.getrlimit(os.RLIMIT_RTPRIO)[0] >= 20)
    except (OSError, AttributeError):
        return False


def test_priority_zero_is_off_and_out_of_range_is_refused():
    assert enable_realtime(0) == (False, 'real-time scheduling off (rt_priority 0)')
    with pytest.raises(ValueError, match='0 .off. or 1-99'):
        enable_realtime(100)


def test_the_thread_goes_to_fifo_where_permitted():
    """In a fresh process (the test process keeps its policy): both threads FIFO at the priority,
    memory locked; where not permitted, the one line says so and both stay SCHED_OTHER."""
    out = subprocess.run([sys.executable, '-c', PROBE], capture_output=True, text=True, timeout=120)
    assert out.returncode == 0, out.stderr
    result, line = out.stdout.strip().splitlines()[-2:]
    throttle = rt_throttle()
    if _permitted() and (throttle is None or throttle[0] >= 0):
        assert result == 'True True 20 True' and line.startswith('process under SCHED_FIFO priority 20: 2 threads')
    else:
        assert result.startswith('False False') and result.endswith('False') and 'SCHED_OTHER' in line


@pytest.mark.skipif(shutil.which('setpriv') is None, reason='setpriv (util-linux) is not installed')
def test_without_cap_sys_nice_it_says_so_in_one_line_and_runs_as_before():
    """As a user without CAP_SYS_NICE (the capability dropped from the bounding set, as on a laptop
    or a CI runner without privileges): not permitted, one line, SCHED_OTHER."""
    out = subprocess.run(['setpriv', '--bounding-set=-sys_nice', '--inh-caps=-sys_nice', sys.executable, '-c', PROBE],
                         capture_output=True, text=True, timeout=120)
    if out.returncode != 0 and 'setpriv' in out.stderr:
        pytest.skip(f'setpriv cannot drop the capability here: {out.stderr.strip()}')
    assert out.returncode == 0, out.stderr
    result, line = out.stdout.strip().splitlines()[-2:]
    assert result.startswith('False False')
    assert line == ('SCHED_FIFO priority 20 not permitted (needs root, CAP_SYS_NICE or an rtprio limit of at least '
                    '20): running as SCHED_OTHER')


def test_transition_work_runs_at_the_ordinary_policy_and_the_loop_returns_to_fifo():
    """ordinary_policy: a FIFO thread runs the block under SCHED_OTHER and is back at its FIFO
    priority after it, also when the block raises; a thread the block started gets the priority
    too; a thread that is not FIFO is left as it is."""
    import threading
    from delta_node_common.realtime import ordinary_policy
    seen = {}

    def probe():
        with ordinary_policy():
            seen['other, before'] = os.sched_getscheduler(0)
        if not _permitted():
            return
        os.sched_setscheduler(0, os.SCHED_FIFO, os.sched_param(20))     # this thread only
        started, go = [], threading.Event()
        with ordinary_policy():
            seen['inside'] = os.sched_getscheduler(0)
            helper = threading.Thread(target=lambda: (started.append(threading.get_native_id()), go.wait()))
            helper.start()
            while not started:
                pass
        seen['after'] = (os.sched_getscheduler(0), os.sched_getparam(0).sched_priority)
        seen['started inside'] = (os.sched_getscheduler(started[0]), os.sched_getparam(started[0]).sched_priority)
        go.set()
        helper.join()
        try:
            with ordinary_policy():
                raise RuntimeError('a failed transition')
        except RuntimeError:
            seen['after a failure'] = (os.sched_getscheduler(0), os.sched_getparam(0).sched_priority)
    worker = threading.Thread(target=probe)
    worker.start()
    worker.join()
    assert seen.pop('other, before') == os.SCHED_OTHER
    if not _permitted():
        pytest.skip('SCHED_FIFO not permitted here: only the no-op was checked')
    assert seen == {'inside': os.SCHED_OTHER, 'after': (os.SCHED_FIFO, 20), 'started inside': (os.SCHED_FIFO, 20),
                    'after a failure': (os.SCHED_FIFO, 20)}
