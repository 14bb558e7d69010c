"""delta_hardware: the CiA 402 power state machine against the profile's state table, the units
against hand calculations, the hardware file's refusals, the bus (no frame lost, counted at both
ends), the master against three simulated drives in their own process (boot, identity, enable,
quick stop, each fault path), and the whole stack through the bus (realtime)."""
from __future__ import annotations

import copy
import json
import math
import pathlib
import subprocess
import sys
import tempfile
import threading
import time

import pytest
import yaml

from delta_description import exit_codes
from delta_hardware import cia402
from delta_hardware.cia402 import (FAULT, FAULT_REACTION, NOT_READY, OPERATION_ENABLED, QUICK_STOP, READY,
                                   SWITCH_ON_DISABLED, SWITCHED_ON, DriveStateMachine, controlword_toward, state_of)
from delta_hardware.hardware_file import HardwareFileError, JointDrive, load_hardware, reference_path
from delta_hardware import loopback
from delta_hardware.hardware_node import frame_bits

from conftest import REPO

HANG_S = 60.0       # bounds a wait on a device's own signal (a hang, not a speed test)

# -- the CiA 402 state machine ------------------------------------------------------------------
# The profile's state diagram (CiA 402-2, device control), written here from the profile and not
# from the module: (state, controlword, next state, transition number)
PROFILE = [
    (SWITCH_ON_DISABLED, 0x0006, READY, 2),
    (READY, 0x0007, SWITCHED_ON, 3),
    (SWITCHED_ON, 0x000F, OPERATION_ENABLED, 4),
    (OPERATION_ENABLED, 0x0007, SWITCHED_ON, 5),
    (SWITCHED_ON, 0x0006, READY, 6),
    (READY, 0x0000, SWITCH_ON_DISABLED, 7),
    (READY, 0x0002, SWITCH_ON_DISABLED, 7),
    (OPERATION_ENABLED, 0x0006, READY, 8),
    (OPERATION_ENABLED, 0x0000, SWITCH_ON_DISABLED, 9),
    (SWITCHED_ON, 0x0000, SWITCH_ON_DISABLED, 10),
    (SWITCHED_ON, 0x0002, SWITCH_ON_DISABLED, 10),
    (OPERATION_ENABLED, 0x0002, QUICK_STOP, 11),
    (QUICK_STOP, 0x0000, SWITCH_ON_DISABLED, 12),
    (QUICK_STOP, 0x000F, OPERATION_ENABLED, 16),
]
# commands that are no transition in a state: the drive stays
NO_TRANSITION = [(SWITCH_ON_DISABLED, 0x0007), (SWITCH_ON_DISABLED, 0x000F), (READY, 0x0006), (SWITCHED_ON, 0x0007),
                 (OPERATION_ENABLED, 0x000F), (QUICK_STOP, 0x0002), (QUICK_STOP, 0x0006), (FAULT, 0x000F),
                 (FAULT, 0x0006)]
# the statusword's state bits of the profile: (mask, value) over bits 0-3, 5, 6
STATUS_BITS = {NOT_READY: (0x4F, 0x00), SWITCH_ON_DISABLED: (0x4F, 0x40), READY: (0x6F, 0x21),
               SWITCHED_ON: (0x6F, 0x23), OPERATION_ENABLED: (0x6F, 0x27), QUICK_STOP: (0x6F, 0x07),
               FAULT_REACTION: (0x4F, 0x0F), FAULT: (0x4F, 0x08)}


def machine_in(state: str) -> DriveStateMachine:
    """A drive's state machine brought to ``state`` by the profile's own commands."""
    m = DriveStateMachine()
    path = {SWITCH_ON_DISABLED: [], READY: [0x06], SWITCHED_ON: [0x06, 0x07], OPERATION_ENABLED: [0x06, 0x07, 0x0F],
            QUICK_STOP: [0x06, 0x07, 0x0F, 0x02]}
    if state == FAULT:
        m.fault()
        m.step_automatic()
    else:
        for word in path[state]:
            m.controlword(word)
    assert m.state == state
    return m


def test_a_drive_boots_into_switch_on_disabled_by_transition_1():
    m = DriveStateMachine()
    assert (m.state, m.transitions) == (SWITCH_ON_DISABLED, [1])


