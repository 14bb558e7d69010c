"""Test helper node: answers every joint state with G(q) - Kp (q - q0) - Kd qd.

Gravity compensation from the model, plus a weak PD on the first pose seen
(which absorbs the torque a realtime watchdog zeroes when a command is late):
a minimal commander that should hold the Delta robot still. It proves that the
plant node's topics carry state and torque correctly, in lockstep and realtime.
"""
import numpy as np
import sys

from delta_node_common.main import run_node
from rclpy.node import Node
from sensor_msgs.msg import JointState
from std_msgs.msg import Float64MultiArray

from delta_description import DeltaDynamics, load_robot
from delta_description.names import EFFORT_COMMANDS, JOINT_STATES
from delta_node_common.qos import stack_qos


class GravityCommander(Node):
    def __init__(self):
        super().__init__('delta_test_gravity_commander')
        self.model = DeltaDynamics(load_robot())
        self.pub = self.create_publisher(Float64MultiArray, EFFORT_COMMANDS, stack_qos(EFFORT_COMMANDS, publisher=True))
        self.create_subscription(JointState, JOINT_STATES, self.on_state, stack_qos())

        self.q0 = None
        self.answered = None

    def on_state(self, msg):
        # each state once, as delta_controller does: the lockstep plant republishes a state left
        # unanswered, and a second answer to it would be taken as the answer to the next state
        stamp = (msg.header.stamp.sec, msg.header.stamp.nanosec)
        if self.answered is not None and stamp <= self.answered:
            return
        self.answered = stamp
        q, qd = np.array(msg.position), np.array(msg.velocity)
        if self.q0 is None:
            self.q0 = q
        G = np.array(self.model.terms(list(q), [0.0, 0.0, 0.0]).G)
        tau = G - 20.0 * (q - self.q0) - 2.0 * qd       # N m/rad, N m s/rad
        self.pub.publish(Float64MultiArray(data=[float(v) for v in tau]))


def main():
    return run_node(GravityCommander, 'delta_test_gravity_commander')


if __name__ == '__main__':
    sys.exit(main())
