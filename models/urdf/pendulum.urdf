<?xml version="1.0"?>
<!-- Seed section 2.2: an ideal uniform rod hinged at one end, swinging in the x-z plane.
     theta = 0 hangs straight down (-z); the hinge axis is +y.  Numbers: models/README.md. -->
<robot name="pendulum">
  <link name="world"/>
  <joint name="hinge" type="revolute">
    <parent link="world"/>
    <child link="rod"/>
    <origin xyz="0 0 1.5" rpy="0 0 0"/>
    <axis xyz="0 1 0"/>
    <limit lower="-6.283185307179586" upper="6.283185307179586" effort="50" velocity="20"/>
  </joint>
  <link name="rod">
    <!-- m = 2 kg, l = 1 m, COM at l/2; I_com = m l^2 / 12 about the transverse axes; a small
         positive axial inertia (1e-4 kg m^2), which MuJoCo needs and which does not enter the
         planar dynamics. -->
    <inertial>
      <origin xyz="0 0 -0.5" rpy="0 0 0"/>
      <mass value="2.0"/>
      <inertia ixx="0.16666666666666666" ixy="0" ixz="0" iyy="0.16666666666666666" iyz="0" izz="0.0001"/>
    </inertial>
  </link>
  <joint name="tip_joint" type="fixed">
    <parent link="rod"/>
    <child link="tip"/>
    <origin xyz="0 0 -1.0" rpy="0 0 0"/>
  </joint>
  <link name="tip"/>
</robot>
