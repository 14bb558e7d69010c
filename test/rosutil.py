"""Helpers for tests that talk to running nodes."""
import time

import numpy as np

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


class Diagnosed:
    """Every DiagnosticStatus seen on /diagnostics (a plain rclpy subscriber), by name."""

    def __init__(self, ros_graph):
        from diagnostic_msgs.msg import DiagnosticArray
        self.latest = {}
        ros_graph.node.create_subscription(DiagnosticArray, '/diagnostics', self._take, 50)

    def _take(self, msg):
        for status in msg.status:
            self.latest[status.name] = (status.level[0] if isinstance(status.level, bytes) else status.level,
                                        status.message, {kv.key: kv.value for kv in status.values})

    def of(self, node):
        return next((v for k, v in self.latest.items() if k.startswith(node + ':')), None)


def wait_until_matched(ros_graph, *nodes):
    """Block until every endpoint of ``nodes`` (each serves ~/get_endpoints) has matched all its
    peers among them: bringup's start gate, for a test that starts the nodes itself. The streams
    are volatile: a subscriber matched after the run started misses its start."""
    from delta_bringup.supervisor import Supervisor

    def abort():
        dead = ros_graph.group.exited()
        return f'{dead[0].name} exited ({dead[0].popen.returncode}):\n{dead[0].log_tail()}' if dead else None
    Supervisor(ros_graph.node, [], nodes, abort).wait_until_matched(timeout=HANG_TIMEOUT)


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
                # what the nodes said last tells a hang from a slow machine
                tails = '\n'.join(f'--- {child.name}:\n{child.log_tail(8)}' for child in ros_graph.group.children)
                raise AssertionError(f'timed out after {timeout} s waiting for {what}\n{tails}')
            dead = ros_graph.group.exited()
            if dead:
                raise AssertionError(f'{dead[0].name} exited ({dead[0].popen.returncode}):\n{dead[0].log_tail()}')
            executor.spin_once(timeout_sec=0.05)
    finally:
        executor.remove_node(ros_graph.node)


def stamp_s(msg):
    return msg.header.stamp.sec + 1e-9 * msg.header.stamp.nanosec


def watchdog_episodes(series, shortest_s: float = 0.01, braked: bool = False) -> list[tuple[float, float]]:
    """(first, last) times of each run of at least ``shortest_s`` in which the plant's watchdog
    applied zero torque, no command having come in time: applied effort exactly zero on every
    joint while the joints move (a law's torque is never exactly zero on all three). With
    ``braked`` also the periods the brakes held after the first commanded one (zero effort, joints
    at rest), for a run that must never brake; without, a deliberate hold (a deactivation, the end
    of the reference) is not an outage. Shorter runs are the ordinary misses of realtime and move
    the platform by less than half a millimetre."""
    zero = np.all(series['applied_effort'] == 0.0, axis=1)
    if braked:
        commanded = np.flatnonzero(~zero)
        if commanded.size:
            zero[:commanded[0]] = False
    else:
        zero &= np.any(series['joint_velocity'] != 0.0, axis=1)
    idx = np.flatnonzero(zero)
    if idx.size == 0:
        return []
    breaks = np.flatnonzero(np.diff(idx) > 1)
    starts, ends = np.r_[idx[0], idx[breaks + 1]], np.r_[idx[breaks], idx[-1]]
    return [(float(series.t[a]), float(series.t[b])) for a, b in zip(starts, ends)
            if series.t[b] - series.t[a] >= shortest_s]


def after_an_outage(t: float, outages, recovery_s: float = 0.5) -> bool:
    """Whether time ``t`` lies in an outage of ``watchdog_episodes`` or the ``recovery_s`` after it."""
    return any(a <= t <= b + recovery_s for a, b in outages)


def explained_by_host_stalls(episodes, host_stalls) -> str | None:
    """None when every watchdog episode can be the host's: each needs a CPU taken away for at least
    as long as the controller went unanswered (delta_node_common.host_stalls); else what is not."""
    stalls = sorted((s.duration_ns * 1e-9 for s in host_stalls.stalls), reverse=True)
    lengths = sorted((b - a for a, b in episodes), reverse=True)
    # the longest episodes against the longest stalls; 3 periods of the watchdog's patience, 5 ms of slack
    unexplained = [f'{length * 1e3:.0f} ms' for i, length in enumerate(lengths)
                   if i >= len(stalls) or length > stalls[i] + 0.005]
    if unexplained:
        return (f'the plant went without commands for {", ".join(unexplained)} that no host stall explains '
                f'(host stalls: {", ".join(f"{s * 1e3:.0f} ms" for s in stalls) or "none"})')
    return None
