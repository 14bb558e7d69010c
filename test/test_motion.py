"""Motions from outside: interpolation, splicing, refusals, time-optimal timing, the pick-and-place
cycle, and the trajectory node following JointTrajectory and MultiDOFJointTrajectory messages
sent by a plain rclpy program."""
import pathlib
import subprocess
import sys

import numpy as np
import pytest

from delta_control import motion as mo
from delta_control.timing import (EFFORT_FRACTION, blended_path, cycle_metrics, plan_cycle, standard_cycle,
                                  time_path_through, workspace_radius)
from delta_description import load_robot
from delta_description.dynamics import DeltaDynamics
from delta_description.kinematics import ikine

ROBOT = load_robot()
DYN = DeltaDynamics(ROBOT)
HOME_Q = ikine(ROBOT, np.asarray(ROBOT.home_position))


def _fd(f, t, h=1e-6):
    return (f(t + h) - f(t - h)) / (2 * h)


# -- interpolation --------------------------------------------------------------------------------
@pytest.mark.parametrize('given', ['pva', 'pv', 'p'])
def test_interpolation_passes_the_points_and_is_continuous_with_the_start(given):
    t = np.array([0.4, 0.9, 1.5])
    p = HOME_Q + np.array([[0.1, -0.05, 0.02], [0.2, 0.0, -0.1], [0.15, 0.05, 0.0]])
    v = np.array([[0.3, 0.1, -0.2], [0.1, 0.0, 0.1], [0.0, 0.0, 0.0]]) if 'v' in given else None
    a = np.array([[1.0, -1.0, 0.5], [0.0, 0.5, 0.0], [-0.5, 0.0, 0.2]]) if 'a' in given else None
    start = (HOME_Q, np.array([0.05, 0.0, -0.05]), np.array([0.2, 0.0, 0.0]))
    m = mo.interpolate(mo.waypoints(t, p, v, a), 2.0, start)
    x, xd, xdd = m.evaluate(2.0 + t)
    assert np.allclose(x, p, atol=1e-12)
    if v is not None:
        assert np.allclose(xd, v, atol=1e-9)
    if a is not None:
        assert np.allclose(xdd[:-1], a[:-1], atol=1e-7)
    x0, xd0, xdd0 = m.evaluate(2.0)
    assert np.allclose(x0[0], start[0]) and np.allclose(xd0[0], start[1], atol=1e-9)
    if given == 'pva':
        assert np.allclose(xdd0[0], start[2], atol=1e-7)       # quintic: the acceleration too
    # the velocity and acceleration are the derivatives of the position (finite differences)
    ts = 2.0 + np.array([0.1, 0.3, 0.55, 0.7, 1.0, 1.2, 1.4])     # away from the knots (cubic: a kink in qdd)
    assert np.allclose(_fd(lambda s: m.evaluate(s)[0], ts), m.evaluate(ts)[1], atol=1e-5)
    assert np.allclose(_fd(lambda s: m.evaluate(s)[1], ts), m.evaluate(ts)[2], atol=1e-4)
    # held after the end, at rest
    x, xd, xdd = m.evaluate([3.5, 10.0])
    assert np.allclose(x, p[-1]) and not xd.any() and not xdd.any()


def test_a_new_motion_replaces_what_remains_from_its_start():
    line = mo.Timeline(ROBOT, HOME_Q)
    first = mo.interpolate(mo.waypoints([1.0], [HOME_Q + 0.2]), 0.5, line.state(0.5, mo.JOINT))
    line.splice(first)
    before = line.sample([0.2, 0.9])
    second = mo.interpolate(mo.waypoints([0.5], [HOME_Q - 0.1]), 1.0, line.state(1.0, mo.JOINT))
    line.splice(second)
    after = line.sample([0.2, 0.9, 1.0, 1.5, 3.0])
    assert np.allclose(after.q[:2], before.q)                   # before the new start: unchanged
    q_first_at_1 = first.evaluate(1.0)
    assert np.allclose(after.q[2], q_first_at_1[0][0]) and np.allclose(after.qd[2], q_first_at_1[1][0])
    assert np.allclose(after.q[3:], HOME_Q - 0.1)               # the new end, held
    # the task-space reference is the forward kinematics of the joint one
    from delta_description.kinematics import fkine
    assert np.allclose(after.p, fkine(ROBOT, after.q))


