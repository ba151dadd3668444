<!--
The paper's two-link arm (ditsmc.model.LinkData, TwoLinkArm.from_links): hinges about z,
links along x, gravity 9.8 m/s^2 along -y (angles from the horizontal).
URDF has no gravity field: load this URDF with load_arm(path, gravity=(0, -9.8, 0));
ditsmc.robots.load('paper') does. Written by ditsmc (python -m ditsmc.robots.build).
-->
<mujoco model="paper">
  <compiler angle="radian" autolimits="true"/>
  <option gravity="0.0 -9.8 0.0" timestep="0.002" integrator="RK4"/>
  <worldbody>
    <body name="link1" pos="0.0 0.0 0.0" quat="1.0 0.0 0.0 0.0">
      <joint name="j1" type="hinge" axis="0.0 0.0 1.0" limited="false"/>
      <inertial pos="0.5 0.0 0.0" mass="10.0" fullinertia="0.83 0.83 0.83 0.0 0.0 0.0"/>
      <body name="link2" pos="1.0 0.0 0.0" quat="1.0 0.0 0.0 0.0">
        <joint name="j2" type="hinge" axis="0.0 0.0 1.0" limited="false"/>
        <inertial pos="0.875 0.0 0.0" mass="10.0" fullinertia="1.32375 1.32375 1.32375 0.0 0.0 0.0"/>
      </body>
    </body>
  </worldbody>
  <actuator>
    <motor name="j1_motor" joint="j1" gear="1" ctrllimited="false"/>
    <motor name="j2_motor" joint="j2" gear="1" ctrllimited="false"/>
  </actuator>
</mujoco>
