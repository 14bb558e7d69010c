# Ground truth of the simulated plant, published by delta_plant on /delta/ground_truth:
# consecutive plant states, sample i at the (sim) time header.stamp + i * period.
# Not what a real robot could measure: noise-free and including the injected
# disturbance. SI units; the end-effector in the robot base frame (REP-103).
# Chunks for the reason given in TrackingReferenceChunk.msg; the controller's own
# input, /joint_states, is one sensor_msgs/JointState per period.

# stamp: the sim time of sample 0.
# frame_id: the frame of the end-effector fields (the base frame).
std_msgs/Header header

# Spacing of the samples (the control period).
builtin_interfaces/Duration period

float64 payload_mass             # extra mass carried by the platform, kg

# Rows of three, sample-major: sample i is elements [3i, 3i + 3) (3 n elements each).
float64[] joint_position         # true actuated joint angles theta, rad
float64[] joint_velocity         # true joint rates, rad/s
float64[] ee_position            # platform centre in the base frame, m
float64[] ee_velocity            # platform centre velocity, m/s
float64[] disturbance_torque     # injected joint disturbance d(t) in the step that led to sample i, N m
float64[] applied_effort         # motor torque applied (after limits) in the step that led to sample i, N m

# One per sample: largest distance between the two halves of any closed-loop
# constraint, m (checked every few steps; the latest check).
float64[] loop_closure_error