# -- refusals -------------------------------------------------------------------------------------
def _joint_msg(names, points):
    from builtin_interfaces.msg import Duration
    from trajectory_msgs.msg import JointTrajectory, JointTrajectoryPoint
    msg = JointTrajectory(joint_names=list(names))
    for t, q in points:
        msg.points.append(JointTrajectoryPoint(positions=list(q), time_from_start=Duration(
            sec=int(t), nanosec=int(round((t - int(t)) * 1e9)))))
    return msg


def _cartesian_msg(names, points):
    from builtin_interfaces.msg import Duration
    from geometry_msgs.msg import Transform, Vector3
    from trajectory_msgs.msg import MultiDOFJointTrajectory, MultiDOFJointTrajectoryPoint
    msg = MultiDOFJointTrajectory(joint_names=list(names))
    for t, p in points:
        msg.points.append(MultiDOFJointTrajectoryPoint(
            transforms=[Transform(translation=Vector3(x=p[0], y=p[1], z=p[2]))],
            time_from_start=Duration(sec=int(t), nanosec=int(round((t - int(t)) * 1e9)))))
    return msg


def _judge(msg):
    """What the trajectory node decides for ``msg`` at t0 = 0 from rest at home (its own functions)."""
    from trajectory_msgs.msg import MultiDOFJointTrajectory

    from delta_control.trajectory_node import cartesian_waypoints, joint_waypoints
    points = cartesian_waypoints(msg) if isinstance(msg, MultiDOFJointTrajectory) else joint_waypoints(ROBOT, msg)
    mo.check_points(ROBOT, points)
    line = mo.Timeline(ROBOT, HOME_Q)
    if points.timed:
        motion = mo.interpolate(points, 0.0, line.state(0.0, points.space))
    else:
        from delta_control.timing import TimedPathMotion
        start = line.state(0.0, mo.TASK)[0]
        motion = TimedPathMotion(time_path_through(ROBOT, DYN, np.vstack([start, points.positions]), 0.005), 0.0)
    return mo.check(ROBOT, DYN, motion, 1e-3)[0]


NAMES = ROBOT.joint_names
HOME = np.asarray(ROBOT.home_position)
REFUSED = {
    'joint_names': _joint_msg(['a', 'b', 'c'], [(1.0, HOME_Q)]),
    'empty': _joint_msg(NAMES, []),
    'size': _joint_msg(NAMES, [(1.0, HOME_Q[:2])]),
    'non_finite': _joint_msg(NAMES, [(1.0, [np.nan, 0.0, 0.0])]),
    'times': _joint_msg(NAMES, [(1.0, HOME_Q + 0.1), (1.0, HOME_Q)]),
    'start': _joint_msg(NAMES, [(0.0, HOME_Q + 0.3), (1.0, HOME_Q)]),
    'joint_limit': _joint_msg(NAMES, [(2.0, [1.6, 0.4, 0.4])]),
    # a clamped cubic from rest over T moving D: peak velocity 1.5 D / T, acceleration 6 D / T^2
    'velocity_limit': _joint_msg(NAMES, [(0.14, HOME_Q + 1.0)]),         # 10.7 rad/s, 306 rad/s^2
    'acceleration_limit': _joint_msg(NAMES, [(0.055, HOME_Q + 0.3)]),     # 8.2 rad/s, 595 rad/s^2
    'effort_limit': _joint_msg(NAMES, [(0.0688, HOME_Q + 0.3)]),          # 6.5 rad/s, 380 rad/s^2: 15.5 N m
    'workspace': _cartesian_msg(['platform'], [(1.0, HOME + [0.0, 0.0, -0.3])]),
    # the three upper arms raised to -1.081 rad (inside the joint limits, -1.2 rad): each lower arm
    # then extends its upper arm, a serial singularity. (In task space the inverse kinematics
    # refuses the reach boundary as 'workspace' before it gets there.)
    'singularity': _joint_msg(NAMES, [(5.0, [-1.081] * 3)]),
}


