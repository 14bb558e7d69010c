"""The CiA 402 master of the robot's three drives on one CANopen network (no ROS import).

Built on canopen (NMT, SDO, PDO, SYNC, EMCY, heartbeat; :class:`canopen.RemoteNode` per drive from
its EDS) over python-can: the code is the same on the delta_hub test bus and on a real one.

* :meth:`Cia402Master.boot` (the node's configure): each drive's identity (0x1018) read and checked
  against its EDS, then by SDO: mode of operation cyclic synchronous torque (0x6060 = 10), rated
  torque 0x6076, max torque 0x6072 (the joint's torque limit), the communication cycle 0x1006, the
  producer heartbeat 0x1017, and the PDO mapping: RPDO1 controlword 0x6040 + target torque 0x6071;
  TPDO1 statusword 0x6041 + position actual 0x6064; TPDO2 velocity actual 0x606C + torque actual
  0x6077 (a classic CAN frame holds 8 bytes: the four actual values need two), all synchronous
  (transmission type 1). Then NMT start.
* :meth:`Cia402Master.cycle`, once per period: the RPDOs (each drive's controlword one transition
  toward the wanted power state, :func:`delta_hardware.cia402.controlword_toward`, and its target
  torque), then the SYNC. The drives apply the RPDOs at the SYNC and answer with their TPDOs; when
  all six have arrived, ``on_feedback`` gets the joint state in SI units.
* Faults, checked every cycle: a drive's EMCY, its statusword in FAULT, no heartbeat or no TPDO from
  it for ``heartbeat_timeout`` (a drive that left the bus, or stopped its cyclic data). The silence is
  counted in the master's own cycles, not in wall time: when this process is held up, no cycle runs
  and no drive is blamed for the frames it could not take. Each is one line naming the drive
  (``DriveLink.fault``).
"""
from __future__ import annotations

import math
import threading
import time
from typing import Callable

import can
import canopen

from . import cia402
from .hardware_file import HardwareFile, JointDrive

SEND_TIMEOUT_S = 0.1            # a frame the bus does not take within this is an error, not a hang
RESET_WINDOW_CYCLES = 10        # after a fault reset is asked, FAULT is expected for this many cycles
MASTER_NODE_ID = 0x7F           # the heartbeat the drives consume (0x1016) comes from this id
IDENTITY = ((1, 'vendor_number', 'vendor'), (2, 'product_number', 'product code'),
            (3, 'revision_number', 'revision'))


class DriveError(RuntimeError):
    """A drive did not boot or configure; the message names its node id."""


class CountingNetwork(canopen.Network):
    """canopen's network, counting the frames it sends (its documented override point) and receives."""

    def __init__(self, bus):
        super().__init__(bus)
        self.frames_sent = 0
        self.listeners.append(_FrameCounter())

    @property
    def frames_received(self) -> int:
        return self.listeners[-1].frames

    def send_message(self, can_id: int, data: bytes, remote: bool = False) -> None:
        # canopen's own send re-raises the receive thread's failure after every frame: here that is
        # the master's check (a fault), so that the cycle can still send the quick stop
        if not self.bus:
            raise RuntimeError('not connected to a CAN bus')
        msg = can.Message(is_extended_id=can_id > 0x7FF, arbitration_id=can_id, data=data, is_remote_frame=remote)
        with self.send_lock:
            self.bus.send(msg, timeout=SEND_TIMEOUT_S)
        self.frames_sent += 1


class _FrameCounter(can.Listener):
    def __init__(self):
        self.frames = 0

    def on_message_received(self, msg) -> None:
        self.frames += 1


