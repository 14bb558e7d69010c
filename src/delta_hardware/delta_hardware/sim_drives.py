"""Three simulated CiA 402 servo drives on a CAN bus, their motors the joints of delta_sim's plant.

``python -m delta_hardware.sim_drives --channel PATH`` (a process of its own: a drive is another
device). Each drive is a CANopen slave built by canopen (:class:`canopen.LocalNode` from the drives'
EDS: NMT, SDO server, PDOs, heartbeat producer, EMCY producer) with the CiA 402 power state machine of
:mod:`delta_hardware.cia402`, in cyclic synchronous torque. On each SYNC, as a drive with synchronous
PDOs does: the RPDOs received since the last SYNC take effect (controlword, target torque), the plant
advances one period with the three torques (or is held by its brakes when any drive's power stage is
off), and each drive sends its TPDOs: statusword and position actual (TPDO1), velocity actual and
torque actual (TPDO2), position and velocity quantized by the encoder, torque by the per-mille unit.

Faults to inject (``--fault NODE:KIND@T``, T in s of drive time: SYNCs since
the three drives first applied torque, times the period):
``heartbeat`` (the drive stops its heartbeat), ``overcurrent`` and ``following`` (an EMCY, 0x2310 or
0x8611, and the fault reaction), ``drop`` (the drive sends no TPDO for ``--drop-cycles`` cycles),
``leave`` (the drive leaves the bus: nothing more from it). No ROS import.
"""
from __future__ import annotations

import argparse
import dataclasses
import signal
import sys
import threading
import time

import canopen
import numpy as np

from delta_description import load_robot
from delta_description.kinematics import ikine
from delta_description.names import ENGINES, SCENARIOS
from delta_description.trajectories import TRAJECTORY_CHOICES, resolve_name, sample

from . import cia402
from .bus import INTERFACE
from .master import MASTER_NODE_ID
from .hardware_file import HardwareFile, JointDrive, load_hardware

READY = 'sim drives: ready'         # the start line on stderr once the boot-up messages are out
COUNTS = 'sim drives: done: '        # the last line: SYNCs, TPDOs, the bus's frames at this end
EMCY_CODES = {'overcurrent': 0x2310, 'following': 0x8611,      # CiA 301/402: continuous over-current, following error,
              'master lost': 0x8130}                          # life guard or heartbeat error
ERROR_REGISTER = {'overcurrent': 0x03, 'following': 0x21, 'master lost': 0x11}   # + current, profile, communication
CONSUMER_CHECK_S = 0.005            # how often the heartbeat consumer looks at the master's heartbeat
FAULT_KINDS = ('heartbeat', 'overcurrent', 'following', 'drop', 'leave')


@dataclasses.dataclass(frozen=True)
class FaultSpec:
    node_id: int
    kind: str
    at: float           # s of drive time

    @classmethod
    def parse(cls, text: str) -> 'FaultSpec':
        try:
            who, rest = text.split(':', 1)
            kind, at = rest.split('@', 1)
            spec = cls(int(who), kind, float(at))
        except ValueError:
            raise ValueError(f'--fault {text!r}: expected NODE:KIND@T, e.g. 2:overcurrent@1.5') from None
        if kind not in FAULT_KINDS:
            raise ValueError(f'--fault {text!r}: unknown kind {kind!r} (one of {", ".join(FAULT_KINDS)})')
        return spec


