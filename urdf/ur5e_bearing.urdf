<?xml version="1.0"?>
<!--
  The UR5e of ur5e.urdf (see that file for the kinematics and their sources) carrying the
  contour-following tool of seed 002, Fig. 2 right: after the flange tool0 (where the F/T sensor
  sits) a holder shaft and, 0.12 m along tool0's z axis, a bearing whose centre is the task
  frame `bearing` (axes parallel to tool0's). The bearing is a ball of radius 11 mm rolling on
  the contour (a collision sphere); the shaft a 6 mm collision cylinder above it. With
  `tasl run` with the MuJoCo robot the collision geometry of the links beyond the sensor link moves
  onto the sensed tool body. The tool links' inertials are tiny on purpose: the tool's mass is
  the task's `tool mass` clause (sensed), not these.
-->
<robot name="ur5e_bearing">
  <link name="base_link">
    <inertial>
      <origin xyz="0 0 0.05" rpy="0 0 0"/>
      <mass value="4.0"/>
      <inertia ixx="0.008958333333333" ixy="0" ixz="0" iyy="0.008958333333333" iyz="0" izz="0.01125"/>
    </inertial>
    <collision>
      <origin xyz="0 0 0.05" rpy="0 0 0"/>
      <geometry><cylinder radius="0.075" length="0.1"/></geometry>
    </collision>
  </link>
  <joint name="shoulder_pan_joint" type="revolute">
    <parent link="base_link"/>
    <child link="shoulder_link"/>
    <origin xyz="0 0 0" rpy="0 0 0"/>
    <axis xyz="0 0 1"/>
    <limit lower="-6.283185307179586" upper="6.283185307179586" velocity="3.141592653589793" effort="150"/>
  </joint>
  <link name="shoulder_link">
    <inertial>
      <origin xyz="0 -0.00193 0.13689" rpy="0 0 0"/>
      <mass value="3.761"/>
      <inertia ixx="0.010436775" ixy="0" ixz="0" iyy="0.010436775" iyz="0" izz="0.0067698"/>
    </inertial>
  </link>
  <joint name="shoulder_lift_joint" type="revolute">
    <parent link="shoulder_link"/>
    <child link="upper_arm_link"/>
    <origin xyz="0 0 0.1625" rpy="1.570796326794897 0 0"/>
    <axis xyz="0 0 1"/>
    <limit lower="-6.283185307179586" upper="6.283185307179586" velocity="3.141592653589793" effort="150"/>
  </joint>
  <link name="upper_arm_link">
    <inertial>
      <origin xyz="-0.2125 0 0.11336" rpy="0 0 0"/>
      <mass value="8.058"/>
      <inertia ixx="0.011748564" ixy="0" ixz="0" iyy="0.1271639695" iyz="0" izz="0.1271639695"/>
    </inertial>
  </link>
  <joint name="elbow_joint" type="revolute">
    <parent link="upper_arm_link"/>
    <child link="forearm_link"/>
    <origin xyz="-0.425 0 0" rpy="0 0 0"/>
    <axis xyz="0 0 1"/>
    <limit lower="-3.141592653589793" upper="3.141592653589793" velocity="3.141592653589793" effort="150"/>
  </joint>
  <link name="forearm_link">
    <inertial>
      <origin xyz="-0.2422 0 0.0265" rpy="0 0 0"/>
      <mass value="2.846"/>
      <inertia ixx="0.0022768" ixy="0" ixz="0" iyy="0.037582378666667" iyz="0" izz="0.037582378666667"/>
    </inertial>
  </link>
  <joint name="wrist_1_joint" type="revolute">
    <parent link="forearm_link"/>
    <child link="wrist_1_link"/>
    <origin xyz="-0.3922 0 0" rpy="0 0 0"/>
    <axis xyz="0 0 1"/>
    <limit lower="-6.283185307179586" upper="6.283185307179586" velocity="3.141592653589793" effort="28"/>
  </joint>
  <link name="wrist_1_link">
    <inertial>
      <origin xyz="0 -0.01634 0.1315" rpy="0 0 0"/>
      <mass value="1.37"/>
      <inertia ixx="0.002192" ixy="0" ixz="0" iyy="0.002192" iyz="0" izz="0.001096"/>
    </inertial>
  </link>
  <joint name="wrist_2_joint" type="revolute">
    <parent link="wrist_1_link"/>
    <child link="wrist_2_link"/>
    <origin xyz="0 0 0.1333" rpy="1.570796326794897 0 0"/>
    <axis xyz="0 0 1"/>
    <limit lower="-6.283185307179586" upper="6.283185307179586" velocity="3.141592653589793" effort="28"/>
  </joint>
  <link name="wrist_2_link">
    <inertial>
      <origin xyz="0 0.01634 0.0979" rpy="0 0 0"/>
      <mass value="1.3"/>
      <inertia ixx="0.00208" ixy="0" ixz="0" iyy="0.00208" iyz="0" izz="0.00104"/>
    </inertial>
  </link>
  <joint name="wrist_3_joint" type="revolute">
    <parent link="wrist_2_link"/>
    <child link="wrist_3_link"/>
    <origin xyz="0 0 0.0997" rpy="-1.570796326794897 0 0"/>
    <axis xyz="0 0 1"/>
    <limit lower="-6.283185307179586" upper="6.283185307179586" velocity="3.141592653589793" effort="28"/>
  </joint>
  <link name="wrist_3_link">
    <inertial>
      <origin xyz="0 0 0.098441" rpy="0 0 0"/>
      <mass value="0.365"/>
      <inertia ixx="0.000165580729167" ixy="0" ixz="0" iyy="0.000165580729167" iyz="0" izz="0.000256640625"/>
    </inertial>
  </link>
  <joint name="wrist_3_link-tool0_fixed_joint" type="fixed">
    <parent link="wrist_3_link"/>
    <child link="tool0"/>
    <origin xyz="0 0 0.0996" rpy="0 0 0"/>
  </joint>
  <link name="tool0"/>
  <joint name="tool0-tcp_fixed_joint" type="fixed">
    <parent link="tool0"/>
    <child link="tcp"/>
    <origin xyz="0 0 0.1" rpy="0 0 0"/>
  </joint>
  <link name="tcp"/>
  <joint name="tool0-bearing_shaft_fixed_joint" type="fixed">
    <parent link="tool0"/>
    <child link="bearing_shaft"/>
    <origin xyz="0 0 0" rpy="0 0 0"/>
  </joint>
  <link name="bearing_shaft">
    <inertial>
      <origin xyz="0 0 0.05" rpy="0 0 0"/>
      <mass value="0.001"/>
      <inertia ixx="1e-7" ixy="0" ixz="0" iyy="1e-7" iyz="0" izz="1e-7"/>
    </inertial>
    <collision>
      <origin xyz="0 0 0.05" rpy="0 0 0"/>
      <geometry><cylinder radius="0.006" length="0.1"/></geometry>
    </collision>
  </link>
  <joint name="bearing_shaft-bearing_fixed_joint" type="fixed">
    <parent link="bearing_shaft"/>
    <child link="bearing"/>
    <origin xyz="0 0 0.12" rpy="0 0 0"/>
  </joint>
  <link name="bearing">
    <inertial>
      <origin xyz="0 0 0" rpy="0 0 0"/>
      <mass value="0.001"/>
      <inertia ixx="1e-7" ixy="0" ixz="0" iyy="1e-7" iyz="0" izz="1e-7"/>
    </inertial>
    <collision>
      <origin xyz="0 0 0" rpy="0 0 0"/>
      <geometry><sphere radius="0.011"/></geometry>
    </collision>
  </link>
</robot>
