<!-- Contour following (seed 002, section V.B): a workpiece lying free on a rubber mat.
     Run: tasl run tasks/contour_follow.task with the options robot mujoco and scene
     tasks/scenes/contour.xml
     (the full commands are in docs/applications/contour.md).

     The workpiece: a 2 kg disk (contour radius R = 0.08 m, 30 mm thick) on a square foot
     inscribed in it (so the foot rests flat on the mat, box on box, and never touches the tool),
     with a free joint. The mat's friction is 1 (rubber), every other geom's 0.05 (the tool's
     bearing rolls; MuJoCo takes the larger coefficient of a pair), so dragging the workpiece
     takes about mu m g = 1 * 2 kg * 9.81 m/s^2 = 19.6 N: the paper's motion-only executions
     pushed more than 20 N and dragged it.

     The section to follow: the contour arc from -45 deg to +45 deg about the disk's axis (the
     side facing the robot's base), 0.126 m long, followed from -52 deg on. Detectors:
     - 20 touch sensors touch_00 ... touch_19 on box sites at the centres of 20 equal bins of the
       section, straddling the contour wall over its full height. A site counts as followed when
       its touch sensor read at least 1 N (the normal force of contacts inside it). Every site
       touched means the contact spanned at least 2.5 % ... 97.5 % of the section, i.e. >= 95 %
       of it was followed while in contact (record with sensor:touch_NN).
     - the workpiece's displacement (record body:workpiece): dragged when it moved more than
       5 mm from where it lay.
     - the site first_contact: where the task frame (the bearing centre, radius 11 mm) is at the
       first contact, at -52 deg (7 deg, 11 mm, before the section starts, so that a contact
       point seen 5 mm off still starts before the section), the true p* for the simulated
       vision (vision p_star=first_contact,0.005).
     The workpiece's pose is a placeholder: scene-set wp_x=-0.57, wp_y=-0.03 (m), wp_yaw=5
     (degrees about the vertical). Elliptic friction cones with impratio 10, as MuJoCo recommends
     for manipulation, and 5 noslip iterations: without them MuJoCo's soft friction lets the
     resting workpiece creep about 0.1 mm/s under an 8 N push; with them it holds still up to
     about 19 N and slides beyond (measured with a force at its centre of mass). -->
