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
from rclpy.parameter import Parameter
from rosgraph_msgs.msg import Clock

from delta_node_common.main import run_node
from delta_node_common.managed import OK, WARN, Diagnostics, ManagedNode
from delta_node_common.parameters import Param, ParameterError, declare
from delta_description import load_robot
from delta_description.names import CLOCK, REFERENCE, TRAJECTORY_NODE
from delta_node_common.qos import stack_qos
from delta_description.trajectories import DEFAULT_DURATION, TRAJECTORY_CHOICES, resolve_name, sample
from delta_description.chunks import REFERENCE_LAYOUT, encode, stamp_ns
from delta_msgs.msg import TrackingReferenceChunk


# the trajectory node's parameters, written once (delta_node_common.parameters)
PARAMETERS = (
    Param('trajectory', 'spiral1', 'the reference trajectory (spiral1..3, or 1..3)', choices=TRAJECTORY_CHOICES),
    Param('duration', DEFAULT_DURATION, 'length of the reference', 's', low=0.0, open_low=True, high=86_400.0),
    Param('period', 1e-3, 'sample spacing (the control period)', 's', low=1e-5, high=1.0),
    Param('lookahead', 1.0, 'how far ahead of /clock to publish (at least one period)', 's',
          low=0.0, open_low=True, high=3600.0),
    Param('chunk', 50, 'samples per message', low=1, high=100_000),
    Param('robot_file', '', 'robot YAML (empty: the reference robot)'),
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
        values = declare(self, PARAMETERS)
        reason = _lookahead_covers_a_period([Parameter(n, value=v) for n, v in values.items()])
        if reason:
            raise ParameterError(reason)
        self.values = values
        self.name_ = resolve_name(values['trajectory'])
        self.duration = float(values['duration'])
        self.period = float(values['period'])
        self.lookahead = float(values['lookahead'])
        self.chunk = values['chunk']
        self.period_ns = int(round(self.period * 1e9))
        self.last_index = int(round(self.duration / self.period))
        self.next_index = 0
        self.clock_ns = None                # the newest /clock
        Diagnostics(self, 'trajectory', self._diagnostics)

    def configure(self) -> None:
        self.robot = load_robot(self.values['robot_file'] or None)
        self.next_index = 0
        self.clock_ns = None
        self.pub = self.publisher(TrackingReferenceChunk, REFERENCE, stack_qos(topic=REFERENCE))
        # only the newest clock matters (depth 1): a backlog of 1 kHz clock messages on a busy
        # machine would make this node fall behind the time it must stay ahead of
        self.subscription(Clock, CLOCK, self._on_clock, 1)
        # the first window does not wait for /clock: the plant's first clock
        # message may go out before this node has discovered it
        self.timer(0.05, self._first_window)
        self.get_logger().info(f'streaming {self.name_} for {self.duration} s, {self.lookahead} s ahead of /clock')

    def activate(self) -> None:
        # the plan is one of time: streaming resumes at the clock's time (what was sent stays valid,
        # what fell due while inactive is skipped)
        if self.clock_ns is not None:
            self.next_index = max(self.next_index, self.clock_ns // self.period_ns)
            self._publish_until(self.clock_ns)

    def _diagnostics(self):
        sent_s = self.next_index * self.period
        values = {'trajectory': self.name_, 'samples sent': self.next_index, 'sent up to (s)': sent_s}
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
        if self.active and self.next_index == 0 and self.count_subscribers(REFERENCE) > 0:
            self._publish_until(0)

    def _on_clock(self, msg: Clock) -> None:
        self.clock_ns = stamp_ns(msg.clock)
        if self.active:
            self._publish_until(self.clock_ns)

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
