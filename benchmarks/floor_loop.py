#!/usr/bin/env python3
"""The realtime floor: the trivial loop the stack's realtime figures are measured against.

``ticker``: a sensor_msgs/JointState on an rclpy timer at the period (stock executor, the
stack's QoS and middleware profile), answered by ``echo`` in a second process with a
std_msgs/Float64MultiArray that names the state it answers (data[0] = the tick). No physics,
no control: what the middleware and the Python executor cost. The ticker counts the ticks at
which the previous state is still unanswered (deadline misses, as the plant counts them) and
the state-to-answer latency of every answered state, late ones included, and writes them as JSON
(the plant's ``stats_file`` keys, from the plant's own delta_sim.latency.LatencyStats): both
measured as the plant measures them.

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
from delta_sim.latency import LatencyStats


class Echo(Node):
    def __init__(self):
        super().__init__('delta_floor_echo')
        self.pub = self.create_publisher(Float64MultiArray, EFFORT_COMMANDS, stack_qos())
        qos = stack_qos(latched=False)
        qos.depth = 1                               # as the realtime controller: the newest state only
        self.create_subscription(JointState, JOINT_STATES, self.on_state, qos)
        self.msg = Float64MultiArray(data=[0.0, 0.0, 0.0])

    def on_state(self, msg):
        self.msg.data[0] = float(msg.header.stamp.nanosec + 1_000_000_000 * msg.header.stamp.sec)
        self.pub.publish(self.msg)


class Ticker(Node):
    def __init__(self, period, duration):
        super().__init__('delta_floor_ticker')
        self.period, self.ticks_wanted = period, int(round(duration / period))
        self.pub = self.create_publisher(JointState, JOINT_STATES, stack_qos())
        self.create_subscription(Float64MultiArray, EFFORT_COMMANDS, self.on_answer, stack_qos(latched=False))
        self.msg = JointState(name=['j1', 'j2', 'j3'], position=[0.0] * 3, velocity=[0.0] * 3, effort=[0.0] * 3)
        self.tick = 0
        self.sent_at = {}               # tick -> publication time, until answered (as the plant keeps them)
        self.answered = True
        self.stats = LatencyStats()
        self.started = False
        self.timer = None

    def start(self):
        self.timer = self.create_timer(self.period, self.on_tick)

    def on_tick(self):
        if self.tick >= self.ticks_wanted:
            raise SystemExit(0)
        self.stats.tick(previous_unanswered=not self.answered)
        self.tick += 1
        self.msg.header.stamp.sec, self.msg.header.stamp.nanosec = divmod(self.tick, 1_000_000_000)
        self.answered = False
        self.sent_at[self.tick] = time.perf_counter()
        if len(self.sent_at) > 1000:                # never answered: forget the oldest
            for tick in sorted(self.sent_at)[:500]:
                del self.sent_at[tick]
        self.pub.publish(self.msg)

    def on_answer(self, msg):
        # every answer counts, also one that comes after the next tick went out: the plant's
        # latency is measured so (a late answer is a miss and a long latency, not a lost sample)
        tick = int(msg.data[0])
        sent = self.sent_at.pop(tick, None)
        if sent is not None:
            self.stats.record(time.perf_counter() - sent, tick * self.period)
            if tick == self.tick:
                self.answered = True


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
    stats = node.stats.summary()
    stats['answers'] = int(node.stats.hist.sum())
    with open(out, 'w') as fh:
        json.dump(stats, fh)
    node.destroy_node()
    rclpy.shutdown()
    return 0


if __name__ == '__main__':
    sys.exit(main(sys.argv[1:]))