@pytest.mark.parametrize('kind', sorted(REFUSED))
def test_each_infeasible_motion_is_refused_by_name(kind):
    with pytest.raises(mo.MotionRefused) as refused:
        _judge(REFUSED[kind])
    assert refused.value.kind == kind, str(refused.value)
    assert str(refused.value) and '\n' not in str(refused.value)


def test_feasible_motions_pass_and_the_cartesian_names_are_checked():
    ref = _judge(_joint_msg(NAMES, [(1.0, HOME_Q + 0.2), (2.0, HOME_Q)]))
    assert np.allclose(ref.q[-1], HOME_Q) and np.all(np.abs(DYN.rne(ref.q, ref.qd, ref.qdd)) < ROBOT.effort_limit)
    ref = _judge(_cartesian_msg(['platform'], [(0.0, HOME), (0.0, HOME + [0.05, 0.0, 0.0])]))   # untimed: planned
    assert np.allclose(ref.p[-1], HOME + [0.05, 0.0, 0.0], atol=1e-6)
    with pytest.raises(mo.MotionRefused, match='platform') as refused:
        _judge(_cartesian_msg(['tool0'], [(1.0, HOME)]))
    assert refused.value.kind == 'joint_names'


# -- time-optimal timing --------------------------------------------------------------------------
@pytest.fixture(scope='module')
def plan():
    return plan_cycle(ROBOT, DYN, standard_cycle(ROBOT))


def test_the_planners_torque_is_the_inverse_dynamics_of_the_planned_motion(plan):
    leg = plan.leg
    # at each grid point the planner's a u + b x + c; the motion there (just after, in the
    # interval whose constant path acceleration u it has) through DeltaDynamics.rne
    t = leg.t_grid[:-1] + 1e-9
    q, qd, qdd = leg.sample(t)
    assert np.allclose(DYN.rne(q, qd, qdd), leg.predicted_torque[:-1], atol=1e-3 * ROBOT.effort_limit)
    # within the planned fraction of the effort limit at the grid, and the limit on the 0.1 ms samples
    assert np.max(np.abs(leg.predicted_torque)) <= EFFORT_FRACTION * ROBOT.effort_limit * (1 + 1e-6)
    q, qd, qdd = leg.sample(np.arange(0, leg.duration, 1e-4))
    assert np.max(np.abs(DYN.rne(q, qd, qdd))) < ROBOT.effort_limit
    assert np.max(np.abs(qd)) <= ROBOT.velocity_limit * 1.001


def test_the_timing_is_time_optimal_and_the_way_back_mirrors_it(plan):
    leg = plan.leg
    # 3 % faster along the same path breaks a limit somewhere (so the planner left nothing on the table)
    t = np.arange(0, leg.duration / 1.03, 1e-4)
    q, qd, qdd = leg.sample(t, speed=1.03)
    torque = np.max(np.abs(DYN.rne(q, qd, qdd))) / (EFFORT_FRACTION * ROBOT.effort_limit)
    velocity = np.max(np.abs(qd)) / ROBOT.velocity_limit
    acceleration = np.max(np.abs(qdd)) / ROBOT.acceleration_limit
    assert max(torque, velocity, acceleration) > 1.02
    # a finer grid finds the same optimum within 1 %
    from delta_control.timing import time_optimal
    s, p = blended_path(plan.cycle.corners(), plan.cycle.blend)
    fine = time_optimal(DYN, s, ikine(ROBOT, p), mo.Limits.of(ROBOT, EFFORT_FRACTION), grid_points=1200)
    assert abs(fine.duration - leg.duration) < 0.01 * leg.duration
    # the way back: the same torque as the way there (time reversal, no friction), at mirrored times
    tt = np.linspace(0.01, leg.duration - 0.01, 7)
    there = plan.sample(tt)
    back = plan.sample(plan.cycle_time() - tt)
    assert np.allclose(there[0], back[0]) and np.allclose(there[1], -back[1])
    assert np.allclose(DYN.rne(*there), DYN.rne(*back))