<mujoco model="contour">
  <option timestep="0.001" cone="elliptic" impratio="10" noslip_iterations="5"/>
  <default>
    <geom friction="0.05 0.005 0.0001"/>
  </default>
  <worldbody>
    <light pos="0 0 3" dir="0 0 -1"/>
    <geom name="table" type="box" pos="-0.55 -0.05 0.097" size="0.3 0.3 0.097" rgba="0.6 0.5 0.4 1"/>
    <geom name="mat" type="box" pos="-0.55 -0.05 0.197" size="0.25 0.25 0.003" friction="1 0.005 0.0001" rgba="0.15 0.15 0.15 1"/>
    <body name="workpiece" pos="${wp_x:--0.585} ${wp_y:--0.04} 0.2" euler="0 0 ${wp_yaw:-0}">
      <freejoint name="workpiece_free"/>
      <geom name="workpiece_foot" type="box" pos="0 0 0.004" size="0.055 0.055 0.004" mass="0.2" rgba="0.5 0.5 0.55 1"/>
      <geom name="workpiece_disk" type="cylinder" pos="0 0 0.023" size="0.08 0.015" mass="1.8" rgba="0.7 0.7 0.75 1"/>
      <site name="contour_00" type="box" size="0.005 0.003 0.016" pos="0.05875 -0.05430 0.023" euler="0 0 -42.75" rgba="0.9 0.2 0.2 0.4"/>
      <site name="contour_01" type="box" size="0.005 0.003 0.016" pos="0.06283 -0.04953 0.023" euler="0 0 -38.25" rgba="0.9 0.2 0.2 0.4"/>
      <site name="contour_02" type="box" size="0.005 0.003 0.016" pos="0.06652 -0.04445 0.023" euler="0 0 -33.75" rgba="0.9 0.2 0.2 0.4"/>
      <site name="contour_03" type="box" size="0.005 0.003 0.016" pos="0.06980 -0.03909 0.023" euler="0 0 -29.25" rgba="0.9 0.2 0.2 0.4"/>
      <site name="contour_04" type="box" size="0.005 0.003 0.016" pos="0.07265 -0.03349 0.023" euler="0 0 -24.75" rgba="0.9 0.2 0.2 0.4"/>
      <site name="contour_05" type="box" size="0.005 0.003 0.016" pos="0.07506 -0.02769 0.023" euler="0 0 -20.25" rgba="0.9 0.2 0.2 0.4"/>
      <site name="contour_06" type="box" size="0.005 0.003 0.016" pos="0.07700 -0.02172 0.023" euler="0 0 -15.75" rgba="0.9 0.2 0.2 0.4"/>
      <site name="contour_07" type="box" size="0.005 0.003 0.016" pos="0.07846 -0.01561 0.023" euler="0 0 -11.25" rgba="0.9 0.2 0.2 0.4"/>
      <site name="contour_08" type="box" size="0.005 0.003 0.016" pos="0.07945 -0.00940 0.023" euler="0 0 -6.75" rgba="0.9 0.2 0.2 0.4"/>
      <site name="contour_09" type="box" size="0.005 0.003 0.016" pos="0.07994 -0.00314 0.023" euler="0 0 -2.25" rgba="0.9 0.2 0.2 0.4"/>
      <site name="contour_10" type="box" size="0.005 0.003 0.016" pos="0.07994 0.00314 0.023" euler="0 0 2.25" rgba="0.9 0.2 0.2 0.4"/>
      <site name="contour_11" type="box" size="0.005 0.003 0.016" pos="0.07945 0.00940 0.023" euler="0 0 6.75" rgba="0.9 0.2 0.2 0.4"/>
      <site name="contour_12" type="box" size="0.005 0.003 0.016" pos="0.07846 0.01561 0.023" euler="0 0 11.25" rgba="0.9 0.2 0.2 0.4"/>
      <site name="contour_13" type="box" size="0.005 0.003 0.016" pos="0.07700 0.02172 0.023" euler="0 0 15.75" rgba="0.9 0.2 0.2 0.4"/>
      <site name="contour_14" type="box" size="0.005 0.003 0.016" pos="0.07506 0.02769 0.023" euler="0 0 20.25" rgba="0.9 0.2 0.2 0.4"/>
      <site name="contour_15" type="box" size="0.005 0.003 0.016" pos="0.07265 0.03349 0.023" euler="0 0 24.75" rgba="0.9 0.2 0.2 0.4"/>
      <site name="contour_16" type="box" size="0.005 0.003 0.016" pos="0.06980 0.03909 0.023" euler="0 0 29.25" rgba="0.9 0.2 0.2 0.4"/>
      <site name="contour_17" type="box" size="0.005 0.003 0.016" pos="0.06652 0.04445 0.023" euler="0 0 33.75" rgba="0.9 0.2 0.2 0.4"/>
      <site name="contour_18" type="box" size="0.005 0.003 0.016" pos="0.06283 0.04953 0.023" euler="0 0 38.25" rgba="0.9 0.2 0.2 0.4"/>
      <site name="contour_19" type="box" size="0.005 0.003 0.016" pos="0.05875 0.05430 0.023" euler="0 0 42.75" rgba="0.9 0.2 0.2 0.4"/>
      <site name="first_contact" type="sphere" size="0.003" pos="0.05603 -0.07171 0.023" rgba="0.1 0.9 0.1 1"/>
    </body>
  </worldbody>
  <sensor>
    <touch name="touch_00" site="contour_00"/>
    <touch name="touch_01" site="contour_01"/>
    <touch name="touch_02" site="contour_02"/>
    <touch name="touch_03" site="contour_03"/>
    <touch name="touch_04" site="contour_04"/>
    <touch name="touch_05" site="contour_05"/>
    <touch name="touch_06" site="contour_06"/>
    <touch name="touch_07" site="contour_07"/>
    <touch name="touch_08" site="contour_08"/>
    <touch name="touch_09" site="contour_09"/>
    <touch name="touch_10" site="contour_10"/>
    <touch name="touch_11" site="contour_11"/>
    <touch name="touch_12" site="contour_12"/>
    <touch name="touch_13" site="contour_13"/>
    <touch name="touch_14" site="contour_14"/>
    <touch name="touch_15" site="contour_15"/>
    <touch name="touch_16" site="contour_16"/>
    <touch name="touch_17" site="contour_17"/>
    <touch name="touch_18" site="contour_18"/>
    <touch name="touch_19" site="contour_19"/>
  </sensor>
</mujoco>
