<?xml version="1.0"?>
<!--
  The UR5e of ur5e.urdf with a bottle opener (1.5 times longer: shaft and blade to the hook scaled by 1.5, the tooth and the 34 mm over the cork unchanged) on tool0, for tasks/bottle_open*.task.

  Universal Robots UR5e, written from the published standard DH parameters
  (T_i = Rz(theta_i) Tz(d_i) Tx(a_i) Rx(alpha_i)):
    d     = [0.1625, 0, 0, 0.1333, 0.0997, 0.0996] m
    a     = [0, -0.425, -0.3922, 0, 0, 0] m
    alpha = [pi/2, 0, 0, pi/2, -pi/2, 0]
  Frames: base_link is DH frame 0. The child link of joint i is DH frame i-1 rotated by theta_i
  about its z axis, so joint i+1 has origin xyz="a_i 0 d_i" rpy="alpha_i 0 0" and axis z.
  tool0 (flange) is exactly DH frame 6; tcp is 0.1 m further along the tool0 z axis.
  Note: this differs from ur_description, whose base_link is rotated by pi about z and whose
  link frames are not DH-aligned.
  Limits: +-2*pi for all joints except the elbow (+-pi); 180 deg/s (pi rad/s) for all joints;
  torque 150 Nm (base, shoulder, elbow), 28 Nm (wrists).
  Inertials: masses and centres of mass from UR's published UR5e dynamics table (centre of mass
  given in DH frame i, here transformed into the link frame; transcribed, verify before
  dynamics use); inertia tensors are uniform-cylinder approximations, not published values.
-->
<robot name="ur5e">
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
  <!-- The bottle opener (1.5 times longer: shaft and blade to the hook scaled by 1.5, the tooth and the 34 mm over the cork unchanged), rigidly on tool0 beyond the F/T sensor there: a shaft
       97.5 mm along the flange normal, a blade 163 mm along tool0's x, and under it a
       tooth 11.5 mm deep whose 4 mm lip points along +x: lowered beside a crown cork with the
       blade on the cork's top, the lip goes under the cork's skirt, and lifting the flange
       about the blade's end (the fulcrum on the cork) pries that edge up. Collision geometry
       only: the tool's mass is the task's `tool mass` clause, the inertials are negligible. -->
  <joint name="tool0-opener_fixed_joint" type="fixed">
    <parent link="tool0"/>
    <child link="opener"/>
    <origin xyz="0 0 0" rpy="0 0 0"/>
  </joint>
  <link name="opener">
    <inertial>
      <mass value="0.001"/>
      <origin xyz="0 0 0" rpy="0 0 0"/>
      <inertia ixx="1e-8" ixy="0" ixz="0" iyy="1e-8" iyz="0" izz="1e-8"/>
    </inertial>
    <collision>
      <origin xyz="0 0 0.0488" rpy="0 0 0"/>
      <geometry><cylinder radius="0.01" length="0.0975"/></geometry>
    </collision>
    <collision>
      <origin xyz="0.0815 0.0000 0.1025" rpy="0 0 0"/>
      <geometry><box size="0.1630 0.0200 0.0040"/></geometry>
    </collision>
    <collision>
      <origin xyz="0.1270 0.0000 0.11025" rpy="0 0 0"/>
      <geometry><box size="0.0040 0.0160 0.0115"/></geometry>
    </collision>
    <collision>
      <origin xyz="0.1310 0.0000 0.1150" rpy="0 0 0"/>
      <geometry><box size="0.0040 0.0160 0.0020"/></geometry>
    </collision>
  </link>
  <!-- The task frame (seed 002 Fig. 2 left): on the tooth's inner face, 5 mm under the blade,
       where the hook first touches the cork's skirt; axes as tool0's. -->
  <joint name="opener-hook_fixed_joint" type="fixed">
    <parent link="opener"/>
    <child link="hook"/>
    <origin xyz="0.1290 0 0.1095" rpy="0 0 0"/>
  </joint>
  <link name="hook"/>
</robot>
