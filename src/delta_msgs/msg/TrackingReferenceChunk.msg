# Consecutive samples of a tracking reference on the control grid, streamed by
# delta_trajectory on /delta/reference. Sample i is the reference for the (sim)
# time header.stamp + i * period. SI units; positions in the robot base frame
# (REP-103: x forward, z up, origin at the centre of the fixed base plate).
#
# Why chunks and not one message per sample: on one host each sample delivered to
# a reader in another process costs the writer 60-90 us and wakes a middleware
# thread in the reader (docs/network.md). One message per chunk of samples keeps
# the reference off the control loop's budget; the lockstep and realtime loops
# carry only one state and one command per period.

# stamp: the time of sample 0, not the time it was sent.
# frame_id: the frame of the end-effector fields (the base frame).
std_msgs/Header header

# Name of the trajectory these samples belong to (e.g. "spiral1").
string trajectory_name

# Spacing of the samples (the control period).
builtin_interfaces/Duration period

# Rows of three, sample-major: sample i is elements [3i, 3i + 3). Every field holds
# 3 n elements for a chunk of n samples. Joints in the robot file's joint order.
float64[] joint_position        # theta_d, rad
float64[] joint_velocity        # d(theta_d)/dt, rad/s
float64[] joint_acceleration    # d2(theta_d)/dt2, rad/s^2
float64[] ee_position           # p_d = (x, y, z) of the platform centre, m
float64[] ee_velocity           # m/s
float64[] ee_acceleration       # m/s^2
