<mujoco model="pendulum">
  <!-- Mirror of models/urdf/pendulum.urdf (seed section 2.2): a uniform rod m = 2 kg, l = 1 m,
       hinged at (0, 0, 1.5) about +y, theta = 0 hanging down.  Body frame = URDF link frame.
       Numbers: models/README.md. -->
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
    <body name="rod" pos="0 0 1.5">
      <inertial pos="0 0 -0.5" mass="2" diaginertia="0.16666666666666666 0.16666666666666666 0.0001"/>
      <joint name="hinge" type="hinge" axis="0 1 0" range="-6.283185307179586 6.283185307179586"/>
      <geom name="rod" type="capsule" fromto="0 0 0 0 0 -1" size="0.02"/>
      <site name="tip" pos="0 0 -1"/>
    </body>
  </worldbody>
  <actuator>
    <!-- Figures 8-9: a torque on the hinge [N m] (URDF effort limit 50 N m). -->
    <motor name="hinge_motor" joint="hinge" gear="1" ctrlrange="-50 50"/>
  </actuator>
  <keyframe>
    <key name="home" qpos="0" qvel="0" ctrl="0"/>
  </keyframe>
</mujoco>
