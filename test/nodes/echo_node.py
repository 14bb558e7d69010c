"""Test helper node: echoes delta_msgs messages from one topic to another.

/echo_in/<kind> -> /echo_out/<kind> for kind in reference, controller_state,
ground_truth. Used to prove the custom messages cross process boundaries.
"""
import sys

from delta_node_common.main import run_node
from rclpy.node import Node
from rclpy.qos import DurabilityPolicy, QoSProfile, ReliabilityPolicy

from delta_msgs.msg import ControllerState, PlantGroundTruthChunk, TrackingReferenceChunk

KINDS = {'reference': TrackingReferenceChunk, 'controller_state': ControllerState,
         'ground_truth': PlantGroundTruthChunk}


# transient local both ways (the stack's streams are volatile): see Echo
ECHO_QOS = QoSProfile(depth=10, reliability=ReliabilityPolicy.RELIABLE, durability=DurabilityPolicy.TRANSIENT_LOCAL)


class Echo(Node):
    def __init__(self):
        super().__init__('delta_test_echo')
        # transient local both ways: a sample sent before both ends of a topic have matched
        # (the graph shows the endpoints a little before the protocol matches them) is not lost
        qos = ECHO_QOS
        self._pubs = {}
        for kind, msg_type in KINDS.items():
            pub = self.create_publisher(msg_type, f'/echo_out/{kind}', qos)
            self._pubs[kind] = pub
            self.create_subscription(msg_type, f'/echo_in/{kind}', pub.publish, qos)


def main():
    return run_node(Echo, 'delta_test_echo')


if __name__ == '__main__':
    sys.exit(main())
