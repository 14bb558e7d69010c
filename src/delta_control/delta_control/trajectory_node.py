"""ROS 2 node ``delta_trajectory``: streams a reference on ``/delta/reference``.

What it streams (``trajectory``): one of the paper's spirals; ``pick_place``, the standard
pick-and-place cycle timed time-optimally under the actuators' limits (delta_control.timing);
or ``external``: it holds the home pose until a motion arrives on ``/delta/joint_trajectory``
(trajectory_msgs/JointTrajectory) or ``/delta/cartesian_trajectory``
(trajectory_msgs/MultiDOFJointTrajectory, one joint named ``platform``), then streams that
(delta_control.motion: interpolation, replace-from-start-time, feasibility). Each motion gets
one delta_msgs/MotionStatus on ``/delta/motion_status`` (accepted, or refused by kind with the
line the node also logs); a refused motion changes nothing.

Each delta_msgs/TrackingReferenceChunk holds ``chunk`` consecutive samples,
stamped with the (sim) time of its first sample (why chunks: the .msg file).
The node follows ``/clock`` and publishes ahead of it (``lookahead`` s), so
that it is never on the critical path of the lockstep loop: the controller
matches reference and state by their grid index. Samples lie on the control
grid t_k = k * period, k = 0 .. duration / period. Parameters are read-only;
an unknown trajectory is refused listing the valid ones.
"""
from __future__ import annotations

import delta_node_common  # noqa: F401 - first: an incomplete install then ends in one clear line

import sys

import math

import numpy as np
import rclpy  # noqa: F401 - ROS node module
from rclpy.parameter import Parameter
from rosgraph_msgs.msg import Clock
from trajectory_msgs.msg import JointTrajectory, MultiDOFJointTrajectory

from delta_node_common.main import run_node
from delta_node_common.managed import OK, WARN, Diagnostics, ManagedNode
from delta_node_common.parameters import Param, ParameterError, declare, parse_point
from delta_description import load_robot
from delta_description.dynamics import DeltaDynamics
from delta_description.kinematics import ikine
from delta_description.names import (CARTESIAN_TRAJECTORY, CLOCK, JOINT_TRAJECTORY, MOTION_STATUS, PLATFORM_JOINT,
                                     REFERENCE, TRAJECTORY_NODE)
from delta_node_common.qos import stack_qos
from delta_node_common.throttle import ThrottledLogger
from delta_description.trajectories import (DEFAULT_DURATION, EXTERNAL, MOTION_SOURCES, PICK_PLACE, TRAJECTORY_CHOICES,
                                            resolve_name, sample)
from delta_description.chunks import REFERENCE_LAYOUT, encode, stamp_ns
from delta_control import motion as mo
from delta_control.leg_shapes import PATHS
from delta_control.timing import EFFORT_FRACTION, plan_from_parameters
from delta_msgs.msg import MotionStatus, TrackingReferenceChunk