@pytest.mark.parametrize('state,word,after,number', PROFILE)
def test_every_transition_of_the_profile(state, word, after, number):
    m = machine_in(state)
    before = len(m.transitions)
    assert m.controlword(word) == after
    assert m.transitions[before:] == [number]


@pytest.mark.parametrize('state,word', NO_TRANSITION)
def test_a_command_that_is_no_transition_leaves_the_state(state, word):
    m = machine_in(state)
    assert m.controlword(word) == state


@pytest.mark.parametrize('state', [SWITCH_ON_DISABLED, READY, SWITCHED_ON, OPERATION_ENABLED, QUICK_STOP])
def test_a_fault_goes_through_fault_reaction_to_fault_and_a_rising_bit_7_resets_it(state):
    m = machine_in(state)
    m.fault()
    assert m.state == FAULT_REACTION and not m.torque_enabled
    m.step_automatic()
    assert m.state == FAULT and m.transitions[-2:] == [13, 14]
    m.controlword(0x0080)
    assert m.state == SWITCH_ON_DISABLED and m.transitions[-1] == 15


def test_the_fault_reset_needs_a_rising_edge():
    m = machine_in(FAULT)
    m.controlword(0x0080)           # the edge: reset
    m.fault()
    m.step_automatic()
    m.controlword(0x0080)           # bit 7 still set: no new edge
    assert m.state == FAULT
    m.controlword(0x0000)
    m.controlword(0x0080)
    assert m.state == SWITCH_ON_DISABLED


@pytest.mark.parametrize('state', list(STATUS_BITS))
def test_each_states_statusword_shows_the_profiles_bits_and_reads_back(state):
    mask, value = STATUS_BITS[state]
    word = cia402.STATUSWORD[state]
    assert word & mask == value
    assert state_of(word) == state


def test_torque_only_in_operation_enabled():
    for state in (SWITCH_ON_DISABLED, READY, SWITCHED_ON, QUICK_STOP, FAULT):
        assert not machine_in(state).torque_enabled
    assert machine_in(OPERATION_ENABLED).torque_enabled


@pytest.mark.parametrize('start', [SWITCH_ON_DISABLED, READY, SWITCHED_ON, QUICK_STOP, FAULT, OPERATION_ENABLED])
@pytest.mark.parametrize('target', [OPERATION_ENABLED, SWITCHED_ON, SWITCH_ON_DISABLED])
def test_the_masters_controlwords_bring_a_drive_to_the_target(start, target):
    m = machine_in(start)
    word = 0
    for _ in range(6):
        word = controlword_toward(state_of(m.statusword), target, word, reset_fault=True)
        m.controlword(word)
        if m.state == target:
            break
    assert m.state == target
    # and the target held: the next controlword keeps it
    assert m.controlword(controlword_toward(m.state, target, word)) == target


@pytest.mark.parametrize('target', [OPERATION_ENABLED, SWITCHED_ON, QUICK_STOP])
def test_a_fault_is_reset_only_when_asked(target):
    m = machine_in(FAULT)
    word = 0
    for _ in range(6):
        word = controlword_toward(m.state, target, word)
        assert m.controlword(word) == FAULT and not word & cia402.CW_FAULT_RESET


@pytest.mark.parametrize('start', [SWITCH_ON_DISABLED, READY, SWITCHED_ON])
def test_a_quick_stop_target_never_passes_through_operation(start):
    m = machine_in(start)
    for _ in range(4):
        m.controlword(controlword_toward(m.state, QUICK_STOP, 0))
        assert m.state == start and not m.torque_enabled


# -- units -------------------------------------------------------------------------------------
JOINT = JointDrive(name='j', node_id=5, encoder_increments=131072, gear_ratio=10.0, direction=-1, zero_offset=1000,
                   rated_torque=1.5, position_limits=(-1.0, 1.0), velocity_limit=20.0, torque_limit=15.0)


