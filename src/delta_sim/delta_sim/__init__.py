"""pybullet closed-chain plant of the Delta robot, as a library and as the ROS 2 node delta_plant."""
