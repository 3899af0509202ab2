<?xml version="1.0"?>
<!--
  KUKA LBR iiwa 14 R820, kinematics only (for the controller tests): the joint frames of
  Drake's iiwa14 model (drake/manipulation/models/iiwa_description), which give KUKA's
  published link lengths: 0.36 m base to shoulder, 0.42 m shoulder to elbow, 0.40 m elbow to
  wrist, 0.126 m wrist to flange; joints 1-3 and 5-7 intersect (spherical shoulder and
  wrist), so joints 5 and 7 are collinear at q6 = 0. Limits as KUKA publishes them: +-170,
  +-120, +-170, +-120, +-170, +-120, +-175 deg; 85, 85, 100, 75, 130, 135, 135 deg/s.
-->
<robot name="iiwa14">
  <link name="iiwa_link_0"/>
  <joint name="iiwa_joint_1" type="revolute">
    <parent link="iiwa_link_0"/>
    <child link="iiwa_link_1"/>
    <origin xyz="0 0 0.1575" rpy="0 0 0"/>
    <axis xyz="0 0 1"/>
    <limit lower="-2.9670597283903604" upper="2.9670597283903604" velocity="1.4835298641951802" effort="320"/>
  </joint>
  <link name="iiwa_link_1"/>
  <joint name="iiwa_joint_2" type="revolute">
    <parent link="iiwa_link_1"/>
    <child link="iiwa_link_2"/>
    <origin xyz="0 0 0.2025" rpy="1.570796326794897 0 3.141592653589793"/>
    <axis xyz="0 0 1"/>
    <limit lower="-2.0943951023931953" upper="2.0943951023931953" velocity="1.4835298641951802" effort="320"/>
  </joint>
  <link name="iiwa_link_2"/>
  <joint name="iiwa_joint_3" type="revolute">
    <parent link="iiwa_link_2"/>
    <child link="iiwa_link_3"/>
    <origin xyz="0 0.2045 0" rpy="1.570796326794897 0 3.141592653589793"/>
    <axis xyz="0 0 1"/>
    <limit lower="-2.9670597283903604" upper="2.9670597283903604" velocity="1.7453292519943295" effort="176"/>
  </joint>
  <link name="iiwa_link_3"/>
  <joint name="iiwa_joint_4" type="revolute">
    <parent link="iiwa_link_3"/>
    <child link="iiwa_link_4"/>
    <origin xyz="0 0 0.2155" rpy="1.570796326794897 0 0"/>
    <axis xyz="0 0 1"/>
    <limit lower="-2.0943951023931953" upper="2.0943951023931953" velocity="1.3089969389957472" effort="176"/>
  </joint>
  <link name="iiwa_link_4"/>
  <joint name="iiwa_joint_5" type="revolute">
    <parent link="iiwa_link_4"/>
    <child link="iiwa_link_5"/>
    <origin xyz="0 0.1845 0" rpy="-1.570796326794897 3.141592653589793 0"/>
    <axis xyz="0 0 1"/>
    <limit lower="-2.9670597283903604" upper="2.9670597283903604" velocity="2.2689280275926285" effort="110"/>
  </joint>
  <link name="iiwa_link_5"/>
  <joint name="iiwa_joint_6" type="revolute">
    <parent link="iiwa_link_5"/>
    <child link="iiwa_link_6"/>
    <origin xyz="0 0 0.2155" rpy="1.570796326794897 0 0"/>
    <axis xyz="0 0 1"/>
    <limit lower="-2.0943951023931953" upper="2.0943951023931953" velocity="2.356194490192345" effort="40"/>
  </joint>
  <link name="iiwa_link_6"/>
  <joint name="iiwa_joint_7" type="revolute">
    <parent link="iiwa_link_6"/>
    <child link="iiwa_link_7"/>
    <origin xyz="0 0.081 0" rpy="-1.570796326794897 3.141592653589793 0"/>
    <axis xyz="0 0 1"/>
    <limit lower="-3.0543261909900767" upper="3.0543261909900767" velocity="2.356194490192345" effort="40"/>
  </joint>
  <link name="iiwa_link_7"/>
  <joint name="iiwa_joint_ee" type="fixed">
    <parent link="iiwa_link_7"/>
    <child link="iiwa_link_ee"/>
    <origin xyz="0 0 0.045" rpy="0 0 0"/>
  </joint>
  <link name="iiwa_link_ee"/>
</robot>