def test_position_velocity_and_torque_units_by_hand():
    # a quarter of a joint turn is 131072 * 10 / 4 = 327680 increments, negative by the direction
    assert JOINT.position(1000 + 327680) == pytest.approx(-math.pi / 2, abs=1e-15)
    assert JOINT.increments(-math.pi / 2) == 1000 + 327680
    assert JOINT.position(1000) == 0.0
    # one motor turn per second = 0.1 joint turn per second
    assert JOINT.velocity(131072) == pytest.approx(-2 * math.pi / 10, abs=1e-15)
    assert JOINT.velocity_increments(-2 * math.pi / 10) == 131072
    # one per mille of 1.5 N m at the motor through a 10:1 gear: 0.015 N m at the joint
    assert JOINT.nm_per_unit == pytest.approx(0.015)
    assert JOINT.torque_units(7.5) == -500
    assert JOINT.torque(-500) == pytest.approx(7.5)
    assert JOINT.torque_units(0.0074) == 0 and JOINT.torque_units(0.0076) == -1      # rounding at half a unit
    assert JOINT.torque_units(40.0) == -1000 and JOINT.torque_units(-40.0) == 1000   # saturated at 15 N m
    assert JOINT.max_torque_units == 1000


def test_round_trips_are_within_half_a_unit():
    for q in (-1.2, -0.3, 0.0, 0.7, 1.5):
        assert abs(JOINT.position(JOINT.increments(q)) - q) <= JOINT.rad_per_increment / 2
    for tau in (-14.9, -0.2, 0.0, 3.3, 14.9):
        assert abs(JOINT.torque(JOINT.torque_units(tau)) - tau) <= JOINT.nm_per_unit / 2 + 1e-12


@pytest.mark.parametrize('dlc', range(9))
def test_frame_bits_match_the_worst_case_formula_of_the_can_literature(dlc):
    # Davis, Burns, Bril, Lukkien (2007): a standard frame takes at most 55 + 10 s bits for s data bytes
    assert frame_bits(dlc) == 55 + 10 * dlc


# -- the hardware file -------------------------------------------------------------------------
def reference_tree() -> dict:
    return yaml.safe_load(reference_path().read_text())


def test_the_reference_hardware_file_loads_for_the_reference_robot():
    from delta_description import load_robot
    robot = load_robot()
    hw = load_hardware(None, robot.joint_names)
    assert [j.node_id for j in hw.joints] == [1, 2, 3] and hw.eds.is_file()
    # its torque limit is the robot file's effort limit
    assert all(j.torque_limit == robot.effort_limit for j in hw.joints)


def _set(tree, path, value):
    node = tree
    for key in path[:-1]:
        node = node[key]
    if value is _DELETE:
        del node[path[-1]]
    else:
        node[path[-1]] = value


_DELETE = object()
BAD = [
    (('joints', 0, 'node_id'), 0, 'joints[0].node_id'),
    (('joints', 1, 'node_id'), 128, 'joints[1].node_id'),
    (('joints', 2, 'node_id'), 1, 'node_id'),
    (('joints', 0, 'direction'), 2, 'joints[0].direction'),
    (('joints', 0, 'gear_ratio'), 0.0, 'joints[0].gear_ratio'),
    (('joints', 0, 'rated_torque'), -1.0, 'joints[0].rated_torque'),
    (('joints', 0, 'encoder_increments'), 1.5, 'joints[0].encoder_increments'),
    (('joints', 0, 'position_limits'), [1.0, -1.0], 'joints[0].position_limits'),
    (('joints', 0, 'torque_limit'), 1e6, 'joints[0].torque_limit'),
    (('joints', 0, 'velocity_limit'), float('nan'), 'joints[0].velocity_limit'),
    (('joints', 0, 'zero_offest'), 3, 'joints[0].zero_offest'),
    (('joints', 0, 'zero_offset'), _DELETE, 'joints[0].zero_offset'),
    (('joints', 0, 'name'), 'elbow', 'joints[].name'),
    (('heartbeat_timeout',), 0.005, 'heartbeat_timeout'),
    (('eds',), 'missing.eds', 'eds'),
    (('bus', 'bitrate'), -5, 'bus.bitrate'),
    (('joints',), [], 'joints'),
    (('colour',), 'red', 'colour'),
]


@pytest.mark.parametrize('path,value,named', BAD, ids=[b[2] + '-' + str(i) for i, b in enumerate(BAD)])
def test_a_bad_hardware_file_is_refused_by_name(tmp_path, path, value, named):
    from delta_description import load_robot
    tree = copy.deepcopy(reference_tree())
    tree['eds'] = str(load_hardware().eds)
    _set(tree, path, value)
    bad = tmp_path / 'hw.yaml'
    bad.write_text(yaml.safe_dump(tree))
    with pytest.raises(HardwareFileError) as err:
        load_hardware(bad, load_robot().joint_names)
    assert named in str(err.value) and '\n' not in str(err.value)


