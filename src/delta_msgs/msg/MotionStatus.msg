# What delta_trajectory did with a motion it received, on /delta/motion_status (one message per
# motion, transient-local: a late subscriber still gets the last ones).

# stamp: when the node decided (sim time); frame_id: the robot's base frame.
std_msgs/Header header

# The topic the motion came on ("/delta/joint_trajectory", "/delta/cartesian_trajectory").
string source
# How many motions this node has received so far, this one included (1, 2, ...).
uint32 sequence

bool accepted
# Accepted: "accepted". Refused: what is wrong, one of delta_control.motion.REFUSALS
# (inactive, empty, joint_names, size, non_finite, times, start, end_velocity, workspace, singularity,
# joint_limit, velocity_limit, acceleration_limit, effort_limit).
string kind
# One line saying what was wrong (or what will be done), the same line the node logs.
string message

# Accepted: when the motion starts and how long it lasts (s); the last point is held after it.
builtin_interfaces/Time start
float64 duration
# Accepted: the largest joint torque the model predicts along it, N m.
float64 peak_effort
