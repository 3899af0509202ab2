<!-- A table top on a compliant mount, for tasks/press.task and tasks/slide.task on the UR5e:
       tasl run tasks/press.task, with the options robot mujoco and scene tasks/scenes/table.xml
     The plate's top is at z = 0.35 m under the tool, as the tasks' `environment` declares.
     The plate rides on a vertical slide joint with a spring of k_e = 5000 N/m: the contact
     itself is MuJoCo's (stiff), and the mount gives the linear stiffness of seed 002's model,
     so the task's K_x estimate means what it says. gravcomp keeps the spring's rest at the top.
     Damping 100 N·s/m: about 0.7 of critical for the 1 kg plate. Friction 0.3 on every geom
     (MuJoCo takes the larger of the two geoms' coefficients). Elliptic friction cones with
     impratio 10, as MuJoCo recommends for manipulation: with the default pyramidal cones the
     sliding tool stick-slips and the normal force dips to a quarter of its target.
     The mount's height is a placeholder: `tasl run ... (scene-set) table_z=0.30` lowers it,
     `tasl sweep ... (scene-grid) table_z=0.32,0.34` varies it; 0.34 puts the top at 0.35 m. -->
<mujoco model="table">
  <option timestep="0.001" cone="elliptic" impratio="10"/>
  <default>
    <geom friction="0.3 0.005 0.0001"/>
  </default>
  <worldbody>
    <light pos="0 0 3" dir="0 0 -1"/>
    <body name="table" pos="-0.45 -0.133 ${table_z:-0.34}" gravcomp="1">
      <joint name="table_mount" type="slide" axis="0 0 1" stiffness="5000" damping="100"/>
      <geom name="table_top" type="box" size="0.2 0.15 0.01" mass="1" rgba="0.6 0.5 0.4 1"/>
    </body>
  </worldbody>
</mujoco>