def test_an_unreadable_or_garbled_hardware_file_is_refused(tmp_path):
    with pytest.raises(HardwareFileError, match='cannot read'):
        load_hardware(tmp_path / 'none.yaml')
    garbled = tmp_path / 'g.yaml'
    garbled.write_text('joints: [unclosed\n')
    with pytest.raises(HardwareFileError, match='not YAML'):
        load_hardware(garbled)


# -- the bus -------------------------------------------------------------------------------------
@pytest.fixture
def bus_dir():
    folder = tempfile.mkdtemp(prefix='delta_can_test_')      # private (0700), and short for a socket path
    yield pathlib.Path(folder)
    import shutil
    shutil.rmtree(folder, ignore_errors=True)


start_hub = loopback.start_hub
stop = loopback.stop_process


SENDER = '''
import sys, can
bus = can.Bus(interface="delta_hub", channel=sys.argv[1])
n = int(sys.argv[2])
for i in range(n):
    bus.send(can.Message(arbitration_id=0x181 + i % 3, data=i.to_bytes(4, "little"), is_extended_id=False))
print(bus.sent, flush=True)
sys.stdin.readline()            # stay on the bus until the test has counted
bus.shutdown()
'''


def test_the_hub_loses_no_frame_of_a_burst_between_processes_and_keeps_their_order(bus_dir):
    import can
    hub, path = start_hub(bus_dir)
    n = 20_000
    try:
        receiver = can.Bus(interface='delta_hub', channel=path)
        sender = subprocess.Popen([sys.executable, '-c', SENDER, path, str(n)], stdout=subprocess.PIPE,
                                  stdin=subprocess.PIPE, text=True)
        got = []
        while len(got) < n:
            msg = receiver.recv(timeout=HANG_S)
            assert msg is not None, f'the bus went quiet after {len(got)} of {n} frames'
            got.append(int.from_bytes(msg.data, 'little'))
        assert int(sender.stdout.readline()) == n           # the sender's own count
        assert got == list(range(n)) and receiver.received == n
        sender.stdin.write('\n')
        sender.stdin.flush()
        sender.wait(timeout=HANG_S)
        receiver.shutdown()
    finally:
        stop(hub)


def test_a_bus_without_a_hub_is_one_clear_error(bus_dir):
    import can
    with pytest.raises(can.CanInitializationError, match='no CAN hub at'):
        can.Bus(interface='delta_hub', channel=str(bus_dir / 'none.sock'), connect_timeout=0.05)


# -- the master against three simulated drives ----------------------------------------------------
PERIOD = 0.002


class Rig:
    """A hub and three simulated drives (processes), the master in this process, cycled at PERIOD."""

    def __init__(self, folder: pathlib.Path, *drive_args: str, hardware_file=None):
        import can
        from delta_hardware.master import Cia402Master, CyclicLoop
        self.hub, path = start_hub(folder)
        self.drives = loopback.start_drives(path, PERIOD, *drive_args)
        self.hardware = load_hardware(hardware_file)
        self.changed = threading.Condition()
        self.feedback_cycles: list[tuple[int, tuple[str, ...]]] = []
        self.master = Cia402Master(self.hardware, can.Bus(interface='delta_hub', channel=path), PERIOD,
                                   on_feedback=self._feedback)
        self.targets = [SWITCH_ON_DISABLED] * 3
        self.torques = (0.0, 0.0, 0.0)
        self.loop = CyclicLoop(PERIOD, lambda: self.master.cycle(self.targets, self.torques))

    def _feedback(self, master):
        with self.changed:
            self.feedback_cycles.append((master.cycles, tuple(link.state for link in master.links)))
            self.changed.notify_all()

    def start(self):
        self.master.boot()
        self.loop.start()

    def wait(self, done, what: str):
        deadline = time.monotonic() + HANG_S
        with self.changed:
            while not done():
                assert time.monotonic() < deadline, f'{what}: not within {HANG_S} s'
                self.changed.wait(1.0)

    def wait_states(self, state: str):
        self.wait(lambda: all(link.state == state for link in self.master.links), f'drives {state}')
        return self.master.cycles

    def close(self) -> str:
        self.loop.stop()
        err = stop(self.drives)
        self.master.close()
        stop(self.hub)
        return err


