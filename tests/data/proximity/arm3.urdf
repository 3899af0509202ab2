<?xml version="1.0"?>
<!-- A 3R arm (yaw, shoulder, elbow) with primitive collision shapes, for the proximity tests. -->
<robot name="arm3">
  <link name="base">
    <collision>
      <origin xyz="0 0 0.05"/>
      <geometry><box size="0.2 0.2 0.1"/></geometry>
    </collision>
  </link>
  <link name="link1">
    <collision>
      <origin xyz="0 0 0.15"/>
      <geometry><cylinder radius="0.05" length="0.3"/></geometry>
    </collision>
  </link>
  <link name="link2">
    <collision>
      <origin xyz="0 0 0.2"/>
      <geometry><capsule radius="0.04" length="0.4"/></geometry>
    </collision>
  </link>
  <link name="link3">
    <collision>
      <origin xyz="0 0 0.2"/>
      <geometry><capsule radius="0.035" length="0.4"/></geometry>
    </collision>
  </link>
  <link name="hand">
    <collision>
      <geometry><sphere radius="0.05"/></geometry>
    </collision>
  </link>
  <link name="marker"/>
  <joint name="j1" type="revolute">
    <parent link="base"/><child link="link1"/>
    <origin xyz="0 0 0.1"/><axis xyz="0 0 1"/>
    <limit lower="-3" upper="3" velocity="2" effort="10"/>
  </joint>
  <joint name="j2" type="revolute">
    <parent link="link1"/><child link="link2"/>
    <origin xyz="0 0 0.3"/><axis xyz="0 1 0"/>
    <limit lower="-2.5" upper="2.5" velocity="2" effort="10"/>
  </joint>
  <joint name="j3" type="revolute">
    <parent link="link2"/><child link="link3"/>
    <origin xyz="0 0 0.4"/><axis xyz="0 1 0"/>
    <limit lower="-2.8" upper="2.8" velocity="2" effort="10"/>
  </joint>
  <joint name="tip" type="fixed">
    <parent link="link3"/><child link="hand"/>
    <origin xyz="0 0 0.45"/>
  </joint>
  <joint name="marker_joint" type="fixed">
    <parent link="hand"/><child link="marker"/>
  </joint>
</robot>