def test_the_standard_cycle_is_scaled_by_the_working_diameter(plan):
    c = standard_cycle(ROBOT)
    diameter = 2 * workspace_radius(ROBOT, ROBOT.home_position[2])
    across = np.linalg.norm(np.subtract(c.place, c.pick))
    assert across == pytest.approx(0.305 / 1.130 * diameter) and c.lift == pytest.approx(0.025 / 1.130 * diameter)
    # the radius is the workspace's edge: inside reachable, just outside not
    from delta_description.kinematics import WorkspaceError
    r = diameter / 2
    ikine(ROBOT, [r - 1e-3, 0.0, ROBOT.home_position[2]])
    with pytest.raises((WorkspaceError, AssertionError)):
        q = ikine(ROBOT, [[(r + 5e-3) * np.cos(a), (r + 5e-3) * np.sin(a), ROBOT.home_position[2]]
                          for a in np.linspace(0, 2 * np.pi, 72, endpoint=False)])
        assert np.all((q >= ROBOT.joint_lower) & (q <= ROBOT.joint_upper))
    s, p = blended_path(c.corners(), c.blend)
    assert np.allclose(p[0], c.pick) and np.allclose(p[-1], c.place)
    assert np.max(p[:, 2]) == pytest.approx(c.pick[2] + c.lift, abs=1e-9)


def test_cycle_metrics_of_a_run_that_follows_exactly(plan):
    t = np.arange(0, 3 * plan.cycle_time() + 0.1, 1e-3)
    ref = plan.reference(ROBOT, t, cycles=3)
    m = cycle_metrics(plan, t, ref.p, ref.p, np.zeros_like(ref.p), cycles=3)
    assert m['max_position_error_mm'] == 0.0 and len(m['place_errors_mm']) == 3
    # the reference reaches the points (within what it moves in the half period to the grid sample)
    assert max(m['place_errors_mm'] + m['pick_errors_mm']) < 1e-2
    assert m['cycle_time_s'] == pytest.approx(plan.cycle_time(), abs=2e-3)
    late = cycle_metrics(plan, t, np.roll(ref.p, 5, axis=0), ref.p, np.zeros_like(ref.p), cycles=3)
    assert min(late['place_errors_mm']) > 0.0


# -- ROS: messages from a plain rclpy program -----------------------------------------------------
SENDER = '''
import sys, rclpy
from builtin_interfaces.msg import Duration
from geometry_msgs.msg import Transform, Vector3
from rclpy.duration import Duration as Wait
from trajectory_msgs.msg import (JointTrajectory, JointTrajectoryPoint, MultiDOFJointTrajectory,
                                 MultiDOFJointTrajectoryPoint)
rclpy.init()
node = rclpy.create_node('a_users_program')
joint_pub = node.create_publisher(JointTrajectory, '/delta/joint_trajectory', 10)
cartesian_pub = node.create_publisher(MultiDOFJointTrajectory, '/delta/cartesian_trajectory', 10)
print('ready', flush=True)
for line in sys.stdin:                  # one motion per line: kind, then t x y z per point
    kind, *rest = line.split()
    values = [float(v) for v in rest]
    if kind == 'joint':
        msg, pub = JointTrajectory(joint_names=['delta_joint_1', 'delta_joint_2', 'delta_joint_3']), joint_pub
        for i in range(0, len(values), 4):
            t, q = values[i], values[i + 1:i + 4]
            msg.points.append(JointTrajectoryPoint(positions=q, time_from_start=Duration(sec=int(t), nanosec=int(t % 1 * 1e9))))
    else:
        msg, pub = MultiDOFJointTrajectory(joint_names=[kind]), cartesian_pub
        for i in range(0, len(values), 4):
            t, p = values[i], values[i + 1:i + 4]
            msg.points.append(MultiDOFJointTrajectoryPoint(transforms=[Transform(translation=Vector3(x=p[0], y=p[1], z=p[2]))],
                                                           time_from_start=Duration(sec=int(t), nanosec=int(t % 1 * 1e9))))
    while pub.get_subscription_count() < 1:          # as `ros2 topic pub -w 1` waits for a subscriber
        rclpy.spin_once(node, timeout_sec=0.05)
    pub.publish(msg)
    while not pub.wait_for_all_acked(Wait(seconds=5.0)):     # reliable: the subscriber has it
        pass
    print('sent', flush=True)
node.destroy_node()
rclpy.shutdown()
'''