@pytest.fixture
def rig_factory(bus_dir):
    rigs = []

    def make(*drive_args, **kw):
        rig = Rig(bus_dir, *drive_args, **kw)
        rigs.append(rig)
        return rig
    yield make
    for rig in rigs:
        if rig.loop._thread.is_alive() or rig.drives.poll() is None:
            rig.close()
        stop(rig.hub)       # also where a test stopped the drives itself and then failed


def test_boot_enable_quick_stop_and_no_frame_lost(rig_factory):
    from delta_hardware.sim_drives import COUNTS
    rig = rig_factory()
    rig.start()
    rig.targets = [SWITCHED_ON] * 3
    rig.wait_states(SWITCHED_ON)
    rig.targets = [OPERATION_ENABLED] * 3
    rig.wait_states(OPERATION_ENABLED)
    q0 = rig.master.joint_state()[0]
    rig.torques = (2.0, 2.0, 2.0)          # the arms move: the torque reaches the plant
    rig.wait(lambda: max(abs(a - b) for a, b in zip(rig.master.joint_state()[0], q0)) > 1e-3, 'the arms move')
    # the quick stop reaches every drive with the next SYNC: its TPDOs show it in that cycle
    with rig.changed:
        asked = rig.master.cycles
        rig.targets = [QUICK_STOP] * 3
    rig.wait_states(QUICK_STOP)

    def quick_stopped():        # the first complete feedback that shows it (its TPDOs may still be in flight)
        return next((c for c, states in rig.feedback_cycles if c > asked and all(s == QUICK_STOP for s in states)),
                    None)
    rig.wait(lambda: quick_stopped() is not None, 'a complete feedback in quick stop')
    first = quick_stopped()
    assert first - asked <= 2          # the SYNC after the change (one more if a cycle was in flight)
    # braked: the arms hold still
    held = rig.master.joint_state()[0]
    n = len(rig.feedback_cycles)
    rig.wait(lambda: len(rig.feedback_cycles) > n + 50, '50 more cycles')
    assert rig.master.joint_state()[0] == pytest.approx(held, abs=2 * rig.hardware.joints[0].rad_per_increment)
    assert rig.master.faults() == []
    rig.loop.stop()
    # the drives have taken every frame the master sent once they answered its last SYNC
    rig.wait(lambda: rig.feedback_cycles[-1][0] == rig.master.cycles, 'the last cycle answered')
    sent_by_master = rig.master.network.frames_sent
    err = stop(rig.drives)
    counts = loopback.DriveCounts.parse(next(ln for ln in err.splitlines() if COUNTS in ln))
    drives_sent, drives_received = counts.frames_sent, counts.frames_received
    # counted at both ends: every frame one end sent the other received
    assert drives_received == sent_by_master
    # the drives' three boot-up messages went out before the master joined the bus (no one to take them)
    before_master = 3
    rig.wait(lambda: rig.master.network.frames_received >= drives_sent - before_master,
             f'the last frames ({rig.master.network.frames_received} of {drives_sent} - {before_master})')
    assert rig.master.network.frames_received == drives_sent - before_master
    rig.master.close()
    stop(rig.hub)


@pytest.mark.parametrize('kind,named', [('overcurrent', 'EMCY 0x2310'), ('following', 'EMCY 0x8611'),
                                        ('heartbeat', 'heartbeat lost'), ('leave', 'drive node 2'),
                                        ('drop', 'no PDOs for')])
def test_each_drive_fault_is_seen_and_named(rig_factory, kind, named):
    rig = rig_factory('--fault', f'2:{kind}@0.1', '--drop-cycles', '40')
    rig.start()
    rig.targets = [OPERATION_ENABLED] * 3
    rig.wait(lambda: rig.master.faults(), f'the {kind} fault')
    faults = rig.master.faults()
    assert len(faults) == 1 and faults[0].startswith('drive node 2 (delta_joint_2)') and named in faults[0], faults
    # a fault quick-stops every drive in the cycle it is seen, whatever the target
    # (a drive that left the bus reports nothing more: the other two are watched)
    watched = [lk for lk in rig.master.links if not (kind == 'leave' and lk.joint.node_id == 2)]
    rig.wait(lambda: all(lk.state != OPERATION_ENABLED for lk in watched), 'no drive in operation')
    if kind in ('overcurrent', 'following'):
        link = rig.master.links[1]
        assert link.last_emcy.startswith(named.split()[1]) and link.error_register != 0
        rig.wait(lambda: link.state == FAULT, 'the drive in FAULT')
        # it stays there until a reset is asked for; then it comes back to operation, no new fault
        n = len(rig.feedback_cycles)
        rig.wait(lambda: len(rig.feedback_cycles) > n + 20, '20 more cycles')
        assert link.state == FAULT
        rig.master.clear_faults()
        rig.wait_states(OPERATION_ENABLED)
        assert rig.master.faults() == []


