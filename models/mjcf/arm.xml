<mujoco model="arm">
  <!-- Mirror of models/urdf/arm.urdf (seed section 2.3): a two-link arm in the x-z plane, both
       joints about -y (theta_1 from the horizontal, theta_2 relative to link 1).  Body frame =
       URDF link frame.  Numbers: models/README.md. -->
  <compiler angle="radian" autolimits="true" inertiafromgeom="false"/>
  <option timestep="0.001" integrator="RK4" gravity="0 0 -9.81">
    <flag contact="disable" energy="enable"/>
  </option>
  <default>
    <joint damping="0" armature="0" frictionloss="0"/>
    <geom contype="0" conaffinity="0" group="1"/>
    <site size="0.02" group="3"/>
  </default>
  <worldbody>
    <body name="link1" pos="0 0 1">
      <inertial pos="0.5 0 0" mass="3" diaginertia="0.0018 0.2509 0.2509"/>
      <joint name="shoulder" type="hinge" axis="0 -1 0" range="-3.141592653589793 3.141592653589793"/>
      <geom name="link1" type="box" pos="0.5 0 0" size="0.5 0.03 0.03"/>
      <body name="link2" pos="1 0 0">
        <inertial pos="0.4 0 0" mass="2" diaginertia="0.0008333333333333334 0.10708333333333334 0.10708333333333334"/>
        <joint name="elbow" type="hinge" axis="0 -1 0" range="-3.141592653589793 3.141592653589793"/>
        <geom name="link2" type="box" pos="0.4 0 0" size="0.4 0.025 0.025"/>
        <site name="tip" pos="0.8 0 0"/>
      </body>
    </body>
  </worldbody>
  <actuator>
    <motor name="shoulder_motor" joint="shoulder" gear="1" ctrlrange="-100 100"/>
    <motor name="elbow_motor" joint="elbow" gear="1" ctrlrange="-60 60"/>
  </actuator>
  <keyframe>
    <key name="home" qpos="0 0" qvel="0 0" ctrl="0 0"/>
  </keyframe>
</mujoco>