class UsersProgram:
    """A plain rclpy program (ros2cli is not installable here) that sends the motions it is given,
    one per line, and says when each is acknowledged. It joins the graph once, before the stack
    moves: a participant joining a loaded machine's graph can hold up the plant's samples for
    0.3 s (docs/modes.md), which a realtime run would take for an outage of the stack."""

    def __init__(self, ros_graph, tmp_path):
        import os
        script = tmp_path / 'users_program.py'
        script.write_text(SENDER)
        env = dict(os.environ, ROS_DOMAIN_ID=str(ros_graph.domain_id))
        self.popen = subprocess.Popen([sys.executable, str(script)], env=env, stdin=subprocess.PIPE,
                                      stdout=subprocess.PIPE, text=True)
        self._expect('ready')

    def _expect(self, word):
        import select
        from rosutil import HANG_TIMEOUT
        ready, _, _ = select.select([self.popen.stdout], [], [], HANG_TIMEOUT)
        line = self.popen.stdout.readline() if ready else ''
        assert line.strip() == word, f'the user\'s program said {line!r} (exit {self.popen.poll()}), not {word!r}'

    def send(self, kind, points):
        self.popen.stdin.write(' '.join([kind] + [str(v) for t, x in points for v in (t, *x)]) + '\n')
        self.popen.stdin.flush()
        self._expect('sent')

    def close(self):
        self.popen.stdin.close()
        try:
            self.popen.wait(timeout=30)
        except subprocess.TimeoutExpired:
            self.popen.kill()
            self.popen.wait()


def _follow_external(ros_graph, tmp_path, mode, host_stalls=None):
    from delta_msgs.msg import MotionStatus
    from delta_node_common.qos import stack_qos
    from delta_description.chunks import REFERENCE_LAYOUT
    from delta_msgs.msg import TrackingReferenceChunk
    from rosutil import ChunkInbox, Inbox, truth_inbox
    truth = truth_inbox(ros_graph)
    reference = ChunkInbox(ros_graph, TrackingReferenceChunk, '/delta/reference', REFERENCE_LAYOUT)
    status = Inbox(ros_graph, MotionStatus, '/delta/motion_status', stack_qos())
    program = UsersProgram(ros_graph, tmp_path)
    try:
        ros_graph.wait_for_nodes('a_users_program')
        _run_external(ros_graph, mode, host_stalls, truth, reference, status, program)
    finally:
        program.close()


