"""Shared fixtures.

``ros_graph``: a private ROS domain (reserved by lock, localhost-only
discovery), a ProcessGroup that starts nodes as separate processes, and an
rclpy node in this process for talking to them. Teardown stops every child it
started, also when the test failed, and fails the test if any is left alive.
"""
import os
import pathlib
import sys

import pytest

os.environ['ROS_AUTOMATIC_DISCOVERY_RANGE'] = 'LOCALHOST'

REPO = pathlib.Path(__file__).resolve().parents[1]
TEST_NODES = pathlib.Path(__file__).resolve().parent / 'nodes'


# Two realtime stacks under SCHED_FIFO on a 2-CPU machine overload it: their loops and the middleware
# threads take both CPUs, and the rest (the trajectory node, the test's own observer) waits. A
# realtime test holds this lock, so the two xdist workers never run two of them at once.
REALTIME_SLOT = pathlib.Path(os.environ.get('TMPDIR', '/tmp')) / 'delta_realtime_slot.lock'


# How xdist shares the suite between its two workers (--dist loadgroup --no-loadscope-reorder,
# pytest.ini): the realtime tests are one group, so one worker runs them one after another while the
# other goes on (they would otherwise wait for each other's realtime_slot below), and every other
# test goes with its file (module fixtures are built once). test_workspace.py joins the realtime
# group: its colcon build, run beside a realtime test, has stalled that test's loop for 330 ms
# (docs/performance.md, "What is left"). The groups are handed out longest first, so that the
# workers end together. Seconds per group, both workers busy, from `make test` with
# PYTEST_ADDOPTS=--junitxml=FILE (2026-12-21); a file not listed is short.
REALTIME_GROUP = 'realtime'
WITH_REALTIME = ('test_workspace.py',)
GROUP_SECONDS = {REALTIME_GROUP: 116, 'test_bringup.py': 45, 'test_fuzz.py': 45, 'test_faults.py': 44,
                 'test_docs.py': 30, 'test_motion.py': 24, 'test_law_plugin.py': 19, 'test_recorder.py': 19,
                 'test_live_view.py': 19, 'test_experiments.py': 16, 'test_ident.py': 13, 'test_foundation.py': 11,
                 'test_lifecycle.py': 10}


def xdist_group_of(item) -> str:
    if item.get_closest_marker('realtime') is not None or item.path.name in WITH_REALTIME:
        return REALTIME_GROUP
    return item.path.name


@pytest.hookimpl(tryfirst=True)
def pytest_collection_modifyitems(config, items):
    gone = [name for name in (*GROUP_SECONDS, *WITH_REALTIME)
            if name != REALTIME_GROUP and not (TEST_NODES.parent / name).exists()]
    if gone:
        raise pytest.UsageError(f'conftest.GROUP_SECONDS names test files that do not exist: {gone}')
    for item in items:
        item.add_marker(pytest.mark.xdist_group(xdist_group_of(item)))
    # a stable sort: within a group, and among the short groups, the collection order stays
    items.sort(key=lambda item: -GROUP_SECONDS.get(xdist_group_of(item), 0))


@pytest.fixture(autouse=True)
def realtime_slot(request):
    if request.node.get_closest_marker('realtime') is None:
        yield
        return
    import fcntl
    with open(REALTIME_SLOT, 'a') as fh:
        fcntl.flock(fh, fcntl.LOCK_EX)          # blocks until the other worker's realtime test is done
        try:
            yield
        finally:
            fcntl.flock(fh, fcntl.LOCK_UN)


@pytest.fixture
def host_stalls():
    """A probe per CPU for the whole test (delta_node_common.host_stalls): what a realtime test
    cannot blame on the stack, a CPU the host took away. ``.stalls`` stops the probes and lists them."""
    from delta_node_common.host_stalls import HostStallProbes
    with HostStallProbes() as probes:
        yield probes


class RosGraph:
    """What a ROS test gets: the domain, the process group and a local node."""

    def __init__(self, domain_id, group, context, node):
        self.domain_id = domain_id
        self.group = group
        self.context = context
        self.node = node

    def start_script(self, name, script, *args):
        return self.group.start(name, [sys.executable, str(script), *map(str, args)])

    def start_module(self, name, module, *args):
        return self.group.start_module(name, module, list(map(str, args)))

    def wait_for_nodes(self, *names, timeout=None):
        from delta_bringup.graph import wait_for_nodes
        from rosutil import HANG_TIMEOUT
        timeout = HANG_TIMEOUT if timeout is None else timeout

        def abort():
            dead = self.group.exited()
            if dead:
                return '; '.join(f'{c.name} exited with {c.popen.returncode}:\n{c.log_tail()}' for c in dead)
            return None
        wait_for_nodes(self.node, names, timeout=timeout, abort=abort)


@pytest.fixture
def ros_graph(tmp_path):
    import rclpy

    from delta_bringup.processes import ProcessGroup, pid_alive, reserve_domain_id
    from delta_node_common.middleware import use_middleware_defaults

    with reserve_domain_id() as domain:
        group = ProcessGroup(domain, tmp_path / 'logs')
        context = rclpy.Context()
        use_middleware_defaults()
        rclpy.init(context=context, domain_id=domain)
        node = rclpy.create_node('delta_test_client', context=context)
        try:
            yield RosGraph(domain, group, context, node)
        finally:
            node.destroy_node()
            rclpy.shutdown(context=context)
            group.stop_all()
            left = [c.name for c in group.children if pid_alive(c.pid)]
            assert not left, f'processes left behind: {left}'
