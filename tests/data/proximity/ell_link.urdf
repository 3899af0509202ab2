<?xml version="1.0"?>
<!-- One fixed link whose collision is the concave L-shaped prism of ell.obj (tests of
     arm.link("tray", "decompose")). -->
<robot name="ell_link">
  <link name="base"/>
  <link name="tray">
    <collision>
      <geometry><mesh filename="proximity_meshes/meshes/ell.obj"/></geometry>
    </collision>
  </link>
  <joint name="j1" type="revolute">
    <parent link="base"/><child link="tray"/>
    <axis xyz="0 0 1"/>
    <limit lower="-3" upper="3" velocity="2" effort="10"/>
  </joint>
</robot>
