# A planned manoeuvre sampled on a uniform grid (paper §4), enough for both controllers.
# Vector quantities are flattened row-major: sample k of a 3-vector is [3k, 3k+3).
std_msgs/Header header

# swing_up | swing_down | up_hold_down | hold_down | hold_up
string maneuver

# Sim time of sample 0; sample k is at start_time + t[k].
builtin_interfaces/Time start_time
float64 sample_period
float64 duration
float64 radius
float64 l_h
float64 g

# Times (relative to start_time) where H is in free fall (V̇_H = g) and u switches sign.
float64[] t_c
float64 s_c

# Oscillation centre H and its time derivatives up to order 4 (m, m/s, ...).
float64[] t
float64[] h
float64[] h_d1
float64[] h_d2
float64[] h_d3
float64[] h_d4

# Pendulum direction u (unit, S to H) and du/dt.
float64[] u
float64[] u_d1

# Signed arc-length rate ṡ_r = u·(A_H − g) (m/s²): −g hanging at rest, +g upright.
float64[] s_r_dot

# Suspension point S, its velocity and acceleration.
float64[] s
float64[] v_s
float64[] a_s

# Joint reference: names of all joints, angles, velocities, accelerations
# (flattened row-major, len(joint_names) per sample).
string[] joint_names
float64[] q
float64[] q_d1
float64[] q_d2

# Reference torques of the actuated joints (N·m), row-major, len(effort_joint_names) per sample.
string[] effort_joint_names
float64[] effort
