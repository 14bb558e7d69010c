"""Computed-torque PD, SMC and fractional-order SMC laws, Caputo operators, and the ROS 2 nodes delta_controller and delta_trajectory."""
