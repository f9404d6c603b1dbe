<?xml version="1.0"?>
<!--
  The 2kpi juggling robot: a 3-joint manipulator (yaw theta1, pitch theta2, pitch theta3)
  carrying a 2-axis passive Cardan joint (phi1, phi2) at the suspension point S, and the
  pendulum. Single source of truth for geometry, inertia and joint limits (paper §6.1).

  Frames. base_link is the world frame O: the rest position of S, z up. The pendulum swings
  in the x-z plane (y = 0). The shoulder (theta1 and theta2 axes intersect) is at
  (0.03, -0.35, 0.00) m: the arm reaches the x-z plane from -y, elbow up. Over the swing
  region of S (x in [-0.17, 0.24] m, z in [-0.04, 0.22] m) the shoulder-S distance stays in
  [0.35, 0.46] m (reach 0.60 m, theta3 between -109 and -79 deg) and S is at least 0.2 m
  off the theta1 axis, so the arm is never folded, stretched or over the yaw axis.
  Link frames: the upper arm and forearm lie along their local x; the pitch axes are -y
  so that a positive theta2 raises the arm.

  Cardan. The first axis (phi1) is fixed in the forearm and is horizontal, in the arm plane,
  pointing from S back towards the base when the arm is at rest: the phi1 joint origin
  pitches the forearm frame by the rest forearm elevation (theta2 + theta3 at rest). A
  swing in the x-z plane is then mainly a rotation about phi1, and over the whole swing
  region every direction of the x-z plane stays more than 37 deg away from that axis
  (gimbal lock is the pendulum along it). The second axis (phi2) is perpendicular, fixed in
  the gimbal. phi1 = phi2 = 0 means hanging straight down (u = -z) at the rest pose;
  positive phi1 moves the pendulum towards +x at rest.

  Masses (aluminium 2700 kg/m^3; motors with harmonic drives):
  - yaw_link: the theta2 motor, 1.2 kg, cylinder r 0.05 m, length 0.10 m along the pitch axis.
  - upper_arm: tube 40 x 2 mm, 0.32 m (0.206 kg) + the theta3 motor at the elbow, 1.0 kg,
    cylinder r 0.04 m, length 0.08 m: 1.206 kg, centre of mass 0.2926 m from the shoulder.
  - forearm: tube 30 x 1.5 mm, 0.28 m (0.102 kg) + the Cardan housing with its two encoders
    at S, 0.40 kg (sphere r 0.03 m): 0.502 kg, centre of mass 0.2517 m from the elbow.
  - cardan: the gimbal ring, nearly massless (1 g) so that it does not alter the pendulum.
  - pendulum: 0.40 m, a thin rod of 60 g (uniform) plus a 50 g bob at its tip (point mass):
    m = 0.11 kg, l_C = |SC| = 0.032/0.11 m, I_S = 0.06*0.4^2/3 + 0.05*0.4^2 = 0.0112 kg m^2,
    I_C = I_S - m l_C^2 = m l_C (l_H - l_C), so l_H = I_C/(m l_C) + l_C = 0.35 m exactly.
    About its own axis the rod (tube 8 x 0.7 mm) has 2.4e-6 kg m^2.
  Limits: peak torques of the motors at the gearbox output (tens of N m: the arm must move H
  with up to 7 g) and about 140 rpm output speed. No collision elements: the simulation
  has no contacts.
