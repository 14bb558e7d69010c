"""ROS 2 node ``delta_hardware``: the robot's three CiA 402 drives on a CAN bus, in the plant's place.

The ROS interface of ``delta_plant`` in realtime, so that the controller, the trajectory node, the
recorder, bringup and the viewers change nothing: ``/joint_states`` (the drives' position, velocity
and torque actual values in SI units at the joints), ``/clock``, ``/delta/ground_truth`` (on a
robot, the measurement is the truth: platform pose from the forward kinematics, no disturbance, no
loop-closure error), ``/robot_description``; the commands on ``/effort_controller/commands``;
``/delta/stop``, ``/delta/reset``, ``/delta/stop_button``; ``/diagnostics`` with every drive's
CiA 402 state, statusword, last EMCY, error register, PDOs missed, and the bus's SYNC jitter and
frame counts.

The cycle runs in a thread of its own (:class:`delta_hardware.master.CyclicLoop`) from configure to
cleanup, because the drives' power state machine moves with the cyclic exchange: each period the
RPDOs and the SYNC go out; when the six TPDOs are in, the state is published (from the bus's
receive thread). The lifecycle:

* configure: the hardware file read and checked, the bus opened, every drive booted and configured
  (a drive that does not answer, or whose identity does not match its EDS, fails configure with
  one line naming its node id); the drives stay disabled (SWITCH ON DISABLED).
* activate: the drives switched on (SWITCHED ON: power stage ready, no torque, the brakes hold) and
  the state published; the first valid command enables operation (torque).
* the watchdog (``watchdog_periods`` without a valid command): target torque zero; after
  ``brake_periods``: quick stop (QUICK STOP ACTIVE, the drive brakes) until the next valid command
  (back to OPERATION ENABLED, transition 16), as the plant's brakes.
* the safe stop (``/delta/stop``, the stop button, a drive's EMCY, FAULT, lost heartbeat or lost
  PDOs, a state beyond the hardware file's position or velocity limits): every drive quick-stopped
  at the next SYNC, latched until ``/delta/reset`` and a fresh valid command; a reset also resets a
  drive's fault (controlword bit 7) and is refused while a drive is off the bus.
* deactivate: quick stop, then disable voltage; cleanup: NMT pre-operational, the bus closed.

A command with NaN/inf or the wrong length is dropped and counted, as the plant does; torques are
saturated at each joint's torque limit before they become drive units: nothing else reaches a drive.
"""
from __future__ import annotations

import delta_node_common  # noqa: F401 - first: an incomplete install then ends in one clear line

import math
import sys
import threading
import time

import numpy as np
import rclpy  # noqa: F401 - ROS node module
from builtin_interfaces.msg import Time
from rosgraph_msgs.msg import Clock
from sensor_msgs.msg import JointState
from std_msgs.msg import Bool, Float64MultiArray, String
from std_srvs.srv import Trigger

from delta_description import load_robot
from delta_description.chunks import TRUTH_LAYOUT, ChunkBuilder, encode
from delta_description.kinematics import fkine, jacob
from delta_description.names import (CLOCK, CONTROLLER_STATE, EFFORT_COMMANDS, GROUND_TRUTH, HARDWARE_NODE,
                                     JOINT_STATES, RESET_SERVICE, ROBOT_DESCRIPTION, SAFE_STOP_KEY, SAFE_STOP_LATCHED,
                                     SAFE_STOP_RELEASED, STOP_BUTTON, STOP_SERVICE)
from delta_description.urdf import urdf
from delta_msgs.msg import ControllerState, PlantGroundTruthChunk
from delta_node_common.loop_params import (BRAKE_PERIODS, MISS_WARN, RT_PRIORITY, STATS_FILE, WATCHDOG_PERIODS,
                                           watchdog_output)
from delta_node_common.main import run_node
from delta_node_common.managed import ERROR, OK, WARN, Diagnostics, ManagedNode, StackPublisher, worst
from delta_node_common.parameters import Param, declare
from delta_node_common.qos import header_stamp_ns, stack_qos
from delta_node_common.throttle import ThrottledLogger
from delta_sim.latency import AnswerMatcher, LatencyStats

from . import cia402
from .hardware_file import load_hardware
from .master import Cia402Master, CyclicLoop