def _run_external(ros_graph, mode, host_stalls, truth, reference, status, program):
    from rosutil import explained_by_host_stalls, spin_until, watchdog_episodes
    home = ','.join(repr(v) for v in ROBOT.home_position)
    # truth in chunks of 0.2 s: this observer's history (1,000 chunks) then holds 200 s, the whole
    # 60 s run, however far a lockstep plant runs ahead of it on a loaded machine
    ros_graph.start_module('plant', 'delta_sim.plant_node', '--ros-args', '-p', f'mode:={mode}',
                           '-p', f'start_position:={home}', '-p', 'truth_chunk:=200')
    ros_graph.start_module('controller', 'delta_control.controller_node', '--ros-args', '-p', f'mode:={mode}')
    ros_graph.start_module('trajectory', 'delta_control.trajectory_node', '--ros-args',
                           '-p', 'trajectory:=external', '-p', 'duration:=60.0')
    ros_graph.wait_for_nodes('delta_plant', 'delta_controller', 'delta_trajectory')
    newest = lambda: max((p.t[-1] for p in truth.parts if len(p)), default=-1.0)
    spin_until(ros_graph, lambda: newest() >= 0.1, what='the run under way')

    def sent(kind, points):
        n = len(status.messages) + 1
        program.send(kind, points)
        spin_until(ros_graph, lambda: len(status.messages) >= n, what=f'motion status #{n}')
        return status.messages[n - 1]

    def started(msg):
        return msg.start.sec + msg.start.nanosec * 1e-9

    joint_points = [(0.6, HOME_Q + [0.15, -0.1, 0.05]), (1.2, HOME_Q + [0.05, 0.1, -0.1])]
    cart_points = [(0.5, HOME + [0.03, 0.02, -0.01]), (1.0, HOME + [-0.02, 0.0, 0.0])]
    # lockstep: at the point's instant; realtime: the closest approach within a window around it
    # (on a busy machine the realtime loop misses periods, and the platform lags the reference)
    window = 0.0 if mode == 'lockstep' else 0.15
    # realtime: a point is not judged in a round where the plant went 10 ms or more without a
    # command in the 0.4 s before it, while the host had taken a CPU away for as long (each such
    # outage must have a host stall to explain it; docs/performance.md); the two motions are then
    # sent again, up to three more rounds, until every point has been judged once. Lockstep has no
    # such outage and runs one round.
    unjudged = {('joint', i) for i in range(2)} | {('platform', i) for i in range(2)}
    outages = []
    for round_ in range(4 if mode == 'realtime' else 1):
        first = sent('joint', joint_points)
        assert first.accepted, first.message
        if round_ == 0:
            refused = sent('joint', [(0.01, HOME_Q + 0.5)])                       # far too fast
            assert not refused.accepted and refused.kind == 'velocity_limit', refused.message
        t0 = started(first)
        spin_until(ros_graph, lambda t0=t0: newest() >= t0 + joint_points[-1][0] + 0.05, what='the joint motion done')
        second = sent('platform', cart_points)
        assert second.accepted, second.message
        t1 = started(second)
        spin_until(ros_graph, lambda t1=t1: newest() >= t1 + cart_points[-1][0] + window + 0.05,
                   what='the Cartesian motion done')
        s = truth.series()
        outages = watchdog_episodes(s, braked=True) if mode == 'realtime' else []

        r = reference.series()

        def closest(field, t, target, distance, s=s):
            near = np.flatnonzero(np.abs(s.t - t) <= max(window, 0.5e-3))
            return min(distance(s[field][i] - target) for i in near)

        def streamed(field, t, target, distance, r=r):
            """What the reference was at ``t`` (a failure tells the stream from the tracking)."""
            i = np.flatnonzero(np.abs(r.t - t) <= 0.5e-3)
            return f'reference {distance(r[field][i[0]] - target):.4g} off' if i.size else 'no reference sample'
        # the refused motion changed nothing: the joints reached the first motion's points
        for kind, field, start, points, distance, bound, said in (
                ('joint', 'joint_position', t0, joint_points, lambda e: np.max(np.abs(e)), 5e-3, first.message),
                ('platform', 'ee_position', t1, cart_points, np.linalg.norm, 1e-3, second.message)):
            for i, (t, target) in enumerate(points):
                if any(start + t - 0.4 - window <= b and a <= start + t + window for a, b in outages):
                    continue
                error = closest(field, start + t, target, distance)
                if error >= bound:
                    warned = [ln for child in ros_graph.group.children for ln in child.log_tail(200).splitlines()
                              if '[WARN]' in ln or '[ERROR]' in ln]
                    raise AssertionError(
                        f'{mode}: {field} {error:.4g} off at {start + t:.3f} s (bound {bound}, '
                        f'{streamed(field, start + t, target, distance)}); {said}; '
                        f'outages {[f"{a:.3f}-{b:.3f}" for a, b in outages]}; logs: {warned[-12:]}')
                unjudged.discard((kind, i))
        if not unjudged:
            break
    assert not unjudged, f'host stalls hit {sorted(unjudged)} in every round: {outages}'
    unexplained = explained_by_host_stalls(outages, host_stalls) if outages else None
    if unexplained is not None:
        warned = [ln for child in ros_graph.group.children for ln in child.log_tail(200).splitlines()
                  if '[WARN]' in ln or '[ERROR]' in ln]
        raise AssertionError(f'{unexplained}; outages (s of sim time) {[f"{a:.3f}-{b:.3f}" for a, b in outages]}; '
                             'what the nodes warned of:\n' + '\n'.join(warned[-20:]))


@pytest.mark.ros
@pytest.mark.slow
def test_external_motions_are_followed_in_lockstep(ros_graph, tmp_path):
    _follow_external(ros_graph, tmp_path, 'lockstep')


@pytest.mark.realtime
@pytest.mark.ros
@pytest.mark.slow
def test_external_motions_are_followed_in_realtime(ros_graph, tmp_path, host_stalls):
    _follow_external(ros_graph, tmp_path, 'realtime', host_stalls)


