<!-- A clamped bottle with a crown cork, for the bottle-opening application (seed 002, V.A):
       tasl run tasks/bottle_open.task, with the options robot mujoco, scene tasks/scenes/bottle.xml
       and vision p_star=cork_contact,0.005 (docs/applications/bottle.md)
     The bottle is fixed to the world (clamped) at its base, placeholders bottle_x, bottle_y,
     bottle_z (m), tilted by tilt_x then tilt_y degrees about the world x and y axes (Table II).
     Its size: bottle_height from the base to the mouth, body radius bottle_radius (m); the
     neck is 23 mm across under the cork.
     The crown cork (radius 16 mm, skirt 7 mm) sits on the mouth on a hinge at its rim on the
     bottle's +y side, axis tangent to the rim (along the bottle's x): it opens only when its
     -y edge is lifted. The hinge's break-away torque is frictionloss 0.3 N·m, so lifting that
     edge needs about 9.4 N (0.3 / 0.032 m lever); pressing down pushes it into the hinge's
     closed limit, and a sideways push at the skirt acts on a lever of a few millimetres (over
     60 N to open). Success: the hinge `cork_hinge` opened past 0.5 rad (about 29 degrees), read
     with the option record joint:cork_hinge.
     The site `cork_contact` is the true first-contact point: the middle of the skirt's -y face,
     where the opener's hook catches (the vision system's p*). Friction 0.3 on every geom;
     elliptic cones with impratio 10 (as in table.xml). -->
<mujoco model="bottle">
  <compiler angle="degree" eulerseq="XYZ"/>
  <option timestep="0.001" cone="elliptic" impratio="10"/>
  <default>
    <geom friction="0.3 0.005 0.0001" solref="0.004 1" solimp="0.95 0.99 0.001"/>
  </default>
  <worldbody>
    <light pos="0 0 3" dir="0 0 -1"/>
    <body name="clamp" pos="${bottle_x:--0.50} ${bottle_y:-0.05} ${bottle_z:-0.0}">
      <geom name="clamp_post" type="box" size="0.02 0.02 0.025" pos="0.06 0 0.025" rgba="0.3 0.3 0.3 1"/>
      <body name="bottle" euler="${tilt_x:-0} ${tilt_y:-0} 0">
        <geom name="bottle_body" type="cylinder" size="${bottle_radius:-0.03}"
              fromto="0 0 0 0 0 ${bottle_height:-0.22}" rgba="0.35 0.2 0.05 0.6" contype="0" conaffinity="0"/>
        <body name="bottle_top" pos="0 0 ${bottle_height:-0.22}">
          <!-- Collision shape relative to the mouth: shoulder, neck, the bead under the cork -->
          <geom name="bottle_shoulder" type="cylinder" size="${bottle_radius:-0.03}"
                fromto="0 0 -${bottle_height:-0.22} 0 0 -0.085" rgba="0.35 0.2 0.05 1"/>
          <geom name="bottle_cone" type="cylinder" size="0.02" fromto="0 0 -0.09 0 0 -0.05"
                rgba="0.35 0.2 0.05 1"/>
          <geom name="bottle_neck" type="cylinder" size="0.0115" fromto="0 0 -0.055 0 0 0"
                rgba="0.35 0.2 0.05 1"/>
          <body name="cork" pos="0 0.016 -0.005">
            <joint name="cork_hinge" type="hinge" axis="-1 0 0" range="0 150" limited="true"
                   frictionloss="0.3" damping="0.002" armature="1e-5"
                   solreflimit="0.004 1"/>
            <geom name="cork_disc" type="cylinder" size="0.016 0.0035" pos="0 -0.016 0.0035"
                  mass="0.003" rgba="0.8 0.7 0.1 1"/>
            <site name="cork_contact" pos="0 -0.032 0.003" size="0.002"/>
            <site name="cork_centre" pos="0 -0.016 0.007" size="0.002"/>
          </body>
        </body>
      </body>
    </body>
  </worldbody>
  <!-- The cork overlaps the mouth it sits on; the hinge limit holds it closed. (MuJoCo filters
       parent-child contacts only for moving parents.) -->
  <contact>
    <exclude body1="bottle_top" body2="cork"/>
  </contact>
</mujoco>
