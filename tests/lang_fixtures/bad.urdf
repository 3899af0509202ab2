<robot name="broken">
  <link name="base"/>
  <joint name="j1" type="revolute">
    <parent link="base"/>
    <child link="missing_link"/>
    <axis xyz="0 0 1"/>
    <limit lower="-1" upper="1" velocity="1" effort="1"/>
  </joint>
</robot>