@pytest.mark.ros
def test_the_stream_waits_for_the_clock_publisher_before_its_first_window(ros_graph):
    """The reference is topped up on /clock: a first window sent before the node can hear the
    plant's clock ran out 0.2 s into the run on a busy machine while the plant braked."""
    from delta_description.chunks import REFERENCE_LAYOUT
    from delta_msgs.msg import TrackingReferenceChunk
    from rosgraph_msgs.msg import Clock
    from diagnostic_msgs.msg import DiagnosticArray
    from rosutil import ChunkInbox, Inbox, spin_until
    reference = ChunkInbox(ros_graph, TrackingReferenceChunk, '/delta/reference', REFERENCE_LAYOUT)
    diagnostics = Inbox(ros_graph, DiagnosticArray, '/diagnostics', 50)
    ros_graph.start_module('trajectory', 'delta_control.trajectory_node', '--ros-args', '-p', 'trajectory:=external')
    ros_graph.wait_for_nodes('delta_trajectory')
    reports = lambda: [s for m in diagnostics.messages for s in m.status if s.name.startswith('delta_trajectory:')]
    spin_until(ros_graph, lambda: ros_graph.node.count_publishers('/delta/reference') > 0,
               what='the reference publisher discovered')
    # two reports of its health (1 Hz) after that: its 0.05 s first-window timer has run many times
    n = len(reports())
    spin_until(ros_graph, lambda: len(reports()) >= n + 2, what='two diagnostics of delta_trajectory')
    last = reports()[-1]
    assert {kv.key: kv.value for kv in last.values}['samples sent'] == '0'
    assert len(reference) == 0 and last.message == 'waiting for /clock', last.message
    clock = ros_graph.node.create_publisher(Clock, '/clock', 10)     # the plant's, as far as it can tell
    spin_until(ros_graph, lambda: len(reference) > 0, what='the first window once /clock is matched')
    assert clock.get_subscription_count() >= 1
    assert reference.series().t[0] == 0.0


BRINGUP = pathlib.Path(__file__).resolve().parents[1] / 'scripts' / 'bringup.py'


@pytest.mark.ros
@pytest.mark.slow
def test_bringup_pick_place_runs_the_cycles_within_the_limits_and_the_markers_draw_its_path(tmp_path):
    import json

    from delta_description.names import MARKERS
    from delta_ident.bags import read_bag
    out, bag = tmp_path / 'metrics.json', tmp_path / 'bag'
    # the smooth leg (pick_place.path fastest: the node and bringup plan the same leg)
    proc = subprocess.run([sys.executable, str(BRINGUP), '--trajectory', 'pick_place', '--cycles', '5',
                           '--path', 'fastest', '--markers', '--record', str(bag), '--metrics-json', str(out)],
                          capture_output=True, text=True, timeout=600)
    assert proc.returncode == 0, proc.stderr[-3000:]
    assert 'cycles/min' in proc.stdout and 'time-optimal bound' in proc.stdout
    m = json.loads(out.read_text())
    assert m['trajectory'] == 'pick_place' and len(m['place_errors_mm']) == 5
    assert m['peak_torque_nm'] < ROBOT.effort_limit
    assert abs(m['cycle_time_s'] - m['cycle_time_bound_s']) <= 0.05 * m['cycle_time_bound_s']
    assert m['full_effort_bound_s'] < m['cycle_time_bound_s']
    # the markers' reference path (the viewers draw the chunks of /delta/reference whatever made
    # them) lies on the planned cycle and reaches both of its ends
    cycle = standard_cycle(ROBOT)
    plan = plan_cycle(ROBOT, DeltaDynamics(ROBOT), cycle, path='fastest')
    assert plan.path == 'smooth'
    assert m['cycle_time_bound_s'] == pytest.approx(plan.cycle_time(), rel=1e-6)
    planned = plan.reference(ROBOT, np.arange(0.0, plan.cycle_time(), 1e-4)).p
    frame = {mk.ns: mk for mk in read_bag(bag, [MARKERS])[MARKERS].messages[-1].markers}
    drawn = np.array([[pt.x, pt.y, pt.z] for pt in frame['reference'].points])
    assert len(drawn) > 100
    off_path = np.min(np.linalg.norm(drawn[:, None] - planned[None], axis=2), axis=1)
    assert off_path.max() < 1e-4, off_path.max()          # the dense sample is 0.1 ms apart
    for end in (cycle.pick, cycle.place):          # one point every 10 ms: near the arrival at rest
        assert np.min(np.linalg.norm(drawn - end, axis=1)) < 5e-5, end


