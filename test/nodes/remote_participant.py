#!/usr/bin/env python3
"""A ROS 2 participant on "another host" (run inside a network namespace by test_network.py).

With the environment it is given (domain, discovery range, static peers; Fast DDS's default
transports) it tries, until all succeed or ``window`` seconds pass, to: see the stack's nodes and
topics, match a publisher on the effort-command topic with the plant's subscription (and publish
a zero command), and read a parameter of the controller through its parameter service.
Prints one JSON line with what it reached.

    remote_participant.py WINDOW_S
"""
import json
import sys
import time

import rclpy
from rcl_interfaces.srv import GetParameters
from std_msgs.msg import Float64MultiArray

from delta_description.names import CONTROLLER_NODE, EFFORT_COMMANDS, PLANT_NODE, TRAJECTORY_NODE


def main(window: float) -> int:
    rclpy.init()        # Fast DDS defaults and the discovery settings of the environment, on purpose
    node = rclpy.create_node('delta_remote_participant')
    pub = node.create_publisher(Float64MultiArray, EFFORT_COMMANDS, 10)
    client = node.create_client(GetParameters, f'/{CONTROLLER_NODE}/get_parameters')
    reached = {'nodes': [], 'topics': [], 'command_subscribers': 0, 'controller_type': None}
    future = None
    deadline = time.monotonic() + window
    while time.monotonic() < deadline:
        rclpy.spin_once(node, timeout_sec=0.1)
        reached['nodes'] = sorted(n for n in node.get_node_names() if n.startswith('delta_') and n != node.get_name())
        reached['topics'] = sorted(t for t, _ in node.get_topic_names_and_types() if t.startswith('/delta'))
        reached['command_subscribers'] = pub.get_subscription_count()
        if reached['command_subscribers']:
            pub.publish(Float64MultiArray(data=[0.0, 0.0, 0.0]))
        if future is None and client.service_is_ready():
            future = client.call_async(GetParameters.Request(names=['controller_type']))
        if future is not None and future.done() and future.result() is not None:
            reached['controller_type'] = future.result().values[0].string_value
        # every node of the stack by name: a node's services can answer before its name is in this graph
        if ({PLANT_NODE, CONTROLLER_NODE, TRAJECTORY_NODE} <= set(reached['nodes']) and reached['topics']
                and reached['command_subscribers'] and reached['controller_type']):
            break
    reached['seconds'] = round(window - max(0.0, deadline - time.monotonic()), 2)
    print(json.dumps(reached), flush=True)
    node.destroy_node()
    rclpy.shutdown()
    return 0


if __name__ == '__main__':
    sys.exit(main(float(sys.argv[1])))
