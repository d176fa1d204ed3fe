<mujoco model="crane">
  <!-- Mirror of models/urdf/crane.urdf (seed section 4) plus what URDF cannot hold, from
       models/crane_equipment.toml: the two hydraulic cylinders (seed section 6, Figure 13) as
       spatial tendons driven by force actuators, the slew motor, the lifting wire (seed
       section 5) as a tension-only spatial tendon, and the ball payload on a free joint.
       Body frame = URDF link frame.  Numbers: models/README.md. -->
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
    <!-- Welded to the deck: no joint, its mass does not enter the dynamics. -->
    <body name="pedestal" pos="0 0 0">
      <inertial pos="0 0 2" mass="15000" diaginertia="25000 25000 9000"/>
      <geom name="pedestal" type="cylinder" fromto="0 0 0 0 0 4" size="1"/>
      <body name="column" pos="0 0 4">
        <inertial pos="0 0 1.5" mass="12000" diaginertia="13320 13320 8640"/>
        <joint name="slew" type="hinge" axis="0 0 1"/>
        <geom name="column" type="cylinder" fromto="0 0 0 0 0 3" size="0.8"/>
        <site name="boom_cylinder_base" pos="1.2 0 0.4"/>
        <body name="boom" pos="0 0 3">
          <inertial pos="5.5 0 0" mass="9000" diaginertia="1230 108480 108750"/>
          <joint name="luff" type="hinge" axis="0 -1 0" range="-0.1 1.2"/>
          <geom name="boom" type="box" pos="6 0 0" size="6 0.4 0.5"/>
          <site name="boom_cylinder_rod" pos="3.8 0 -0.7"/>
          <site name="jib_cylinder_base" pos="8 0 -0.7"/>
          <body name="jib" pos="12 0 0">
            <inertial pos="4.5 0 0" mass="5000" diaginertia="470 41870 42030"/>
            <joint name="knuckle" type="hinge" axis="0 -1 0" range="-2.3 0.2"/>
            <geom name="jib" type="box" pos="5 0 0" size="5 0.3 0.4"/>
            <site name="jib_cylinder_rod" pos="1.4 0 -0.5"/>
            <!-- The sheave at the jib tip (URDF link jib_tip): the wire's upper end. -->
            <site name="jib_tip" pos="10 0 0"/>
          </body>
        </body>
      </body>
    </body>
    <!-- The ball payload: a solid sphere on a free joint; the wire acts through its centre, so
         its rotational dofs keep their initial (zero) velocity. -->
    <body name="payload" pos="19.90402737891614 0 -1.272478899251288">
      <freejoint name="payload_free"/>
      <inertial pos="0 0 0" mass="20000" diaginertia="5120.000000000001 5120.000000000001 5120.000000000001"/>
      <geom name="payload" type="sphere" size="0.8"/>
      <site name="payload_hook" pos="0 0 0"/>
    </body>
  </worldbody>
  <tendon>
    <!-- Lifting wire, seed section 5: k = E A / l with A = 0.6 pi d^2 / 4 [N/m], c_d = 0.25 * 2
         sqrt(m k) [N s/m]; springlength "0 L0": no spring force when slack. MuJoCo >= 4.1
         makes this a cable (smooth pull-only tension, no damping when slack); older MuJoCo
         damps it slack or taut. validate probes which law the installed engine applies. -->
    <spatial name="wire" stiffness="4071504.0790523714" damping="142679.78271381638" springlength="0 15" width="0.02">
      <site site="jib_tip"/>
      <site site="payload_hook"/>
    </spatial>
    <!-- Hydraulic cylinders, seed section 6 / Figure 13: the length between the mounts. -->
    <spatial name="boom_cylinder" width="0.1">
      <site site="boom_cylinder_base"/>
      <site site="boom_cylinder_rod"/>
    </spatial>
    <spatial name="jib_cylinder" width="0.08">
      <site site="jib_cylinder_base"/>
      <site site="jib_cylinder_rod"/>
    </spatial>
  </tendon>
  <actuator>
    <motor name="slew_motor" joint="slew" gear="1" ctrlrange="-2000000 2000000"/>
    <!-- Cylinder force [N], positive pushing (extending the cylinder). -->
    <motor name="boom_cylinder_force" tendon="boom_cylinder" gear="1" ctrlrange="-8000000 8000000"/>
    <motor name="jib_cylinder_force" tendon="jib_cylinder" gear="1" ctrlrange="-6000000 6000000"/>
  </actuator>
  <keyframe>
    <!-- Boom 0.6 rad up, jib horizontal, payload at rest at static equilibrium under the tip. -->
    <key name="home" qpos="0 0.6 -0.6 19.90402737891614 0 -1.272478899251288 1 0 0 0" qvel="0 0 0 0 0 0 0 0 0" ctrl="0 0 0"/>
  </keyframe>
</mujoco>
