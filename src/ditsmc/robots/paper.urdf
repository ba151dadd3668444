<?xml version="1.0"?>
<!--
The paper's two-link arm (ditsmc.model.LinkData, TwoLinkArm.from_links): hinges about z,
links along x, gravity 9.8 m/s^2 along -y (angles from the horizontal).
URDF has no gravity field: load this URDF with load_arm(path, gravity=(0, -9.8, 0));
ditsmc.robots.load('paper') does. Written by ditsmc (python -m ditsmc.robots.build).
-->
<robot name="paper">
  <link name="world"/>
  <link name="link1">
    <inertial>
      <origin xyz="0.5 0.0 0.0" rpy="0 0 0"/>
      <mass value="10.0"/>
      <inertia ixx="0.83" ixy="0.0" ixz="0.0" iyy="0.83" iyz="0.0" izz="0.83"/>
    </inertial>
  </link>
  <joint name="j1" type="continuous">
    <parent link="world"/>
    <child link="link1"/>
    <origin xyz="0.0 0.0 0.0" rpy="0.0 0.0 0.0"/>
    <axis xyz="0.0 0.0 1.0"/>
  </joint>
  <link name="link2">
    <inertial>
      <origin xyz="0.875 0.0 0.0" rpy="0 0 0"/>
      <mass value="10.0"/>
      <inertia ixx="1.32375" ixy="0.0" ixz="0.0" iyy="1.32375" iyz="0.0" izz="1.32375"/>
    </inertial>
  </link>
  <joint name="j2" type="continuous">
    <parent link="link1"/>
    <child link="link2"/>
    <origin xyz="1.0 0.0 0.0" rpy="0.0 0.0 0.0"/>
    <axis xyz="0.0 0.0 1.0"/>
  </joint>
</robot>
