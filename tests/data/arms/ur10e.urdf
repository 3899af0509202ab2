<?xml version="1.0"?>
<!--
  Universal Robots UR10e, kinematics only (for the controller tests), written from the
  published standard DH parameters as urdf/ur5e.urdf is (T_i = Rz(theta_i) Tz(d_i) Tx(a_i)
  Rx(alpha_i)):
    d     = [0.1807, 0, 0, 0.17415, 0.11985, 0.11655] m
    a     = [0, -0.6127, -0.57155, 0, 0, 0] m
    alpha = [pi/2, 0, 0, pi/2, -pi/2, 0]
  Joint i+1 has origin xyz="a_i 0 d_i" rpy="alpha_i 0 0" and axis z; tool0 is DH frame 6, tcp
  0.1 m further along its z axis.
  Limits: +-2*pi for all joints except the elbow (+-pi); 120 deg/s for base and shoulder,
  180 deg/s for the elbow and wrists; torque 330 / 150 / 56 Nm.
-->
<robot name="ur10e">
  <link name="base_link"/>
  <joint name="shoulder_pan_joint" type="revolute">
    <parent link="base_link"/>
    <child link="shoulder_link"/>
    <origin xyz="0 0 0" rpy="0 0 0"/>
    <axis xyz="0 0 1"/>
    <limit lower="-6.283185307179586" upper="6.283185307179586" velocity="2.0943951023931953" effort="330"/>
  </joint>
  <link name="shoulder_link"/>
  <joint name="shoulder_lift_joint" type="revolute">
    <parent link="shoulder_link"/>
    <child link="upper_arm_link"/>
    <origin xyz="0 0 0.1807" rpy="1.570796326794897 0 0"/>
    <axis xyz="0 0 1"/>
    <limit lower="-6.283185307179586" upper="6.283185307179586" velocity="2.0943951023931953" effort="330"/>
  </joint>
  <link name="upper_arm_link"/>
  <joint name="elbow_joint" type="revolute">
    <parent link="upper_arm_link"/>
    <child link="forearm_link"/>
    <origin xyz="-0.6127 0 0" rpy="0 0 0"/>
    <axis xyz="0 0 1"/>
    <limit lower="-3.141592653589793" upper="3.141592653589793" velocity="3.141592653589793" effort="150"/>
  </joint>
  <link name="forearm_link"/>
  <joint name="wrist_1_joint" type="revolute">
    <parent link="forearm_link"/>
    <child link="wrist_1_link"/>
    <origin xyz="-0.57155 0 0" rpy="0 0 0"/>
    <axis xyz="0 0 1"/>
    <limit lower="-6.283185307179586" upper="6.283185307179586" velocity="3.141592653589793" effort="56"/>
  </joint>
  <link name="wrist_1_link"/>
  <joint name="wrist_2_joint" type="revolute">
    <parent link="wrist_1_link"/>
    <child link="wrist_2_link"/>
    <origin xyz="0 0 0.17415" rpy="1.570796326794897 0 0"/>
    <axis xyz="0 0 1"/>
    <limit lower="-6.283185307179586" upper="6.283185307179586" velocity="3.141592653589793" effort="56"/>
  </joint>
  <link name="wrist_2_link"/>
  <joint name="wrist_3_joint" type="revolute">
    <parent link="wrist_2_link"/>
    <child link="wrist_3_link"/>
    <origin xyz="0 0 0.11985" rpy="-1.570796326794897 0 0"/>
    <axis xyz="0 0 1"/>
    <limit lower="-6.283185307179586" upper="6.283185307179586" velocity="3.141592653589793" effort="56"/>
  </joint>
  <link name="wrist_3_link"/>
  <joint name="wrist_3_link-tool0_fixed_joint" type="fixed">
    <parent link="wrist_3_link"/>
    <child link="tool0"/>
    <origin xyz="0 0 0.11655" rpy="0 0 0"/>
  </joint>
  <link name="tool0"/>
  <joint name="tool0-tcp_fixed_joint" type="fixed">
    <parent link="tool0"/>
    <child link="tcp"/>
    <origin xyz="0 0 0.1" rpy="0 0 0"/>
  </joint>
  <link name="tcp"/>
</robot>
