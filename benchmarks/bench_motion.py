"""delta_control.motion / .timing: planning the pick-and-place cycle; refusing a motion.

Targets (issue: your own motion): a time-optimal cycle on the 1 ms grid in <= 50 ms; a refusal by
the joint-space checks within one control period (1 ms) of the message, by the dynamic check
(interpolation, inverse dynamics along the motion) in <= 50 ms. The checks are timed from the
message, as the trajectory node runs them (delta_control.trajectory_node.joint_waypoints).
"""
import pathlib
import sys

import numpy as np

sys.path.insert(0, str(pathlib.Path(__file__).parent))
from _timing import median_seconds  # noqa: E402

from builtin_interfaces.msg import Duration  # noqa: E402
from trajectory_msgs.msg import JointTrajectory, JointTrajectoryPoint  # noqa: E402

from delta_control import motion as mo  # noqa: E402
from delta_control.timing import plan_cycle, standard_cycle  # noqa: E402
from delta_control.trajectory_node import joint_waypoints  # noqa: E402
from delta_description import DeltaDynamics, ikine, load_robot  # noqa: E402


def _msg(robot, points, at_rest=False):
    msg = JointTrajectory(joint_names=list(robot.joint_names))
    for t, q in points:
        msg.points.append(JointTrajectoryPoint(positions=list(q), velocities=[0.0] * 3 if at_rest else [],
                                               time_from_start=Duration(sec=int(t), nanosec=int(round((t % 1) * 1e9)))))
    return msg


def _refusal(fn):
    try:
        fn()
    except mo.MotionRefused as exc:
        return exc.kind
    raise AssertionError('not refused')


def run():
    robot = load_robot()
    model = DeltaDynamics(robot)
    cycle = standard_cycle(robot)
    plan_cycle(robot, model, cycle)                          # the import and first call, not timed
    plan = median_seconds(lambda: plan_cycle(robot, model, cycle), repeat=5, number=1)
    home = ikine(robot, np.asarray(robot.home_position))
    # joint limit at a point: refused before any interpolation
    out_of_range = _msg(robot, [(1.0, home + 0.2), (2.0, [1.6, 0.4, 0.4])])

    def structural():
        mo.check_points(robot, joint_waypoints(robot, out_of_range))
    assert _refusal(structural) == 'joint_limit'
    # a 2 s motion that needs more than the effort limit: interpolated (cubic Hermite, every point
    # at rest) and checked on the grid; the step of 0.3 rad in 68.8 ms needs 15.5 N m
    too_hard = _msg(robot, [(1.0, home), (1.0688, home + 0.3), (2.0, home + 0.3)], at_rest=True)
    line = mo.Timeline(robot, home)

    def dynamic():
        points = joint_waypoints(robot, too_hard)
        mo.check_points(robot, points)
        mo.check(robot, model, mo.interpolate(points, 0.0, line.state(0.0, mo.JOINT)), 1e-3)
    assert _refusal(dynamic) == 'effort_limit'
    t_struct = median_seconds(lambda: _refusal(structural))
    t_dyn = median_seconds(lambda: _refusal(dynamic), repeat=5)
    return [dict(name='plan the pick-and-place cycle (TOPP-RA, 400 grid points)', value=plan * 1e3, unit='ms',
                 target='<= 50 ms', ok=plan <= 0.05),
            dict(name='refuse a motion: joint-space checks', value=t_struct * 1e6, unit='us',
                 target=f'{t_struct / 1e-3:.2f}x the 1 ms period (<= 1x)', ok=t_struct <= 1e-3),
            dict(name='refuse a motion: dynamic check of 2 s on the 1 ms grid', value=t_dyn * 1e3, unit='ms',
                 target='<= 50 ms', ok=t_dyn <= 0.05)]
