<mujoco model="osp_knuckle_boom">
  <!-- Mirror of knuckle_boom.urdf (OSP's KnuckleBoomCrane.fmu, 20-sim; README.md here).  Body
       frame = URDF link frame.  Gravity is the harness's 9.81 m/s2, as for the URDF; the FMU's
       g_n = 9.80665 m/s2 is in knuckle_boom.map.toml, which sets it for the FMU check. -->
  <compiler angle="radian" autolimits="true" inertiafromgeom="false"/>
  <option timestep="0.001" integrator="RK4" gravity="0 0 -9.81">
    <flag contact="disable" energy="enable"/>
  </option>
  <default>
    <joint damping="0" armature="0" frictionloss="0" limited="false"/>
    <geom contype="0" conaffinity="0" group="1"/>
    <site size="0.05" group="3"/>
  </default>
  <worldbody>
    <body name="pedestal" pos="0 0 0">
      <inertial pos="0 0 1.55" mass="1524" diaginertia="1178 1265 328"/>
      <joint name="slew" type="hinge" axis="0 0 -1"/>
      <geom name="pedestal" type="cylinder" pos="0 0 1.1" size="0.4 1.1"/>
      <body name="boom" pos="0 0 2.2">
        <inertial pos="0 3.458 0" mass="2236" diaginertia="7995 7971 371"/>
        <joint name="luff" type="hinge" axis="1 0 0"/>
        <geom name="boom" type="box" pos="0 3.5 0" size="0.2 3.5 0.25"/>
        <body name="jib" pos="0 7 0">
          <inertial pos="0 2.105 0" mass="1264" diaginertia="3162 3114 129"/>
          <joint name="knuckle" type="hinge" axis="1 0 0"/>
          <geom name="jib" type="box" pos="0 2.6 0" size="0.15 2.6 0.2"/>
          <site name="tip" pos="0 5.2 0"/>
        </body>
      </body>
    </body>
  </worldbody>
</mujoco>
