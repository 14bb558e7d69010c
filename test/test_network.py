"""Localhost means localhost: in the default mode no socket of the stack is bound to an address
other than loopback, and a participant on a second host (a network namespace joined by a veth
pair, with every discovery setting that could reach the stack) sees nothing, cannot publish
commands and cannot read parameters; with ``bringup.py --network`` the same participant reaches
all of it (so the test shows that it could have).
"""
from __future__ import annotations

import json
import os
import pathlib
import shutil
import signal
import subprocess
import sys

import pytest

from conftest import REPO, TEST_NODES

HOST_ADDRESS, REMOTE_ADDRESS = '198.51.100.1', '198.51.100.2'     # TEST-NET-2, clear of this machine's networks
# how long the remote participant tries: with --network it reaches everything in ~1-3 s (printed) and
# stops there, so its window only bounds a hang; against the default, nothing may arrive in WINDOW_S
OPEN_WINDOW_S = 120.0
WINDOW_S = 10.0
BRINGUP = [sys.executable, str(REPO / 'scripts' / 'bringup.py')]


def socket_addresses(pid: int) -> list[tuple[str, int]]:
    """(local address, port) of every UDP/TCP socket the process holds, from /proc."""
    inodes = set()
    for fd in pathlib.Path(f'/proc/{pid}/fd').iterdir():
        try:
            target = os.readlink(fd)
        except OSError:
            continue
        if target.startswith('socket:['):
            inodes.add(target[8:-1])
    found = []
    for table in ('udp', 'tcp', 'udp6', 'tcp6'):
        for line in pathlib.Path(f'/proc/{pid}/net/{table}').read_text().splitlines()[1:]:
            fields = line.split()
            if fields[9] in inodes:
                addr, port = fields[1].split(':')
                if len(addr) == 8:
                    ip = '.'.join(str(int(addr[i:i + 2], 16)) for i in (6, 4, 2, 0))
                else:
                    ip = f'ipv6:{addr}'
                found.append((ip, int(port, 16)))
    return found


@pytest.mark.ros
@pytest.mark.parametrize('network', [False, True], ids=['default', 'network'])
def test_no_stack_socket_on_a_non_loopback_address_unless_network(ros_graph, tmp_path, network):
    from delta_bringup.processes import ProcessGroup
    group = ProcessGroup(ros_graph.domain_id, tmp_path / 'net', localhost_only=not network)
    ros_graph.group.children = group.children       # the fixture stops them
    for name, module in (('plant', 'delta_sim.plant_node'), ('controller', 'delta_control.controller_node'),
                         ('trajectory', 'delta_control.trajectory_node')):
        group.start_module(name, module)
    ros_graph.wait_for_nodes('delta_plant', 'delta_controller', 'delta_trajectory')
    for child in group.children:
        sockets = socket_addresses(child.pid)
        assert sockets, f'{child.name} holds no socket at all?'
        outside = [s for s in sockets if not s[0].startswith('127.')]
        if network:     # the same check sees the open profile's sockets: it could have failed
            assert outside, f'{child.name}: {sockets}'
        else:
            assert not outside, f'{child.name} has sockets beyond loopback: {outside}'


def test_the_mode_picks_the_profile_and_range_and_the_users_choice_wins():
    from delta_node_common.middleware import fastdds_profile, middleware_defaults
    lo, net = str(fastdds_profile(False)), str(fastdds_profile(True))
    assert middleware_defaults({}) == {'FASTRTPS_DEFAULT_PROFILES_FILE': lo,
                                       'ROS_AUTOMATIC_DISCOVERY_RANGE': 'SYSTEM_DEFAULT'}
    assert middleware_defaults({'ROS_AUTOMATIC_DISCOVERY_RANGE': 'LOCALHOST'})['ROS_AUTOMATIC_DISCOVERY_RANGE'] \
        == 'SYSTEM_DEFAULT'
    assert middleware_defaults({'DELTA_NETWORK': '1'}) == {'FASTRTPS_DEFAULT_PROFILES_FILE': net,
                                                           'ROS_AUTOMATIC_DISCOVERY_RANGE': 'SUBNET'}
    # a loopback parent's own settings do not stick to a network child
    parent = {'FASTRTPS_DEFAULT_PROFILES_FILE': lo, 'ROS_AUTOMATIC_DISCOVERY_RANGE': 'SYSTEM_DEFAULT'}
    assert middleware_defaults({**parent, 'DELTA_NETWORK': '1'}) == {'FASTRTPS_DEFAULT_PROFILES_FILE': net,
                                                                     'ROS_AUTOMATIC_DISCOVERY_RANGE': 'SUBNET'}
    assert middleware_defaults(parent) == {}
    # the user's own profile and range are kept
    mine = {'FASTRTPS_DEFAULT_PROFILES_FILE': '/etc/mine.xml', 'ROS_AUTOMATIC_DISCOVERY_RANGE': 'SUBNET'}
    assert middleware_defaults(mine) == {} and middleware_defaults({**mine, 'DELTA_NETWORK': '1'}) == {}


def test_both_profiles_hold_the_same_reliable_protocol_timers_and_discovery_settings():
    import xml.etree.ElementTree as ET

    from delta_node_common.middleware import fastdds_profile

    def settings(path):
        root = ET.parse(path).getroot()
        return sorted(tuple((d.tag.split('}')[1], (d.text or '').strip()) for d in e.iter()) for e in root.iter()
                      if e.tag.endswith(('}data_writer', '}data_reader', '}discovery_config')))
    loopback = settings(fastdds_profile(False))
    assert loopback == settings(fastdds_profile(True))
    assert len(loopback) >= 2 and any(('nackSupressionDuration', '') in e for e in loopback)


