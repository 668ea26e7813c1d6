<!-- The tracetwin robot cell. This first version holds the static cell: floor, work table and
     lights. The IA20 arm, end effector, teaching pen, tracker cameras and the workpieces are
     added by the cell issue (see models/README.md). -->
<mujoco model="tracetwin_cell">
  <compiler angle="radian" autolimits="true"/>
  <option integrator="implicitfast" timestep="0.002"/>

  <visual>
    <!-- Offscreen buffer large enough for the tracker's 1280x1024 cameras and the Kinect. -->
    <global offwidth="1280" offheight="1024"/>
    <!-- Tight clipping planes keep depth precision (REFERENCE.md §2); scaled by stat.extent. -->
    <map znear="0.01" zfar="5"/>
  </visual>
  <statistic extent="2" center="0.8 0 0.8"/>

  <default>
    <default class="visual">
      <geom group="2" contype="0" conaffinity="0"/>
    </default>
    <default class="collision">
      <geom group="3"/>
    </default>
  </default>

  <asset>
    <texture name="grid" type="2d" builtin="checker" rgb1="0.2 0.3 0.4" rgb2="0.1 0.2 0.3"
             width="512" height="512"/>
    <material name="floor" texture="grid" texrepeat="4 4" reflectance="0"/>
    <material name="table" rgba="0.55 0.45 0.35 1"/>
  </asset>

  <worldbody>
    <light name="top" pos="0.8 0 3" dir="0 0 -1" directional="true"/>
    <geom name="floor" type="plane" size="4 4 0.05" material="floor"/>
    <!-- Work table: top surface 0.75 m above the floor, centred 0.8 m in front of the robot
         base (thesis §2.3 cell, dimensions estimated). -->
    <body name="table" pos="0.8 0 0.725">
      <geom name="table_top" type="box" size="0.4 0.6 0.025" material="table"/>
    </body>
  </worldbody>
</mujoco>
