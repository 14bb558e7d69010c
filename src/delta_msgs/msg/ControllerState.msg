# Internal state of delta_controller for one control tick, on /delta/controller_state.
# Joint arrays are in the robot file's joint order.

# stamp: the stamp of the joint state this tick answered.
std_msgs/Header header

# Active control law: "pd", "smc" or "fosmc".
string controller_type

float64[3] error              # e = theta - theta_d, rad
float64[3] error_rate         # de/dt = theta_dot - theta_dot_d, rad/s
# Sliding surface s (rad/s): smc s = de/dt + lambda e, fosmc s = de/dt + D^alpha e + Kp e; pd reports
# s = de/dt + (Kp/Kd) e (the PD error dynamics e'' + Kd e' + Kp e = 0 divided by Kd) for comparison.
float64[3] sliding_surface
# Fractional term D^alpha e (Caputo), rad/s^alpha; zero for pd and smc.
float64[3] fractional_term
float64[3] effort             # commanded joint torque after saturation, N m
bool[3] saturated             # true where the law asked for more than the effort limit

# Stamp of the reference sample that was used (equal to header.stamp in lockstep).
builtin_interfaces/Time reference_stamp
# Inputs dropped since start. States: NaN/inf, wrong length, stale or duplicated stamps.
# Reference: each non-finite sample of a chunk, and each malformed chunk (counted once).
uint32 dropped_state
uint32 dropped_reference
