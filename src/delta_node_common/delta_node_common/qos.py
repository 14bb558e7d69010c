"""The QoS every topic of the stack uses, and a raw-message helper: ROS-specific, so not in
:mod:`delta_description.names` (which stays plain strings)."""
from __future__ import annotations

from delta_description.names import CLOCK, GROUND_TRUTH, MARKERS, MOTION_INPUTS, REFERENCE

# History depth of every topic of the stack (reliable, keep-last). Deep, so that a
# slower observer (bringup, the recorder) loses nothing while the lockstep loop runs
# at full speed: the writers keep this many samples for it.
QOS_DEPTH = 10000
# The same for the chunked topics (reference, ground truth), in messages: 1,000 chunks of
# 20-50 samples are 20-50 s of the run, and the history stops growing after that long
CHUNK_QOS_DEPTH = 1000
CHUNKED_TOPICS = (REFERENCE, GROUND_TRUTH)
# The markers: a late viewer needs the last few frames only (each holds the paths drawn so far)
MARKERS_QOS_DEPTH = 30


def qos_depth(topic: str | None) -> int:
    """The history depth of one of the stack's topics (QOS_DEPTH; CHUNK_QOS_DEPTH for chunks,
    MARKERS_QOS_DEPTH for the markers)."""
    if topic == MARKERS:
        return MARKERS_QOS_DEPTH
    return CHUNK_QOS_DEPTH if topic in CHUNKED_TOPICS else QOS_DEPTH


def header_stamp_ns(cdr: bytes) -> int:
    """header.stamp (ns) of a serialized message whose first field is a std_msgs/Header (every
    stamped type of the stack): 4-byte CDR encapsulation, then int32 sec and uint32 nanosec,
    little-endian. Lets raw subscribers sort messages without deserializing them."""
    return (int.from_bytes(cdr[4:8], 'little', signed=True) * 1_000_000_000
            + int.from_bytes(cdr[8:12], 'little'))


def stack_qos(latched: bool = True, topic: str | None = None):
    """The QoS of the stack's topics: reliable, keep-last ``qos_depth(topic)`` and, for publishers
    (``latched``), transient-local, so that an observer that joins late (bringup, the
    recorder, ``ros2 topic echo --qos-durability transient_local``) still receives the
    run from its first sample. Subscribers that must not see old samples (the
    controller's state input) pass ``latched=False``.
    """
    from rclpy.qos import DurabilityPolicy, HistoryPolicy, QoSProfile, ReliabilityPolicy
    return QoSProfile(depth=qos_depth(topic), history=HistoryPolicy.KEEP_LAST, reliability=ReliabilityPolicy.RELIABLE,
                      durability=DurabilityPolicy.TRANSIENT_LOCAL if latched else DurabilityPolicy.VOLATILE)


def recorded_qos(topic: str):
    """The QoS the recorder takes ``topic`` with and the bag player gives it back: the stack's,
    transient-local except ``/clock`` (volatile, as the plant publishes it) and the motions users
    send (volatile: it matches a reliable publisher of either durability, as ``ros2 topic pub``'s)."""
    return stack_qos(latched=topic != CLOCK and topic not in MOTION_INPUTS, topic=topic)
