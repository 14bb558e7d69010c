"""The QoS every topic of the stack uses, and a raw-message helper: ROS-specific, so not in
:mod:`delta_description.names` (which stays plain strings).

Streams (the loop's topics, the ground truth, ``/clock``, the motions users send) are volatile,
as ROS's convention for ``/joint_states`` is: a subscriber that joins during a run gets the next
sample, the current state, not a replay of the past. What must be complete from the first sample
(the recorder, bringup's collector) subscribes before the run: bringup activates nothing until
every publisher has matched every subscription. What a late subscriber needs is transient-local:
the robot description, the status of each motion, the markers' last frames, and the reference,
which the trajectory node sends ahead of the clock (a controller started or matched after a
window went out still gets it; its writer is not in the loop's processes).
"""
from __future__ import annotations

from delta_description.names import EFFORT_COMMANDS, GROUND_TRUTH, MARKERS, MOTION_STATUS, REFERENCE, ROBOT_DESCRIPTION

# History depth of the streams (reliable, keep-last), in samples. Volatile: no late subscriber
# ever receives it; it is how far a matched reliable reader (bringup, the recorder) may fall
# behind the lockstep loop, which runs at 1,500-2,000 steps/s, before it loses a sample: the
# writer keeps a sample until it is overwritten, about 5 s of lockstep.
QOS_DEPTH = 10000
# The same for the chunked topics (reference, ground truth), in messages of 20-50 samples
CHUNK_QOS_DEPTH = 1000
CHUNKED_TOPICS = (REFERENCE, GROUND_TRUTH)
# State, not streams: transient-local with the depth a late subscriber needs
LATCHED_DEPTHS = {
    ROBOT_DESCRIPTION: 1,       # the URDF, once
    MOTION_STATUS: 100,         # the outcome of the last 100 motions received
    MARKERS: 30,                # the last few frames (each holds the paths drawn so far)
    REFERENCE: CHUNK_QOS_DEPTH,  # the plan ahead of /clock, for a controller that matches late
}
LATCHED_TOPICS = tuple(LATCHED_DEPTHS)
# Streams whose writers are transient-local and readers volatile (a volatile reader matches a
# writer of either durability, as `ros2 topic pub`'s): the commands. A lockstep plant and a
# controller started by hand (no bringup, so no start gate) match each other's endpoints one side
# at a time; the controller answers each state once, so a first answer sent before the controller's
# writer had matched the plant's reader was lost for good and the run waited forever (the plant
# resends the state, the controller does not answer a state twice). Transient-local, the plant
# gets that answer when the match completes.
WRITER_LATCHED_TOPICS = (EFFORT_COMMANDS,)


def qos_depth(topic: str | None) -> int:
    """The history depth of one of the stack's topics."""
    if topic in LATCHED_DEPTHS:
        return LATCHED_DEPTHS[topic]
    return CHUNK_QOS_DEPTH if topic in CHUNKED_TOPICS else QOS_DEPTH


def latched(topic: str | None, publisher: bool = False) -> bool:
    """Whether ``topic`` is state (transient-local) rather than a stream (volatile), for its
    ``publisher`` or its subscribers."""
    return topic in LATCHED_DEPTHS or (publisher and topic in WRITER_LATCHED_TOPICS)


def header_stamp_ns(cdr: bytes) -> int:
    """header.stamp (ns) of a serialized message whose first field is a std_msgs/Header (every
    stamped type of the stack): 4-byte CDR encapsulation, then int32 sec and uint32 nanosec,
    little-endian. Lets raw subscribers sort messages without deserializing them."""
    return (int.from_bytes(cdr[4:8], 'little', signed=True) * 1_000_000_000
            + int.from_bytes(cdr[8:12], 'little'))


def stack_qos(topic: str | None = None, publisher: bool = False):
    """The QoS of one of the stack's topics, for its subscribers or (``publisher``) its
    publishers (the recorder and the bag player too): reliable, keep-last ``qos_depth(topic)``;
    transient-local for the state topics (``LATCHED_TOPICS``) and the commands' publishers
    (``WRITER_LATCHED_TOPICS``), volatile for every other stream (``topic=None``: a stream)."""
    from rclpy.qos import DurabilityPolicy, HistoryPolicy, QoSProfile, ReliabilityPolicy
    return QoSProfile(depth=qos_depth(topic), history=HistoryPolicy.KEEP_LAST, reliability=ReliabilityPolicy.RELIABLE,
                      durability=DurabilityPolicy.TRANSIENT_LOCAL if latched(topic, publisher) else DurabilityPolicy.VOLATILE)