-->
<robot name="twokpi">
  <material name="grey"><color rgba="0.6 0.6 0.65 1"/></material>
  <material name="dark"><color rgba="0.2 0.2 0.25 1"/></material>
  <material name="orange"><color rgba="0.95 0.5 0.1 1"/></material>
  <material name="brass"><color rgba="0.8 0.65 0.2 1"/></material>

  <!-- The pedestal (fixed; its inertia only keeps pybullet from inventing one). -->
  <link name="base_link">
    <inertial>
      <origin xyz="0.03 -0.35 -0.33" rpy="0 0 0"/>
      <mass value="5.0"/>
      <inertia ixx="0.13" ixy="0" ixz="0" iyy="0.13" iyz="0" izz="0.004"/>
    </inertial>
    <visual>
      <origin xyz="0.03 -0.35 -0.33" rpy="0 0 0"/>
      <geometry><cylinder radius="0.04" length="0.56"/></geometry>
      <material name="dark"/>
    </visual>
  </link>

  <joint name="theta1" type="revolute">
    <parent link="base_link"/>
    <child link="yaw_link"/>
    <origin xyz="0.03 -0.35 0.0" rpy="0 0 1.5707963267948966"/>
    <axis xyz="0 0 1"/>
    <limit lower="-2.5" upper="2.5" effort="30.0" velocity="15.0"/>
  </joint>

  <link name="yaw_link">
    <inertial>
      <origin xyz="0 0 0" rpy="0 0 0"/>
      <mass value="1.2"/>
      <inertia ixx="0.00175" ixy="0" ixz="0" iyy="0.0015" iyz="0" izz="0.00175"/>
    </inertial>
    <visual>
      <origin xyz="0 0 0" rpy="1.5707963267948966 0 0"/>
      <geometry><cylinder radius="0.05" length="0.10"/></geometry>
      <material name="dark"/>
    </visual>
  </link>

  <joint name="theta2" type="revolute">
    <parent link="yaw_link"/>
    <child link="upper_arm"/>
    <origin xyz="0 0 0" rpy="0 0 0"/>
    <axis xyz="0 -1 0"/>
    <limit lower="-0.5" upper="2.6" effort="40.0" velocity="15.0"/>
  </joint>

  <link name="upper_arm">
    <inertial>
      <origin xyz="0.292638 0 0" rpy="0 0 0"/>
      <mass value="1.20629"/>
      <inertia ixx="0.00100801" ixy="0" ixz="0" iyy="0.00697557" iyz="0" izz="0.00710891"/>
    </inertial>
    <visual>
      <origin xyz="0.16 0 0" rpy="0 1.5707963267948966 0"/>
      <geometry><cylinder radius="0.02" length="0.32"/></geometry>
      <material name="grey"/>
    </visual>
    <visual>
      <origin xyz="0.32 0 0" rpy="1.5707963267948966 0 0"/>
      <geometry><cylinder radius="0.04" length="0.08"/></geometry>
      <material name="dark"/>
    </visual>
  </link>

  <joint name="theta3" type="revolute">
    <parent link="upper_arm"/>
    <child link="forearm"/>
    <origin xyz="0.32 0 0" rpy="0 0 0"/>
    <axis xyz="0 -1 0"/>
    <limit lower="-2.9" upper="0.0" effort="25.0" velocity="15.0"/>
  </joint>

  <link name="forearm">
    <inertial>
      <origin xyz="0.251658 0 0" rpy="0 0 0"/>
      <mass value="0.501533"/>
      <inertia ixx="0.000164670" ixy="0" ixz="0" iyy="0.00240486" iyz="0" izz="0.00240486"/>
    </inertial>
    <visual>
      <origin xyz="0.14 0 0" rpy="0 1.5707963267948966 0"/>
      <geometry><cylinder radius="0.015" length="0.28"/></geometry>
      <material name="grey"/>
    </visual>
    <visual>
      <origin xyz="0.28 0 0" rpy="0 0 0"/>
      <geometry><sphere radius="0.03"/></geometry>
      <material name="dark"/>
    </visual>
  </link>

  <!-- S is the origin of this joint; its pitch is the forearm elevation at rest. -->
  <joint name="phi1" type="continuous">
    <parent link="forearm"/>
    <child link="cardan"/>
    <origin xyz="0.28 0 0" rpy="0 -1.0410782378133647 0"/>
    <axis xyz="-1 0 0"/>
  </joint>

  <link name="cardan">
    <inertial>
      <origin xyz="0 0 0" rpy="0 0 0"/>
      <mass value="0.001"/>
      <inertia ixx="1e-8" ixy="0" ixz="0" iyy="1e-8" iyz="0" izz="1e-8"/>
    </inertial>
    <visual>
      <origin xyz="0 0 0" rpy="0 1.5707963267948966 0"/>
      <geometry><cylinder radius="0.012" length="0.04"/></geometry>
      <material name="orange"/>
    </visual>
  </link>

  <joint name="phi2" type="continuous">
    <parent link="cardan"/>
    <child link="pendulum"/>
    <origin xyz="0 0 0" rpy="0 0 0"/>
    <axis xyz="0 1 0"/>
  </joint>

  <!-- The rod points along -z from S; the centre of mass C is at l_C on it. -->
  <link name="pendulum">
    <inertial>
      <origin xyz="0 0 -0.290909090909091" rpy="0 0 0"/>
      <mass value="0.11"/>
      <inertia ixx="0.00189090909090909" ixy="0" ixz="0"
               iyy="0.00189090909090909" iyz="0" izz="2.4e-6"/>
    </inertial>
    <visual>
      <origin xyz="0 0 -0.2" rpy="0 0 0"/>
      <geometry><cylinder radius="0.004" length="0.40"/></geometry>
      <material name="orange"/>
    </visual>
    <visual>
      <origin xyz="0 0 -0.40" rpy="0 0 0"/>
      <geometry><sphere radius="0.0112"/></geometry>
      <material name="brass"/>
    </visual>
  </link>

  <!-- The oscillation centre H, at l_H from S (for /tf and RViz; massless). -->
  <joint name="h_point_joint" type="fixed">
    <parent link="pendulum"/>
    <child link="h_point"/>
    <origin xyz="0 0 -0.35" rpy="0 0 0"/>
  </joint>

  <link name="h_point">
    <inertial>
      <origin xyz="0 0 0" rpy="0 0 0"/>
      <mass value="0"/>
      <inertia ixx="0" ixy="0" ixz="0" iyy="0" iyz="0" izz="0"/>
    </inertial>
  </link>
</robot>
