"""ROS 2 node ``delta_markers``: the robot for RViz and Foxglove, live and in recorded bags.

Publishes ``/delta/markers``
(visualization_msgs/MarkerArray, frame ``delta_base``, REP-103) at ``rate`` Hz
of sim time: the base triangle, the upper arms, the parallelogram rods and the
platform (``delta_description.markers``: the same kinematics as the plant and
the controller), the reference path and the path actually travelled. It
follows the plant's ``/delta/ground_truth`` and the trajectory's
``/delta/reference`` (chunks) in its own process, so the control loop does not
wait for it; each MarkerArray is stamped with the sim time of the state it draws.
"""
from __future__ import annotations

import delta_node_common  # noqa: F401 - first: an incomplete install then ends in one clear line

import rclpy  # noqa: F401 - ROS node module
from geometry_msgs.msg import Point
from rclpy.node import Node
from visualization_msgs.msg import Marker, MarkerArray

from delta_description import load_robot
from delta_description.chunks import REFERENCE_LAYOUT, TRUTH_LAYOUT, ChunkError, decode
from delta_description.markers import PARTS, STYLE, robot_segments
from delta_description.names import GROUND_TRUTH, MARKERS, MARKERS_NODE, REFERENCE
from delta_msgs.msg import PlantGroundTruthChunk, TrackingReferenceChunk
from delta_node_common.main import run_node
from delta_node_common.managed import OK, Diagnostics, StackPublisher, serve_endpoints
from delta_node_common.parameters import Param, declare
from delta_node_common.qos import stack_qos
from delta_node_common.throttle import ThrottledLogger

# the markers node's parameters, written once (delta_node_common.parameters)
PARAMETERS = (
    Param('rate', 30.0, 'markers per second of sim time', 'Hz', low=0.1, high=1000.0),
    Param('path_points', 1000, 'points kept of each path (reference and travelled)', low=2, high=1_000_000),
    Param('path_every', 10, 'one path point every this many samples', low=1, high=100_000),
    Param('robot_file', '', 'robot YAML (empty: the reference robot)'),
)


def _point(xyz) -> Point:
    return Point(x=float(xyz[0]), y=float(xyz[1]), z=float(xyz[2]))


class MarkersNode(Node):
    def __init__(self):
        super().__init__(MARKERS_NODE)
        self._say = ThrottledLogger(self.get_logger())     # throttled lines without rclpy's per-call cost
        values = declare(self, PARAMETERS)
        self.robot = load_robot(values['robot_file'] or None)
        self.every_ns = int(round(1e9 / values['rate']))
        self.path_points, self.path_every = values['path_points'], values['path_every']
        # counted (bringup checks a recording against it); always on: this node is not managed
        self.pub = self.create_publisher(MarkerArray, MARKERS, stack_qos(topic=MARKERS), publisher_class=StackPublisher)
        self.pub.on_activate(None)
        serve_endpoints(self)
        Diagnostics(self, 'markers', lambda: (OK, f'{self.pub.published} frames', {
            'frames': self.pub.published, 'samples': self.samples, 'dropped chunks': self.dropped}))
        self.next_ns = 0
        self.samples = 0
        self.travelled: list[Point] = []
        self.reference: list[Point] = []
        self.dropped = 0
        self.create_subscription(PlantGroundTruthChunk, GROUND_TRUTH, self._on_truth, stack_qos(topic=GROUND_TRUTH))
        self.create_subscription(TrackingReferenceChunk, REFERENCE, self._on_reference, stack_qos(topic=REFERENCE))
        self.get_logger().info(f'markers up: {values["rate"]} Hz of sim time on {MARKERS}')

    def _decode(self, msg, layout):
        try:
            return decode(msg, layout)
        except ChunkError as exc:
            self.dropped += 1
            self._say.warn('dropped chunk', f'dropped chunk #{self.dropped}: {exc}')
            return None

    def _on_reference(self, msg) -> None:
        chunk = self._decode(msg, REFERENCE_LAYOUT)
        if chunk is None:
            return
        for i in range(0, len(chunk), self.path_every):
            self.reference.append(_point(chunk['ee_position'][i]))
        del self.reference[:-self.path_points]

    def _on_truth(self, msg) -> None:
        chunk = self._decode(msg, TRUTH_LAYOUT)
        if chunk is None:
            return
        for i, t_ns in enumerate(chunk.t_ns):
            if self.samples % self.path_every == 0:
                self.travelled.append(_point(chunk['ee_position'][i]))
            self.samples += 1
            if t_ns >= self.next_ns:
                # on the grid next_ns = k / rate: the mean rate is exact, the spacing a whole number of periods
                self.next_ns += self.every_ns * (1 + (int(t_ns) - self.next_ns) // self.every_ns)
                self.pub.publish(self.markers(int(t_ns), chunk['joint_position'][i], chunk['ee_position'][i]))
        del self.travelled[:-self.path_points]

    def markers(self, t_ns: int, q, p) -> MarkerArray:
        out = MarkerArray()
        segments = robot_segments(self.robot, q, p)
        lines = [(name, Marker.LINE_LIST, [_point(x) for seg in segments[name] for x in seg]) for name in PARTS]
        lines += [('reference', Marker.LINE_STRIP, self.reference), ('travelled', Marker.LINE_STRIP, self.travelled)]
        for k, (name, kind, points) in enumerate(lines):
            m = Marker(ns=name, id=k, type=kind, action=Marker.ADD, points=list(points))
            m.header.frame_id = self.robot.base_frame
            m.header.stamp.sec, m.header.stamp.nanosec = divmod(t_ns, 1_000_000_000)
            m.pose.orientation.w = 1.0
            (m.color.r, m.color.g, m.color.b), m.scale.x = STYLE[name]
            m.color.a = 1.0
            out.markers.append(m)
        return out


def main(args=None) -> int:
    return run_node(MarkersNode, MARKERS_NODE, args)


if __name__ == '__main__':
    raise SystemExit(main())