def test_the_drives_fault_when_the_masters_heartbeat_stops(rig_factory):
    """Each drive consumes the master's heartbeat (0x1016): a master that stops cycling leaves no
    drive in operation."""
    rig = rig_factory()
    rig.start()
    rig.targets = [OPERATION_ENABLED] * 3
    rig.wait_states(OPERATION_ENABLED)
    rig.loop.stop()                 # no SYNC, no heartbeat from the master any more
    deadline = time.monotonic() + HANG_S
    states = []
    while time.monotonic() < deadline:
        states = [state_of(link.node.sdo[0x6041].raw) for link in rig.master.links]     # by SDO: no PDOs now
        if all(s == FAULT for s in states):
            break
    assert states == [FAULT] * 3
    assert all(link.last_emcy.startswith('0x8130') for link in rig.master.links)


def test_a_drive_that_does_not_answer_fails_the_boot_naming_its_node(bus_dir, tmp_path):
    import can
    from delta_hardware.master import Cia402Master, DriveError
    hub, path = start_hub(bus_dir)
    tree = reference_tree()
    tree['eds'] = str(load_hardware().eds)
    tree['boot_timeout'] = 0.3
    hw_file = tmp_path / 'hw.yaml'
    hw_file.write_text(yaml.safe_dump(tree))
    master = Cia402Master(load_hardware(hw_file), can.Bus(interface='delta_hub', channel=path), PERIOD)
    try:
        with pytest.raises(DriveError, match=r'drive node 1 \(delta_joint_1\) does not answer'):
            master.boot()
    finally:
        master.close()
        stop(hub)


def test_a_drive_whose_identity_differs_from_its_eds_fails_the_boot(rig_factory, tmp_path):
    from delta_hardware.master import DriveError
    eds = load_hardware().eds.read_text().replace('ProductNumber=0x00000402', 'ProductNumber=0x00000999')
    (tmp_path / 'other.eds').write_text(eds)
    tree = reference_tree()
    tree['eds'] = str(tmp_path / 'other.eds')
    hw_file = tmp_path / 'hw.yaml'
    hw_file.write_text(yaml.safe_dump(tree))
    rig = rig_factory(hardware_file=hw_file)
    with pytest.raises(DriveError, match=r'drive node 1 .*product code 0x00000402 does not match its EDS'):
        rig.master.boot()


@pytest.mark.parametrize('direction', [1, -1])
def test_commissioning_reads_each_joints_angle_through_the_bus(bus_dir, tmp_path, direction):
    """The read-only check a user makes first: the angles the hardware file computes from the drives'
    encoders are the simulated robot's (spiral 1's start pose), with the file's direction."""
    from delta_description import load_robot
    from delta_description.trajectories import sample
    tree = reference_tree()
    tree['eds'] = str(load_hardware().eds)
    tree['bus'] = {'interface': 'delta_hub', 'channel': str(bus_dir / 'bus.sock'), 'bitrate': 1000000}
    # the drives count with the reference's direction; the commissioning file may have it wrong on joint 2
    drives_file = tmp_path / 'drives.yaml'
    drives_file.write_text(yaml.safe_dump(tree))
    tree['joints'][1]['direction'] = direction
    hw_file = tmp_path / 'hw.yaml'
    hw_file.write_text(yaml.safe_dump(tree))
    rig = Rig(bus_dir, '--hardware-file', str(drives_file))        # its own master stays unbooted
    try:
        res = subprocess.run([sys.executable, str(REPO / 'scripts' / 'commission.py'), '--hardware-file', str(hw_file),
                              '--duration', '0.2', '--json'], capture_output=True, text=True, timeout=HANG_S)
    finally:
        rig.close()
    assert res.returncode == 0, res.stderr
    rows = json.loads(res.stdout)
    q0 = sample(load_robot(), 'spiral1', [0.0]).q[0]
    step = load_hardware(hw_file).joints[0].rad_per_increment
    expected = [q0[0], direction * q0[1], q0[2]]
    assert [r['node_id'] for r in rows] == [1, 2, 3] and all(r['state'] == SWITCH_ON_DISABLED for r in rows)
    assert [r['angle_rad'] for r in rows] == pytest.approx(expected, abs=step)


