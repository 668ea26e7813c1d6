<!-- The teaching pen (thesis §4.2, Fig. 4.3a), a mocap body driven by sim::Operator. Frame:
     origin at the top marker's base, z along the pen toward the top. The tip is 150 mm below.
     Four markers, all pairwise distances different (47.8 ... 87.1 mm), one at the top. The
     operator's hand is a capsule around the grip that occludes markers and the workpiece. -->
<mujoco>
  <body name="pen" mocap="true" pos="0.65 0.2 0.6">
    <geom class="visual" type="capsule" size="0.006" fromto="0 0 -0.145 0 0 0" rgba="0.9 0.5 0.1 1"/>
    <!-- The shaft as an occluder for the tracker (group 3 like the other collision shapes). -->
    <geom name="pen_shaft" type="capsule" size="0.006" fromto="0 0 -0.145 0 0 -0.005" group="3"
          contype="0" conaffinity="0"/>
    <geom class="visual" type="sphere" size="0.004" pos="0 0 -0.146" rgba="0.2 0.2 0.2 1"/>
    <site name="pen_tip" pos="0 0 -0.15" size="0.002"/>
    <geom class="visual" type="capsule" size="0.003" fromto="0 0 -0.012 0.038 0 -0.012" rgba="0.3 0.3 0.3 1"/>
    <geom class="visual" type="capsule" size="0.003" fromto="0 0 0 -0.022 0.03 0" rgba="0.3 0.3 0.3 1"/>
    <geom class="visual" type="capsule" size="0.003" fromto="0 0 -0.032 0 -0.048 -0.032" rgba="0.3 0.3 0.3 1"/>
    <geom name="pen_m1" class="marker" pos="0 0 0.03"/>
    <geom name="pen_m2" class="marker" pos="0.038 0 -0.012"/>
    <geom name="pen_m3" class="marker" pos="-0.022 0.03 0"/>
    <geom name="pen_m4" class="marker" pos="0 -0.048 -0.032"/>
    <!-- The hand holding the grip (occluder, no contact). -->
    <geom name="hand" type="capsule" size="0.035" fromto="0.0 0.045 -0.11 0.0 0.02 -0.06" group="1"
          contype="0" conaffinity="0" rgba="0.85 0.65 0.55 1"/>
  </body>
</mujoco>
