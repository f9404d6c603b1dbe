# Non-geometric parameters of the 2kpi robot (paper §6.1). Geometry, inertia and joint
# limits live in urdf/twokpi.urdf only; l_h is repeated here because the pendulum loop
# needs only g and l_H (tests check it against the URDF pendulum's inertia).
g: 9.81                       # m/s^2
l_h: 0.35                     # m, oscillation centre H from the suspension point S
joint_names: [theta1, theta2, theta3, phi1, phi2]
actuated_joints: [theta1, theta2, theta3]
# rad between two electrical transitions, per joint in joint_names order
encoder_resolution: [0.000314, 0.000314, 0.000314, 0.000628, 0.000785]
transition_clock: 800.0e-9    # s, clock timestamping the encoder transitions
measurement_period: 0.004     # s
h_max_acceleration: 68.67     # m/s^2 (7 g), capacity of the manipulator at H
# Arm angles with S at O, elbow up (inverse kinematics of the URDF, checked by the tests).
q_rest: [0.08550529367820481, 0.8557774386663874, -1.8968556764797522]
