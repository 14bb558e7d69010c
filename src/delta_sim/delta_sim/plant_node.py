"""ROS 2 node ``delta_plant``: the pybullet Delta robot behind standard topics.

Publishes ``/joint_states`` (sensor_msgs/JointState: names from the robot file;
position and velocity as the controller's sensors see them; effort = the
torque actually applied in the step that led to this state), ``/clock``
(rosgraph_msgs/Clock, sim time) and ``/delta/ground_truth``
(delta_msgs/PlantGroundTruthChunk: ``truth_chunk`` consecutive states per
message, and what is pending once the loop has been idle for ``TRUTH_FLUSH_S``).
Subscribes to ``/effort_controller/commands``
(std_msgs/Float64MultiArray, 3 torques in N m: the ros2_control
forward-command convention).

Modes (parameter ``mode``, read-only):

* ``lockstep``: the plant publishes state k, then advances one period when a
  command arrives (the answer to state k) and publishes state k+1.
  Deterministic and as fast as the graph allows. A state that is not answered
  within ``resend_timeout`` s of wall time is published again (the
  controller drops duplicates by stamp).
* ``realtime``: a wall-clock timer at the period applies the newest valid
  command (until the first one arrives the robot is held at its start pose,
  as by brakes, and the start state is repeated); if none arrived during the last ``watchdog_periods``
  periods (counted in plant ticks) the torque is zero and a (throttled) warning says so.

A command with NaN/inf or the wrong length is dropped and counted (throttled
warning); the last valid command (or zero) applies. A diverging simulation
stops the node with an error and exit status 3.

Realtime statistics (``stats_file``): ticks, deadline misses (the previous
state still unanswered at a tick) and the state-to-answer latency: from the
state's publication to this node taking the command that answers it. Commands
carry no stamp, so with ``stats_file`` set the plant also follows
``/delta/controller_state`` (raw), which delta_controller publishes right
after each command and which names the state it answered: the answer to
state k is the last command taken before that ControllerState (the two are
sent in this order, and this node takes commands before the controller's
states of the same turn).
"""
from __future__ import annotations

import delta_node_common  # noqa: F401 - first: an incomplete install then ends in one clear line

import dataclasses
import math
import sys
import time

import numpy as np
import rclpy  # noqa: F401 - ROS node module
from builtin_interfaces.msg import Time
from rclpy.node import Node
from rosgraph_msgs.msg import Clock
from sensor_msgs.msg import JointState
from std_msgs.msg import Float64MultiArray

from delta_node_common.main import run_node
from delta_node_common.parameters import Param, declare
from delta_description import exit_codes, load_robot
from delta_description.chunks import TRUTH_LAYOUT, ChunkBuilder, encode
from delta_description.names import (CLOCK, CONTROLLER_STATE, EFFORT_COMMANDS, ENGINES, GROUND_TRUTH, INTEGRATORS,
                                     JOINT_STATES, PLANT_NODE, SCENARIOS)
from delta_node_common.qos import header_stamp_ns, stack_qos
from delta_node_common.period_trace import COMMAND_TAKEN, STATE_SENT, TICK, PeriodTrace
from delta_node_common.throttle import ThrottledLogger
from delta_description.trajectories import TRAJECTORY_CHOICES, resolve_name, sample
from delta_msgs.msg import ControllerState, PlantGroundTruthChunk

from .latency import AnswerMatcher, LatencyStats
from .plant import PlantDiverged, make_plant
from .scenarios import Sensor, scenario as make_scenario

EXIT_DIVERGED = exit_codes.DIVERGED
LOOP_CHECK_EVERY = 10   # steps between loop-closure checks (each costs ~50 us)
TRUTH_FLUSH_S = 0.02    # lockstep: publish a partial ground-truth chunk once the loop is idle this long (wall, s)


MODES = ('lockstep', 'realtime')

# the plant's parameters, written once (delta_node_common.parameters)
PARAMETERS = (
    Param('mode', 'lockstep', 'lockstep (sim time, one step per command) or realtime (wall clock)', choices=MODES),
    Param('period', 1e-3, 'control period', 's', low=1e-5, high=1.0),
    Param('engine', 'pybullet', 'physics engine of the plant', choices=ENGINES),
    Param('substeps', 1, 'physics steps per control period', low=1, high=1000),
    Param('integrator', 'Euler', "MuJoCo's integrator (pybullet has one: semi-implicit Euler)", choices=INTEGRATORS),
    Param('scenario', 'nominal', "the paper's scenario: disturbance, payload, sensor noise", choices=SCENARIOS),
    Param('seed', 0, 'seed of the sensor noise', low=0),
    Param('start_trajectory', 'spiral1', "the robot starts at rest at this trajectory's first pose",
          choices=TRAJECTORY_CHOICES),
    Param('robot_file', '', 'robot YAML (empty: the reference robot)'),
    Param('clock_every', 10, 'publish /clock every this many steps (10: 100 Hz at 1 kHz); stamps, not /clock, '
          'pace the control loop', low=1, high=100_000),
    Param('truth_chunk', 20, 'ground-truth samples per message (20: 50 Hz at 1 kHz)', low=1, high=10_000),
    Param('limit_effort', True, "saturate commands at the robot file's effort limit"),
    Param('max_loop_error', 1e-3, 'stop as diverged above this loop-closure error', 'm', low=0.0, open_low=True),
    Param('stats_file', '', 'realtime: write deadline and latency statistics (JSON) here at exit'),
    Param('watchdog_periods', 3, 'realtime: zero torque after this many periods without a valid command',
          'periods', settable=True, low=1, high=100_000),
    Param('resend_timeout', 1.0, 'lockstep: republish an unanswered state after this long (wall clock)', 's',
          settable=True, low=1e-3, high=3600.0),
)


