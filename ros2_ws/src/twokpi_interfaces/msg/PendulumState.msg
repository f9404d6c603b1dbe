# What the pendulum (high-level) controller sees and decides at one control instant (paper §5.2).
# header.stamp is the measurement time the decision was computed from.
std_msgs/Header header

# idle_down | idle_up | tracking | aborted | damping | settling | stale_input
# (after an abort: damping the swing, then settling, then back to idle_down)
string mode
# Name of the manoeuvre being tracked, empty when none.
string maneuver
# Time since the start of the manoeuvre (s); negative before it starts.
float64 t_rel

# Measured oscillation centre H, its velocity, pendulum direction u and suspension point S.
geometry_msgs/Vector3 h
geometry_msgs/Vector3 v_h
geometry_msgs/Vector3 u
geometry_msgs/Vector3 s

# The reference at the same instant.
geometry_msgs/Vector3 h_ref
geometry_msgs/Vector3 v_h_ref
geometry_msgs/Vector3 u_ref
float64 s_r_dot

# Errors: p = H − H^r, e = V_H − V_H^r; angle between u and u^r (rad).
geometry_msgs/Vector3 position_error
geometry_msgs/Vector3 velocity_error
float64 angle_error

# Angle of u from the upward vertical (rad): 0 upright, pi hanging.
float64 angle_from_up

# Dynamic feedback states (ξ ≈ 1, ζ) and the Cartesian velocity set-point V of S.
float64 xi
float64 zeta
geometry_msgs/Vector3 v_setpoint
