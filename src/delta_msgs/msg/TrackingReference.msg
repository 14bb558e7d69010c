# One sample of a tracking reference, streamed by delta_trajectory on /delta/reference.
# SI units throughout; positions are in the robot base frame (REP-103: x forward,
# z up, origin at the centre of the fixed base plate).

# stamp: the (sim) time this reference sample is for, not the time it was sent.
# frame_id: the frame of the end-effector fields (the base frame).
std_msgs/Header header

# Name of the trajectory this sample belongs to (e.g. "spiral1").
string trajectory_name

# Joint-space reference of the three actuated joints, in the robot file's joint order.
float64[3] joint_position       # theta_d, rad
float64[3] joint_velocity       # d(theta_d)/dt, rad/s
float64[3] joint_acceleration   # d2(theta_d)/dt2, rad/s^2

# Task-space reference of the platform centre, base frame.
float64[3] ee_position          # p_d = (x, y, z), m
float64[3] ee_velocity          # m/s
float64[3] ee_acceleration      # m/s^2