# -- the stack through the bus ---------------------------------------------------------------------
BRINGUP = [sys.executable, str(REPO / 'scripts' / 'bringup.py')]


@pytest.mark.ros
@pytest.mark.realtime
def test_the_stack_tracks_spiral_1_through_the_bus(tmp_path):
    out, stats = tmp_path / 'metrics.json', tmp_path / 'stats.json'
    res = subprocess.run(BRINGUP + ['--hardware', 'sim-can', '--duration', '2', '--metrics-json', str(out),
                                    '--realtime-stats', str(stats), '--log-dir', str(tmp_path / 'logs')],
                         capture_output=True, text=True, timeout=300)
    assert res.returncode == 0, res.stderr[-3000:]
    assert 'through the bus (sim-can)' in res.stdout
    metrics = json.loads(out.read_text())
    assert metrics['hardware'] == 'sim-can' and metrics['period'] == 0.002
    # the direct plant tracks spiral 1 within 1.7 mm (global norm); through the bus it must stay of that order
    assert metrics['global_norm_mm'] < 10.0, metrics['global_norm_mm']
    record = json.loads(stats.read_text())
    assert record['faults'] == [] and record['stops'] == 0
    assert record['cycles'] > 2 / 0.002


@pytest.mark.ros
@pytest.mark.realtime
def test_an_emcy_stops_all_three_drives_within_three_periods_and_names_the_drive(tmp_path):
    stats = tmp_path / 'stats.json'
    res = subprocess.run(BRINGUP + ['--hardware', 'sim-can', '--duration', '1.5', '--drive-fault', '2:overcurrent@0.2',
                                    '--realtime-stats', str(stats), '--log-dir', str(tmp_path / 'logs')],
                         capture_output=True, text=True, timeout=300)
    # the run goes to its end with the robot held, and bringup says so: not a success
    assert res.returncode == exit_codes.SAFE_STOPPED, res.stderr[-3000:]
    assert 'bringup: the safe stop latched during the run (drive node 2 (delta_joint_2): EMCY 0x2310' in res.stderr
    assert 'global norm' in res.stdout
    record = json.loads(stats.read_text())
    assert record['stops'] == 1 and record['stop_reason'].startswith('drive node 2 (delta_joint_2): EMCY 0x2310')
    assert record['stop_reaction_periods'] is not None and record['stop_reaction_periods'] <= 3
    log = (tmp_path / 'logs' / 'delta_hardware.log').read_text()
    lines = [ln for ln in log.splitlines() if 'safe stop latched' in ln]
    assert len(lines) == 1 and 'drive node 2' in lines[0]


@pytest.mark.ros
def test_bringup_names_the_drive_that_does_not_answer(tmp_path, bus_dir):
    hub, path = start_hub(bus_dir)
    tree = reference_tree()
    tree['eds'] = str(load_hardware().eds)
    tree['bus'] = {'interface': 'delta_hub', 'channel': path, 'bitrate': 1000000}
    tree['boot_timeout'] = 0.5
    hw_file = tmp_path / 'hw.yaml'
    hw_file.write_text(yaml.safe_dump(tree))
    try:
        res = subprocess.run(BRINGUP + ['--hardware', 'can', '--hardware-file', str(hw_file), '--duration', '1',
                                        '--log-dir', str(tmp_path / 'logs')],
                             capture_output=True, text=True, timeout=300)
    finally:
        stop(hub)
    assert res.returncode == exit_codes.NODE_FAILED, res.stderr[-2000:]
    assert 'node delta_hardware failed to configure' in res.stderr
    assert 'drive node 1 (delta_joint_1) does not answer' in res.stderr


def start_drives(path: str, *args: str) -> subprocess.Popen:
    return loopback.start_drives(path, PERIOD, *args)


