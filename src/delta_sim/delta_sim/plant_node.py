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
  periods (counted in plant ticks) the torque is zero, after ``brake_periods`` the brakes
  go on (:meth:`~delta_sim.plant.ClosedChainPlant.hold`) until the next valid command, and a (throttled)
  warning says so.

A lifecycle node (delta_node_common.managed; docs/lifecycle.md): configure builds the
engine and publishes ``/robot_description`` (the URDF, transient-local, once),
activate starts the loop, deactivate stops it (nothing is integrated: the platform
stays where it is). The safe stop is its own, in every state: ``/delta/stop`` and
``/delta/reset`` (std_srvs/Trigger) and ``/delta/stop_button`` (std_msgs/Bool) latch
and release the brakes whatever the commands are. Health on ``/diagnostics`` at 1 Hz (a
second publisher on the commands is a warning: a command has no stamp to tell whose it is).

A command with NaN/inf or the wrong length is dropped and counted (throttled
warning); the last valid command (or zero) applies. A diverging simulation
stops the node with an error and exit status 5 (exit_codes.DIVERGED).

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
from rosgraph_msgs.msg import Clock
from sensor_msgs.msg import JointState
from std_msgs.msg import Bool, Float64MultiArray, String
from std_srvs.srv import Trigger

from delta_node_common.main import run_node
from delta_node_common.managed import ERROR, OK, WARN, Diagnostics, ManagedNode, StackPublisher, Window, worst
from delta_node_common.parameters import Param, declare, parse_point
from delta_description import exit_codes, load_robot
from delta_description.chunks import TRUTH_LAYOUT, ChunkBuilder, encode
from delta_description.names import (CLOCK, CONTROLLER_STATE, EFFORT_COMMANDS, ENGINES, GROUND_TRUTH, INTEGRATORS,
                                     JOINT_STATES, PLANT_NODE, RESET_SERVICE, ROBOT_DESCRIPTION, SAFE_STOP_KEY,
                                     SAFE_STOP_LATCHED, SAFE_STOP_RELEASED, SCENARIOS, STOP_BUTTON, STOP_SERVICE)
from delta_description.kinematics import ikine
from delta_description.urdf import urdf
from delta_node_common.qos import header_stamp_ns, stack_qos
from delta_node_common.loop_params import (BRAKE_PERIODS, MISS_WARN, RT_PRIORITY, STATS_FILE, WATCHDOG_PERIODS,
                                           watchdog_output)
from delta_node_common.period_trace import COMMAND_TAKEN, STATE_SENT, TICK, PeriodTrace
from delta_node_common.throttle import ThrottledLogger
from delta_description.trajectories import TRAJECTORY_CHOICES, resolve_name, sample
from delta_msgs.msg import ControllerState, PlantGroundTruthChunk

from .latency import AnswerMatcher, LatencyStats
from .engines import make_plant
from .plant import PlantDiverged
from .scenarios import Sensor, scenario as make_scenario

EXIT_DIVERGED = exit_codes.DIVERGED
# /robot_description: reliable, transient-local, once (what robot_state_publisher does)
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
    Param('start_position', '', "the robot starts at rest with the platform at 'x,y,z' in delta_base (empty: "
          'at start_trajectory\'s first pose)', 'm'),
    Param('robot_file', '', 'robot YAML (empty: the reference robot)'),
    Param('clock_every', 10, 'publish /clock every this many steps (10: 100 Hz at 1 kHz); stamps, not /clock, '
          'pace the control loop', low=1, high=100_000),
    Param('truth_chunk', 20, 'ground-truth samples per message (20: 50 Hz at 1 kHz)', low=1, high=10_000),
    Param('limit_effort', True, "saturate commands at the robot file's effort limit"),
    Param('max_loop_error', 1e-3, 'stop as diverged above this loop-closure error', 'm', low=0.0, open_low=True),
    STATS_FILE, RT_PRIORITY, WATCHDOG_PERIODS, BRAKE_PERIODS, MISS_WARN,
    Param('diagnostics.saturation_warn', 0.5, 'WARN when the command saturated in more than this fraction of '
          'the last second\'s periods', settable=True, low=0.0, high=1.0),
    Param('diagnostics.loop_error_warn', 0.5, 'WARN when the loop-closure error exceeds this fraction of '
          'max_loop_error', settable=True, low=0.0, high=1.0),
    Param('resend_timeout', 1.0, 'lockstep: republish an unanswered state after this long (wall clock)', 's',
          settable=True, low=1e-3, high=3600.0),
)