class PlantNode(Node):
    def __init__(self):
        super().__init__(PLANT_NODE)
        self._say = ThrottledLogger(self.get_logger())     # throttled lines without rclpy's per-call cost
        self._trace = PeriodTrace.from_env(PLANT_NODE)     # DELTA_TRACE_DIR: scripts/period_trace.py
        values = declare(self, PARAMETERS)
        self.mode = mode = values['mode']
        self.period = float(values['period'])
        scen = values['scenario']
        robot_file = values['robot_file'] or None
        self.robot = load_robot(robot_file)
        plant_cfg, sensor_cfg = make_scenario(scen, self.period, values['seed'])
        plant_cfg = dataclasses.replace(plant_cfg, limit_effort=values['limit_effort'],
                                        max_loop_error=float(values['max_loop_error']), engine=values['engine'],
                                        substeps=values['substeps'], integrator=values['integrator'])
        self.plant = make_plant(self.robot, plant_cfg)
        self.sensor = Sensor(sensor_cfg, self.period)
        start = resolve_name(values['start_trajectory'])
        self.plant.reset(sample(self.robot, start, [0.0]).q[0])
        self.period_ns = int(round(self.period * 1e9))
        self.clock_every = values['clock_every']

        self.command = np.zeros(3)          # last valid command
        self.command_stamp = None           # wall time it arrived (monotonic)
        self.ticks_since_command = 0        # realtime: plant periods since the last valid command
        self.dropped = 0
        self.received = 0
        self.loop_error = self.plant.loop_closure_error()
        self.waiting_since = None           # lockstep: wall time the outstanding state was published
        self.failed = None                  # set when the simulation diverged
        self.stats = LatencyStats()         # realtime statistics (stats_file), delta_sim.latency
        self._answers = AnswerMatcher()     # which command answers which state (module docstring)
        self._measure = self.mode == 'realtime' and bool(self.get_parameter('stats_file').value)

        self._js = JointState()
        self._js.name = list(self.robot.joint_names)
        truth_chunk = int(self.get_parameter('truth_chunk').value)
        if truth_chunk < 1:
            raise ValueError(f'truth_chunk must be >= 1, got {truth_chunk}')
        self._truth = ChunkBuilder(TRUTH_LAYOUT, truth_chunk, self.period_ns)
        self.pub_state = self.create_publisher(JointState, JOINT_STATES, stack_qos())
        self.pub_clock = self.create_publisher(Clock, CLOCK, stack_qos(latched=False))
        self.pub_truth = self.create_publisher(PlantGroundTruthChunk, GROUND_TRUTH, stack_qos(topic=GROUND_TRUTH))
        self.create_subscription(Float64MultiArray, EFFORT_COMMANDS, self._on_command, stack_qos(latched=False))
        if self._measure:
            self.create_subscription(ControllerState, CONTROLLER_STATE, self._on_answer_seen,
                                     stack_qos(latched=False), raw=True)
        if self.mode == 'lockstep':
            self.started = False
            self.create_timer(0.05, self._lockstep_housekeeping)
        else:
            self.create_timer(self.period, self._realtime_tick)
            self._publish_state()
        self.get_logger().info(f'{mode} plant up: scenario {scen}, period {self.period} s, '
                               f'start pose of {start}')

    # -- parameters ------------------------------------------------------------
    # -- commands --------------------------------------------------------------
    def _valid(self, msg: Float64MultiArray):
        data = msg.data
        # math.isfinite per entry: an order of magnitude cheaper than numpy for three values
        if len(data) != 3 or not all(map(math.isfinite, data)):
            self.dropped += 1
            self._say.warn('dropped command', f'dropped command #{self.dropped}: expected 3 finite torques, '
                                              f'got {len(data)} value(s) {list(data)[:6]}')
            return None
        return np.array(data, dtype=float)

    def _on_command(self, msg: Float64MultiArray) -> None:
        if self._trace:
            self._trace.mark(COMMAND_TAKEN, self.plant.steps)
        if self._measure:
            self._answers.command_taken(time.monotonic())
        data = self._valid(msg)
        if data is not None:
            self.command = data
            self.command_stamp = time.monotonic()
            self.ticks_since_command = 0
            self.received += 1
        if self.mode == 'lockstep' and self.waiting_since is not None:
            # the answer to the outstanding state (a bad one still advances, with the last valid torque)
            self.waiting_since = None
            self._advance(self.command)

    # -- stepping --------------------------------------------------------------
    def _advance(self, tau) -> None:
        try:
            self.plant.step(tau)
        except PlantDiverged as exc:
            self._fail(str(exc))
            return
        self._publish_state()

    def _publish_state(self) -> None:
        # one JointState object, refilled each period (publish copies it): constructing a
        # message per period cost more than the rest of this method
        plant = self.plant
        t_ns = plant.steps * self.period_ns
        sec, nanosec = divmod(t_ns, 1_000_000_000)
        qm, qdm = self.sensor.measure(plant.q, plant.qd)
        js = self._js
        js.header.stamp.sec, js.header.stamp.nanosec = sec, nanosec
        js.position, js.velocity, js.effort = qm.tolist(), qdm.tolist(), plant.applied.tolist()
        self.pub_state.publish(js)        # first: the controller's input is on the critical path
        if self._trace:
            self._trace.mark(STATE_SENT, plant.steps)
        if self._measure:
            self._answers.state_sent(t_ns, time.monotonic())
        if plant.steps % self.clock_every == 0:
            self.pub_clock.publish(Clock(clock=Time(sec=sec, nanosec=nanosec)))
        # the loop check and the ground truth run while the controller computes its answer: off the
        # critical path (a check costs as much as a physics step)
        if plant.steps and plant.steps % LOOP_CHECK_EVERY == 0:
            try:
                self.loop_error = plant.check_loops()
            except PlantDiverged as exc:
                self._fail(str(exc))
                return
        p, pd, _ = plant.platform_state()
        self._truth.add(t_ns, plant.q, plant.qd, p, pd, plant.disturbance, plant.applied, self.loop_error)
        if self._truth.full:
            self._publish_truth()
        self._last_state = js
        self.waiting_since = time.monotonic()

    def _publish_truth(self) -> None:
        start_ns, fields = self._truth.take()
        msg = PlantGroundTruthChunk()
        msg.header.frame_id = self.robot.base_frame
        msg.payload_mass = float(self.plant.config.payload)
        self.pub_truth.publish(encode(msg, start_ns, self.period_ns, fields, TRUTH_LAYOUT))

    def _lockstep_housekeeping(self) -> None:
        if self.failed:
            return
        if self._truth.n and self.waiting_since is not None and time.monotonic() - self.waiting_since > TRUTH_FLUSH_S:
            self._publish_truth()       # the loop is idle (the run is over or a node is slow): show what we have
        if not self.started:
            # start when someone listens to the state and someone commands
            if self.count_subscribers(JOINT_STATES) and self.count_publishers(EFFORT_COMMANDS):
                self.started = True
                self._publish_state()
            return
        timeout = self.get_parameter('resend_timeout').value
        if self.waiting_since is not None and time.monotonic() - self.waiting_since > timeout:
            self._say.warn('resend', f'state at t = {self.plant.t:.3f} s unanswered for {timeout} s: '
                                     'publishing it again', every_s=5.0)
            self.pub_clock.publish(Clock(clock=self._last_state.header.stamp))
            self.pub_state.publish(self._last_state)
            self.waiting_since = time.monotonic()

    def _realtime_tick(self) -> None:
        if self._trace:
            self._trace.mark(TICK, self.plant.steps)
        if self.failed:
            return
        if self.command_stamp is None:
            # brakes on until the first valid command: keep showing the start state
            self.pub_state.publish(self._last_state)
            return
        if self._measure:
            self.stats.tick(previous_unanswered=self._answers.last_state_unanswered())
        # counted in plant periods, not wall time: if this process itself was descheduled, the
        # controller is not to blame for the periods that did not happen
        limit = self.get_parameter('watchdog_periods').value
        fresh = self.ticks_since_command < limit
        self.ticks_since_command += 1
        if not fresh:
            self._say.warn('watchdog', f'no valid command for {limit} periods: zero torque')
        self._advance(self.command if fresh else np.zeros(3))

    def _on_answer_seen(self, data: bytes) -> None:
        latency = self._answers.answer_seen(header_stamp_ns(data), time.monotonic())
        if latency is not None:
            self.stats.record(latency, self.plant.t)

    def realtime_stats(self) -> dict:
        return {**self.stats.summary(), 'commands': self.received, 'dropped_commands': self.dropped}

    def close(self) -> None:
        if self._truth.n and self.context.ok():     # after Ctrl-C the context is gone: nothing can be sent
            self._publish_truth()
        path = self.get_parameter('stats_file').value
        if self.mode == 'realtime' and path:
            import json
            with open(path, 'w') as fh:
                json.dump(self.realtime_stats(), fh, indent=2)
        self.plant.close()

    def _fail(self, reason: str) -> None:
        self.failed = reason
        self.get_logger().error(f'simulation diverged, stopping: {reason}')
        raise SystemExit(EXIT_DIVERGED)


def main(args=None) -> int:
    return run_node(PlantNode, PLANT_NODE, args, on_close=lambda n: n.close())


if __name__ == '__main__':
    sys.exit(main())
