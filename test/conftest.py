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

# The fuzz tests' seed: drawn afresh for each suite (so the suite keeps searching rather than
# repeating one input set), shown in the header, named by a failure; DELTA_FUZZ_SEED=N replays
# one. Set here, before xdist starts its workers, so that every worker uses the same one.
FUZZ_SEED_ENV = 'DELTA_FUZZ_SEED'
if FUZZ_SEED_ENV not in os.environ:
    import secrets
    os.environ[FUZZ_SEED_ENV] = str(secrets.randbelow(1_000_000))


def pytest_report_header(config):
    return f'fuzz seed: {os.environ[FUZZ_SEED_ENV]} (replay with {FUZZ_SEED_ENV}={os.environ[FUZZ_SEED_ENV]})'

REPO = pathlib.Path(__file__).resolve().parents[1]
TEST_NODES = pathlib.Path(__file__).resolve().parent / 'nodes'


# Two realtime stacks under SCHED_FIFO on a 2-CPU machine overload it: their loops and the middleware
# threads take both CPUs, and the rest (the trajectory node, the test's own observer) waits. A
# realtime test holds this lock, so the two xdist workers never run two of them at once.
REALTIME_SLOT = pathlib.Path(os.environ.get('TMPDIR', '/tmp')) / 'delta_realtime_slot.lock'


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