def test_the_pick_place_study_runs_a_case_and_names_the_fastest_law_within_tolerance():
    from delta_experiments import pick_place_study as S
    row = S.run_case(S.Case('pd', 0.5, 'nominal', 'pybullet'))
    assert row['bound_s'] > 0 and len(S.cases()) == len(S.STUDY_PATHS) * 2 * 2 * len(S.SPEEDS) * len(__import__(
        'delta_control.law_api', fromlist=['x']).law_names())
    assert row['peak_torque_nm'] < ROBOT.effort_limit and row['max_place_error_mm'] > 0
    assert row['shape'] is None and row['path'] == 'blended'
    with pytest.raises(ValueError, match="'curved' is not one of"):
        S.cases(paths=('curved',))
    error = {('a', 0.5): 0.05, ('b', 0.5): 0.06, ('b', 0.75): 0.09}        # mm; 0.5 mm elsewhere
    # the smooth leg: 30 % more cycles a minute at each speed
    rows = [dict(row, law=law, speed=speed, engine=engine, scenario=scenario, path=path,
                 shape=None if path == 'blended' else {'ratio': 0.05, 'inner': 0.5},
                 bound_s=row['bound_s'] / (1.3 if path == 'smooth' else 1.0),
                 cycles_per_minute=row['cycles_per_minute'] * speed / 0.5 * (1.3 if path == 'smooth' else 1.0),
                 max_place_error_mm=error.get((law, speed), 0.5))
            for path in S.STUDY_PATHS for engine in S.ENGINES for scenario in S.SCENARIOS for law in 'ab'
            for speed in S.SPEEDS]
    # a row of the shape sweep: its own section, not in the verdicts
    swept = S.run_case(S.sweep_cases()[0])
    assert swept['shape'] == {'ratio': S.SWEEP_RATIOS[0], 'inner': S.SWEEP_INNER} and swept['bound_s'] < row['bound_s']
    rows.append(dict(swept, max_place_error_mm=0.01))
    assert all(v['law'] == 'b' and v['speed'] == 0.75 for v in S.verdicts(rows).values())
    text = S.report(rows, 'scripts/pick_place_study.py', 'commit x')
    assert '**b** at speed 0.75' in text and text.count('## ') == len(S.STUDY_PATHS) * 2 * 2 + 3
    assert f'| {S.SWEEP_RATIOS[0]:g} | {swept["bound_s"]:.4f} s |' in text
    assert '(23 % shorter)' in text         # 1 - 1/1.3


def test_a_motion_too_long_for_one_message_is_refused_and_a_timeline_forgets_what_is_over():
    with pytest.raises(mo.MotionRefused, match='lasts 1e\\+06 s: at most 60 s') as refused:
        _judge(_joint_msg(NAMES, [(1e6, HOME_Q)]))
    assert refused.value.kind == 'times'
    line = mo.Timeline(ROBOT, HOME_Q)
    for k in range(1, 6):
        line.splice(mo.interpolate(mo.waypoints([0.5], [HOME_Q + 0.01 * k]), float(k), line.state(float(k), mo.JOINT)))
    before = line.sample(np.array([3.2, 4.7, 5.9]))
    line.forget_before(3.2)
    assert [m.t0 for m in line.motions] == [3.0, 4.0, 5.0]       # the one under way at 3.2 and the later ones
    after = line.sample(np.array([3.2, 4.7, 5.9]))
    np.testing.assert_array_equal(before.q, after.q)


def test_an_untimed_path_to_where_the_platform_is_is_refused_not_raised():
    """What make fuzz found: a Cartesian path with every time zero whose only point is the start
    left blended_path with one point, and its ValueError reached the node's callback."""
    with pytest.raises(mo.MotionRefused) as refused:
        _judge(_cartesian_msg(['platform'], [(0.0, HOME)]))
    assert refused.value.kind == 'empty' and 'at least 2 points' in str(refused.value)
