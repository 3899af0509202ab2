<!-- A box on a compliant mount in front of the Panda, for tasks/panda_press.task:
       tasl run tasks/panda_press.task, with the options robot mujoco and scene tasks/scenes/box.xml
     The box (0.2 x 0.2 x 0.1 m, top at z = 0.45 m) rides on a vertical slide joint with a spring
     of k_e = 5000 N/m, the linear stiffness of seed 002's model; MuJoCo's own contact is stiff.
     gravcomp keeps the spring's rest at the nominal height; damping 100 N·s/m is about 0.7 of
     critical for the 1 kg box. Friction 0.3 on every geom; elliptic friction cones with impratio 10,
     as MuJoCo recommends for manipulation (pyramidal cones make a sliding tool stick-slip). -->
<mujoco model="box">
  <option timestep="0.001" cone="elliptic" impratio="10"/>
  <default>
    <geom friction="0.3 0.005 0.0001"/>
  </default>
  <worldbody>
    <light pos="0 0 3" dir="0 0 -1"/>
    <body name="box" pos="0.35 0 0.40" gravcomp="1">
      <joint name="box_mount" type="slide" axis="0 0 1" stiffness="5000" damping="100"/>
      <geom name="box_geom" type="box" size="0.1 0.1 0.05" mass="1" rgba="0.3 0.5 0.7 1"/>
    </body>
  </worldbody>
</mujoco>