DEFAULT_PERIOD = 0.002          # s: the mapping's ten frames take ~0.9 ms of a 1 Mbit/s bus (docs/hardware.md)
CLOCK_EVERY = 5                 # /clock every this many periods
STANDSTILL_RAD_S = 0.01         # deactivate disables the drives once every joint is slower than this

PARAMETERS = (
    Param('period', DEFAULT_PERIOD, 'control period: the SYNC period of the bus', 's', low=1e-4, high=1.0),
    Param('hardware_file', '', "the drives and the bus (YAML; empty: the reference robot's, "
          'delta_hardware/config/reference_hardware.yaml)'),
    Param('can_interface', '', "python-can interface (empty: the hardware file's)"),
    Param('can_channel', '', "python-can channel (empty: the hardware file's)"),
    Param('robot_file', '', 'robot YAML (empty: the reference robot)'),
    Param('truth_chunk', 20, 'ground-truth samples per message', low=1, high=10_000),
    Param('transition_timeout', 1.0, "how long activate and deactivate wait for the drives' power state", 's',
          low=0.01, high=60.0),
    STATS_FILE, RT_PRIORITY, WATCHDOG_PERIODS, BRAKE_PERIODS, MISS_WARN,
)


class HardwareNode(ManagedNode):
    def __init__(self):
        super().__init__(HARDWARE_NODE)
        self._say = ThrottledLogger(self.log)
        self.values = declare(self, PARAMETERS)
        self.period = float(self.values['period'])
        self.rt_priority = self.values['rt_priority']
        self.stop_latched = False
        self.stop_reason = ''
        self.stops = 0
        self.stop_reaction_periods: int | None = None   # SYNCs from the latch to every drive out of operation
        self._stop_cycle = 0
        self.master: Cia402Master | None = None
        self.loop: CyclicLoop | None = None
        # one lock for what the cycle thread, the bus's receive thread and the executor share: the
        # command and its watchdog, the safe stop, the stamps and the latency statistics
        self._lock = threading.RLock()
        self._state_changed = threading.Condition()
        self.create_service(Trigger, STOP_SERVICE, self._on_stop)
        self.create_service(Trigger, RESET_SERVICE, self._on_reset)
        self.create_subscription(Bool, STOP_BUTTON, self._on_stop_button, 10)
        Diagnostics(self, 'hardware', self._diagnostics)

    # -- lifecycle ---------------------------------------------------------------------------
    def configure(self) -> None:
        import can
        np.percentile([0.0], [50, 99])          # numpy.ma's import, here and not in the loop
        values = self.values
        self.robot = load_robot(values['robot_file'] or None)
        self.hardware = hw = load_hardware(values['hardware_file'] or None, self.robot.joint_names)
        interface = values['can_interface'] or hw.interface
        channel = values['can_channel'] or hw.channel
        self.bus = can.Bus(interface=interface, channel=channel, bitrate=hw.bitrate)
        self.period_ns = int(round(self.period * 1e9))
        self.command = (0.0, 0.0, 0.0)
        self.command_stamp = None
        self.ticks_since_command = 0
        self.received = self.dropped = self.watchdog_trips = 0
        self.longest_command_gap = self.brake_episodes = 0
        self._gap_is_stop = False
        self._fresh_needed = False
        self.output = 'brakes'
        self.steps = 0                      # the published state's stamp, in periods
        self._last_sent_ns = -1
        self.running = False                # the first valid command of this activation came
        self.stats = LatencyStats()
        self._answers = AnswerMatcher(self.stats)
        self._recent_latencies: list[float] = []
        self._misses_before = 0
        self._ticks = 0
        self._js = JointState()
        self._js.name = list(self.robot.joint_names)
        self._truth = ChunkBuilder(TRUTH_LAYOUT, values['truth_chunk'], self.period_ns)
        self._truth_last_ns = -1
        self._targets = [cia402.SWITCH_ON_DISABLED] * 3
        description = self.create_publisher(String, ROBOT_DESCRIPTION, stack_qos(ROBOT_DESCRIPTION),
                                            publisher_class=StackPublisher)
        description.on_activate(None)
        description.publish(String(data=urdf(self.robot)))
        self._owned.append(description)
        self.pub_state = self.publisher(JointState, JOINT_STATES, stack_qos())
        self.pub_clock = self.publisher(Clock, CLOCK, stack_qos())
        self.pub_truth = self.publisher(PlantGroundTruthChunk, GROUND_TRUTH, stack_qos(topic=GROUND_TRUTH))
        self.subscription(Float64MultiArray, EFFORT_COMMANDS, self._on_command, stack_qos())
        self.subscription(ControllerState, CONTROLLER_STATE, self._on_answer_seen, stack_qos(), raw=True)
        try:
            self.master = Cia402Master(hw, self.bus, self.period, on_feedback=self._on_feedback)
            self.master.boot()
        except Exception:
            self._close_bus()
            raise
        self.loop = CyclicLoop(self.period, self._tick, on_error=self._on_cycle_error)
        self.loop.start()
        self.get_logger().info(f'drives {", ".join(str(j.node_id) for j in hw.joints)} configured on {interface} '
                               f'{channel}: cyclic synchronous torque, period {self.period} s, bus load '
                               f'{100 * self.bus_load():.0f} % at {hw.bitrate} bit/s')

    def activate(self) -> None:
        with self._lock:
            self.command_stamp = None
            self.running = False
            if self._last_sent_ns >= 0:
                self.steps += 1             # a new stamp: the controller answers each stamp once
        self._wait_for(cia402.SWITCHED_ON, 'switch on', fail_on_fault=True)

    def on_deactivate(self, state):
        # the quick stop is the target before the node stops being active (no cycle in between
        # sends the inactive state's target to a drive in operation)
        if self.master is not None:
            self._targets = [cia402.QUICK_STOP if link.state in (cia402.OPERATION_ENABLED, cia402.QUICK_STOP)
                             else link.state for link in self.master.links]
        return super().on_deactivate(state)

    def deactivate(self) -> None:
        """Quick stop, standstill, then disable voltage (a drive in FAULT stays there); the ground
        truth so far goes out."""
        self.running = False
        if self.master is None:
            return
        links = self.master.links
        if any(link.state == cia402.OPERATION_ENABLED for link in links):
            self._wait_for(cia402.QUICK_STOP, 'quick stop', only_from=(cia402.OPERATION_ENABLED,))
        self._wait_until(lambda: all(abs(v) < STANDSTILL_RAD_S for v in self.master.joint_state()[1]),
                         'standstill before disabling')
        self._wait_for(cia402.SWITCH_ON_DISABLED, 'disable', accept=(cia402.FAULT,))
        if self._truth.n:
            self._publish_truth()

    def cleanup(self) -> None:
        if self.loop is not None:
            self.loop.stop()
        if self.master is not None:
            self._bus_record = self._bus_counts()       # the statistics file is written after cleanup
        self.loop = None
        self._close_bus()

    def _close_bus(self) -> None:
        if self.master is not None:
            self.master.close()
            self.master = None
        elif getattr(self, 'bus', None) is not None:
            self.bus.shutdown()
        self.bus = None

    def _wait_for(self, state: str, what: str, only_from=(), accept=(), fail_on_fault: bool = False) -> None:
        """Steer every drive to ``state`` (those in ``only_from``, if given; those in ``accept`` stay)
        and wait on their statuswords, up to transition_timeout."""
        links = self.master.links
        self._targets = [link.state if (only_from and link.state not in only_from) or link.state in accept
                         else state for link in links]

        def reached():
            if fail_on_fault and self.master.faults():
                raise RuntimeError(f'{what}: {self.master.faults()[0]}')
            return all(link.state == target or link.state in accept for link, target in zip(links, self._targets))
        self._wait_until(reached, f'{what}: not {state}', lambda: ', '.join(
            f'{link.name} in {link.state}' for link, t in zip(links, self._targets) if link.state != t))

    def _wait_until(self, done, what: str, detail=lambda: '') -> None:
        timeout = self.get_parameter('transition_timeout').value
        deadline = time.monotonic() + timeout
        with self._state_changed:
            while not done():
                left = deadline - time.monotonic()
                if left <= 0:
                    raise RuntimeError(f'{what} within {timeout} s' + (f': {detail()}' if detail() else ''))
                self._state_changed.wait(left)      # notified at each cycle's feedback

    # -- the safe stop -----------------------------------------------------------------------
    def _latch_stop(self, why: str) -> str:
        with self._lock:
            if not self.stop_latched:
                self.stop_latched, self.stop_reason = True, why
                self.stops += 1
                self._stop_cycle = self.master.cycles if self.master is not None else 0
                self.stop_reaction_periods = None
                self.log.warn(f'safe stop latched ({why}): every drive quick-stopped, commands ignored until '
                              f'{RESET_SERVICE}')
            return f'safe stop latched ({self.stop_reason}): drives quick-stopped until {RESET_SERVICE}'

    def _on_stop(self, _request, response):
        response.success, response.message = True, self._latch_stop(f'{STOP_SERVICE} called')
        return response

    def _on_stop_button(self, msg: Bool) -> None:
        if msg.data:
            self._latch_stop(f'{STOP_BUTTON} pressed')

    def _on_reset(self, _request, response):
        master = self.master
        with self._lock:
            if master is not None:
                gone = [link.name for link in master.links if master.monitoring and
                        master.cycles - link.last_heartbeat_cycle > master.liveness_cycles]
                if gone:
                    response.success = False
                    response.message = f'not released: {", ".join(gone)} silent (heartbeat lost)'
                    return response
            # a fresh command is needed first: set before the latch is released (the cycle reads both)
            self._fresh_needed = True
            self._gap_is_stop = True
            self.ticks_since_command = max(self.ticks_since_command, self.get_parameter('brake_periods').value,
                                           self.get_parameter('watchdog_periods').value)
            if master is not None:
                master.clear_faults()
            if self.stop_latched:
                self.stop_latched, self.stop_reason = False, ''
                self.log.info('safe stop released: drives stay quick-stopped until a fresh valid command')
                response.message = 'safe stop released: drives stay quick-stopped until a fresh valid command'
            else:
                response.message = 'no safe stop was latched'
        response.success = True
        return response

    # -- commands ----------------------------------------------------------------------------
    def _on_command(self, msg: Float64MultiArray) -> None:
        if not self.active:
            return
        data = msg.data
        with self._lock:
            self._answers.command_taken(time.monotonic())
            if len(data) != 3 or not all(map(math.isfinite, data)):
                self.dropped += 1
                self._say.warn('dropped command', f'dropped command #{self.dropped}: expected 3 finite torques, '
                                                  f'got {len(data)} value(s) {list(data)[:6]}')
                return
            if self.running and self.command_stamp is not None and not self.stop_latched and not self._gap_is_stop:
                gap = self.ticks_since_command
                self.longest_command_gap = max(self.longest_command_gap, gap)
                self.brake_episodes += gap > self.get_parameter('brake_periods').value
            self._gap_is_stop = self.stop_latched
            self.command = (float(data[0]), float(data[1]), float(data[2]))
            self.command_stamp = time.monotonic()
            self.ticks_since_command = 0
            if not self.stop_latched:
                self._fresh_needed = False
            self.received += 1
            if not self.running and not self.stop_latched:
                self.running = True

    # -- the cycle (the loop thread) -----------------------------------------------------------
    def _tick(self) -> None:
        master = self.master
        if master is None:
            return
        links = master.links
        torques = (0.0, 0.0, 0.0)
        with self._lock:
            if not self.active:
                targets = self._targets
            elif self.stop_latched or not self.running:
                targets = [self._braked(link) for link in links]
            else:
                self._answers.tick(time.monotonic())
                self._ticks += 1
                since = self.ticks_since_command
                self.ticks_since_command += 1
                output = 'brakes' if self._fresh_needed else watchdog_output(
                    since, self.get_parameter('watchdog_periods').value, self.get_parameter('brake_periods').value)
                if output != 'command' and not self._fresh_needed:
                    if self.output == 'command':
                        self.watchdog_trips += 1
                    self._say.warn('watchdog', f'no valid command for {since} periods: '
                                               f'{"quick stop" if output == "brakes" else "zero torque"}')
                self.output = output
                if output == 'brakes':
                    targets = [self._braked(link) for link in links]
                else:
                    targets = [cia402.OPERATION_ENABLED] * 3
                    if output == 'command':
                        torques = self.command
        master.cycle(targets, torques)          # a drive's fault makes it quick-stop all three, here
        faults = master.faults()
        if faults and not self.stop_latched:
            self._latch_stop(faults[0])

    def _on_cycle_error(self, exc: BaseException) -> None:
        """The cycle raised (the bus refused a frame, a driver error): the stop latches, the cycle goes
        on trying (its next frames carry the quick stop)."""
        if not self.stop_latched:
            self._latch_stop(f'the bus cycle failed: {type(exc).__name__}: {exc}')
        self._say.warn('cycle error', f'the bus cycle failed: {type(exc).__name__}: {exc}', every_s=5.0)

    def _braked(self, link) -> str:
        """The target of a drive that must hold still while active: quick stop from operation, else
        switched on (a drive in FAULT stays there: the master resets it only when asked)."""
        if link.state in (cia402.OPERATION_ENABLED, cia402.QUICK_STOP):
            return cia402.QUICK_STOP
        return cia402.SWITCHED_ON

    def _on_feedback(self, master: Cia402Master) -> None:
        """All six TPDOs of a cycle are in (the bus's receive thread)."""
        with self._state_changed:
            self._state_changed.notify_all()
        with self._lock:
            if self.stop_latched and self.stop_reaction_periods is None \
                    and not any(link.state == cia402.OPERATION_ENABLED for link in master.links):
                self.stop_reaction_periods = master.cycles - self._stop_cycle
            if not self.active:
                return
            q, qd, tau = master.joint_state()
            for joint, qi, qdi in zip(self.hardware.joints, q, qd):
                lo, hi = joint.position_limits
                if not (lo <= qi <= hi and abs(qdi) <= joint.velocity_limit) and not self.stop_latched:
                    self._latch_stop(f'{joint.name} at {qi:.4f} rad, {qdi:.3f} rad/s: beyond the hardware '
                                     f'file\'s limits [{lo}, {hi}] rad, {joint.velocity_limit} rad/s')
            # time runs once the run has started, and while the stop is latched (the controller answers
            # a new stamp after the reset): one period per state received, as the plant counts the
            # periods it stepped (a cycle whose TPDOs came after the next SYNC is counted in
            # 'PDOs missed' and its state goes out with the next; the ground truth stays contiguous)
            advancing = self.running or self.stop_latched
            if advancing:
                self.steps += 1
            t_ns = self.steps * self.period_ns
            new = t_ns > self._last_sent_ns
            if new:
                self._last_sent_ns = t_ns
                self._answers.state_sent(t_ns, time.monotonic())
        sec, nanosec = divmod(t_ns, 1_000_000_000)
        js = self._js
        js.header.stamp.sec, js.header.stamp.nanosec = sec, nanosec
        js.position, js.velocity, js.effort = q, qd, tau
        self.pub_state.publish(js)
        if new and self.steps % CLOCK_EVERY == 0:
            self.pub_clock.publish(Clock(clock=Time(sec=sec, nanosec=nanosec)))
        if not advancing:
            self._held = (t_ns, q, qd, tau)     # the state the run will start from (the robot is braked)
            return
        if self._held is not None:
            self._add_truth(*self._held)
            self._held = None
        self._add_truth(t_ns, q, qd, tau)

    _held = None

    def _add_truth(self, t_ns: int, q, qd, tau) -> None:
        if t_ns <= self._truth_last_ns:
            return
        self._truth_last_ns = t_ns
        try:
            p = fkine(self.robot, q)
            pd = jacob(self.robot, q, p) @ np.asarray(qd)
        except Exception:  # noqa: BLE001 - a pose the kinematics cannot close: published as NaN
            p = pd = np.full(3, math.nan)
        self._truth.add(t_ns, q, qd, p, pd, (0.0, 0.0, 0.0), tau, 0.0)
        if self._truth.full:
            self._publish_truth()


    def _publish_truth(self) -> None:
        start_ns, fields = self._truth.take()
        msg = PlantGroundTruthChunk()
        msg.header.frame_id = self.robot.base_frame
        msg.payload_mass = 0.0
        self.pub_truth.publish(encode(msg, start_ns, self.period_ns, fields, TRUTH_LAYOUT))

    def _on_answer_seen(self, data: bytes) -> None:
        with self._lock:
            latency = self._answers.answer_seen(header_stamp_ns(data), time.monotonic())
        if latency is not None:
            self._recent_latencies.append(latency)

    # -- diagnostics ---------------------------------------------------------------------------
    def bus_load(self) -> float:
        """The cyclic frames' share of the bus at its bitrate (classic CAN frames, worst-case stuffing)."""
        bits = frame_bits(0) + 3 * frame_bits(4) + 6 * frame_bits(6)
        return bits / (self.hardware.bitrate * self.period)

    def _diagnostics(self):
        values = {SAFE_STOP_KEY: SAFE_STOP_LATCHED if self.stop_latched else SAFE_STOP_RELEASED}
        master = self.master
        if master is None:
            return (ERROR if self.stop_latched else OK), ('not configured' if not self.stop_latched
                                                          else f'safe stop latched ({self.stop_reason})'), values
        rms, worst_late = self.loop.jitter() if self.loop else (math.nan, math.nan)
        with self._lock:
            misses = self.stats.deadline_misses + self._answers.overdue()
        missed = max(misses - self._misses_before, 0) / max(self._ticks, 1)
        self._misses_before, self._ticks = misses, 0
        recent, self._recent_latencies = self._recent_latencies, []
        p50, p99 = np.percentile(recent, [50, 99]) if recent else (math.nan, math.nan)
        if self.stop_reaction_periods is not None:
            values['stop reaction (periods)'] = self.stop_reaction_periods
        values.update({'output': self.output, 'time (s)': self.steps * self.period, 'commands': self.received,
                       'dropped commands': self.dropped, 'watchdog trips': self.watchdog_trips,
                       'deadline misses': self.stats.deadline_misses, 'missed fraction': missed,
                       'latency p50 (s)': float(p50), 'latency p99 (s)': float(p99),
                       'SYNC jitter rms (s)': rms, 'SYNC jitter max (s)': worst_late,
                       'cycles skipped': self.loop.skipped if self.loop else 0,
                       'frames sent': master.network.frames_sent, 'frames received': master.network.frames_received,
                       'bus load': self.bus_load(),
                       'SYNC to feedback p99 (s)': master.feedback_latency.percentile(99)})
        for link in master.links:
            key = f'node {link.joint.node_id}'
            values.update({f'{key} state': link.state, f'{key} statusword': f'0x{link.statusword:04X}',
                           f'{key} last EMCY': link.last_emcy or 'none',
                           f'{key} error register': f'0x{link.error_register:02X}',
                           f'{key} PDOs missed': link.pdos_missed})
        faults = master.faults()
        return worst((ERROR, faults[0]) if faults else (OK, ''),
                     (ERROR, f'safe stop latched ({self.stop_reason})') if self.stop_latched else (OK, ''),
                     (WARN, f'{100 * missed:.1f} % of periods missed')
                     if missed > self.get_parameter('diagnostics.miss_warn').value else (OK, '')) + (values,)

    def realtime_stats(self) -> dict:
        master = self.master
        with self._lock:
            out = {**self.stats.summary(), 'unanswered_at_end': self._answers.unanswered()}
        out.update({'commands': self.received,
               'dropped_commands': self.dropped, 'watchdog_trips': self.watchdog_trips,
               'brake_episodes': self.brake_episodes, 'longest_command_gap_periods': self.longest_command_gap,
               'stops': self.stops, 'stop_reason': self.stop_reason, 'stop_reaction_periods': self.stop_reaction_periods})
        out.update(self._bus_counts() if master is not None else self._bus_record)
        return out

    _bus_record: dict = {}

    def _bus_counts(self) -> dict:
        master, out = self.master, {}
        out.update({'faults': master.faults(), 'frames_sent': master.network.frames_sent,
                    'frames_received': master.network.frames_received,
                    'pdos_missed': {link.joint.node_id: link.pdos_missed for link in master.links},
                    'cycles': master.cycles, 'feedbacks': master.feedbacks,
                    'feedback_latency_p50_s': master.feedback_latency.percentile(50),
                    'feedback_latency_p99_s': master.feedback_latency.percentile(99),
                    'feedback_latency_max_s': master.feedback_latency.max})
        if self.loop is not None:
            out['sync_jitter_rms_s'], out['sync_jitter_max_s'] = self.loop.jitter()
            out['cycles_skipped'] = self.loop.skipped
        return out

    def close(self) -> None:
        path = self.get_parameter('stats_file').value
        if path and hasattr(self, 'stats'):
            import json
            with open(path, 'w') as fh:
                json.dump(self.realtime_stats(), fh, indent=2)
        self.cleanup()


def frame_bits(dlc: int) -> int:
    """Bits of a classic CAN frame with an 11-bit id and ``dlc`` data bytes, with worst-case bit
    stuffing (CAN 2.0A: 47 + 8 dlc bits, of which 34 + 8 dlc are stuffed, one bit per four)."""
    return 47 + 8 * dlc + (34 + 8 * dlc - 1) // 4


def main(args=None) -> int:
    return run_node(HardwareNode, HARDWARE_NODE, args, on_close=lambda n: n.close())


if __name__ == '__main__':
    sys.exit(main())
