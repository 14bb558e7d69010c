"""Names of the ROS graph: topics, nodes, parameters. Defined here once.

Plain strings, no ROS import, so that the pure modules, the nodes, the
recorder, bringup and the tests all agree on them. The QoS of these topics is
ROS-specific and lives in :mod:`delta_node_common.qos`.
"""

# Topics (absolute; remap in a namespace with the usual ROS arguments)
JOINT_STATES = '/joint_states'                      # sensor_msgs/JointState, plant -> controller
EFFORT_COMMANDS = '/effort_controller/commands'     # std_msgs/Float64MultiArray, controller -> plant
REFERENCE = '/delta/reference'                      # delta_msgs/TrackingReferenceChunk (chunks.py)
CONTROLLER_STATE = '/delta/controller_state'        # delta_msgs/ControllerState
GROUND_TRUTH = '/delta/ground_truth'                # delta_msgs/PlantGroundTruthChunk (chunks.py)
CLOCK = '/clock'                                    # rosgraph_msgs/Clock
ROBOT_DESCRIPTION = '/robot_description'            # std_msgs/String, the URDF (transient-local, once)
MARKERS = '/delta/markers'                          # visualization_msgs/MarkerArray, the robot for viewers
DIAGNOSTICS = '/diagnostics'                        # diagnostic_msgs/DiagnosticArray, every node at 1 Hz
STOP_BUTTON = '/delta/stop_button'                  # std_msgs/Bool, plant: true latches the safe stop
# Motions a user sends to delta_trajectory (trajectory:=external), and what it did with each
JOINT_TRAJECTORY = '/delta/joint_trajectory'        # trajectory_msgs/JointTrajectory, the robot's joint names
CARTESIAN_TRAJECTORY = '/delta/cartesian_trajectory'  # trajectory_msgs/MultiDOFJointTrajectory, PLATFORM_JOINT
MOTION_STATUS = '/delta/motion_status'              # delta_msgs/MotionStatus, one per motion received
# The one joint of a Cartesian motion: the platform (its translation in the base frame)
PLATFORM_JOINT = 'platform'

# Services (std_srvs/srv/Trigger) of the plant's safe stop: stop latches, reset releases
STOP_SERVICE = '/delta/stop'
RESET_SERVICE = '/delta/reset'
# Every node of the stack: its publishers and subscriptions, matched peers and message counts
# (delta_msgs/srv/GetEndpoints, relative: /<node>/get_endpoints)
ENDPOINTS_SERVICE = '~/get_endpoints'
# The diagnostics' key of the plant's safe stop and its values (read by the live view)
SAFE_STOP_KEY = 'safe stop'
SAFE_STOP_LATCHED, SAFE_STOP_RELEASED = 'latched', 'released'

# Node names
PLANT_NODE = 'delta_plant'
HARDWARE_NODE = 'delta_hardware'                    # the robot's drives on a fieldbus, in the plant's place
CONTROLLER_NODE = 'delta_controller'
TRAJECTORY_NODE = 'delta_trajectory'
RECORDER_NODE = 'delta_recorder'
MARKERS_NODE = 'delta_markers'
VIEW_NODE = 'delta_view'

# Message type names as rosbag2 / ROS 2 spell them
TOPIC_TYPES = {
    JOINT_STATES: 'sensor_msgs/msg/JointState',
    EFFORT_COMMANDS: 'std_msgs/msg/Float64MultiArray',
    REFERENCE: 'delta_msgs/msg/TrackingReferenceChunk',
    CONTROLLER_STATE: 'delta_msgs/msg/ControllerState',
    GROUND_TRUTH: 'delta_msgs/msg/PlantGroundTruthChunk',
    CLOCK: 'rosgraph_msgs/msg/Clock',
    ROBOT_DESCRIPTION: 'std_msgs/msg/String',
    MARKERS: 'visualization_msgs/msg/MarkerArray',
    JOINT_TRAJECTORY: 'trajectory_msgs/msg/JointTrajectory',
    CARTESIAN_TRAJECTORY: 'trajectory_msgs/msg/MultiDOFJointTrajectory',
    MOTION_STATUS: 'delta_msgs/msg/MotionStatus',
}
# The topics a user publishes into the stack (the motions): whatever their publisher's QoS
MOTION_INPUTS = (JOINT_TRAJECTORY, CARTESIAN_TRAJECTORY)

SCENARIOS = ('nominal', 'disturbance', 'payload', 'noise')
ENGINES = ('pybullet', 'mujoco')          # the plant's physics engines (delta_sim.engines.make_plant)
INTEGRATORS = ('Euler', 'implicitfast', 'RK4')   # MuJoCo's (pybullet has one: semi-implicit Euler)
