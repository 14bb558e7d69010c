# Ground truth of the simulated plant, published by delta_plant on /delta/ground_truth.
# Not what a real robot could measure: noise-free and including the injected disturbance.

# stamp: the sim time of this state.
# frame_id: the frame of the end-effector fields (the base frame).
std_msgs/Header header

float64[3] joint_position        # true actuated joint angles theta, rad
float64[3] joint_velocity        # true joint rates, rad/s
float64[3] ee_position           # platform centre in the base frame, m
float64[3] ee_velocity           # platform centre velocity, m/s
float64[3] disturbance_torque    # injected joint disturbance d(t) this step, N m
float64[3] applied_effort        # motor torque applied (after limits), N m
float64 payload_mass             # extra mass carried by the platform, kg
# Largest distance between the two halves of any closed-loop constraint, m.
float64 loop_closure_error
