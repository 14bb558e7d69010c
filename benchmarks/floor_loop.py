#!/usr/bin/env python3
"""The realtime floor: the trivial loop the stack's realtime figures are measured against.

``ticker``: a sensor_msgs/JointState on an rclpy timer at the period (stock executor, the
stack's QoS and middleware profile), answered by ``echo`` in a second process with a
std_msgs/Float64MultiArray that names the state it answers (data[0] = the tick). No physics,
no control: what the middleware and the Python executor cost. The ticker judges its periods
with the plant's own delta_sim.latency.AnswerMatcher (a period is missed when its answer came
after the next tick, or never) and writes the plant's ``stats_file`` keys as JSON: measured
as the plant measures them, the echo's answer being both the command and the message naming
the state.

    floor_loop.py echo
    floor_loop.py ticker PERIOD_S DURATION_S STATS_JSON
"""
import json
import sys
import time

import rclpy
from rclpy.node import Node
from sensor_msgs.msg import JointState
from std_msgs.msg import Float64MultiArray

from delta_description.names import EFFORT_COMMANDS, JOINT_STATES
from delta_node_common.middleware import use_middleware_defaults
from delta_node_common.qos import stack_qos
from delta_sim.latency import AnswerMatcher, LatencyStats


class Echo(Node):
    def __init__(self):
        super().__init__('delta_floor_echo')
        self.pub = self.create_publisher(Float64MultiArray, EFFORT_COMMANDS, stack_qos(EFFORT_COMMANDS, publisher=True))
        qos = stack_qos()
        qos.depth = 1                               # as the realtime controller: the newest state only
        self.create_subscription(JointState, JOINT_STATES, self.on_state, qos)
        self.msg = Float64MultiArray(data=[0.0, 0.0, 0.0])

    def on_state(self, msg):
        self.msg.data[0] = float(msg.header.stamp.nanosec + 1_000_000_000 * msg.header.stamp.sec)   # exact below 2**53 ns
        self.pub.publish(self.msg)


class Ticker(Node):
    def __init__(self, period, duration):
        super().__init__('delta_floor_ticker')
        self.period, self.ticks_wanted = period, int(round(duration / period))
        self.pub = self.create_publisher(JointState, JOINT_STATES, stack_qos())
        self.create_subscription(Float64MultiArray, EFFORT_COMMANDS, self.on_answer, stack_qos())
        self.msg = JointState(name=['j1', 'j2', 'j3'], position=[0.0] * 3, velocity=[0.0] * 3, effort=[0.0] * 3)
        self.tick = 0
        self.stats = LatencyStats()
        self.answers = AnswerMatcher(self.stats)
        self.started = False
        self.timer = None

    def start(self):
        self.timer = self.create_timer(self.period, self.on_tick)

    def on_tick(self):
        if self.tick >= self.ticks_wanted:
            raise SystemExit(0)
        self.answers.tick(time.monotonic())
        self.tick += 1
        # the stamp: the tick's time on the control grid (as the plant's states carry it)
        t_ns = int(round(self.tick * self.period * 1e9))
        self.msg.header.stamp.sec, self.msg.header.stamp.nanosec = divmod(t_ns, 1_000_000_000)
        self.pub.publish(self.msg)
        self.answers.state_sent(t_ns, time.monotonic())

    def on_answer(self, msg):
        # every answer counts, also one that comes after the next tick went out: the plant's
        # latency is measured so (a late answer is a miss and a long latency, not a lost sample)
        now = time.monotonic()
        self.answers.command_taken(now)
        self.answers.answer_seen(int(msg.data[0]), now)


def main(argv):
    use_middleware_defaults()
    rclpy.init()
    if argv[0] == 'echo':
        node = Echo()
        try:
            rclpy.spin(node)
        except (KeyboardInterrupt, rclpy.executors.ExternalShutdownException):
            pass
        return 0
    period, duration, out = float(argv[1]), float(argv[2]), argv[3]
    node = Ticker(period, duration)
    executor = rclpy.executors.SingleThreadedExecutor()
    executor.add_node(node)
    while node.count_subscribers(JOINT_STATES) < 1 or node.count_publishers(EFFORT_COMMANDS) < 1:
        executor.spin_once(timeout_sec=0.05)        # the echo's endpoints matched: then start ticking
    node.start()
    try:
        while True:
            executor.spin_once(timeout_sec=0.1)
    except SystemExit:
        pass
    stats = {**node.stats.summary(), 'unanswered_at_end': node.answers.unanswered()}
    stats['answers'] = int(node.stats.hist.sum())
    with open(out, 'w') as fh:
        json.dump(stats, fh)
    node.destroy_node()
    rclpy.shutdown()
    return 0


if __name__ == '__main__':
    sys.exit(main(sys.argv[1:]))
