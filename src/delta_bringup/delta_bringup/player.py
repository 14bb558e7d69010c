"""Play a recorded bag back onto the ROS graph (``ros2 bag play`` is not in the wheels).

Every recorded topic (or those asked for) is republished with the stack's QoS for it
(``delta_node_common.qos``: reliable, transient-local where the stack's publishers are) and
the recorded timing: message i goes out at ``(t_i - t_0) / rate`` s after the start, where
t is the time the recorder stored (the publisher's send time). The recorded ``/clock`` (sim
time from the plant) is republished like any topic; ``--clock`` publishes ``/clock`` from the
bag's own time instead, as ``ros2 bag play --clock`` does. The serialized messages are sent as
they were recorded, never decoded and encoded again.
"""
from __future__ import annotations

import time

from delta_description.names import CLOCK
from delta_ident.bags import BagError, raw_messages
from delta_node_common.messages import message_class
from delta_node_common.qos import stack_qos


def load(path, topics=None, start_s: float = 0.0):
    """({topic: type}, messages) of the bag, the ``topics`` only (all: None), from ``start_s`` s
    after its first message. BagError for a bag that cannot be read, an asked topic it lacks,
    a message type this installation does not know, or nothing left to play."""
    types, messages = raw_messages(path)
    if topics:
        missing = [t for t in topics if t not in types]
        if missing:
            raise BagError(f'{path}: no topic {", ".join(missing)} in the bag (it has {", ".join(sorted(types))})')
        types = {t: types[t] for t in topics}
        messages = [m for m in messages if m[1] in types]
    for topic, msgtype in types.items():
        try:
            message_class(msgtype)
        except ValueError as exc:
            raise BagError(f'{path}: topic {topic}: {exc}') from None
    if not messages:
        raise BagError(f'{path}: no messages to play')
    t0 = messages[0][0]
    messages = [m for m in messages if m[0] - t0 >= start_s * 1e9]
    if not messages:
        raise BagError(f'{path}: nothing after --start {start_s} s')
    return types, messages


def recorded_urdf(messages) -> str | None:
    """The last /robot_description (the URDF the run's delta_markers published) in the bag, if any."""
    from rclpy.serialization import deserialize_message
    from std_msgs.msg import String

    from delta_description.names import ROBOT_DESCRIPTION
    found = [data for _, topic, data in messages if topic == ROBOT_DESCRIPTION]
    return deserialize_message(found[-1], String).data if found else None


class Player:
    """Publishers for the bag's topics on ``node``; :meth:`Player.play` sends the messages in time."""

    def __init__(self, node, types: dict[str, str], clock: bool = False):
        self.node = node
        self.clock = clock
        self.publishers = {}
        for topic, msgtype in types.items():
            if clock and topic == CLOCK:
                continue                    # the bag's own time is the clock instead
            self.publishers[topic] = node.create_publisher(message_class(msgtype), topic, stack_qos(topic))
        if clock:
            from rosgraph_msgs.msg import Clock
            self._clock_msg = Clock()
            self.clock_pub = node.create_publisher(Clock, CLOCK, stack_qos())

    def play(self, messages, rate: float = 1.0, stop=lambda: False, spin_once=None) -> int:
        """Send ``messages`` at ``rate`` x the recorded pace; returns how many went out. ``stop()``
        ends early (Ctrl-C); ``spin_once(timeout_s)`` serves the node while waiting."""
        t0_bag, t0 = messages[0][0], time.monotonic()
        sent = 0
        for t_ns, topic, data in messages:
            if stop():
                break
            due = t0 + (t_ns - t0_bag) * 1e-9 / rate
            while True:                      # pacing to the recorded timing, serving the node meanwhile
                wait = due - time.monotonic()
                if wait <= 0 or stop():
                    break
                if spin_once is not None:
                    spin_once(min(wait, 0.05))
                else:
                    time.sleep(min(wait, 0.05))
            if self.clock:
                self._clock_msg.clock.sec, self._clock_msg.clock.nanosec = divmod(t_ns, 1_000_000_000)
                self.clock_pub.publish(self._clock_msg)
            if topic in self.publishers:
                self.publishers[topic].publish(data)
                sent += 1
        return sent

    def subscribed(self) -> bool:
        """True when every topic's publisher has a matched subscriber."""
        return all(pub.get_subscription_count() > 0 for pub in self.publishers.values())

    def wait_for_delivery(self, timeout_s: float = 30.0) -> bool:
        """Wait until every matched reliable subscriber acknowledged what was sent (before the
        publishers go away with the process); False if one did not within ``timeout_s``."""
        from rclpy.duration import Duration
        return all(pub.wait_for_all_acked(Duration(seconds=timeout_s)) for pub in self.publishers.values())
