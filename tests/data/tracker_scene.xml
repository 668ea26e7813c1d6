<!-- Test scene for the simulated tracker: the cell's six tracker cameras, the teaching pen,
     a pen with a symmetric (square) marker layout, and a mocap box to occlude them. -->
<mujoco model="tracker_scene">
  <compiler angle="radian"/>
  <option timestep="0.002"/>
  <default>
    <default class="visual">
      <geom group="2" contype="0" conaffinity="0"/>
    </default>
    <default class="marker">
      <geom type="sphere" size="0.0075" group="1" contype="0" conaffinity="0"/>
    </default>
  </default>
  <worldbody>
    <geom name="floor" type="plane" size="5 5 0.1"/>
    <site name="tracker_frame" pos="1.2 0.8 0" euler="0 0 0.5"/>
    <body name="occluder" mocap="true" pos="5 5 5">
      <geom name="occluder" type="box" size="0.4 0.4 0.01" group="0" contype="0" conaffinity="0"/>
    </body>
    <include file="../../models/pen.xml"/>
    <!-- Four markers on a 60 mm square: every distance repeats, so views are ambiguous. -->
    <body name="sympen" mocap="true" pos="0.65 -0.2 0.6">
      <geom class="visual" type="capsule" size="0.006" fromto="0 0 -0.145 0 0 0"/>
      <geom name="sympen_m1" class="marker" pos="0.03 0.03 0"/>
      <geom name="sympen_m2" class="marker" pos="-0.03 0.03 0"/>
      <geom name="sympen_m3" class="marker" pos="-0.03 -0.03 0"/>
      <geom name="sympen_m4" class="marker" pos="0.03 -0.03 0"/>
    </body>
    <body name="tracker_cam1" pos="2.6419 1.1500 2.0000">
      <geom class="visual" type="box" size="0.04 0.04 0.05" rgba="0.15 0.15 0.15 1"/>
      <camera name="tracker_cam1" xyaxes="-0.500000 0.866025 0.000000 -0.450287 -0.259973 0.854199" fovy="46.09"/>
    </body>
    <body name="tracker_cam2" pos="0.6500 2.3000 2.2500">
      <geom class="visual" type="box" size="0.04 0.04 0.05" rgba="0.15 0.15 0.15 1"/>
      <camera name="tracker_cam2" xyaxes="-1.000000 0.000000 0.000000 -0.000000 -0.582908 0.812538" fovy="46.09"/>
    </body>
    <body name="tracker_cam3" pos="-1.3419 1.1500 2.5000">
      <geom class="visual" type="box" size="0.04 0.04 0.05" rgba="0.15 0.15 0.15 1"/>
      <camera name="tracker_cam3" xyaxes="-0.500000 -0.866025 0.000000 0.551556 -0.318441 0.770962" fovy="46.09"/>
    </body>
    <body name="tracker_cam4" pos="-1.3419 -1.1500 2.0000">
      <geom class="visual" type="box" size="0.04 0.04 0.05" rgba="0.15 0.15 0.15 1"/>
      <camera name="tracker_cam4" xyaxes="0.500000 -0.866025 0.000000 0.450287 0.259973 0.854199" fovy="46.09"/>
    </body>
    <body name="tracker_cam5" pos="0.6500 -2.3000 2.2500">
      <geom class="visual" type="box" size="0.04 0.04 0.05" rgba="0.15 0.15 0.15 1"/>
      <camera name="tracker_cam5" xyaxes="1.000000 -0.000000 0.000000 0.000000 0.582908 0.812538" fovy="46.09"/>
    </body>
    <body name="tracker_cam6" pos="2.6419 -1.1500 2.5000">
      <geom class="visual" type="box" size="0.04 0.04 0.05" rgba="0.15 0.15 0.15 1"/>
      <camera name="tracker_cam6" xyaxes="0.500000 0.866025 -0.000000 -0.551556 0.318441 0.770962" fovy="46.09"/>
    </body>
  </worldbody>
</mujoco>
