<?xml version="1.0"?>
<!-- Invalid on purpose: a revolute joint without <limit>. -->
<robot name="missing_limit">
  <link name="base"/>
  <link name="arm"/>
  <joint name="elbow" type="revolute">
    <parent link="base"/>
    <child link="arm"/>
    <axis xyz="0 0 1"/>
  </joint>
</robot>
