"""ROS 2 node ``delta_trajectory``: streams a reference on ``/delta/reference``.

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

import numpy as np
import rclpy  # noqa: F401 - ROS node module
from rcl_interfaces.msg import ParameterDescriptor
from rclpy.node import Node
from rosgraph_msgs.msg import Clock

from delta_node_common.main import run_node
from delta_description import load_robot
from delta_description.names import CLOCK, REFERENCE, TRAJECTORY_NODE
from delta_node_common.qos import stack_qos
from delta_description.trajectories import DEFAULT_DURATION, resolve_name, sample, trajectory_names
from delta_description.chunks import REFERENCE_LAYOUT, encode, stamp_ns
from delta_msgs.msg import TrackingReferenceChunk


class TrajectoryNode(Node):
    def __init__(self):
        super().__init__(TRAJECTORY_NODE)
        ro = lambda text: ParameterDescriptor(description=text, read_only=True)
        self.declare_parameter('trajectory', 'spiral1', ro(f'one of {", ".join(trajectory_names())} (or 1, 2, 3)'))
        self.declare_parameter('duration', DEFAULT_DURATION, ro('s'))
        self.declare_parameter('period', 1e-3, ro('sample spacing, s (the control period)'))
        self.declare_parameter('lookahead', 1.0, ro('how far ahead of /clock to publish, s'))
        self.declare_parameter('chunk', 50, ro('samples per message'))
        self.declare_parameter('robot_file', '', ro('robot YAML (empty: the reference robot)'))
        self.name_ = resolve_name(self.get_parameter('trajectory').value)
        self.duration = float(self.get_parameter('duration').value)
        self.period = float(self.get_parameter('period').value)
        self.lookahead = float(self.get_parameter('lookahead').value)
        self.chunk = int(self.get_parameter('chunk').value)
        if not (self.duration > 0 and self.period > 0 and self.lookahead >= self.period and self.chunk >= 1):
            raise ValueError('need duration > 0, period > 0, lookahead >= period and chunk >= 1')
        self.robot = load_robot(self.get_parameter('robot_file').value or None)
        self.period_ns = int(round(self.period * 1e9))
        self.last_index = int(round(self.duration / self.period))
        self.next_index = 0
        self.pub = self.create_publisher(TrackingReferenceChunk, REFERENCE, stack_qos(topic=REFERENCE))
        # only the newest clock matters (depth 1): a backlog of 1 kHz clock messages on a busy
        # machine would make this node fall behind the time it must stay ahead of
        self.create_subscription(Clock, CLOCK, self._on_clock, 1)
        # the first window does not wait for /clock: the plant's first clock
        # message may go out before this node has discovered it
        self.create_timer(0.05, self._first_window)
        self.get_logger().info(f'streaming {self.name_} for {self.duration} s, {self.lookahead} s ahead of /clock')

    def _first_window(self) -> None:
        if self.next_index == 0 and self.count_subscribers(REFERENCE) > 0:
            self._publish_until(0)

    def _on_clock(self, msg: Clock) -> None:
        self._publish_until(stamp_ns(msg.clock))

    def _publish_until(self, now: int) -> None:
        # top up once less than half the lookahead is left, up to the full lookahead, in whole
        # chunks (the kinematics is vectorized: a chunk costs about as much as one sample)
        ahead = int(self.lookahead * 1e9) // self.period_ns
        if self.next_index > now // self.period_ns + ahead // 2:
            return
        horizon = min(self.last_index, now // self.period_ns + ahead)
        while self.next_index <= horizon:
            stop = min(self.last_index, self.next_index + self.chunk - 1)
            ks = np.arange(self.next_index, stop + 1)
            ref = sample(self.robot, self.name_, ks * self.period)
            msg = TrackingReferenceChunk()
            msg.header.frame_id = self.robot.base_frame
            msg.trajectory_name = self.name_
            self.pub.publish(encode(msg, int(ks[0]) * self.period_ns, self.period_ns, ref.chunk_fields(),
                                    REFERENCE_LAYOUT))
            self.next_index = stop + 1


def main(args=None) -> int:
    return run_node(TrajectoryNode, TRAJECTORY_NODE, args)


if __name__ == '__main__':
    sys.exit(main())