@pytest.mark.ros
def test_the_lifecycle_drives_the_power_states_and_the_safe_stop_latches(ros_graph, bus_dir):
    """What `ros2 lifecycle set` and `ros2 service call` do, through the same services."""
    from diagnostic_msgs.msg import DiagnosticArray
    from lifecycle_msgs.msg import Transition
    from std_srvs.srv import Trigger
    from rosutil import spin_until
    from test_lifecycle import _call, _change_state, _get_state
    hub, path = start_hub(bus_dir)
    drives = start_drives(path)
    # what this checks is the lifecycle and the stop: the drives and the hub run unprivileged
    # beside the rest of the suite here, where a 30 ms gap in a heartbeat happens (the fault
    # tests check the heartbeat's own limit)
    import yaml
    from delta_hardware.hardware_file import reference_path
    tree = yaml.safe_load(reference_path().read_text())
    tree['heartbeat_timeout'] = 0.25
    hardware_file = bus_dir / 'patient_hardware.yaml'
    hardware_file.write_text(yaml.safe_dump(tree))
    try:
        latest = {}

        def on_diag(msg):
            for status in msg.status:
                if status.name == 'delta_hardware: hardware':
                    latest.clear()
                    latest.update({kv.key: kv.value for kv in status.values}, level=status.level[0],
                                  message=status.message)
        ros_graph.node.create_subscription(DiagnosticArray, '/diagnostics', on_diag, 10)
        ros_graph.start_module('hardware', 'delta_hardware.hardware_node', '--ros-args', '-p', 'autostart:=false',
                               '-p', 'can_interface:=delta_hub', '-p', f'can_channel:={path}', '-p', 'rt_priority:=0',
                               '-p', f'hardware_file:={hardware_file}')
        ros_graph.wait_for_nodes('delta_hardware')

        def drives_in(state, lifecycle):
            return lambda: latest.get('lifecycle state') == lifecycle and all(
                latest.get(f'node {n} state') == state for n in (1, 2, 3))
        assert _get_state(ros_graph, 'delta_hardware') == 'unconfigured'
        assert _change_state(ros_graph, 'delta_hardware', Transition.TRANSITION_CONFIGURE)
        spin_until(ros_graph, drives_in(SWITCH_ON_DISABLED, 'inactive'), what='configured, drives disabled')
        assert _change_state(ros_graph, 'delta_hardware', Transition.TRANSITION_ACTIVATE)
        spin_until(ros_graph, drives_in(SWITCHED_ON, 'active'), what='active, drives switched on')
        stop_client = ros_graph.node.create_client(Trigger, '/delta/stop')
        reset = ros_graph.node.create_client(Trigger, '/delta/reset')
        assert _call(ros_graph, stop_client, Trigger.Request()).success
        spin_until(ros_graph, lambda: latest.get('safe stop') == 'latched' and latest['level'] == 2,
                   what='ERROR diagnostics with the stop latched')
        assert '/delta/stop called' in latest['message']
        assert _call(ros_graph, reset, Trigger.Request()).success
        spin_until(ros_graph, lambda: latest.get('safe stop') == 'released' and latest['level'] == 0,
                   what='OK again once released')
        assert _change_state(ros_graph, 'delta_hardware', Transition.TRANSITION_DEACTIVATE)
        spin_until(ros_graph, drives_in(SWITCH_ON_DISABLED, 'inactive'), what='deactivated, drives disabled')
        assert _change_state(ros_graph, 'delta_hardware', Transition.TRANSITION_CLEANUP)
        assert _get_state(ros_graph, 'delta_hardware') == 'unconfigured'
    finally:
        ros_graph.group.stop_all()
        stop(drives)
        stop(hub)


def test_bringup_refuses_can_without_a_hardware_file_and_a_bad_one_by_name(tmp_path):
    res = subprocess.run(BRINGUP + ['--hardware', 'can'], capture_output=True, text=True, timeout=120)
    assert res.returncode == exit_codes.USAGE and '--hardware-file' in res.stderr
    tree = reference_tree()
    tree['eds'] = str(load_hardware().eds)
    tree['joints'][1]['direction'] = 2
    bad = tmp_path / 'hw.yaml'
    bad.write_text(yaml.safe_dump(tree))
    res = subprocess.run(BRINGUP + ['--hardware', 'sim-can', '--hardware-file', str(bad)], capture_output=True,
                         text=True, timeout=120)
    assert res.returncode == exit_codes.USAGE and 'joints[1].direction = 2: must be 1 or -1' in res.stderr


if __name__ == '__main__':
    sys.exit(pytest.main([__file__, '-v']))


