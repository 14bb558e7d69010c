"""One robot definition of the Delta robot (geometry, inertia, joint names), URDF, kinematics, Jacobians, joint-space dynamics, regressors and reference trajectories. Pure Python/numpy."""
