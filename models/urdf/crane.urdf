<?xml version="1.0"?>
<!-- Seed section 4: a 3-DOF knuckle-boom crane.  slew about the vertical z axis; luff (boom) and
     knuckle (jib) about horizontal axes (-y in the link frames, so a positive angle raises the
     link).  Each link frame has its x axis along the link and its principal axes of inertia
     aligned with the frame; every centre of mass lies on the link axis, as the seed assumes, so
     its closed-form M(theta) applies.  theta_2 is the boom elevation above the horizontal and
     theta_3 the jib angle relative to the boom.  Numbers and their sources: models/README.md.
     Cylinders, wire and payload: models/crane_equipment.toml. -->
<robot name="crane">
  <link name="world"/>
  <joint name="pedestal_joint" type="fixed">
    <parent link="world"/>
    <child link="pedestal"/>
    <origin xyz="0 0 0" rpy="0 0 0"/>
  </joint>
  <!-- The pedestal is welded to the deck: its mass merges into the fixed base and does not
       enter the dynamics. -->
  <link name="pedestal">
    <inertial>
      <origin xyz="0 0 2.0" rpy="0 0 0"/>
      <mass value="15000"/>
      <inertia ixx="25000" ixy="0" ixz="0" iyy="25000" iyz="0" izz="9000"/>
    </inertial>
  </link>
  <joint name="slew" type="continuous">
    <parent link="pedestal"/>
    <child link="column"/>
    <origin xyz="0 0 4.0" rpy="0 0 0"/>
    <axis xyz="0 0 1"/>
    <limit effort="2.0e6" velocity="0.3"/>
  </joint>
  <link name="column">
    <inertial>
      <origin xyz="0 0 1.5" rpy="0 0 0"/>
      <mass value="12000"/>
      <inertia ixx="13320" ixy="0" ixz="0" iyy="13320" iyz="0" izz="8640"/>
    </inertial>
  </link>
  <joint name="luff" type="revolute">
    <parent link="column"/>
    <child link="boom"/>
    <origin xyz="0 0 3.0" rpy="0 0 0"/>
    <axis xyz="0 -1 0"/>
    <limit lower="-0.1" upper="1.2" effort="1.2e7" velocity="0.2"/>
  </joint>
  <link name="boom">
    <inertial>
      <origin xyz="5.5 0 0" rpy="0 0 0"/>
      <mass value="9000"/>
      <inertia ixx="1230" ixy="0" ixz="0" iyy="108480" iyz="0" izz="108750"/>
    </inertial>
  </link>
  <joint name="knuckle" type="revolute">
    <parent link="boom"/>
    <child link="jib"/>
    <origin xyz="12.0 0 0" rpy="0 0 0"/>
    <axis xyz="0 -1 0"/>
    <limit lower="-2.3" upper="0.2" effort="6.0e6" velocity="0.3"/>
  </joint>
  <link name="jib">
    <inertial>
      <origin xyz="4.5 0 0" rpy="0 0 0"/>
      <mass value="5000"/>
      <inertia ixx="470" ixy="0" ixz="0" iyy="41870" iyz="0" izz="42030"/>
    </inertial>
  </link>
  <joint name="jib_tip_joint" type="fixed">
    <parent link="jib"/>
    <child link="jib_tip"/>
    <origin xyz="10.0 0 0" rpy="0 0 0"/>
  </joint>
  <!-- The sheave at the jib tip: the wire's upper end (a frame, no mass). -->
  <link name="jib_tip"/>
</robot>