# the trajectory node's parameters, written once (delta_node_common.parameters)
PARAMETERS = (
    Param('trajectory', 'spiral1', 'the reference: spiral1..3 (or 1..3); pick_place (the cycle of the '
          'pick_place.* parameters); external (motions from /delta/joint_trajectory and '
          '/delta/cartesian_trajectory)', choices=TRAJECTORY_CHOICES + MOTION_SOURCES),
    Param('duration', DEFAULT_DURATION, 'length of the reference', 's', low=0.0, open_low=True, high=86_400.0),
    Param('period', 1e-3, 'sample spacing (the control period)', 's', low=1e-5, high=1.0),
    Param('lookahead', 1.0, 'how far ahead of /clock to publish (at least one period)', 's',
          low=0.0, open_low=True, high=3600.0),
    Param('chunk', 50, 'samples per message', low=1, high=100_000),
    Param('robot_file', '', 'robot YAML (empty: the reference robot)'),
    Param('pick_place.pick', '', "pick point 'x,y,z' in delta_base (empty: the standard cycle scaled to the "
          'robot, delta_control.timing.standard_cycle)', 'm'),
    Param('pick_place.place', '', "place point 'x,y,z' (empty: the standard cycle's)", 'm'),
    Param('pick_place.lift', 0.0, "how high the platform lifts at each end (0: the standard cycle's)", 'm',
          low=0.0, high=0.5),
    Param('pick_place.blend', 0.0, 'corner blend length (0: half the lift)', 'm', low=0.0, high=0.5),
    Param('pick_place.path', 'blended', 'the leg: blended (up, across, down, corners blended); smooth (the '
          'fastest smooth curve with the same ends and height, delta_control.leg_shapes); fastest (the faster '
          'of the two)', choices=PATHS),
    Param('pick_place.dwell', 0.0, 'rest at the pick and at the place point', 's', low=0.0, high=60.0),
    Param('pick_place.cycles', 5, 'cycles, then the platform holds at the pick point', low=1, high=100_000),
    Param('pick_place.speed', 1.0, 'fraction of the time-optimal speed (1: as fast as the limits allow)',
          low=0.0, open_low=True, high=1.0),
    Param('motion.effort_fraction', EFFORT_FRACTION, 'timed by this node (pick_place, an untimed Cartesian '
          'path): use this fraction of the effort limit (the rest is for feedback)', low=0.0, open_low=True,
          high=1.0),
    Param('motion.blend', 0.005, 'external untimed Cartesian path: corner blend length', 'm', low=0.0,
          open_low=True, high=0.5),
    Param('motion.lookahead', 0.5, 'external: send only this much reference ahead of /clock (in place of '
          'lookahead): a motion starts with the first sample not yet sent, so at most this late', 's',
          low=0.0, open_low=True, high=10.0),
    Param('diagnostics.margin_warn', 0.1, 'WARN when less than this much reference is ahead of /clock', 's',
          settable=True, low=0.0, high=3600.0),
)


def _lookahead_covers_a_period(params) -> str | None:
    values = {p.name: p.value for p in params}
    if 'lookahead' in values and 'period' in values and values['lookahead'] < values['period']:
        return f'lookahead = {values["lookahead"]} s is shorter than the period {values["period"]} s'
    return None