class SimDrive:
    """One drive: its CANopen node, its power state machine, and what it reports."""

    def __init__(self, joint: JointDrive, eds: str, network: canopen.Network, period: float):
        self.joint = joint
        self.node = canopen.LocalNode(joint.node_id, canopen.import_od(eds, joint.node_id))
        network.add_node(self.node)
        self.machine = cia402.DriveStateMachine()
        self.period = period
        self.mode = 0
        self.max_torque_units = 1000
        self.target_units = 0
        self.error_code = 0
        self.error_register = 0
        self.position = self.velocity = self.torque = 0     # the last reported values, drive units
        self.pdos_ready = False
        self.silent_cycles = 0          # 'drop': TPDOs left to drop
        self.on_bus = True
        self.tpdo_sent = 0
        self.master_heartbeat: float | None = None      # when the consumed heartbeat (0x1016) last came
        self.node.add_write_callback(self._on_write)
        self.node.add_read_callback(self._on_read)
        network.subscribe(0, self._on_nmt)      # after the node's own NMT handler: the new state

    # SDO access to the objects the drive keeps live
    def _on_read(self, index, subindex, od):
        return {0x6041: self.machine.statusword, 0x6061: self.mode, 0x6064: self.position, 0x606C: self.velocity,
                0x6077: self.torque, 0x1001: self.error_register, 0x603F: self.error_code}.get(index)

    def _on_write(self, index, subindex, od, data):
        value = od.decode_raw(data)
        if index == 0x6040:
            self.machine.controlword(value)
        elif index == 0x6060:
            # the display follows a supported mode only (0x6502: torque and cyclic synchronous torque)
            if value in (0, 4, cia402.CYCLIC_SYNCHRONOUS_TORQUE):
                self.mode = value
        elif index == 0x6072:
            self.max_torque_units = value
        elif index == 0x1006 and value and abs(value * 1e-6 - self.period) > 1e-9:
            # the master's cycle must be the plant's step
            raise canopen.SdoAbortedError(0x06090030)

    def check_master(self, now: float) -> None:
        """The heartbeat consumer (0x1016): a drive in operation or quick stop whose master is silent
        for the consumer time faults (EMCY 0x8130): its power stage off, the brakes on."""
        entry = self.node.sdo[0x1016][1].raw
        timeout_s, producer = (entry & 0xFFFF) / 1000.0, (entry >> 16) & 0x7F
        if not timeout_s or self.master_heartbeat is None or not self.on_bus:
            return
        if now - self.master_heartbeat > timeout_s and self.machine.state in (cia402.OPERATION_ENABLED,
                                                                              cia402.QUICK_STOP):
            print(f'sim drives: node {self.joint.node_id}: no heartbeat from node {producer} for '
                  f'{1e3 * (now - self.master_heartbeat):.0f} ms: fault', file=sys.stderr, flush=True)
            self.inject('master lost', 0)
            self.machine.step_automatic()

    def boot(self) -> None:
        self.node.nmt.send_command(0x81)        # reset: the boot-up message
        self.node.nmt.send_command(0x80)        # pre-operational: SDO, heartbeat (0x1017)

    def _on_nmt(self, can_id, data, timestamp) -> None:
        if self.node.nmt.state != 'OPERATIONAL':
            self.pdos_ready = False
        elif not self.pdos_ready and self.on_bus:
            # the mapping the master wrote by SDO, read from this node's own store
            self.node.rpdo.read()
            self.node.tpdo.read()
            rpdo, tpdo1, tpdo2 = self.node.rpdo[1], self.node.tpdo[1], self.node.tpdo[2]
            self._rpdo = rpdo
            self._cw, self._target = rpdo[0x6040], rpdo[0x6071]
            self._tpdos = tpdo1, tpdo2
            self._sw, self._pos = tpdo1[0x6041], tpdo1[0x6064]
            self._vel, self._tq = tpdo2[0x606C], tpdo2[0x6077]
            self.pdos_ready = True

    def latch(self) -> None:
        """The RPDO received before this SYNC takes effect."""
        if not self.on_bus:
            return
        self.machine.step_automatic()
        if self.pdos_ready and self._rpdo.is_received:
            self.machine.controlword(self._cw.raw)
            self.target_units = self._target.raw

    @property
    def applying(self) -> bool:
        return self.on_bus and self.machine.torque_enabled and self.mode == cia402.CYCLIC_SYNCHRONOUS_TORQUE

    def torque_command(self) -> float:
        """The joint torque (N m) the power stage applies now: the target, within 0x6072."""
        units = max(-self.max_torque_units, min(self.max_torque_units, self.target_units))
        return self.joint.torque(units) if self.applying else 0.0

    def report(self, q: float, qd: float, applied: float) -> None:
        j = self.joint
        self.position, self.velocity = j.increments(q), j.velocity_increments(qd)
        self.torque = int(round(j.direction * applied / j.nm_per_unit))
        if not (self.on_bus and self.pdos_ready):
            return
        if self.silent_cycles:
            self.silent_cycles -= 1
            return
        tpdo1, tpdo2 = self._tpdos
        self._sw.raw = self.machine.statusword
        self._pos.raw = self.position
        self._vel.raw = self.velocity
        self._tq.raw = self.torque
        tpdo1.transmit()
        tpdo2.transmit()
        self.tpdo_sent += 2

    def inject(self, kind: str, drop_cycles: int) -> None:
        if kind == 'heartbeat':
            self.node.nmt.stop_heartbeat()
        elif kind in EMCY_CODES:
            self.error_code, self.error_register = EMCY_CODES[kind], ERROR_REGISTER[kind]
            self.machine.fault()
            self.node.emcy.send(self.error_code, self.error_register)
        elif kind == 'drop':
            self.silent_cycles = drop_cycles
        elif kind == 'leave':
            self.node.nmt.stop_heartbeat()
            self.node.remove_network()
            self.on_bus = False


