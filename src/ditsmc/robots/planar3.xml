<!--
A planar three-joint arm (ditsmc.robots.specs.planar3_spec): links 0.5, 0.4, 0.3 m,
3, 2, 1 kg, torque limits 80, 40, 15 N*m, gravity -9.81 m/s^2 along z.
Written by ditsmc (python -m ditsmc.robots.build).
-->
<mujoco model="planar3">
  <compiler angle="radian" autolimits="true"/>
  <option gravity="0.0 0.0 -9.81" timestep="0.002" integrator="RK4"/>
  <worldbody>
    <body name="link1" pos="0.0 0.0 0.0" quat="1.0 0.0 0.0 0.0">
      <joint name="joint1" type="hinge" axis="0.0 -1.0 0.0" range="-3.141592653589793 3.141592653589793"/>
      <inertial pos="0.25 0.0 0.0" mass="3.0" fullinertia="0.00135 0.063175 0.063175 0.0 0.0 0.0"/>
      <body name="link2" pos="0.5 0.0 0.0" quat="1.0 0.0 0.0 0.0">
        <joint name="joint2" type="hinge" axis="0.0 -1.0 0.0" range="-3.141592653589793 3.141592653589793"/>
        <inertial pos="0.2 0.0 0.0" mass="2.0" fullinertia="0.0009 0.027116666666666674 0.027116666666666674 0.0 0.0 0.0"/>
        <body name="link3" pos="0.4 0.0 0.0" quat="1.0 0.0 0.0 0.0">
          <joint name="joint3" type="hinge" axis="0.0 -1.0 0.0" range="-3.141592653589793 3.141592653589793"/>
          <inertial pos="0.15 0.0 0.0" mass="1.0" fullinertia="0.00045 0.007724999999999999 0.007724999999999999 0.0 0.0 0.0"/>
        </body>
      </body>
    </body>
  </worldbody>
  <actuator>
    <motor name="joint1_motor" joint="joint1" gear="1" ctrlrange="-80.0 80.0"/>
    <motor name="joint2_motor" joint="joint2" gear="1" ctrlrange="-40.0 40.0"/>
    <motor name="joint3_motor" joint="joint3" gear="1" ctrlrange="-15.0 15.0"/>
  </actuator>
</mujoco>