class PlantNode(ManagedNode):
    def __init__(self):
        super().__init__(PLANT_NODE)
        self._say = ThrottledLogger(self.log)     # throttled lines, written by the log relay's thread
        self._trace = PeriodTrace.from_env(PLANT_NODE)     # DELTA_TRACE_DIR: scripts/period_trace.py
        self.values = declare(self, PARAMETERS)
        self.mode = self.values['mode']
        self.period = float(self.values['period'])
        self.rt_priority = self.values['rt_priority'] if self.mode == 'realtime' else 0   # main() applies it
        self.stop_latched = False           # the safe stop: latched by stop, released only by reset
        self.stop_reason = ''
        self.stop_t = 0.0                   # sim time of the last period before the stop (s)
        self.plant = None
        # the stop is the plant's own, in every lifecycle state, whatever the controller does
        self.create_service(Trigger, STOP_SERVICE, self._on_stop)
        self.create_service(Trigger, RESET_SERVICE, self._on_reset)
        self.create_subscription(Bool, STOP_BUTTON, self._on_stop_button, 10)
        self._window = Window()
        Diagnostics(self, 'plant', self._diagnostics)

    def configure(self) -> None:
        # the diagnostics' percentile imports numpy.ma on its first call: here, not in the loop
        np.percentile([0.0], [50, 99])
        values = self.values
        mode, scen = self.mode, values['scenario']
        self.robot = load_robot(values['robot_file'] or None)
        plant_cfg, sensor_cfg = make_scenario(scen, self.period, values['seed'])
        plant_cfg = dataclasses.replace(plant_cfg, limit_effort=values['limit_effort'],
                                        max_loop_error=float(values['max_loop_error']), engine=values['engine'],
                                        substeps=values['substeps'], integrator=values['integrator'])
        self.plant = make_plant(self.robot, plant_cfg)
        self.sensor = Sensor(sensor_cfg, self.period)
        if values['start_position'].strip():
            point = parse_point(values['start_position'], 'start_position')
            self.plant.reset(ikine(self.robot, np.asarray(point)))
            start = 'the platform at ' + ', '.join(f'{v:g}' for v in point) + ' m'
        else:
            start = resolve_name(values['start_trajectory'])
            self.plant.reset(sample(self.robot, start, [0.0]).q[0])
        self.period_ns = int(round(self.period * 1e9))
        self.clock_every = values['clock_every']

        self.command = np.zeros(3)          # last valid command
        self.command_stamp = None           # wall time it arrived (monotonic)
        self.ticks_since_command = 0        # realtime: plant periods since the last valid command
        self.dropped = 0
        self.received = 0
        self.watchdog_trips = 0
        # realtime, counted when a valid command ends them (the gap after the run's last command is no
        # outage): the most periods ticked in a row without one, and the gaps that put the brakes on
        self.longest_command_gap = 0
        self.brake_episodes = 0
        self._gap_is_stop = False           # the gap under way began with the safe stop: no outage
        self.output = 'brakes'              # what the last period applied: command, zero (watchdog), brakes
        self.loop_error = self.plant.loop_closure_error()
        self.waiting_since = None           # lockstep: wall time the outstanding state was published
        self.failed = None                  # set when the simulation diverged
        self.stats = LatencyStats()         # realtime statistics (stats_file, diagnostics), delta_sim.latency
        self._answers = AnswerMatcher(self.stats)   # which command answers which state, misses
        self._measure = self.mode == 'realtime'
        self._recent_latencies: list[float] = []
        self._limit = self.robot.effort_limit
        # the diagnostics' window, in plain ints (this is the 1 kHz path)
        self._periods = self._saturated = self._ticks = 0
        self._misses_before = 0             # misses and overdue states before the window

        self._js = JointState()
        self._js.name = list(self.robot.joint_names)
        self._last_state = None
        self._truth = ChunkBuilder(TRUTH_LAYOUT, values['truth_chunk'], self.period_ns)
        # the robot, once, for viewers and every recording (transient-local: a late reader gets it)
        description = self.create_publisher(String, ROBOT_DESCRIPTION, stack_qos(ROBOT_DESCRIPTION), publisher_class=StackPublisher)
        description.on_activate(None)       # not the loop's: sent now, whatever the state
        description.publish(String(data=urdf(self.robot)))
        self._owned.append(description)
        self.pub_state = self.publisher(JointState, JOINT_STATES, stack_qos())
        self.pub_clock = self.publisher(Clock, CLOCK, stack_qos())
        self.pub_truth = self.publisher(PlantGroundTruthChunk, GROUND_TRUTH, stack_qos(topic=GROUND_TRUTH))
        self.sub_command = self.subscription(Float64MultiArray, EFFORT_COMMANDS, self._on_command,
                                             stack_qos())
        if self._measure:
            self.subscription(ControllerState, CONTROLLER_STATE, self._on_answer_seen, stack_qos(),
                              raw=True)
        if self.mode == 'lockstep':
            self.started = False
            self.timer(0.05, self._lockstep_housekeeping, autostart=False)
        else:
            self.timer(self.period, self._realtime_tick, autostart=False)
        self.get_logger().info(f'{mode} plant up (configured): scenario {scen}, period {self.period} s, '
                               f'start pose of {start}')

    def activate(self) -> None:
        for timer in self._owned:
            if hasattr(timer, 'timer_period_ns'):
                timer.reset()
        if self.mode == 'realtime':
            # brakes on until the first valid command of this activation
            self.command_stamp = None
        if self.plant.steps or self._last_state is not None:
            # a re-activation: one braked period, so that a state with a new stamp goes out (the
            # controller answers each stamp once; the last one may have been answered while inactive)
            self.waiting_since = None
            self._advance('brakes')
            self.started = True
        elif self.mode == 'lockstep':
            self.started = False
            self._lockstep_housekeeping()       # the first state now if someone listens and commands
        else:
            self._publish_state()

    def deactivate(self) -> None:
        """Brakes on: the loop stops, so the platform stays where it is (nothing is integrated);
        the ground truth so far goes out."""
        for timer in self._owned:
            if hasattr(timer, 'timer_period_ns'):
                timer.cancel()
        self.waiting_since = None
        self.output = 'brakes'
        if self._truth.n:
            self._publish_truth()

    def cleanup(self) -> None:
        if self.plant is not None:
            self.plant.close()
            self.plant = None

    # -- the safe stop -----------------------------------------------------------------
    def _latch_stop(self, why: str) -> str:
        """Latch the stop; every period after the current one is braked. The answer names the sim
        time of the last period that was not (a client can check the record from there)."""
        if not self.stop_latched:
            self.stop_latched, self.stop_reason = True, why
            self.stop_t = self.plant.t if self.plant is not None else 0.0
            self.log.warn(f'safe stop latched at t = {self.stop_t:.3f} s ({why}): brakes on, commands '
                          f'ignored until {RESET_SERVICE}')
        return f'safe stop latched at t = {self.stop_t:.3f} s ({self.stop_reason}): brakes on until {RESET_SERVICE}'

    def _on_stop(self, _request, response):
        response.success, response.message = True, self._latch_stop(f'{STOP_SERVICE} called')
        return response

    def _on_stop_button(self, msg: Bool) -> None:
        if msg.data:
            self._latch_stop(f'{STOP_BUTTON} pressed')

    def _on_reset(self, _request, response):
        if self.stop_latched:
            self.stop_latched, self.stop_reason = False, ''
            self.log.info('safe stop released: brakes stay on until a fresh valid command')
            response.message = 'safe stop released: brakes stay on until a fresh valid command'
        else:
            response.message = 'no safe stop was latched'
        # a fresh command is needed to release the brakes (realtime): the last one predates the stop
        self._gap_is_stop = True
        self.ticks_since_command = max(self.ticks_since_command, self.get_parameter('brake_periods').value,
                                       self.get_parameter('watchdog_periods').value)
        response.success = True
        return response

    # -- diagnostics --------------------------------------------------------------------
    def _diagnostics(self):
        values = {SAFE_STOP_KEY: SAFE_STOP_LATCHED if self.stop_latched else SAFE_STOP_RELEASED}
        if self.stop_latched:
            values['stop latched at (s)'] = self.stop_t
        if self.plant is None:
            level = ERROR if self.stop_latched else OK
            return level, (f'safe stop latched ({self.stop_reason})' if self.stop_latched else 'not configured'), \
                values
        window = self._window.take()
        periods = max(self._periods, 1)
        # decided misses and the states overdue now (a controller that stopped answering shows at once)
        misses = self.stats.deadline_misses + self._answers.overdue()
        missed = max(misses - self._misses_before, 0) / max(self._ticks, 1)
        saturated = self._saturated / periods
        self._periods = self._saturated = self._ticks = 0
        self._misses_before = misses
        limit = self.get_parameter('diagnostics.miss_warn').value
        values.update({'mode': self.mode, 'sim time (s)': self.plant.t, 'output': self.output,
                       'commands': self.received, 'dropped commands': self.dropped,
                       'watchdog trips': self.watchdog_trips, 'saturated fraction': saturated,
                       'loop-closure error (m)': self.loop_error})
        if self._measure:
            # the last second's answers (a percentile of the whole histogram would cost a period)
            recent, self._recent_latencies = self._recent_latencies, []
            p50, p99 = np.percentile(recent, [50, 99]) if recent else (math.nan, math.nan)
            values.update({'deadline misses': self.stats.deadline_misses, 'missed fraction': missed,
                           'latency p50 (s)': float(p50), 'latency p99 (s)': float(p99)})
        # a command carries no stamp: with two commanders the plant takes whichever comes first
        # (lockstep: as the answer to the state outstanding), so a second one is said, not guessed at
        commanders = self.count_publishers(EFFORT_COMMANDS)
        values['command publishers'] = commanders
        if commanders > 1:
            self._say.warn('commanders', f'{commanders} publishers on {EFFORT_COMMANDS}: the plant applies whichever '
                                         'command comes first (a second controller on this ROS domain?)', every_s=10.0)
        loop_limit = self.get_parameter('diagnostics.loop_error_warn').value * self.plant.config.max_loop_error
        return worst((WARN, f'{commanders} command publishers') if commanders > 1 else (OK, ''),
                     (ERROR, f'safe stop latched ({self.stop_reason})') if self.stop_latched else (OK, ''),
                     (WARN, f'watchdog tripped {window["trips"]:.0f} time(s)') if window.get('trips') else (OK, ''),
                     (WARN, f'dropped {window["dropped"]:.0f} command(s)') if window.get('dropped') else (OK, ''),
                     (WARN, f'{100 * missed:.1f} % of periods missed') if self._measure and missed > limit
                     else (OK, ''),
                     (WARN, f'saturated in {100 * saturated:.0f} % of periods')
                     if saturated > self.get_parameter('diagnostics.saturation_warn').value else (OK, ''),
                     (WARN, f'loop-closure error {self.loop_error:.2e} m') if self.loop_error > loop_limit
                     else (OK, '')) + (values,)

    # -- commands --------------------------------------------------------------
    def _valid(self, msg: Float64MultiArray):
        data = msg.data
        # math.isfinite per entry: an order of magnitude cheaper than numpy for three values
        if len(data) != 3 or not all(map(math.isfinite, data)):
            self.dropped += 1
            self._window.add('dropped')
            self._say.warn('dropped command', f'dropped command #{self.dropped}: expected 3 finite torques, '
                                              f'got {len(data)} value(s) {list(data)[:6]}')
            return None
        return data

    def _on_command(self, msg: Float64MultiArray) -> None:
        if not self.active:
            return                          # inactive: the brakes hold, nothing is stepped
        if self._trace:
            self._trace.mark(COMMAND_TAKEN, self.plant.steps)
        if self._measure:
            self._answers.command_taken(time.monotonic())
        data = self._valid(msg)
        if data is not None:
            if self.mode == 'realtime' and self.command_stamp is not None and not self.stop_latched \
                    and not self._gap_is_stop:
                gap = self.ticks_since_command
                self.longest_command_gap = max(self.longest_command_gap, gap)
                self.brake_episodes += gap > self.get_parameter('brake_periods').value
            self._gap_is_stop = self.stop_latched
            self.command = data
            self.command_stamp = time.monotonic()
            self.ticks_since_command = 0
            self.received += 1
        if self.mode == 'lockstep' and self.waiting_since is not None:
            # the answer to the outstanding state (a bad one still advances, with the last valid torque)
            self.waiting_since = None
            self._advance('brakes' if self.stop_latched else 'command')

    # -- stepping --------------------------------------------------------------
    def _advance(self, output: str) -> None:
        """One period of ``output``: 'command' (the last valid one), 'zero' or 'brakes'."""
        self.output = output
        self._periods += 1
        try:
            if output == 'brakes':
                self.plant.hold()
            else:
                t0, t1, t2 = self.command if output == 'command' else (0.0, 0.0, 0.0)
                lim = self._limit
                if abs(t0) > lim or abs(t1) > lim or abs(t2) > lim:
                    self._saturated += 1
                self.plant.advance(float(t0), float(t1), float(t2))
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
            # start when the state has a reader and the commands a writer matched to this node's own
            # endpoints, not merely seen in the graph: a commander answers each state once, so an
            # answer sent before its writer matched the plant's reader is lost and the run waits
            if self.pub_state.get_subscription_count() and self.sub_command.get_publisher_count():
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
        if self.command_stamp is None and not self.stop_latched:
            # brakes on until the first valid command: keep showing the current state
            self.pub_state.publish(self._last_state)
            return
        if self._measure:
            self._answers.tick(time.monotonic())
            self._ticks += 1
        # counted in plant periods, not wall time: if this process itself was descheduled, the
        # controller is not to blame for the periods that did not happen
        since = self.ticks_since_command
        self.ticks_since_command += 1
        output = 'brakes' if self.stop_latched else watchdog_output(
            since, self.get_parameter('watchdog_periods').value, self.get_parameter('brake_periods').value)
        if output != 'command' and not self.stop_latched:
            if self.output == 'command':
                self.watchdog_trips += 1
                self._window.add('trips')
            self._say.warn('watchdog', f'no valid command for {since} periods: '
                                       f'{"brakes on" if output == "brakes" else "zero torque"}')
        self._advance(output)

    def _on_answer_seen(self, data: bytes) -> None:
        latency = self._answers.answer_seen(header_stamp_ns(data), time.monotonic())
        if latency is not None:
            self._recent_latencies.append(latency)

    def realtime_stats(self) -> dict:
        return {**self.stats.summary(), 'unanswered_at_end': self._answers.unanswered(),
                'commands': self.received, 'dropped_commands': self.dropped, 'watchdog_trips': self.watchdog_trips,
                'brake_episodes': self.brake_episodes, 'longest_command_gap_periods': self.longest_command_gap}

    def close(self) -> None:
        """At exit (after the lifecycle's shutdown): the realtime statistics file."""
        path = self.get_parameter('stats_file').value
        if self.mode == 'realtime' and path and hasattr(self, 'stats'):
            import json
            with open(path, 'w') as fh:
                json.dump(self.realtime_stats(), fh, indent=2)
        if self.plant is not None:
            self.plant.close()

    def _fail(self, reason: str) -> None:
        self.failed = reason
        self.log.error(f'simulation diverged, stopping: {reason}')
        raise SystemExit(EXIT_DIVERGED)


def main(args=None) -> int:
    return run_node(PlantNode, PLANT_NODE, args, on_close=lambda n: n.close())


if __name__ == '__main__':
    sys.exit(main())
