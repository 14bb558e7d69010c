"""Names of the ROS graph: topics, nodes, parameters. Defined here once.

Plain strings, no ROS import, so that the pure modules, the nodes, the
recorder, bringup and the tests all agree on them.
"""

# Topics (absolute; remap in a namespace with the usual ROS arguments)
JOINT_STATES = '/joint_states'                      # sensor_msgs/JointState, plant -> controller
EFFORT_COMMANDS = '/effort_controller/commands'     # std_msgs/Float64MultiArray, controller -> plant
REFERENCE = '/delta/reference'                      # delta_msgs/TrackingReferenceChunk (chunks.py)
CONTROLLER_STATE = '/delta/controller_state'        # delta_msgs/ControllerState
GROUND_TRUTH = '/delta/ground_truth'                # delta_msgs/PlantGroundTruthChunk (chunks.py)
CLOCK = '/clock'                                    # rosgraph_msgs/Clock

# Node names
PLANT_NODE = 'delta_plant'
CONTROLLER_NODE = 'delta_controller'
TRAJECTORY_NODE = 'delta_trajectory'
RECORDER_NODE = 'delta_recorder'

# Message type names as rosbag2 / ROS 2 spell them
TOPIC_TYPES = {
    JOINT_STATES: 'sensor_msgs/msg/JointState',
    EFFORT_COMMANDS: 'std_msgs/msg/Float64MultiArray',
    REFERENCE: 'delta_msgs/msg/TrackingReferenceChunk',
    CONTROLLER_STATE: 'delta_msgs/msg/ControllerState',
    GROUND_TRUTH: 'delta_msgs/msg/PlantGroundTruthChunk',
    CLOCK: 'rosgraph_msgs/msg/Clock',
}

CONTROLLER_TYPES = ('pd', 'smc', 'fosmc')
SCENARIOS = ('nominal', 'disturbance', 'payload', 'noise')

# History depth of every topic of the stack (reliable, keep-last). Deep, so that a
# slower observer (bringup, the recorder) loses nothing while the lockstep loop runs
# at full speed: the writers keep this many samples for it.
QOS_DEPTH = 10000
# The same for the chunked topics (reference, ground truth), in messages: 1,000 chunks of
# 20-50 samples are 20-50 s of the run, and the history stops growing after that long
CHUNK_QOS_DEPTH = 1000
CHUNKED_TOPICS = (REFERENCE, GROUND_TRUTH)


def qos_depth(topic: str) -> int:
    """The history depth of one of the stack's topics (QOS_DEPTH, or CHUNK_QOS_DEPTH for chunks)."""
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
    controller's state input) pass ``latched=False``. (Imports rclpy when called.)
    """
    from rclpy.qos import DurabilityPolicy, HistoryPolicy, QoSProfile, ReliabilityPolicy
    return QoSProfile(depth=qos_depth(topic), history=HistoryPolicy.KEEP_LAST, reliability=ReliabilityPolicy.RELIABLE,
                      durability=DurabilityPolicy.TRANSIENT_LOCAL if latched else DurabilityPolicy.VOLATILE)