class DriveLink:
    """The master's view of one drive: its last TPDO values, power state and faults."""

    def __init__(self, joint: JointDrive, node: canopen.RemoteNode):
        self.joint = joint
        self.node = node
        self.statusword = 0
        self.state = 'UNKNOWN'
        self.controlword = 0
        self.target_units = 0
        self.position = self.velocity = self.torque = 0     # drive units, from the TPDOs
        self.got = 0                    # TPDOs of this cycle received: bit 0 TPDO1, bit 1 TPDO2
        self.pdos_missed = 0            # cycles whose TPDOs were not all in when the next one began
        self.last_tpdo_cycle = 0        # the master's cycle count at the last TPDO, and heartbeat
        self.last_heartbeat_cycle = 0
        self.last_heartbeat: float | None = None
        self.last_emcy: str = ''
        self.error_register = 0
        self.fault: str | None = None
        self.reset_until = -1           # a fault reset asked: the master's cycle until which FAULT is expected

    @property
    def name(self) -> str:
        return f'drive node {self.joint.node_id} ({self.joint.name})'


class Cia402Master:
    """The three drives of ``hardware`` on ``bus`` (a python-can bus), cycled at ``period``."""

    def __init__(self, hardware: HardwareFile, bus, period: float,
                 on_feedback: Callable[[Cia402Master], None] | None = None):
        self.hardware = hardware
        self.period = period
        self.on_feedback = on_feedback
        self.network = CountingNetwork(bus)
        self.links: list[DriveLink] = []
        for joint in hardware.joints:
            node = canopen.RemoteNode(joint.node_id, canopen.import_od(str(hardware.eds), joint.node_id))
            self.network.add_node(node)
            link = DriveLink(joint, node)
            node.tpdo[1].add_callback(lambda _m, link=link: self._on_tpdo1(link))
            node.tpdo[2].add_callback(lambda _m, link=link: self._on_tpdo2(link))
            node.emcy.add_callback(lambda e, link=link: self._on_emcy(link, e))
            node.nmt.add_heartbeat_callback(lambda _s, link=link: self._on_heartbeat(link))
            self.links.append(link)
        self.cycles = 0
        # silence longer than this many of the master's cycles is a lost drive
        self.liveness_cycles = max(1, math.ceil(hardware.heartbeat_timeout / period))
        self.feedbacks = 0
        self.feedback_latency = Histogram()     # from the SYNC sent to the cycle's last TPDO taken
        self._sync_sent = 0.0
        self.monitoring = False         # heartbeats are watched once the drives are started,
        self.pdos_seen = False          # the TPDOs once a cycle's first full set arrived
        self._lock = threading.Lock()
        # the master's heartbeat goes out from the cycle, so it stops when the cycle does: a drive
        # that consumes it (0x1016) stops when the master is gone
        self._heartbeat_every = max(1, round(hardware.heartbeat_period / period))
        self.network.connect()

    # -- boot ------------------------------------------------------------------------
    def boot(self) -> None:
        """Identity, configuration and NMT start of every drive; DriveError naming the first that fails."""
        deadline = time.monotonic() + self.hardware.boot_timeout
        for link in self.links:
            self._check_identity(link, deadline)
        for link in self.links:
            try:
                self._configure(link)
            except (canopen.SdoAbortedError, canopen.SdoCommunicationError) as exc:
                raise DriveError(f'{link.name}: configuration refused: {exc}') from None
        now = time.monotonic()
        for link in self.links:
            link.last_heartbeat = now
            link.last_heartbeat_cycle = link.last_tpdo_cycle = self.cycles
            link.node.nmt.state = 'OPERATIONAL'
        self.monitoring = True

    def _check_identity(self, link: DriveLink, deadline: float) -> None:
        node, info = link.node, link.node.object_dictionary.device_information
        while True:
            try:
                got = {key: node.sdo[0x1018][sub].raw for sub, key, _ in IDENTITY}
                break
            except canopen.SdoCommunicationError:
                if time.monotonic() > deadline:
                    raise DriveError(f'{link.name} does not answer (no SDO response within '
                                     f'{self.hardware.boot_timeout} s)') from None
            except canopen.SdoAbortedError as exc:
                raise DriveError(f'{link.name}: identity 0x1018 unreadable: {exc}') from None
        for _sub, key, label in IDENTITY:
            want = getattr(info, key)
            if want is not None and got[key] != want:
                raise DriveError(f'{link.name}: {label} 0x{got[key]:08X} does not match its EDS '
                                 f'({self.hardware.eds.name}: 0x{want:08X})')

    def _configure(self, link: DriveLink) -> None:
        node, joint = link.node, link.joint
        node.nmt.state = 'PRE-OPERATIONAL'
        sdo = node.sdo
        sdo[0x6060].raw = cia402.CYCLIC_SYNCHRONOUS_TORQUE
        if sdo[0x6061].raw != cia402.CYCLIC_SYNCHRONOUS_TORQUE:
            raise DriveError(f'{link.name}: cyclic synchronous torque (0x6060 = 10) not taken')
        sdo[0x6076].raw = int(round(joint.rated_torque * 1000))     # mN m
        sdo[0x6072].raw = joint.max_torque_units
        sdo[0x6071].raw = 0
        sdo[0x1006].raw = int(round(self.period * 1e6))             # us
        sdo[0x1017].raw = int(round(self.hardware.heartbeat_period * 1000))
        od = node.object_dictionary
        if 0x605A in od:
            sdo[0x605A].raw = 6         # quick stop: decelerate, then stay in QUICK STOP ACTIVE (transition 16)
        if 0x1016 in od:
            # consume the master's heartbeat: a master silent for heartbeat_timeout is a drive's fault
            sdo[0x1016][1].raw = (MASTER_NODE_ID << 16) | int(round(self.hardware.heartbeat_timeout * 1000))
        if 0x6007 in od:
            sdo[0x6007].raw = 3         # abort connection option: quick stop
        layout = {('rpdo', 1): (0x6040, 0x6071), ('tpdo', 1): (0x6041, 0x6064), ('tpdo', 2): (0x606C, 0x6077)}
        for kind, pdos in (('rpdo', node.rpdo), ('tpdo', node.tpdo)):
            for number, pdo in pdos.map.items():
                entries = layout.get((kind, number))
                pdo.clear()
                pdo.cob_id = pdo.predefined_cob_id
                pdo.enabled = entries is not None
                pdo.trans_type = 1
                for index in entries or ():
                    pdo.add_variable(index)
                pdo.save()
        # the mapped variables, looked up once (by name each cycle costs as much as the encoding)
        link.cw, link.target = node.rpdo[1][0x6040], node.rpdo[1][0x6071]
        link.sw, link.pos = node.tpdo[1][0x6041], node.tpdo[1][0x6064]
        link.vel, link.tq = node.tpdo[2][0x606C], node.tpdo[2][0x6077]

    # -- the cycle -------------------------------------------------------------------------
    def cycle(self, targets, torques_nm=(0.0, 0.0, 0.0)) -> None:
        """One period: faults checked, the RPDOs (each drive's controlword one transition toward its
        target power state; its target torque, zero unless the target is OPERATION ENABLED: a drive
        applies it once enabled), the master's heartbeat when due, then the SYNC. While any drive has a fault every drive is steered to
        QUICK STOP with zero torque, whatever was asked: a fault stops all three in this cycle."""
        self.check()
        if any(link.fault for link in self.links):
            targets, torques_nm = [cia402.QUICK_STOP] * len(self.links), (0.0,) * len(self.links)
        with self._lock:
            for link in self.links:
                link.got = 0
            self.cycles += 1
        for link, target, tau in zip(self.links, targets, torques_nm):
            link.controlword = cia402.controlword_toward(link.state, target, link.controlword,
                                                         reset_fault=self.cycles <= link.reset_until)
            link.target_units = link.joint.torque_units(tau) \
                if target == cia402.OPERATION_ENABLED and math.isfinite(tau) else 0
            link.cw.raw = link.controlword
            link.target.raw = link.target_units
            link.node.rpdo[1].transmit()
        # the heartbeat before the SYNC: a drive that answered this SYNC has had every frame of the cycle
        if self.monitoring and self.cycles % self._heartbeat_every == 0:
            self.network.send_message(0x700 + MASTER_NODE_ID, bytes([0x05]))     # 0x05: operational
        self._sync_sent = time.monotonic()
        self.network.sync.transmit()

    def check(self) -> None:
        """Incomplete TPDOs of the last cycle are counted; silent drives and the bus's failure become
        faults (named per drive)."""
        if not self.monitoring:
            return
        failed = self.network.notifier.exception if self.network.notifier is not None else None
        if failed is not None:
            for link in self.links:
                link.fault = link.fault or f'{link.name}: the bus failed ({failed})'
            return
        limit = self.liveness_cycles
        for link in self.links:
            if self.pdos_seen and link.got != 3:
                link.pdos_missed += 1
            if link.fault is not None:
                continue
            if self.cycles - link.last_heartbeat_cycle > limit:
                link.fault = (f'{link.name}: heartbeat lost (none for {self.cycles - link.last_heartbeat_cycle} '
                              f'cycles, {1e3 * self.hardware.heartbeat_timeout:.0f} ms allowed)')
            elif self.pdos_seen and self.cycles - link.last_tpdo_cycle > limit:
                link.fault = f'{link.name}: no PDOs for {self.cycles - link.last_tpdo_cycle} cycles (off the bus?)'
            elif link.state == cia402.FAULT and self.cycles > link.reset_until:
                link.fault = f'{link.name}: in FAULT (statusword 0x{link.statusword:04X})'

    def _on_heartbeat(self, link: DriveLink) -> None:
        link.last_heartbeat = time.monotonic()
        link.last_heartbeat_cycle = self.cycles

    def _on_tpdo1(self, link: DriveLink) -> None:
        link.statusword = link.sw.raw
        link.state = cia402.state_of(link.statusword)
        link.position = link.pos.raw
        self._received(link, 1)

    def _on_tpdo2(self, link: DriveLink) -> None:
        link.velocity = link.vel.raw
        link.torque = link.tq.raw
        self._received(link, 2)

    def _received(self, link: DriveLink, bit: int) -> None:
        # a TPDO later than the next SYNC counts toward that cycle (a TPDO carries no cycle number);
        # the cycle it missed was counted in pdos_missed
        with self._lock:
            link.last_tpdo_cycle = self.cycles
            before = link.got
            link.got |= bit
            complete = before != 3 and link.got == 3 and all(other.got == 3 for other in self.links)
        if complete:
            self.feedbacks += 1
            self.feedback_latency.add(time.monotonic() - self._sync_sent)
            self.pdos_seen = True           # from now on a missing TPDO counts
            if self.on_feedback is not None:
                self.on_feedback(self)

    def _on_emcy(self, link: DriveLink, error) -> None:
        if error.code & 0xFF00 == 0:
            return                      # an error reset
        link.last_emcy = f'0x{error.code:04X} {error.get_desc()}'.strip()
        link.error_register = error.register
        if link.fault is None:
            link.fault = f'{link.name}: EMCY {link.last_emcy} (error register 0x{error.register:02X})'

    # -- what it reads --------------------------------------------------------------------
    def joint_state(self) -> tuple[list[float], list[float], list[float]]:
        """q (rad), qd (rad/s), tau (N m) at the joints, from the last TPDOs."""
        links = self.links
        return ([lk.joint.position(lk.position) for lk in links], [lk.joint.velocity(lk.velocity) for lk in links],
                [lk.joint.torque(lk.torque) for lk in links])

    def faults(self) -> list[str]:
        return [link.fault for link in self.links if link.fault]

    def clear_faults(self) -> None:
        """After a reset: the faults are forgotten and a drive in FAULT gets its fault reset in the
        next cycles (bit 7's rising edge); one still in FAULT after RESET_WINDOW_CYCLES, or still
        silent, faults again."""
        for link in self.links:
            link.fault = None
            link.reset_until = self.cycles + RESET_WINDOW_CYCLES
            link.last_tpdo_cycle = max(link.last_tpdo_cycle, self.cycles - self.liveness_cycles // 2)
            link.last_heartbeat_cycle = max(link.last_heartbeat_cycle, self.cycles - self.liveness_cycles // 2)

    def close(self) -> None:
        """NMT pre-operational for every drive (their PDOs stop), then the bus closed; a bus already
        gone is no error here."""
        for link in self.links:
            try:
                link.node.nmt.state = 'PRE-OPERATIONAL'
            except (can.CanError, RuntimeError):
                pass
        try:
            self.network.disconnect()
        except (can.CanError, RuntimeError):
            pass


class Histogram:
    """Durations in 10 us bins up to 50 ms (bounded memory for any run length; a later one counts in the
    last bin); percentiles to the bin."""

    BIN_S, BINS = 1e-5, 5000

    def __init__(self):
        self.counts = [0] * self.BINS
        self.n = 0
        self.max = 0.0

    def add(self, seconds: float) -> None:
        self.counts[min(int(seconds / self.BIN_S), self.BINS - 1)] += 1
        self.n += 1
        if seconds > self.max:
            self.max = seconds

    def percentile(self, q: float) -> float:
        """The upper edge of the bin holding the q-th percentile (s); nan when empty."""
        if not self.n:
            return math.nan
        need, seen = q / 100.0 * self.n, 0
        for i, c in enumerate(self.counts):
            seen += c
            if seen >= need:
                return (i + 1) * self.BIN_S
        return self.BINS * self.BIN_S


class CyclicLoop:
    """Calls ``tick`` every ``period`` s in a thread of its own, at absolute deadlines (a late tick
    does not shift the later ones; ticks more than one period late are skipped and counted). Records
    each tick's lateness for the SYNC jitter. A tick that raises is handed to ``on_error`` and the
    cycle goes on (without ``on_error`` it ends the thread)."""

    def __init__(self, period: float, tick: Callable[[], None], name: str = 'delta_bus_cycle',
                 on_error: Callable[[BaseException], None] | None = None):
        self.period = period
        self.tick = tick
        self.on_error = on_error
        self.errors = 0
        self.skipped = 0
        self.ticks = 0
        self.lateness_max = 0.0
        self._lateness_sum = self._lateness_sq = 0.0
        self._stop = threading.Event()
        self._thread = threading.Thread(target=self._run, name=name, daemon=True)

    def start(self) -> None:
        self._thread.start()

    def _run(self) -> None:
        next_t = time.monotonic()
        while not self._stop.is_set():
            now = time.monotonic()
            if next_t > now:
                time.sleep(next_t - now)
                now = time.monotonic()
            late = now - next_t
            if late > self.period:
                missed = int(late // self.period)
                self.skipped += missed
                next_t += missed * self.period
                late -= missed * self.period
            self.ticks += 1
            self.lateness_max = max(self.lateness_max, late)
            self._lateness_sum += late
            self._lateness_sq += late * late
            try:
                self.tick()
            except Exception as exc:  # noqa: BLE001 - the cycle must go on (its next frames stop the drives)
                self.errors += 1
                if self.on_error is None:
                    raise
                self.on_error(exc)
            next_t += self.period

    def jitter(self) -> tuple[float, float]:
        """(rms, max) lateness of the ticks, s."""
        n = max(self.ticks, 1)
        return math.sqrt(self._lateness_sq / n), self.lateness_max

    def stop(self) -> None:
        self._stop.set()
        if self._thread.is_alive() and threading.current_thread() is not self._thread:
            self._thread.join(timeout=2.0)
