# The Delta robot: the one source of truth for geometry, inertia, actuators and
# names. Everything else (kinematics, dynamics, URDF, plant, controllers) reads
# this file through delta_description.load_robot().
#
# Units: SI (m, kg, kg m^2, rad, N m, s). Frames (REP-103): the base frame
# "delta_base" has its origin at the centre of the fixed base plate, z up; the
# platform hangs below it (z ~ -0.285 m at home). Chain i's motor sits at
# R*(cos phi_i, sin phi_i, 0) with its axis along (-sin phi_i, cos phi_i, 0);
# theta_i > 0 turns the upper arm below the horizontal (theta_i = 0: arm
# horizontal, pointing radially outward).
name: delta_reference

# Actuated joints, in the order used by every array and message of the stack.
joint_names: [delta_joint_1, delta_joint_2, delta_joint_3]
base_frame: delta_base

geometry:
  chain_angles: [0.0, 2.0943951023931953, 4.1887902047863905]  # phi_i, rad (0, 120, 240 deg)
  base_radius: 0.12          # R: base centre to motor axis, m
  platform_radius: 0.04      # r: platform centre to the lower-arm attachment, m
  upper_arm_length: 0.18     # a: motor axis to elbow, m
  lower_arm_length: 0.35     # b: elbow to platform, m (parallelogram rod length)
  parallelogram_width: 0.05  # distance between the two rods of a lower arm, m (plant only)

inertia:
  upper_arm:
    mass: 0.10               # kg
    com_distance: 0.09       # motor axis to centre of mass, m (uniform rod: a/2)
    inertia_com: 2.7e-4      # about the COM, parallel to the motor axis, kg m^2 (m a^2/12)
  lower_arm:
    mass: 0.05               # the rod pair together, kg
  platform:
    mass: 0.10               # kg
    inertia_com: [1.0e-4, 1.0e-4, 2.0e-4]  # principal moments about the COM, kg m^2
  motor_inertia: 0.035       # reflected rotor+gear inertia per actuator, about its axis, kg m^2

actuators:
  effort_limit: 15.0         # |tau_i| <= effort_limit, N m
  velocity_limit: 10.0       # |theta_dot_i| a motion may ask, rad/s (optional: none if absent)
  acceleration_limit: 400.0  # |theta_ddot_i| a motion may ask, rad/s^2 (optional)
  viscous_friction: 0.0      # tau_f = viscous * theta_dot, N m s/rad
  coulomb_friction: 0.0      # tau_f = coulomb * sign(theta_dot), N m

joint_limits:
  lower: -1.2                # rad (arm above horizontal)
  upper: 1.5                 # rad (arm below horizontal)

gravity: 9.81                # m/s^2, along -z of the base frame

# Home: the platform position (base frame, m) the plant starts at by default and
# the centre of spiral 1.
home_position: [0.0, 0.0, -0.285]
