"""The robot for viewers: marker geometry from the kinematics, and the delta_markers node."""
import numpy as np
import pytest

from delta_description import fkine, ikine, load_robot
from delta_description.kinematics import chain_frames, elbow_positions
from delta_description.markers import robot_segments

ROBOT = load_robot()


@pytest.mark.parametrize('p', [[0.0, 0.0, -0.285], [0.05, -0.03, -0.31], [-0.07, 0.06, -0.26]])
def test_every_link_ends_where_the_kinematics_put_it(p):
    q = ikine(ROBOT, p)
    s = robot_segments(ROBOT, q)
    u, v = chain_frames(ROBOT)
    elbows, motors = elbow_positions(ROBOT, q), ROBOT.base_radius * u
    attach = fkine(ROBOT, q) + ROBOT.platform_radius * u
    assert np.allclose(s['upper_arms'][:, 0], motors, atol=1e-9) and np.allclose(s['upper_arms'][:, 1], elbows, atol=1e-9)
    assert np.allclose(np.linalg.norm(s['upper_arms'][:, 1] - s['upper_arms'][:, 0], axis=1), ROBOT.upper_arm_length,
                       atol=1e-9)
    # the rods: elbow to attachment, +-w/2 along the motor axis, each of length b (the loops close)
    mid = 0.5 * (s['rods'][:3] + s['rods'][3:])
    assert np.allclose(mid[:, 0], elbows, atol=1e-9) and np.allclose(mid[:, 1], attach, atol=1e-9)
    assert np.allclose(np.linalg.norm(s['rods'][:, 1] - s['rods'][:, 0], axis=1), ROBOT.lower_arm_length, atol=1e-9)
    assert np.allclose(s['rods'][:3, 0] - s['rods'][3:, 0], ROBOT.parallelogram_width * v, atol=1e-9)
    assert np.allclose(s['platform'][:, 0], attach, atol=1e-9) and np.allclose(s['base'][:, 0, 2], 0.0)
    assert np.allclose(s['platform'][:, 0].mean(axis=0), p, atol=1e-9)      # the platform centre is p


@pytest.mark.ros
def test_the_markers_node_draws_the_plants_robot_at_30_hz_of_sim_time(ros_graph):
    from std_msgs.msg import String
    from visualization_msgs.msg import MarkerArray

    from conftest import TEST_NODES
    from delta_node_common.qos import stack_qos
    from rclpy.qos import DurabilityPolicy, QoSProfile, ReliabilityPolicy
    from rosutil import Diagnosed, Inbox, spin_until, truth_inbox, wait_until_matched
    truth = truth_inbox(ros_graph)
    diagnosed = Diagnosed(ros_graph)
    markers = Inbox(ros_graph, MarkerArray, '/delta/markers', stack_qos(topic='/delta/markers'))
    description = Inbox(ros_graph, String, '/robot_description', QoSProfile(
        depth=1, reliability=ReliabilityPolicy.RELIABLE, durability=DurabilityPolicy.TRANSIENT_LOCAL))
    ros_graph.start_module('markers', 'delta_viz.markers_node')
    ros_graph.start_module('plant', 'delta_sim.plant_node')
    ros_graph.wait_for_nodes('delta_markers', 'delta_plant')
    # the ground truth is volatile: the markers node draws from t = 0 once it matched before the run
    wait_until_matched(ros_graph, 'delta_markers', 'delta_plant')
    ros_graph.start_script('commander', TEST_NODES / 'gravity_commander.py')
    stamp = lambda m: m.markers[0].header.stamp.sec + 1e-9 * m.markers[0].header.stamp.nanosec

    def checkable() -> int:
        """Marker frames whose state this test has received as ground truth (this observer joins the
        markers late, as a viewer would: transient-local keep-last 30; the truth is a volatile stream,
        received from whenever this subscription matched the plant's)."""
        oldest = min((p.t[0] for p in truth.parts if len(p)), default=np.inf)
        newest = max((p.t[-1] for p in truth.parts if len(p)), default=-1.0)
        return sum(oldest - 1e-9 <= stamp(m) <= newest + 1e-9 for m in markers.messages)
    spin_until(ros_graph, lambda: len(markers.messages) >= 10 and description.messages and checkable() >= 5,
               what='10 marker frames, 5 of them of states received as ground truth, and the robot description')
    assert '<robot name=' in description.messages[0].data
    gt = truth.series()
    frames = sorted(markers.messages, key=stamp)
    stamps = np.array([stamp(m) for m in frames])
    # 30 Hz of sim time: frame k at the first 1 ms grid point at or after k/30 s, none twice
    every_ns = round(1e9 / 30)
    stamps_ns = [m.markers[0].header.stamp.sec * 1_000_000_000 + m.markers[0].header.stamp.nanosec for m in frames]
    grid = [-(-k * every_ns // 1_000_000) * 1_000_000 for k in range(stamps_ns[-1] // every_ns + 2)]
    assert set(stamps_ns) <= set(grid) and len(set(stamps_ns)) == len(stamps_ns)
    # the rate from the node's own counts (a busy observer misses frames of a viewer topic,
    # keep-last 30): as many frames as grid points up to its newest sample, its samples from t = 0
    # one period apart, none lost on the way to it
    def counts():
        status = diagnosed.of('delta_markers')
        return None if status is None else (int(status[2]['frames']), int(status[2]['samples']))
    spin_until(ros_graph, lambda: counts() is not None and counts()[1] >= 500, what='the markers node\'s counts')
    frames_drawn, samples = counts()
    assert frames_drawn == (samples - 1) * 1_000_000 // every_ns + 1, (frames_drawn, samples)
    checked = 0
    for frame, t in zip(frames, stamps):
        if t > gt.t[-1] + 1e-9 or t < gt.t[0] - 1e-9:
            continue            # drawn from a ground-truth chunk this test has not received
        checked += 1
        by_ns = {m.ns: m for m in frame.markers}
        assert set(by_ns) == {'base', 'upper_arms', 'rods', 'platform', 'reference', 'travelled'}
        assert all(m.header.frame_id == 'delta_base' for m in frame.markers)
        k = int(np.argmin(np.abs(gt.t - t)))
        assert abs(gt.t[k] - t) < 1e-9
        expected = robot_segments(ROBOT, gt['joint_position'][k], gt['ee_position'][k])
        for part in ('base', 'upper_arms', 'rods', 'platform'):
            pts = np.array([[p.x, p.y, p.z] for p in by_ns[part].points])
            assert np.allclose(pts, expected[part].reshape(-1, 3), atol=1e-9), part
    assert checked >= 5