class SecondHost:
    """A network namespace joined to this one by a veth pair, with its own /dev/shm."""

    def __init__(self):
        tag = f'{os.getpid() % 100000}'
        self.ns, self.host_if, self.remote_if = f'delta_remote_{tag}', f'dlh{tag}', f'dlr{tag}'

    def __enter__(self):
        ip = shutil.which('ip')
        if os.geteuid() != 0 or ip is None:
            pytest.skip('a network namespace needs root and iproute2 (ip)')
        steps = [['ip', 'netns', 'add', self.ns],
                 ['ip', 'link', 'add', self.host_if, 'type', 'veth', 'peer', 'name', self.remote_if],
                 ['ip', 'link', 'set', self.remote_if, 'netns', self.ns],
                 ['ip', 'addr', 'add', f'{HOST_ADDRESS}/24', 'dev', self.host_if],
                 ['ip', 'link', 'set', self.host_if, 'up'],
                 ['ip', 'netns', 'exec', self.ns, 'ip', 'addr', 'add', f'{REMOTE_ADDRESS}/24', 'dev', self.remote_if],
                 ['ip', 'netns', 'exec', self.ns, 'ip', 'link', 'set', self.remote_if, 'up'],
                 ['ip', 'netns', 'exec', self.ns, 'ip', 'link', 'set', 'lo', 'up']]
        for step in steps:
            res = subprocess.run(step, capture_output=True, text=True)
            if res.returncode != 0:
                self.__exit__()
                if step is steps[0] or step is steps[1]:
                    pytest.skip(f'this machine cannot make a network namespace: {" ".join(step)}: {res.stderr.strip()}')
                raise AssertionError(f'{" ".join(step)}: {res.stderr}')
        return self

    def __exit__(self, *exc):
        subprocess.run(['ip', 'link', 'del', self.host_if], capture_output=True)
        subprocess.run(['ip', 'netns', 'del', self.ns], capture_output=True)

    def participant(self, domain: int, window: float) -> dict:
        """Run the remote participant there, on ``domain``; what it reached."""
        env = {k: v for k, v in os.environ.items() if not k.startswith(('ROS_', 'FASTRTPS', 'DELTA_'))}
        env.update(ROS_DOMAIN_ID=str(domain), ROS_AUTOMATIC_DISCOVERY_RANGE='SUBNET', ROS_STATIC_PEERS=HOST_ADDRESS)
        # a private /dev/shm: a second host shares no shared memory with this one
        inner = (f'mount -t tmpfs tmpfs /dev/shm && exec {sys.executable} '
                 f'{TEST_NODES / "remote_participant.py"} {window}')
        cmd = ['ip', 'netns', 'exec', self.ns, 'unshare', '--mount', 'sh', '-c', inner]
        res = subprocess.run(cmd, env=env, capture_output=True, text=True, timeout=120 + window)
        assert res.returncode == 0, res.stderr[-2000:]
        return json.loads(res.stdout.strip().splitlines()[-1])


def reach_from_second_host(host: SecondHost, window: float, *bringup_args: str) -> dict:
    proc = subprocess.Popen(BRINGUP + ['--realtime', '--duration', '600', *bringup_args],  # stopped below
                            stdout=subprocess.DEVNULL, stderr=subprocess.PIPE, text=True)
    try:
        from delta_bringup.bringup import announced_domain
        domain = announced_domain(proc.stderr)
        assert domain is not None, 'bringup ended before it started the stack'
        return host.participant(domain, window)
    finally:
        proc.send_signal(signal.SIGINT)
        proc.communicate(timeout=120)


@pytest.mark.realtime
@pytest.mark.ros
@pytest.mark.slow
def test_a_second_host_reaches_nothing_by_default_and_everything_with_network():
    with SecondHost() as host:
        opened = reach_from_second_host(host, OPEN_WINDOW_S, '--network')
        print('with --network:', opened)
        assert opened['nodes'] and 'delta_controller' in opened['nodes'], opened
        assert '/delta/reference' in opened['topics'], opened
        assert opened['command_subscribers'] >= 1 and opened['controller_type'] == 'fosmc', opened
        closed = reach_from_second_host(host, WINDOW_S)
        print('default:', closed)
        assert closed['nodes'] == [] and closed['topics'] == [], closed
        assert closed['command_subscribers'] == 0 and closed['controller_type'] is None, closed


def test_orphaned_shared_memory_files_are_removed_and_live_ones_kept(tmp_path):
    """What ``fastdds shm clean`` removes: a segment or port whose lock file nobody holds."""
    import fcntl

    from delta_node_common.middleware import remove_orphaned_shm
    dead, live = 'fastrtps_0123456789abcdef', 'fastrtps_fedcba9876543210'
    for name in (dead, f'{dead}_el', live, f'{live}_el', 'fastrtps_port7415', 'fastrtps_port7415_sl',
                 'sem.fastrtps_port7415_mutex', 'fastrtps_port7417', 'unrelated_el'):
        (tmp_path / name).write_bytes(b'')
    with open(tmp_path / f'{live}_el', 'ab') as held:
        fcntl.flock(held, fcntl.LOCK_EX)                # as its live owner holds it
        assert remove_orphaned_shm(tmp_path) == 0       # all too young: one may be a starting participant's
        assert remove_orphaned_shm(tmp_path, min_age_s=0.0) == 2
    assert sorted(p.name for p in tmp_path.iterdir()) == sorted(
        [live, f'{live}_el', 'fastrtps_port7417', 'unrelated_el'])
    assert remove_orphaned_shm(tmp_path / 'missing') == 0