class TrajectoryNode(ManagedNode):
    def __init__(self):
        super().__init__(TRAJECTORY_NODE)
        self._say = ThrottledLogger(self.log)
        values = declare(self, PARAMETERS)
        reason = _lookahead_covers_a_period([Parameter(n, value=v) for n, v in values.items()])
        if reason:
            raise ParameterError(reason)
        for name in ('pick_place.pick', 'pick_place.place'):
            parse_point(values[name], name)
        self.values = values
        self.name_ = values['trajectory'] if values['trajectory'] in MOTION_SOURCES else resolve_name(values['trajectory'])
        self.duration = float(values['duration'])
        self.period = float(values['period'])
        self.lookahead = float(values['lookahead'])
        self.chunk = values['chunk']
        self.period_ns = int(round(self.period * 1e9))
        self.last_index = int(round(self.duration / self.period))
        self.next_index = 0
        self.clock_ns = None                # the newest /clock
        self.motions_received = 0
        Diagnostics(self, 'trajectory', self._diagnostics)

    def configure(self) -> None:
        self.robot = load_robot(self.values['robot_file'] or None)
        self.next_index = 0
        self.clock_ns = None
        self.source = self._source()
        self.pub = self.publisher(TrackingReferenceChunk, REFERENCE, stack_qos(topic=REFERENCE))
        if self.name_ == EXTERNAL:
            self.lookahead = min(self.lookahead, max(self.values['motion.lookahead'], self.period))
            self.pub_status = self.publisher(MotionStatus, MOTION_STATUS, stack_qos(topic=MOTION_STATUS))
            self.subscription(JointTrajectory, JOINT_TRAJECTORY, self._on_joint_trajectory, 10)
            self.subscription(MultiDOFJointTrajectory, CARTESIAN_TRAJECTORY, self._on_cartesian_trajectory, 10)
            self._warm_up_motions()
        # only the newest clock matters (depth 1): a backlog of 1 kHz clock messages on a busy
        # machine would make this node fall behind the time it must stay ahead of
        self.clock_sub = self.subscription(Clock, CLOCK, self._on_clock, 1)
        # the first window does not wait for a /clock message (the plant sends none before the run
        # starts) but for the match with the plant's /clock publisher: the stream is topped up on
        # /clock, and a window sent before this node can hear the clock runs out 0.2 s into the
        # run while the clock's match is still under way on a busy machine (the plant then brakes)
        self.timer(0.05, self._first_window)
        what = {EXTERNAL: 'the home pose until a motion arrives on '
                          f'{JOINT_TRAJECTORY} or {CARTESIAN_TRAJECTORY}'}.get(self.name_, self.name_)
        self.get_logger().info(f'streaming {what} for {self.duration} s, {self.lookahead} s ahead of /clock')

    def _source(self):
        """samples(t) -> Reference: what this node streams."""
        if self.name_ == EXTERNAL:
            self.dynamics = DeltaDynamics(self.robot)
            self.timeline = mo.Timeline(self.robot, ikine(self.robot, np.asarray(self.robot.home_position)))
            return self.timeline.sample
        if self.name_ == PICK_PLACE:
            try:
                plan = plan_from_parameters(self.robot, self.values)
            except ValueError as exc:
                raise ParameterError(f'pick_place: {exc}') from None
            speed, cycles = self.values['pick_place.speed'], self.values['pick_place.cycles']
            self.get_logger().info(f'pick and place ({plan.path} leg): {cycles} cycle(s) of {plan.cycle_time(speed):.4f} s '
                                   f'at {speed:g} of the time-optimal speed (time-optimal cycle '
                                   f'{plan.cycle_time():.4f} s)')
            return lambda t: plan.reference(self.robot, t, speed, cycles)
        return lambda t: sample(self.robot, self.name_, t)

    def activate(self) -> None:
        # the plan is one of time: streaming resumes at the clock's time (what was sent stays valid,
        # what fell due while inactive is skipped)
        if self.clock_ns is not None:
            self.next_index = max(self.next_index, self.clock_ns // self.period_ns)
            self._publish_until(self.clock_ns)

    def _diagnostics(self):
        sent_s = self.next_index * self.period
        values = {'trajectory': self.name_, 'samples sent': self.next_index, 'sent up to (s)': sent_s}
        if self.name_ == EXTERNAL:
            values['motions received'] = self.motions_received
        if self.clock_ns is None:
            return OK, ('waiting for /clock' if self.active else self.state), values
        clock_s = self.clock_ns * 1e-9
        margin = sent_s - clock_s
        values.update({'clock (s)': clock_s, 'lookahead margin (s)': margin})
        if not self.active:
            return OK, self.state, values
        if self.next_index > self.last_index:
            return OK, 'whole trajectory sent', values
        if margin < self.get_parameter('diagnostics.margin_warn').value:
            return WARN, f'only {margin:.3f} s ahead of /clock', values
        return OK, f'{margin:.2f} s ahead of /clock', values

    def _first_window(self) -> None:
        if (self.active and self.next_index == 0 and self.count_subscribers(REFERENCE) > 0
                and self.clock_sub.get_publisher_count() > 0):
            self._publish_until(0)

    def _on_clock(self, msg: Clock) -> None:
        self.clock_ns = stamp_ns(msg.clock)
        if self.active:
            self._publish_until(self.clock_ns)

    def _publish_until(self, now: int) -> None:
        # top up in whole chunks (the kinematics is vectorized: a chunk costs about as much as one
        # sample) as soon as one fits in the lookahead, so that the stream stays at least the
        # lookahead less a chunk ahead of /clock: this node's input can stall for 0.3 s while a
        # participant joins the graph on a busy machine (docs/motion.md), and the controller
        # must not run out meanwhile. A chunk longer than half the lookahead goes out once less
        # than half is left.
        ahead = int(self.lookahead * 1e9) // self.period_ns
        now_k = now // self.period_ns
        while self.next_index <= min(self.last_index, now_k + ahead):
            stop = min(self.last_index, self.next_index + self.chunk - 1)
            if stop > now_k + ahead and self.next_index > now_k + ahead // 2:
                return
            ks = np.arange(self.next_index, stop + 1)
            ref = self.source(ks * self.period)
            msg = TrackingReferenceChunk()
            msg.header.frame_id = self.robot.base_frame
            msg.trajectory_name = self.name_
            self.pub.publish(encode(msg, int(ks[0]) * self.period_ns, self.period_ns, ref.chunk_fields(),
                                    REFERENCE_LAYOUT))
            self.next_index = stop + 1

    # -- external motions ------------------------------------------------------------------
    def _on_joint_trajectory(self, msg: JointTrajectory) -> None:
        self._take(JOINT_TRAJECTORY, msg, lambda: joint_waypoints(self.robot, msg))

    def _on_cartesian_trajectory(self, msg: MultiDOFJointTrajectory) -> None:
        self._take(CARTESIAN_TRAJECTORY, msg, lambda: cartesian_waypoints(msg))

    def _take(self, source: str, msg, read) -> None:
        """Check a motion and, if it can be followed, splice it in and stream it from its start."""
        self.motions_received += 1
        status = MotionStatus(source=source, sequence=self.motions_received)
        status.header.frame_id = self.robot.base_frame
        now_ns = self.clock_ns or 0
        status.header.stamp.sec, status.header.stamp.nanosec = divmod(now_ns, 1_000_000_000)
        if not self.active:
            self._report(status, False, 'inactive', 'refused: the node is not active')
            return
        try:
            points = read()
            mo.check_points(self.robot, points)
            t0 = self._start_time(msg, points)
            motion = self._motion(points, t0)
            _, effort = mo.check(self.robot, self.dynamics, motion, self.period)
        except mo.MotionRefused as exc:
            self._report(status, False, exc.kind, f'refused: {exc}')
            return
        self.timeline.forget_before(self.next_index * self.period)     # what was streamed stays streamed
        self.timeline.splice(motion)
        k0 = self._grid_index(motion.t0)
        peak = float(np.max(np.abs(effort)))
        status.start.sec, status.start.nanosec = divmod(k0 * self.period_ns, 1_000_000_000)
        status.duration, status.peak_effort = motion.duration, peak
        self._report(status, True, 'accepted', f'accepted: {len(points.times)} point(s) from t = '
                                               f'{k0 * self.period:.3f} s for {motion.duration:.3f} s, '
                                               f'peak effort {peak:.2f} N m')
        if self.clock_ns is not None:
            self._publish_until(self.clock_ns)

    def _warm_up_motions(self) -> None:
        """Check and time one motion of each kind now, at configure, and throw them away: the first
        call imports and compiles (interpolation, the inverse dynamics, TOPP-RA) for longer than the
        lookahead, so a user's first motion would reach the stream after its own start."""
        here = self.timeline.state(0.0, mo.TASK)[0]
        q = self.timeline.state(0.0, mo.JOINT)[0]
        for points in (mo.waypoints([0.5], [q]), mo.waypoints([0.0], [here + [0.01, 0.0, 0.0]], space=mo.TASK)):
            try:
                mo.check(self.robot, self.dynamics, self._motion(points, 0.0), self.period)
            except mo.MotionRefused:
                pass                    # the work is done either way; nothing is spliced

    def _start_time(self, msg, points: mo.Waypoints) -> float:
        """When the motion starts, s: its stamp (zero: now), but not before the newest /clock nor
        the first sample not yet sent (what was sent stays: in lockstep the controller may already
        have used it); an untimed Cartesian path starts when the motion under way is at rest."""
        earliest = max(self.next_index * self.period_ns, self.clock_ns or 0)
        t0 = self._grid_index(max(stamp_ns(msg.header.stamp), earliest) * 1e-9) * self.period
        if not points.timed:
            _, qd, _ = self.timeline.state(t0, mo.JOINT)
            if np.max(np.abs(qd)) > 1e-9:
                t0 = max(t0, self._grid_index(self.timeline.end) * self.period)
        return t0

    def _grid_index(self, t: float) -> int:
        """The first control-grid index at or after time t (s)."""
        return int(math.ceil(round(t / self.period, 9)))

    def _motion(self, points: mo.Waypoints, t0: float) -> mo.Motion:
        if points.timed:
            return mo.interpolate(points, t0, self.timeline.state(t0, points.space))
        if points.space == mo.JOINT:
            raise mo.MotionRefused('times', 'a joint trajectory needs time_from_start on its points '
                                            '(only a Cartesian path is timed by this node)')
        from delta_control.timing import TimedPathMotion, time_path_through
        start = self.timeline.state(t0, mo.TASK)[0]
        path = np.vstack([start, points.positions])
        keep = np.concatenate([[True], np.linalg.norm(np.diff(path, axis=0), axis=1) > 1e-9])
        timed = time_path_through(self.robot, self.dynamics, path[keep], self.values['motion.blend'],
                                  self.values['motion.effort_fraction'])
        return TimedPathMotion(timed, t0)

    def _report(self, status: MotionStatus, accepted: bool, kind: str, message: str) -> None:
        status.accepted, status.kind, status.message = accepted, kind, message
        # every verdict goes to the status topic; the log says each kind at most once a second
        # (a client sending bad motions in a loop does not flood it)
        verdict = 'accepted' if accepted else f'refused ({kind})'
        line = f'motion #{status.sequence} on {status.source} {verdict}: {message}'
        if accepted:
            self._say.info(verdict, line)
        else:
            self._say.warn(verdict, line)
        self.pub_status.publish(status)


def joint_waypoints(robot, msg: JointTrajectory) -> mo.Waypoints:
    """The waypoints of a JointTrajectory, columns in the robot's joint order (MotionRefused)."""
    names = list(msg.joint_names)
    if sorted(names) != sorted(robot.joint_names):
        raise mo.MotionRefused('joint_names', f'joint_names {names} are not the robot\'s {list(robot.joint_names)}')
    order = [names.index(n) for n in robot.joint_names]
    points = msg.points

    def column(field):
        rows = [list(getattr(p, field)) for p in points]
        if not any(rows):
            return None
        if not all(len(r) == len(names) for r in rows):
            raise mo.MotionRefused('size', f'{field}: every point needs {len(names)} values or none does')
        return np.asarray(rows, dtype=float)[:, order]
    if not points:
        raise mo.MotionRefused('empty', 'the motion has no points')
    positions = column('positions')
    if positions is None:
        raise mo.MotionRefused('size', 'positions: every point needs 3 positions')
    times = [stamp_ns(p.time_from_start) * 1e-9 for p in points]
    return mo.waypoints(times, positions, column('velocities'), column('accelerations'), mo.JOINT)


def cartesian_waypoints(msg: MultiDOFJointTrajectory) -> mo.Waypoints:
    """The platform positions (and linear velocities, accelerations) of a MultiDOFJointTrajectory."""
    if list(msg.joint_names) != [PLATFORM_JOINT]:
        raise mo.MotionRefused('joint_names', f'joint_names {list(msg.joint_names)}: a Cartesian motion has one '
                                              f'joint, {PLATFORM_JOINT!r} (the platform in the base frame)')
    if not msg.points:
        raise mo.MotionRefused('empty', 'the motion has no points')

    def column(field, part):
        rows = [getattr(p, field) for p in msg.points]
        if not any(len(r) for r in rows):
            return None
        if not all(len(r) == 1 for r in rows):
            raise mo.MotionRefused('size', f'{field}: every point needs one entry (the platform) or none does')
        return np.array([[getattr(getattr(r[0], part), a) for a in 'xyz'] for r in rows], dtype=float)
    positions = column('transforms', 'translation')
    if positions is None:
        raise mo.MotionRefused('size', 'transforms: every point needs the platform\'s translation')
    times = [stamp_ns(p.time_from_start) * 1e-9 for p in msg.points]
    return mo.waypoints(times, positions, column('velocities', 'linear'), column('accelerations', 'linear'),
                        mo.TASK)


def main(args=None) -> int:
    return run_node(TrajectoryNode, TRAJECTORY_NODE, args)


if __name__ == '__main__':
    sys.exit(main())
