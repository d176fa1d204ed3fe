<?xml version="1.0"?>
<!-- OSP's knuckle-boom crane (KnuckleBoomCrane.fmu, 20-sim 4.7.1, MPL-2.0; README.md here),
     written from the FMU's parameters and its C sources (sources/xxmodel.c), not from a drawing.
     What the sources fix, and how it is written here:
       * slew: the FMU integrates mt0 and uses theta1 = -mt0 (Inertia_Crane\theta1); the joint
         coordinate is mt0, so the axis is -z.  The pedestal's mass m1 = 1524 kg sits on the
         slew axis at r0 = 1.55 m; only Iz1 = 328 kg m2 enters the dynamics (fixed pedestal).
       * luff: at the top of the pedestal, l0 = 2.2 m above the base, about x; theta2 from the
         horizontal (+y at theta2 = 0), up positive: I11 holds Iy2 s2^2 + Iz2 c2^2 + m2 r1^2 c2^2,
         so the boom's own frame has x = the luff axis, y = along the boom.  m2 = 2236 kg at
         r1 = 3.458 m along the boom; Ix2, Iy2, Iz2 = 7995, 7971, 371 kg m2 about the centre of
         mass (I22 adds m2 r1^2).
       * knuckle: at l1 = 7 m along the boom, about x, theta3 relative to the boom (the FMU's
         theta3 = acos(...) + 3.2074 lies in 3.66..5.51 rad over the cylinder's 2.1..3.7 m).
         m3 = 1264 kg at r2 = 2.105 m along the jib, Ix3, Iy3, Iz3 = 3162, 3114, 129 kg m2.
       * l2 = 5.2 m (the jib's length) only places the tip frame; the FMU has no tip output.
     The cylinders are not in this file: the FMU maps cylinder forces to joint torques inside
     (MTF_Actuator), and the cross-check reads those torques (knuckle_boom.map.toml). -->
<robot name="osp_knuckle_boom">
  <link name="world"/>
  <joint name="slew" type="revolute">
    <parent link="world"/>
    <child link="pedestal"/>
    <origin xyz="0 0 0" rpy="0 0 0"/>
    <axis xyz="0 0 -1"/>
    <limit lower="-3.0" upper="3.0" effort="1e6" velocity="1"/>
  </joint>
  <link name="pedestal">
    <inertial>
      <origin xyz="0 0 1.55" rpy="0 0 0"/>
      <mass value="1524.0"/>
      <inertia ixx="1178.0" ixy="0" ixz="0" iyy="1265.0" iyz="0" izz="328.0"/>
    </inertial>
  </link>
  <joint name="luff" type="revolute">
    <parent link="pedestal"/>
    <child link="boom"/>
    <origin xyz="0 0 2.2" rpy="0 0 0"/>
    <axis xyz="1 0 0"/>
    <limit lower="-0.6" upper="1.6" effort="1e7" velocity="1"/>
  </joint>
  <link name="boom">
    <inertial>
      <origin xyz="0 3.458 0" rpy="0 0 0"/>
      <mass value="2236.0"/>
      <inertia ixx="7995.0" ixy="0" ixz="0" iyy="7971.0" iyz="0" izz="371.0"/>
    </inertial>
  </link>
  <joint name="knuckle" type="revolute">
    <parent link="boom"/>
    <child link="jib"/>
    <origin xyz="0 7.0 0" rpy="0 0 0"/>
    <axis xyz="1 0 0"/>
    <limit lower="3.6" upper="5.6" effort="1e7" velocity="1"/>
  </joint>
  <link name="jib">
    <inertial>
      <origin xyz="0 2.105 0" rpy="0 0 0"/>
      <mass value="1264.0"/>
      <inertia ixx="3162.0" ixy="0" ixz="0" iyy="3114.0" iyz="0" izz="129.0"/>
    </inertial>
  </link>
  <joint name="tip_joint" type="fixed">
    <parent link="jib"/>
    <child link="tip"/>
    <origin xyz="0 5.2 0" rpy="0 0 0"/>
  </joint>
  <link name="tip"/>
</robot>