class SimDrives:
    """The three drives and the plant they move, stepped once per SYNC."""

    def __init__(self, hardware: HardwareFile, network: canopen.Network, plant, period: float,
                 faults=(), drop_cycles: int = 5):
        self.network = network
        self.plant = plant
        self.period = period
        self.drives = [SimDrive(j, str(hardware.eds), network, period) for j in hardware.joints]
        self.faults = sorted(faults, key=lambda f: f.at)
        self.drop_cycles = drop_cycles
        self.syncs = 0
        self.running = False
        self.run_syncs = 0      # the faults' clock
        self.failed: str | None = None
        network.subscribe(0x80, self.on_sync)
        network.subscribe(0x700 + MASTER_NODE_ID, self._on_master_heartbeat)

    def _on_master_heartbeat(self, can_id, data, timestamp) -> None:
        now = time.monotonic()
        for drive in self.drives:
            drive.master_heartbeat = now

    def check_master(self) -> None:
        now = time.monotonic()
        for drive in self.drives:
            drive.check_master(now)

    def boot(self) -> None:
        for drive in self.drives:
            drive.boot()

    def on_sync(self, can_id, data, timestamp) -> None:
        if self.failed:
            return
        drives = self.drives
        for drive in drives:
            drive.latch()
        # drive time starts when all three first apply torque, then runs with the cyclic exchange:
        # a fault at T lands T s into the run however long the start took
        if any(d.pdos_ready for d in drives):
            self.syncs += 1
            self.running = self.running or all(d.applying for d in drives)
            self.run_syncs += self.running
        t = self.run_syncs * self.period
        while self.faults and self.faults[0].at <= t:
            fault = self.faults.pop(0)
            for drive in drives:
                if drive.joint.node_id == fault.node_id:
                    print(f'sim drives: node {fault.node_id}: injecting {fault.kind} at t = {t:.3f} s',
                          file=sys.stderr, flush=True)
                    drive.inject(fault.kind, self.drop_cycles)
        try:
            if all(d.applying for d in drives):
                t0, t1, t2 = (d.torque_command() for d in drives)
                self.plant.advance(t0, t1, t2)
            else:
                self.plant.hold()       # a power stage off: the motors' brakes hold the robot
        except Exception as exc:  # noqa: BLE001 - a diverged plant: every drive faults, said once
            self.failed = str(exc)
            print(f'sim drives: the plant failed ({exc}): every drive faults', file=sys.stderr, flush=True)
            for drive in drives:
                drive.inject('following', 0)
            return
        q, qd, applied = self.plant.q, self.plant.qd, self.plant.applied
        for i, drive in enumerate(drives):
            drive.report(float(q[i]), float(qd[i]), float(applied[i]))


