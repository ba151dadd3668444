<!--
Franka Emika Panda, 7-joint arm without hand and without meshes.
Kinematics, joint limits (position, velocity, torque 87/87/87/87/12/12/12 N*m) and joint
damping from Franka's franka_description (https://github.com/frankaemika/franka_ros,
franka_description/robots/common/franka_arm.xacro and robots/panda/joint_limits.yaml),
Copyright Franka Emika GmbH, licensed under the Apache License, Version 2.0
(http://www.apache.org/licenses/LICENSE-2.0); this file is a derived work in another format.
Inertial parameters from franka_description/robots/common/inertial.yaml, which states they
are not official but the identification by C. Gaz, M. Cognetti, A. Oliva, P. Robuffo
Giordano and A. De Luca (IEEE Robotics and Automation Letters 4(4), 2019).
Gravity -9.81 m/s^2 along z. Written by ditsmc (python -m ditsmc.robots.build).
-->
<mujoco model="panda">
  <compiler angle="radian" autolimits="true"/>
  <option gravity="0.0 0.0 -9.81" timestep="0.002" integrator="RK4"/>
  <worldbody>
    <body name="panda_link0" pos="0.0 0.0 0.0" quat="1.0 0.0 0.0 0.0">
      <inertial pos="-0.041018 -0.00014 0.049974" mass="0.629769" fullinertia="0.00315 0.00388 0.004285 8.2904e-07 0.00015 8.2299e-06"/>
      <body name="panda_link1" pos="0.0 0.0 0.333" quat="1.0 0.0 0.0 0.0">
        <joint name="panda_joint1" type="hinge" axis="0.0 0.0 1.0" range="-2.8973 2.8973" damping="0.003"/>
        <inertial pos="0.003875 0.002081 -0.04762" mass="4.970684" fullinertia="0.70337 0.70661 0.009117 -0.000139 0.006772 0.019169"/>
        <body name="panda_link2" pos="0.0 0.0 0.0" quat="0.7071067811865476 -0.7071067811865475 0.0 0.0">
          <joint name="panda_joint2" type="hinge" axis="0.0 0.0 1.0" range="-1.7628 1.7628" damping="0.003"/>
          <inertial pos="-0.003141 -0.02872 0.003495" mass="0.646926" fullinertia="0.007962 0.02811 0.025995 -0.003925 0.010254 0.000704"/>
          <body name="panda_link3" pos="0.0 -0.316 0.0" quat="0.7071067811865476 0.7071067811865475 0.0 0.0">
            <joint name="panda_joint3" type="hinge" axis="0.0 0.0 1.0" range="-2.8973 2.8973" damping="0.003"/>
            <inertial pos="0.027518 0.039252 -0.066502" mass="3.228604" fullinertia="0.037242 0.036155 0.01083 -0.004761 -0.011396 -0.012805"/>
            <body name="panda_link4" pos="0.0825 0.0 0.0" quat="0.7071067811865476 0.7071067811865475 0.0 0.0">
              <joint name="panda_joint4" type="hinge" axis="0.0 0.0 1.0" range="-3.0718 -0.0698" damping="0.003"/>
              <inertial pos="-0.05317 0.104419 0.027454" mass="3.587895" fullinertia="0.025853 0.019552 0.028323 0.007796 -0.001332 0.008641"/>
              <body name="panda_link5" pos="-0.0825 0.384 0.0" quat="0.7071067811865476 -0.7071067811865475 0.0 0.0">
                <joint name="panda_joint5" type="hinge" axis="0.0 0.0 1.0" range="-2.8973 2.8973" damping="0.003"/>
                <inertial pos="-0.011953 0.041065 -0.038437" mass="1.225946" fullinertia="0.035549 0.029474 0.008627 -0.002117 -0.004037 0.000229"/>
                <body name="panda_link6" pos="0.0 0.0 0.0" quat="0.7071067811865476 0.7071067811865475 0.0 0.0">
                  <joint name="panda_joint6" type="hinge" axis="0.0 0.0 1.0" range="-0.0175 3.7525" damping="0.003"/>
                  <inertial pos="0.060149 -0.014117 -0.010517" mass="1.666555" fullinertia="0.001964 0.004354 0.005433 0.000109 -0.001158 0.000341"/>
                  <body name="panda_link7" pos="0.088 0.0 0.0" quat="0.7071067811865476 0.7071067811865475 0.0 0.0">
                    <joint name="panda_joint7" type="hinge" axis="0.0 0.0 1.0" range="-2.8973 2.8973" damping="0.003"/>
                    <inertial pos="0.010517 -0.004252 0.061597" mass="0.735522" fullinertia="0.012516 0.010027 0.004815 -0.000428 -0.001196 -0.000741"/>
                  </body>
                </body>
              </body>
            </body>
          </body>
        </body>
      </body>
    </body>
  </worldbody>
  <actuator>
    <motor name="panda_joint1_motor" joint="panda_joint1" gear="1" ctrlrange="-87.0 87.0"/>
    <motor name="panda_joint2_motor" joint="panda_joint2" gear="1" ctrlrange="-87.0 87.0"/>
    <motor name="panda_joint3_motor" joint="panda_joint3" gear="1" ctrlrange="-87.0 87.0"/>
    <motor name="panda_joint4_motor" joint="panda_joint4" gear="1" ctrlrange="-87.0 87.0"/>
    <motor name="panda_joint5_motor" joint="panda_joint5" gear="1" ctrlrange="-12.0 12.0"/>
    <motor name="panda_joint6_motor" joint="panda_joint6" gear="1" ctrlrange="-12.0 12.0"/>
    <motor name="panda_joint7_motor" joint="panda_joint7" gear="1" ctrlrange="-12.0 12.0"/>
  </actuator>
</mujoco>
