<?xml version="1.0"?>
<!--
A planar three-joint arm (ditsmc.robots.specs.planar3_spec): links 0.5, 0.4, 0.3 m,
3, 2, 1 kg, torque limits 80, 40, 15 N*m, gravity -9.81 m/s^2 along z.
Written by ditsmc (python -m ditsmc.robots.build).
-->
<robot name="planar3">
  <link name="world"/>
  <link name="link1">
    <inertial>
      <origin xyz="0.25 0.0 0.0" rpy="0 0 0"/>
      <mass value="3.0"/>
      <inertia ixx="0.00135" ixy="0.0" ixz="0.0" iyy="0.063175" iyz="0.0" izz="0.063175"/>
    </inertial>
  </link>
  <joint name="joint1" type="revolute">
    <parent link="world"/>
    <child link="link1"/>
    <origin xyz="0.0 0.0 0.0" rpy="0.0 0.0 0.0"/>
    <axis xyz="0.0 -1.0 0.0"/>
    <limit effort="80.0" velocity="0" lower="-3.141592653589793" upper="3.141592653589793"/>
  </joint>
  <link name="link2">
    <inertial>
      <origin xyz="0.2 0.0 0.0" rpy="0 0 0"/>
      <mass value="2.0"/>
      <inertia ixx="0.0009" ixy="0.0" ixz="0.0" iyy="0.027116666666666674" iyz="0.0" izz="0.027116666666666674"/>
    </inertial>
  </link>
  <joint name="joint2" type="revolute">
    <parent link="link1"/>
    <child link="link2"/>
    <origin xyz="0.5 0.0 0.0" rpy="0.0 0.0 0.0"/>
    <axis xyz="0.0 -1.0 0.0"/>
    <limit effort="40.0" velocity="0" lower="-3.141592653589793" upper="3.141592653589793"/>
  </joint>
  <link name="link3">
    <inertial>
      <origin xyz="0.15 0.0 0.0" rpy="0 0 0"/>
      <mass value="1.0"/>
      <inertia ixx="0.00045" ixy="0.0" ixz="0.0" iyy="0.007724999999999999" iyz="0.0" izz="0.007724999999999999"/>
    </inertial>
  </link>
  <joint name="joint3" type="revolute">
    <parent link="link2"/>
    <child link="link3"/>
    <origin xyz="0.4 0.0 0.0" rpy="0.0 0.0 0.0"/>
    <axis xyz="0.0 -1.0 0.0"/>
    <limit effort="15.0" velocity="0" lower="-3.141592653589793" upper="3.141592653589793"/>
  </joint>
</robot>
