<!-- 250 x 120 x 80 mm cardboard-like box (thesis Fig. 6.17a: a 250x120 mm box; the 80 mm
     height is an ESTIMATE). Frame: bottom centre, z up. Task curves (sim::GroundTruth): its
     top edges. -->
<mujoco>
  <geom name="wp_body" type="box" size="0.125 0.06 0.04" pos="0 0 0.04" material="workpiece"/>
</mujoco>