def build_plant(robot, engine: str, scenario_name: str, period: float, start_trajectory: str, start_position):
    from delta_sim.engines import make_plant
    from delta_sim.scenarios import scenario
    plant_cfg, _sensor = scenario(scenario_name, period)       # the drives' encoders are the sensors
    plant = make_plant(robot, dataclasses.replace(plant_cfg, engine=engine))
    if start_position is not None:
        plant.reset(ikine(robot, np.asarray(start_position)))
    else:
        plant.reset(sample(robot, resolve_name(start_trajectory), [0.0]).q[0])
    return plant


def parse_args(argv=None):
    ap = argparse.ArgumentParser(description='Three simulated CiA 402 servo drives on a CAN bus, moving '
                                             "delta_sim's plant.")
    ap.add_argument('--channel', required=True, help='the bus: the delta_hub socket (or a python-can channel)')
    ap.add_argument('--interface', default=INTERFACE, help='python-can interface of the bus')
    ap.add_argument('--hardware-file', default='', help='the drives (default: the reference robot\'s)')
    ap.add_argument('--period', type=float, default=1e-3, help='the plant\'s step, s: the master\'s SYNC period')
    ap.add_argument('--engine', default='pybullet', choices=ENGINES)
    ap.add_argument('--scenario', default='nominal', choices=SCENARIOS)
    ap.add_argument('--start-trajectory', default='spiral1', choices=TRAJECTORY_CHOICES)
    ap.add_argument('--start-position', default=None, help="'x,y,z' of the platform at rest, m")
    ap.add_argument('--fault', action='append', default=[], help='NODE:KIND@T, KIND one of ' + ', '.join(FAULT_KINDS))
    ap.add_argument('--drop-cycles', type=int, default=5, help="'drop': how many cycles' TPDOs a drive drops")
    ap.add_argument('--rt-priority', type=int, default=0, help='SCHED_FIFO priority of the process (0: off)')
    return ap.parse_args(argv)


def main(argv=None) -> int:
    import can
    args = parse_args(argv)
    try:
        faults = [FaultSpec.parse(f) for f in args.fault]
        robot = load_robot()
        hardware = load_hardware(args.hardware_file or None, robot.joint_names)
        start = None if args.start_position is None else [float(v) for v in args.start_position.split(',')]
        plant = build_plant(robot, args.engine, args.scenario, args.period, args.start_trajectory, start)
        bus = can.Bus(interface=args.interface, channel=args.channel)
    except (ValueError, OSError, can.CanError) as exc:
        print(f'sim drives: {exc}', file=sys.stderr)
        return 3
    network = canopen.Network(bus)
    drives = SimDrives(hardware, network, plant, args.period, faults, args.drop_cycles)
    network.connect()
    if args.rt_priority:
        from delta_node_common.realtime import enable_realtime
        print(f'sim drives: {enable_realtime(args.rt_priority)[1]}', file=sys.stderr)
    done = threading.Event()
    signal.signal(signal.SIGTERM, lambda *_: done.set())
    signal.signal(signal.SIGINT, lambda *_: done.set())
    drives.boot()
    print(f'{READY} on {args.channel}: nodes {", ".join(str(j.node_id) for j in hardware.joints)}, '
          f'{args.engine} plant, period {args.period} s', file=sys.stderr, flush=True)
    while not done.wait(CONSUMER_CHECK_S):
        drives.check_master()
        if network.notifier.exception is not None:
            print(f'sim drives: the bus failed: {network.notifier.exception}', file=sys.stderr)
            break
    failed = network.notifier.exception
    for drive in drives.drives:
        drive.node.nmt.stop_heartbeat()
    sent = sum(d.tpdo_sent for d in drives.drives)
    print(f'{COUNTS}{drives.syncs} SYNCs, {sent} TPDOs; frames sent {getattr(bus, "sent", -1)}, received '
          f'{getattr(bus, "received", -1)}', file=sys.stderr, flush=True)
    try:
        network.disconnect()
    except (can.CanError, RuntimeError):
        pass
    plant.close()
    return 1 if failed is not None and not done.is_set() else 0


if __name__ == '__main__':
    sys.exit(main())
