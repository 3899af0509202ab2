<?xml version="1.0"?>
<!-- A tree-shaped test robot: a torso (yaw) carrying two 2-DOF arms. The left hand holds a
     parallel gripper whose right finger mimics the left one (multiplier -1); the right hand has a
     wrist roll that mimics the right elbow (multiplier 0.5, offset 0.1). Axes and offsets are
     chosen for testing, not taken from a real robot. -->
<robot name="two_arm_gripper">
  <link name="base_link"/>
  <joint name="torso_joint" type="revolute">
    <parent link="base_link"/>
    <child link="torso"/>
    <origin xyz="0 0 0.5" rpy="0 0 0"/>
    <axis xyz="0 0 1"/>
    <limit lower="-3.141592653589793" upper="3.141592653589793" velocity="1.0" effort="100"/>
  </joint>
  <link name="torso">
    <inertial>
      <origin xyz="0 0 0.2" rpy="0 0 0"/>
      <mass value="10"/>
      <inertia ixx="0.189583333333333" ixy="0" ixz="0" iyy="0.189583333333333" iyz="0" izz="0.1125"/>
    </inertial>
  </link>
  <joint name="left_shoulder" type="revolute">
    <parent link="torso"/>
    <child link="left_upper_arm"/>
    <origin xyz="0 0.3 0.4" rpy="0 0 0"/>
    <axis xyz="0 1 0"/>
    <limit lower="-2" upper="2" velocity="1.5" effort="50"/>
  </joint>
  <link name="left_upper_arm">
    <inertial>
      <origin xyz="0.2 0 0" rpy="0 0 0"/>
      <mass value="2"/>
      <inertia ixx="0.0016" ixy="0" ixz="0" iyy="0.027466666666667" iyz="0" izz="0.027466666666667"/>
    </inertial>
  </link>
  <joint name="left_elbow" type="revolute">
    <parent link="left_upper_arm"/>
    <child link="left_forearm"/>
    <origin xyz="0.4 0 0" rpy="0 0 0"/>
    <axis xyz="0 1 0"/>
    <limit lower="-2.5" upper="2.5" velocity="1.5" effort="30"/>
  </joint>
  <link name="left_forearm">
    <inertial>
      <origin xyz="0.15 0 0" rpy="0 0 0"/>
      <mass value="1"/>
      <inertia ixx="0.00045" ixy="0" ixz="0" iyy="0.007725" iyz="0" izz="0.007725"/>
    </inertial>
  </link>
  <joint name="left_hand_joint" type="fixed">
    <parent link="left_forearm"/>
    <child link="left_hand"/>
    <origin xyz="0.3 0 0" rpy="0 0 0"/>
  </joint>
  <link name="left_hand"/>
  <joint name="right_shoulder" type="revolute">
    <parent link="torso"/>
    <child link="right_upper_arm"/>
    <origin xyz="0 -0.3 0.4" rpy="0 0 0"/>
    <axis xyz="0 1 0"/>
    <limit lower="-2" upper="2" velocity="1.5" effort="50"/>
  </joint>
  <link name="right_upper_arm">
    <inertial>
      <origin xyz="0.2 0 0" rpy="0 0 0"/>
      <mass value="2"/>
      <inertia ixx="0.0016" ixy="0" ixz="0" iyy="0.027466666666667" iyz="0" izz="0.027466666666667"/>
    </inertial>
  </link>
  <joint name="right_elbow" type="revolute">
    <parent link="right_upper_arm"/>
    <child link="right_forearm"/>
    <origin xyz="0.4 0 0" rpy="0 0 0"/>
    <axis xyz="0 0 1"/>
    <limit lower="-2.5" upper="2.5" velocity="1.5" effort="30"/>
  </joint>
  <link name="right_forearm">
    <inertial>
      <origin xyz="0.15 0 0" rpy="0 0 0"/>
      <mass value="1"/>
      <inertia ixx="0.00045" ixy="0" ixz="0" iyy="0.007725" iyz="0" izz="0.007725"/>
    </inertial>
  </link>
  <joint name="right_hand_joint" type="fixed">
    <parent link="right_forearm"/>
    <child link="right_hand"/>
    <origin xyz="0.3 0 0" rpy="0 0 0"/>
  </joint>
  <link name="right_hand"/>
  <joint name="left_finger_joint" type="prismatic">
    <parent link="left_hand"/>
    <child link="left_finger"/>
    <origin xyz="0.05 0.01 0" rpy="0 0 0"/>
    <axis xyz="0 1 0"/>
    <limit lower="0" upper="0.04" velocity="0.1" effort="20"/>
  </joint>
  <link name="left_finger"/>
  <joint name="right_finger_joint" type="prismatic">
    <parent link="left_hand"/>
    <child link="right_finger"/>
    <origin xyz="0.05 -0.01 0" rpy="0 0 0"/>
    <axis xyz="0 1 0"/>
    <limit lower="-0.04" upper="0" velocity="0.1" effort="20"/>
    <mimic joint="left_finger_joint" multiplier="-1" offset="0"/>
  </joint>
  <link name="right_finger"/>
  <joint name="right_wrist_roll" type="revolute">
    <parent link="right_hand"/>
    <child link="right_tool"/>
    <origin xyz="0.02 0 0" rpy="0 0.3 0"/>
    <axis xyz="1 0 0"/>
    <limit lower="-3" upper="3" velocity="2" effort="5"/>
    <mimic joint="right_elbow" multiplier="0.5" offset="0.1"/>
  </joint>
  <link name="right_tool"/>
  <joint name="right_tool_tip_joint" type="fixed">
    <parent link="right_tool"/>
    <child link="right_tool_tip"/>
    <origin xyz="0.1 0 0.02" rpy="0 0 0"/>
  </joint>
  <link name="right_tool_tip"/>
</robot>
