<?xml version="1.0"?>
<robot name="arm3_mesh">
  <link name="base"/>
  <link name="link1">
    <collision>
      <geometry><mesh filename="package://proximity_meshes/meshes/cube.stl" scale="0.1 0.1 0.1"/></geometry>
    </collision>
  </link>
  <joint name="j1" type="revolute">
    <parent link="base"/><child link="link1"/>
    <origin xyz="0 0 0.1"/><axis xyz="0 0 1"/>
    <limit lower="-3" upper="3" velocity="2" effort="10"/>
  </joint>
</robot>
