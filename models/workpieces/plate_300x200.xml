<!-- Flat plate 300 x 200 x 10 mm: paths drawn on a surface, not along an edge. Frame: bottom
     centre, z up. -->
<mujoco>
  <geom name="wp_body" type="box" size="0.15 0.1 0.005" pos="0 0 0.005" material="workpiece"/>
</mujoco>
