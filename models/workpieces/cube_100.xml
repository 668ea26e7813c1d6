<!-- 100 mm cube: two perpendicular top edges meet at a corner. Frame: bottom centre, z up. -->
<mujoco>
  <geom name="wp_body" type="box" size="0.05 0.05 0.05" pos="0 0 0.05" material="workpiece"/>
</mujoco>
