<?xml version="1.0"?>
<!-- Seed section 2.3: a two-link planar arm in the vertical x-z plane.  theta_1 is measured
     from the horizontal +x axis, positive upward (rotation about -y), theta_2 relative to link 1.
     Numbers: models/README.md. -->
<robot name="arm">
  <link name="world"/>
  <joint name="shoulder" type="revolute">
    <parent link="world"/>
    <child link="link1"/>
    <origin xyz="0 0 1.0" rpy="0 0 0"/>
    <axis xyz="0 -1 0"/>
    <limit lower="-3.141592653589793" upper="3.141592653589793" effort="100" velocity="10"/>
  </joint>
  <link name="link1">
    <!-- l1 = 1.0 m, m1 = 3 kg, r1 = 0.5 m; a 1.0 x 0.06 x 0.06 m bar. -->
    <inertial>
      <origin xyz="0.5 0 0" rpy="0 0 0"/>
      <mass value="3.0"/>
      <inertia ixx="0.0018" ixy="0" ixz="0" iyy="0.2509" iyz="0" izz="0.2509"/>
    </inertial>
  </link>
  <joint name="elbow" type="revolute">
    <parent link="link1"/>
    <child link="link2"/>
    <origin xyz="1.0 0 0" rpy="0 0 0"/>
    <axis xyz="0 -1 0"/>
    <limit lower="-3.141592653589793" upper="3.141592653589793" effort="60" velocity="10"/>
  </joint>
  <link name="link2">
    <!-- l2 = 0.8 m, m2 = 2 kg, r2 = 0.4 m; a 0.8 x 0.05 x 0.05 m bar. -->
    <inertial>
      <origin xyz="0.4 0 0" rpy="0 0 0"/>
      <mass value="2.0"/>
      <inertia ixx="0.00083333333333333339" ixy="0" ixz="0" iyy="0.10708333333333334" iyz="0" izz="0.10708333333333334"/>
    </inertial>
  </link>
  <joint name="tip_joint" type="fixed">
    <parent link="link2"/>
    <child link="tip"/>
    <origin xyz="0.8 0 0" rpy="0 0 0"/>
  </joint>
  <link name="tip"/>
</robot>
