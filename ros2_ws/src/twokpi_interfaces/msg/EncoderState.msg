# What the robot's incremental encoders give at one measurement instant (paper §6.1).
# header.stamp is the measurement time (sim time).
std_msgs/Header header

# Joint names, in the order of every array below.
string[] name

# Signed count: the true angle is in [count, count + 1) * resolution.
int64[] count

# Angle between two electrical transitions (rad/count).
float64[] resolution

# Time of the last count transition of each joint, quantized to the transition
# clock (800 ns on the real robot). Zero when the joint has not moved yet.
builtin_interfaces/Time[] last_transition

# Direction of the last transition: +1 (count went up), -1 (down), 0 (none yet).
int8[] last_direction

# Period of the transition-timestamp clock (s).
float64 transition_clock_period
