<?xml version="1.0"?>
<!-- Planar 2R arm: link lengths l1 = 1.0 m and l2 = 0.8 m along x, both joint axes z.
     tip = (l1 cos q1 + l2 cos(q1+q2), l1 sin q1 + l2 sin(q1+q2), 0). -->
<robot name="planar_2r">
  <link name="base_link"/>
  <joint name="joint1" type="revolute">
    <parent link="base_link"/>
    <child link="link1"/>
    <origin xyz="0 0 0" rpy="0 0 0"/>
    <axis xyz="0 0 1"/>
    <limit lower="-3.141592653589793" upper="3.141592653589793" velocity="2.0" effort="10"/>
  </joint>
  <link name="link1">
    <inertial>
      <origin xyz="0.5 0 0" rpy="0 0 0"/>
      <mass value="1.0"/>
      <inertia ixx="0.00045" ixy="0" ixz="0" iyy="0.083558333333333" iyz="0" izz="0.083558333333333"/>
    </inertial>
  </link>
  <joint name="joint2" type="revolute">
    <parent link="link1"/>
    <child link="link2"/>
    <origin xyz="1.0 0 0" rpy="0 0 0"/>
    <axis xyz="0 0 1"/>
    <limit lower="-3.141592653589793" upper="3.141592653589793" velocity="2.0" effort="10"/>
  </joint>
  <link name="link2">
    <inertial>
      <origin xyz="0.4 0 0" rpy="0 0 0"/>
      <mass value="0.8"/>
      <inertia ixx="0.00036" ixy="0" ixz="0" iyy="0.042846666666667" iyz="0" izz="0.042846666666667"/>
    </inertial>
  </link>
  <joint name="tip_joint" type="fixed">
    <parent link="link2"/>
    <child link="tip"/>
    <origin xyz="0.8 0 0" rpy="0 0 0"/>
  </joint>
  <link name="tip"/>
</robot>
