"""Helpers for tests that talk to running nodes."""
import time

# Every wait in the tests is for a condition (a message, a match, a node's own signal); the
# timeout only bounds a hang, so it is generous enough for a heavily loaded machine.
from delta_bringup.graph import HANG_TIMEOUT_S as HANG_TIMEOUT  # noqa: E402

from rclpy.executors import SingleThreadedExecutor


class Inbox:
    """Collect messages of one topic; wait for a condition by spinning (no sleeps)."""

    def __init__(self, ros_graph, msg_type, topic, qos=None):
        from delta_node_common.qos import stack_qos
        self.messages = []
        self.graph = ros_graph
        ros_graph.node.create_subscription(msg_type, topic, self.messages.append, qos or stack_qos())


class ChunkInbox:
    """Collect the samples of a chunked topic (delta_description.chunks): ``len`` counts samples,
    ``series()`` joins them in time order."""

    def __init__(self, ros_graph, msg_type, topic, layout):
        from delta_description.chunks import decode
        from delta_node_common.qos import stack_qos
        self.parts = []
        ros_graph.node.create_subscription(msg_type, topic, lambda m: self.parts.append(decode(m, layout)),
                                           stack_qos(topic=topic))

    def __len__(self) -> int:
        return sum(len(p) for p in self.parts)

    def series(self):
        from delta_description.chunks import join
        return join(self.parts)


def truth_inbox(ros_graph):
    """A ChunkInbox of the plant's ground truth."""
    from delta_description.chunks import TRUTH_LAYOUT
    from delta_msgs.msg import PlantGroundTruthChunk
    return ChunkInbox(ros_graph, PlantGroundTruthChunk, '/delta/ground_truth', TRUTH_LAYOUT)


def spin_until(ros_graph, condition, timeout=HANG_TIMEOUT, what='condition'):
    executor = SingleThreadedExecutor(context=ros_graph.context)
    executor.add_node(ros_graph.node)
    deadline = time.monotonic() + timeout
    try:
        while not condition():
            if time.monotonic() > deadline:
                raise AssertionError(f'timed out after {timeout} s waiting for {what}')
            dead = ros_graph.group.exited()
            if dead:
                raise AssertionError(f'{dead[0].name} exited ({dead[0].popen.returncode}):\n{dead[0].log_tail()}')
            executor.spin_once(timeout_sec=0.05)
    finally:
        executor.remove_node(ros_graph.node)


def stamp_s(msg):
    return msg.header.stamp.sec + 1e-9 * msg.header.stamp.nanosec
